#pragma once
// The training set: Bandai Namco motion (both archives) as normalised features with labels,
// phrases and splits, stored in one binary file (DIR/dataset.bin) that load() memory-maps.
// Side files for people and scripts: mean.npy, std.npy, clips.tsv, summary.txt.
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/skeleton/skeleton.hpp"

namespace anim::data {

struct ClipInfo {
  std::string name;             // file stem, e.g. "dataset-2_walk_elderly_001"
  std::string content;          // canonical action name (phrases.hpp), e.g. "wave right hand"
  std::string style;            // canonical style name, e.g. "elderly"
  int dataset = 0;              // 1 or 2 (which Bandai archive)
  std::string split;            // "train", "val", "test"
  bool held_out_combo = false;  // (content, style) never in train; always split "test"
  int64_t offset = 0;           // first row in the feature matrix
  int64_t length = 0;           // feature frames
  std::string raw_content;      // label as in the file name ("wave-right-hand")
  std::string raw_style;
};

struct BuildOptions {
  std::string data_dir;  // folder with the two .tar.xz archives (default: shared data)
  std::string out_dir;   // where dataset.bin and side files go
  std::string work_dir;  // extraction folder; empty -> <out_dir>/.extract (removed after)
  bool keep_extracted = false;
  uint64_t seed = 20240607;   // split seed (documented in docs/data.md)
  double val_fraction = 0.1;  // per content label
  double test_fraction = 0.1;
  // (content, style) canonical names held out of training; empty -> default_held_out_combos().
  std::vector<std::pair<std::string, std::string>> held_out;
  int threads = 2;
  double std_floor = 1e-3;  // std below this is raised to it (near-constant features)
  int64_t max_clips = -1;   // >0 limits the number of clips (tests)
};

std::vector<std::pair<std::string, std::string>> default_held_out_combos();

class MotionDataset {
 public:
  static Result<MotionDataset> load(const std::string& dir);  // mmap of DIR/dataset.bin

  int64_t feature_dim() const;
  int fps() const;  // 30
  const std::vector<ClipInfo>& clips() const;
  const float* features(size_t clip) const;  // normalised, [length, F] row-major
  int64_t total_frames() const;              // rows in the matrix
  const float* all_features() const;         // [total_frames, F]
  const std::vector<float>& mean() const;
  const std::vector<float>& std() const;
  const skeleton::Skeleton& skeleton() const;
  const skeleton::FeatureLayout& layout() const;
  std::vector<std::string> phrases(size_t clip) const;  // phrases_for(content, style)
  // Indices of clips in a split ("train", "val", "test").
  std::vector<size_t> clips_in_split(const std::string& split) const;

  MotionDataset();
  ~MotionDataset();
  MotionDataset(MotionDataset&&) noexcept;
  MotionDataset& operator=(MotionDataset&&) noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Extracts the archives, reads every BVH, computes features at 30 fps, normalises, assigns splits
// and writes DIR. Prints progress and the summary to `progress`.
Status build_dataset(const BuildOptions& options, std::ostream& progress);

// Split assignment (exposed for tests): deterministic for a given seed and clip list; clips of a
// held-out combo go to "test" with held_out_combo = true; the rest is stratified by content.
void assign_splits(std::vector<ClipInfo>& clips, const BuildOptions& options);

// Human-readable summary (clips, frames, hours, per content/style, per split).
std::string summarize(const std::vector<ClipInfo>& clips, int fps);

}  // namespace anim::data
