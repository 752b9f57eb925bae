#include "runtime/app/motionctl/record.hpp"

#include <algorithm>
#include <fstream>
#include <map>

#include "runtime/core/npy.hpp"

namespace anim::motionctl {
namespace {

// b - a for a < b without overflow: indices come from the network and may be anything.
uint64_t distance(int64_t a, int64_t b) {
  return static_cast<uint64_t>(b) - static_cast<uint64_t>(a);
}

}  // namespace

Arrival Recorder::add(mpk::DecodedFrame f) {
  if (newest_ != std::numeric_limits<int64_t>::min()) {
    // Frame indices start again at 0 when motiond restarts; merging the two runs would
    // interleave them. A small step back is a reordered message, not a restart.
    if (f.index < newest_ && distance(f.index, newest_) > 30) return Arrival::kRestarted;
    if (f.index > newest_ && distance(newest_, f.index) > kMaxFilledGap) return Arrival::kJumped;
  }
  newest_ = std::max(newest_, f.index);
  rec_.frames.push_back(std::move(f));
  return Arrival::kKept;
}

Status write_recording(const std::string& path, const Recording& r, const std::string& source) {
  if (r.frames.empty())
    return error(Errc::kNotFound, "record: no frames received (is motiond streaming?)");
  std::string base = path;
  if (base.size() > 4 && base.substr(base.size() - 4) == ".npy") base.resize(base.size() - 4);
  std::map<int64_t, const mpk::DecodedFrame*> by_index;
  for (const auto& f : r.frames) by_index[f.index] = &f;
  for (auto it = std::next(by_index.begin()); it != by_index.end(); ++it) {
    if (distance(std::prev(it)->first, it->first) > kMaxFilledGap) {
      by_index.erase(it, by_index.end());
      break;
    }
  }
  const int64_t first = by_index.begin()->first, last = by_index.rbegin()->first;
  const size_t J3 = by_index.begin()->second->joints.size();
  if (J3 == 0 || J3 % 3 != 0)
    return error(Errc::kInvalidArgument, "record: frames carry no joints");
  // Rows, not indices, from here on: an index may sit at INT64_MAX, where i + 1 overflows.
  const int64_t N = static_cast<int64_t>(distance(first, last)) + 1;
  std::vector<float> data(static_cast<size_t>(N) * J3, 0.f);
  std::vector<float> yaw(static_cast<size_t>(N), 0.f);
  std::vector<uint64_t> seg(static_cast<size_t>(N), 0);
  mpk::Array filled;
  const mpk::DecodedFrame* prev = nullptr;
  size_t prev_row = 0;
  for (const auto& [i, f] : by_index) {
    if (f->joints.size() != J3) continue;
    const size_t row = static_cast<size_t>(distance(first, i));
    std::copy(f->joints.begin(), f->joints.end(),
              data.begin() + static_cast<std::ptrdiff_t>(row * J3));
    yaw[row] = f->root_yaw;
    seg[row] = f->segment_id;
    if (prev && row - prev_row > 1) {
      for (size_t rk = prev_row + 1; rk < row; ++rk) {
        const float u = static_cast<float>(rk - prev_row) / static_cast<float>(row - prev_row);
        for (size_t c = 0; c < J3; ++c)
          data[rk * J3 + c] = (1 - u) * prev->joints[c] + u * f->joints[c];
        yaw[rk] = (1 - u) * prev->root_yaw + u * f->root_yaw;
        seg[rk] = u < 0.5f ? prev->segment_id : f->segment_id;
        filled.emplace_back(static_cast<int64_t>(rk));
      }
    }
    prev = f;
    prev_row = row;
  }
  const int64_t J = static_cast<int64_t>(J3 / 3);
  if (Status s = npy::write(base + ".npy", {N, J, 3}, data); !s) return s;

  // Segments as record-relative half-open frame ranges.
  mpk::Array segs;
  std::map<uint64_t, std::string> texts;
  for (const auto& [i, f] : by_index) texts.emplace(f->segment_id, f->text);
  int64_t start = 0;
  for (int64_t k = 1; k <= N; ++k) {
    if (k == N || seg[static_cast<size_t>(k)] != seg[static_cast<size_t>(start)]) {
      mpk::Map s;
      s.emplace_back("segment_id", mpk::Value(seg[static_cast<size_t>(start)]));
      s.emplace_back("text", mpk::Value(texts[seg[static_cast<size_t>(start)]]));
      s.emplace_back("start", mpk::Value(start));
      s.emplace_back("end", mpk::Value(k));
      segs.emplace_back(std::move(s));
      start = k;
    }
  }
  mpk::Map j;
  j.emplace_back("format", mpk::Value("flowmotion.stream_record"));
  j.emplace_back("version", mpk::Value(1));
  const mpk::Value* fps = r.meta.find("fps");
  j.emplace_back("fps", fps ? *fps : mpk::Value(30.0));
  j.emplace_back("frames", mpk::Value(N));
  j.emplace_back("joints", mpk::Value(J));
  j.emplace_back("npy", mpk::Value(base.substr(base.find_last_of('/') + 1) + ".npy"));
  j.emplace_back("first_stream_frame", mpk::Value(first));
  for (const char* k : {"joint_names", "parents", "units", "frame", "up", "model", "fake"}) {
    if (const mpk::Value* v = r.meta.find(k)) j.emplace_back(k, *v);
  }
  j.emplace_back("source", mpk::Value(source));
  j.emplace_back("segments", mpk::Value(std::move(segs)));
  mpk::Array yaws;
  for (float y : yaw) yaws.emplace_back(static_cast<double>(y));
  j.emplace_back("root_yaw", mpk::Value(std::move(yaws)));
  j.emplace_back("filled_frames", mpk::Value(std::move(filled)));
  std::ofstream out(base + ".json");
  if (!out) return error(Errc::kIoError, "record: cannot write " + base + ".json");
  out << mpk::to_json(mpk::Value(std::move(j))) << "\n";
  out.close();  // a short sidecar sits in the buffer until close, where a full disk shows
  return out.good() ? Status::ok()
                    : error(Errc::kIoError, "record: write failed: " + base + ".json");
}

}  // namespace anim::motionctl
