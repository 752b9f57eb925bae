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

// At most `max_clips` clips (<= 0: all), spread over both archives rather than the first N
// names.
std::vector<BandaiClip> select_clips(std::vector<BandaiClip> files, int64_t max_clips) {
  if (max_clips > 0 && static_cast<int64_t>(files.size()) > max_clips) {
    std::vector<BandaiClip> picked;
    const double step = static_cast<double>(files.size()) / static_cast<double>(max_clips);
    for (int64_t i = 0; i < max_clips; ++i) {
      picked.push_back(files[static_cast<size_t>(static_cast<double>(i) * step)]);
    }
    files = std::move(picked);
  }
  return files;
}

// Every clip's features and frame count, parsed on `threads` threads; the skeleton of the
// first clip.
struct ParsedClips {
  std::vector<std::vector<float>> feats;
  std::vector<int64_t> lengths;
  skeleton::Skeleton first_skeleton;
};

Result<ParsedClips> read_features(const std::vector<BandaiClip>& files, int threads,
                                  std::ostream& progress) {
  ParsedClips out;
  out.feats.resize(files.size());
  out.lengths.assign(files.size(), 0);
  std::vector<std::string> errors;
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
        out.feats[i] = std::move(r).value();
        out.lengths[i] = n;
        if (i == 0) out.first_skeleton = sk;
      }
      const size_t d = ++done;
      if (d % 500 == 0 || d == files.size()) {
        progress << "  " << d << "/" << files.size() << " clips\n" << std::flush;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  if (!errors.empty()) {
    std::string msg = std::to_string(errors.size()) + " of " + std::to_string(files.size()) +
                      " clips failed; first: " + errors.front();
    return error(Errc::kParseError, msg);
  }
  return out;
}

// The clip table: names, raw and canonical labels, rows in the cache; `rows` gets the total.
std::vector<ClipInfo> label_clips(const std::vector<BandaiClip>& files,
                                  const std::vector<int64_t>& lengths, int64_t& rows) {
  std::vector<ClipInfo> clips(files.size());
  rows = 0;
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
  return clips;
}

// Per-feature mean and std (floored at std_floor; `floored` counts those).
struct FeatureStats {
  std::vector<float> mean, stdv;
  int floored = 0;
};

// Mean/std over the training split only, so validation/test stay unseen.
Result<FeatureStats> train_stats(const std::vector<ClipInfo>& clips,
                                 const std::vector<std::vector<float>>& feats, int64_t F,
                                 double std_floor) {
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
  FeatureStats st;
  st.mean.resize(static_cast<size_t>(F));
  st.stdv.resize(static_cast<size_t>(F));
  for (int64_t k = 0; k < F; ++k) {
    const double m = sum[static_cast<size_t>(k)] / static_cast<double>(n_train);
    const double var =
        std::max(0.0, sq[static_cast<size_t>(k)] / static_cast<double>(n_train) - m * m);
    double s = std::sqrt(var);
    if (s < std_floor) {
      s = std_floor;
      ++st.floored;
    }
    st.mean[static_cast<size_t>(k)] = static_cast<float>(m);
    st.stdv[static_cast<size_t>(k)] = static_cast<float>(s);
  }
  return st;
}

// All clips normalised into one [rows, F] block at their offsets; each clip's own features
// are freed as it is copied.
std::vector<float> normalise_all(const std::vector<ClipInfo>& clips,
                                 std::vector<std::vector<float>>& feats, int64_t F, int64_t rows,
                                 const FeatureStats& st) {
  std::vector<float> all(static_cast<size_t>(rows * F));
  for (size_t i = 0; i < clips.size(); ++i) {
    float* dst = all.data() + clips[i].offset * F;
    const auto& f = feats[i];
    for (int64_t r = 0; r < clips[i].length; ++r) {
      for (int64_t k = 0; k < F; ++k) {
        dst[r * F + k] = (f[static_cast<size_t>(r * F + k)] - st.mean[static_cast<size_t>(k)]) /
                         st.stdv[static_cast<size_t>(k)];
      }
    }
    std::vector<float>().swap(feats[i]);
  }
  return all;
}

// Writes the cache under a temporary name and renames it into place; returns its path.
Result<std::string> write_cache(const std::string& out_dir, const skeleton::FeatureLayout& layout,
                                int64_t rows, const skeleton::Skeleton& first_skeleton,
                                const std::vector<ClipInfo>& clips, const FeatureStats& st,
                                const std::vector<float>& all) {
  cache::Header h;
  h.layout = layout.name;
  h.fps = layout.fps;
  h.dim = layout.dim;
  h.rows = rows;
  h.skeleton = first_skeleton.num_joints() > 0 ? first_skeleton : layout.skeleton;
  h.clips = clips;
  const std::string bin = out_dir + "/" + cache::kFileName;
  const std::string tmp = bin + ".tmp";
  if (Status s = cache::write(tmp, h, st.mean, st.stdv, all.data()); !s) return s;
  std::error_code ec;
  fs::rename(tmp, bin, ec);
  if (ec) return error(Errc::kIoError, bin + ": rename failed (" + ec.message() + ")");
  return bin;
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
  const std::vector<BandaiClip> files = select_clips(std::move(listed).value(), options.max_clips);
  progress << "reading " << files.size() << " BVH files with " << options.threads << " threads\n"
           << std::flush;

  const auto& layout = skeleton::bandai_layout();
  const int64_t F = layout.dim;
  auto parsed = read_features(files, options.threads, progress);
  if (!parsed) return parsed.status();
  const double t_parse = seconds_since(t0) - t_extract;

  int64_t rows = 0;
  std::vector<ClipInfo> clips = label_clips(files, parsed->lengths, rows);
  assign_splits(clips, options);
  auto st = train_stats(clips, parsed->feats, F, options.std_floor);
  if (!st) return st.status();
  const std::vector<float> all = normalise_all(clips, parsed->feats, F, rows, *st);

  const double t_stats = seconds_since(t0) - t_extract - t_parse;
  auto bin = write_cache(options.out_dir, layout, rows, parsed->first_skeleton, clips, *st, all);
  if (!bin) return bin.status();
  const std::string summary = summarize(clips, layout.fps);
  if (Status s = write_side_files(options.out_dir, clips, st->mean, st->stdv, summary); !s)
    return s;
  const double t_write = seconds_since(t0) - t_extract - t_parse - t_stats;
  if (!options.keep_extracted && options.work_dir.empty()) fs::remove_all(work, ec);

  char buf[256];
  progress << summary;
  std::snprintf(buf, sizeof buf,
                "features: layout %s, %lld-D, %d fps; %d of %lld std values floored at %g\n",
                layout.name.c_str(), static_cast<long long>(F), layout.fps, st->floored,
                static_cast<long long>(F), options.std_floor);
  progress << buf;
  std::snprintf(
      buf, sizeof buf,
      "time: extract %.1f s, parse+features %.1f s, stats+normalise %.1f s, write %.1f s, "
      "total %.1f s; wrote %s (%.1f MB)\n",
      t_extract, t_parse, t_stats, t_write, seconds_since(t0), bin->c_str(),
      static_cast<double>(fs::file_size(*bin, ec)) / 1e6);
  progress << buf << std::flush;
  return Status::ok();
}

}  // namespace anim::data
