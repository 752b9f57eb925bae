#pragma once
// Training batches: random crops (min_crop..max_crop frames) of random clips, each with a random
// phrase of its clip, zero-padded to the longest crop with a validity mask. Sampling uses the
// caller's std::mt19937_64 so checkpoints can store and restore it for exact resume.
#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::data {
class MotionDataset;
}
namespace anim::skeleton {
struct FeatureLayout;
}

namespace anim::train {

// Draws from the caller's std::mt19937_64 with explicit arithmetic (not the <random>
// distributions, whose algorithms are implementation-defined), so the same seed gives the same
// training run on every toolchain and a checkpointed RNG resumes it exactly.
uint64_t uniform_below(std::mt19937_64& rng, uint64_t n);  // [0, n); 0 when n <= 1
double uniform01(std::mt19937_64& rng);                    // [0, 1) from 53 random bits

struct TrainingClip {
  std::string name;
  const float* features = nullptr;  // normalised [length, F] row-major (not owned)
  int64_t length = 0;
  std::vector<std::string> phrases;
  std::string group;  // content label, for content-balanced sampling
};

struct ClipSet {
  int64_t feature_dim = 0;
  std::vector<TrainingClip> clips;
  // What speed augmentation needs to decode and re-encode a crop: the feature layout and the
  // normalisation the features are stored with. Absent (null / empty) for synthetic sets.
  const skeleton::FeatureLayout* layout = nullptr;
  std::vector<float> mean, stdv;
  int64_t total_frames() const;
};

// Clips of one split of the dataset; held-out combinations never appear in "train".
ClipSet clips_from_dataset(const data::MotionDataset& ds, const std::string& split);

struct Batch {
  torch::Tensor x0;    // [B, T, F] float, zero beyond each crop
  torch::Tensor mask;  // [B, T] bool
  std::vector<std::string> texts;
  std::vector<int64_t> lengths;
  std::vector<double> speeds;    // playback speed of each crop (1 = as captured)
  std::vector<size_t> clips;     // index into the ClipSet
  std::vector<int64_t> offsets;  // first source frame of each crop
  int64_t valid_frames = 0;
  // Two-segment compositions (CropSampler::set_composition); empty when that is off. splits[b]
  // is the first frame of the second segment (= lengths[b] for a single-text crop), texts2[b]
  // its phrase (empty for a single-text crop).
  std::vector<int64_t> splits;
  std::vector<std::string> texts2;
  std::vector<size_t> clips2;     // the second part's clip (= clips[b] for a single-text crop)
  std::vector<int64_t> offsets2;  // its first source frame, at output frame splits - blend / 2
  bool has_compositions() const;
};

// Two-segment training crops: with probability `prob` a crop of L frames becomes the first
// part of its own clip followed by a crop of a clip with another content label, the two
// cross-faded over `blend` frames around the split, each part with its own phrase. Bandai's
// clips hold one action each, so without them the model never sees a frame whose neighbours
// within the RPE horizon carry another text, and at a boundary the neighbours' action drowns
// the segment's own (docs/model.md, "Attention window"). Off (prob 0) draws nothing extra.
struct Composition {
  double prob = 0.0;
  int64_t blend = 10;        // frames of the cross-fade, centred on the split
  int64_t min_segment = 15;  // frames each side keeps at least
};

// Speed augmentation: with probability `prob`, a crop of a clip whose content is in `contents`
// (empty = every content) is the clip played back at a speed drawn uniformly from
// [1, max_speed] (skeleton::retime_features). The capture has each gesture at its performers'
// pace only; every bow in it lasts 2.3 s or more, so a 2 s "bow" was only ever seen as part of
// one. Off (prob 0) draws nothing extra from the RNG, so earlier runs replay exactly.
struct SpeedAugment {
  double prob = 0.0;
  double max_speed = 1.0;
  std::vector<std::string> contents;
};

class CropSampler {
 public:
  // content_balance b in [0, 1] weights each clip by 1 / n^b, n = clips of its group: 0 picks
  // clips uniformly (the reference's behaviour), 1 makes every group equally likely. Bandai's
  // groups range from 1 clip (kick) to 349 (raise right hand), so with 0 a kick is seen once
  // per ~2,200 samples.
  CropSampler(const ClipSet& set, int64_t min_crop, int64_t max_crop, double content_balance = 0.0);
  // Refused when the set has no layout/normalisation or the numbers are out of range.
  Status set_speed_augment(const SpeedAugment& a);
  // Refused when the numbers are out of range or the set has a single content label.
  Status set_composition(const Composition& c);
  // On: one target length L per batch, each crop min(L, clip): batches pad only where a clip is
  // shorter than L, where per-crop lengths padded every batch to its longest crop (~40% of
  // the frames of 30-200 frame crops). Off (the default) keeps earlier runs' draws exactly.
  void set_batch_length(bool on) { batch_length_ = on; }
  // Clips shorter than min_crop are used whole.
  Batch next(int64_t batch_size, std::mt19937_64& rng) const;

 private:
  size_t pick_clip(std::mt19937_64& rng) const;
  bool speed_eligible(const TrainingClip& c) const;
  void compose(Batch& out, int64_t b, std::mt19937_64& rng) const;

  const ClipSet& set_;
  int64_t min_crop_, max_crop_;
  std::vector<double> cumulative_;  // empty: uniform over clips
  SpeedAugment speed_;
  Composition composition_;
  bool batch_length_ = false;
};

}  // namespace anim::train
