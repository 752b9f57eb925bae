// `motion dataset build`: archives -> features -> normalised cache.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <ostream>
#include <thread>

#include "runtime/core/npy.hpp"
#include "runtime/data/bandai.hpp"
#include "runtime/data/cache_format.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/labels/phrases.hpp"

namespace fs = std::filesystem;

namespace anim::data {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Status write_side_files(const std::string& out, const std::vector<ClipInfo>& clips,
                        const std::vector<float>& mean, const std::vector<float>& stdv,
                        const std::string& summary) {
  const auto F = static_cast<int64_t>(mean.size());
  if (Status s = npy::write(out + "/mean.npy", {F}, mean); !s) return s;
  if (Status s = npy::write(out + "/std.npy", {F}, stdv); !s) return s;
  std::ofstream tsv(out + "/clips.tsv");
  tsv << "name\tcontent\tstyle\tdataset\tsplit\theld_out_combo\toffset\tlength\traw_content\t"
         "raw_style\n";
  for (const auto& c : clips) {
    tsv << c.name << '\t' << c.content << '\t' << c.style << '\t' << c.dataset << '\t' << c.split
        << '\t' << (c.held_out_combo ? 1 : 0) << '\t' << c.offset << '\t' << c.length << '\t'
        << c.raw_content << '\t' << c.raw_style << '\n';
  }
  std::ofstream sum(out + "/summary.txt");
  sum << summary;
  tsv.close();  // buffers are written at close, where a full disk shows
  sum.close();
  if (!tsv || !sum) return error(Errc::kIoError, out + ": writing clips.tsv/summary.txt failed");
  return Status::ok();
}

}  // namespace

Status build_dataset(const BuildOptions& options, std::ostream& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.out_dir.empty())
    return error(Errc::kInvalidArgument, "dataset build: --out is required");
  if (options.data_dir.empty())
    return error(Errc::kInvalidArgument, "dataset build: no data folder");
  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (ec) return error(Errc::kIoError, options.out_dir + ": cannot create (" + ec.message() + ")");
  const std::string work =
      options.work_dir.empty() ? options.out_dir + "/.extract" : options.work_dir;
  if (Status s = extract_archives(options.data_dir, work, progress); !s) return s;
  const double t_extract = seconds_since(t0);
  auto listed = list_clips(work);
  if (!listed) return listed.status();
  std::vector<BandaiClip> files = std::move(listed).value();
  if (options.max_clips > 0 && static_cast<int64_t>(files.size()) > options.max_clips) {
    // Keep a spread over both archives rather than the first N names.
    std::vector<BandaiClip> picked;
    const double step = static_cast<double>(files.size()) / static_cast<double>(options.max_clips);
    for (int64_t i = 0; i < options.max_clips; ++i) {
      picked.push_back(files[static_cast<size_t>(static_cast<double>(i) * step)]);
    }
    files = std::move(picked);
  }
  progress << "reading " << files.size() << " BVH files with " << options.threads << " threads\n"
           << std::flush;

  const auto& layout = skeleton::bandai_layout();
  const int64_t F = layout.dim;
  std::vector<std::vector<float>> feats(files.size());
  std::vector<int64_t> lengths(files.size(), 0);
  std::vector<std::string> errors;
  skeleton::Skeleton first_skeleton;
  std::mutex mu;
  std::atomic<size_t> next{0}, done{0};
  auto worker = [&] {
    while (true) {
      const size_t i = next.fetch_add(1);
      if (i >= files.size()) return;
      int64_t n = 0;
      skeleton::Skeleton sk;
      auto r = bandai_clip_features(files[i].path, &n, i == 0 ? &sk : nullptr);
      std::lock_guard<std::mutex> lock(mu);
      if (!r) {
        errors.push_back(r.message());
      } else {
        feats[i] = std::move(r).value();
        lengths[i] = n;
        if (i == 0) first_skeleton = sk;
      }
      const size_t d = ++done;
      if (d % 500 == 0 || d == files.size()) {
        progress << "  " << d << "/" << files.size() << " clips\n" << std::flush;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, options.threads); ++t) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  if (!errors.empty()) {
    std::string msg = std::to_string(errors.size()) + " of " + std::to_string(files.size()) +
                      " clips failed; first: " + errors.front();
    return error(Errc::kParseError, msg);
  }
  const double t_parse = seconds_since(t0) - t_extract;

  std::vector<ClipInfo> clips(files.size());
  int64_t rows = 0;
  for (size_t i = 0; i < files.size(); ++i) {
    ClipInfo& c = clips[i];
    c.name = files[i].name;
    c.dataset = files[i].dataset;
    c.raw_content = files[i].raw_content;
    c.raw_style = files[i].raw_style;
    c.content = canonical_content(c.raw_content);
    c.style = canonical_style(c.raw_style);
    c.offset = rows;
    c.length = lengths[i];
    rows += c.length;
  }
  assign_splits(clips, options);

  // Mean/std over the training split only, so validation/test stay unseen.
  std::vector<double> sum(static_cast<size_t>(F), 0.0), sq(static_cast<size_t>(F), 0.0);
  int64_t n_train = 0;
  for (size_t i = 0; i < clips.size(); ++i) {
    if (clips[i].split != "train") continue;
    const auto& f = feats[i];
    for (int64_t r = 0; r < clips[i].length; ++r) {
      for (int64_t k = 0; k < F; ++k) {
        const double x = f[static_cast<size_t>(r * F + k)];
        sum[static_cast<size_t>(k)] += x;
        sq[static_cast<size_t>(k)] += x * x;
      }
    }
    n_train += clips[i].length;
  }
  if (n_train == 0) return error(Errc::kInvalidArgument, "dataset build: no training frames");
  std::vector<float> mean(static_cast<size_t>(F)), stdv(static_cast<size_t>(F));
  int floored = 0;
  for (int64_t k = 0; k < F; ++k) {
    const double m = sum[static_cast<size_t>(k)] / static_cast<double>(n_train);
    const double var =
        std::max(0.0, sq[static_cast<size_t>(k)] / static_cast<double>(n_train) - m * m);
    double s = std::sqrt(var);
    if (s < options.std_floor) {
      s = options.std_floor;
      ++floored;
    }
    mean[static_cast<size_t>(k)] = static_cast<float>(m);
    stdv[static_cast<size_t>(k)] = static_cast<float>(s);
  }
  std::vector<float> all(static_cast<size_t>(rows * F));
  for (size_t i = 0; i < clips.size(); ++i) {
    float* dst = all.data() + clips[i].offset * F;
    const auto& f = feats[i];
    for (int64_t r = 0; r < clips[i].length; ++r) {
      for (int64_t k = 0; k < F; ++k) {
        dst[r * F + k] = (f[static_cast<size_t>(r * F + k)] - mean[static_cast<size_t>(k)]) /
                         stdv[static_cast<size_t>(k)];
      }
    }
    std::vector<float>().swap(feats[i]);
  }

  const double t_stats = seconds_since(t0) - t_extract - t_parse;
  cache::Header h;
  h.layout = layout.name;
  h.fps = layout.fps;
  h.dim = F;
  h.rows = rows;
  h.skeleton = first_skeleton.num_joints() > 0 ? first_skeleton : layout.skeleton;
  h.clips = clips;
  const std::string bin = options.out_dir + "/" + cache::kFileName;
  const std::string tmp = bin + ".tmp";
  if (Status s = cache::write(tmp, h, mean, stdv, all.data()); !s) return s;
  fs::rename(tmp, bin, ec);
  if (ec) return error(Errc::kIoError, bin + ": rename failed (" + ec.message() + ")");
  const std::string summary = summarize(clips, layout.fps);
  if (Status s = write_side_files(options.out_dir, clips, mean, stdv, summary); !s) return s;
  const double t_write = seconds_since(t0) - t_extract - t_parse - t_stats;
  if (!options.keep_extracted && options.work_dir.empty()) fs::remove_all(work, ec);

  char buf[256];
  progress << summary;
  std::snprintf(buf, sizeof buf,
                "features: layout %s, %lld-D, %d fps; %d of %lld std values floored at %g\n",
                layout.name.c_str(), static_cast<long long>(F), layout.fps, floored,
                static_cast<long long>(F), options.std_floor);
  progress << buf;
  std::snprintf(
      buf, sizeof buf,
      "time: extract %.1f s, parse+features %.1f s, stats+normalise %.1f s, write %.1f s, "
      "total %.1f s; wrote %s (%.1f MB)\n",
      t_extract, t_parse, t_stats, t_write, seconds_since(t0), bin.c_str(),
      static_cast<double>(fs::file_size(bin, ec)) / 1e6);
  progress << buf << std::flush;
  return Status::ok();
}

}  // namespace anim::data
