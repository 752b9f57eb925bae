#include "runtime/train/batch_sampler.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

#include "runtime/data/dataset.hpp"
#include "runtime/skeleton/retime.hpp"

namespace anim::train {

uint64_t uniform_below(std::mt19937_64& rng, uint64_t n) { return n <= 1 ? 0 : rng() % n; }

double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

int64_t ClipSet::total_frames() const {
  int64_t n = 0;
  for (const auto& c : clips) n += c.length;
  return n;
}

ClipSet clips_from_dataset(const data::MotionDataset& ds, const std::string& split) {
  ClipSet set;
  set.feature_dim = ds.feature_dim();
  const auto& info = ds.clips();
  for (size_t i : ds.clips_in_split(split)) {
    if (split == "train" && info[i].held_out_combo) continue;
    if (info[i].length < 2) continue;
    set.clips.push_back(
        {info[i].name, ds.features(i), info[i].length, ds.phrases(i), info[i].content});
  }
  set.layout = &ds.layout();
  set.mean = ds.mean();
  set.stdv = ds.std();
  return set;
}

CropSampler::CropSampler(const ClipSet& set, int64_t min_crop, int64_t max_crop,
                         double content_balance)
    : set_(set), min_crop_(min_crop), max_crop_(max_crop) {
  if (content_balance <= 0.0 || set.clips.empty()) return;
  std::map<std::string, int64_t> count;
  for (const auto& c : set.clips) ++count[c.group];
  double total = 0;
  for (const auto& c : set.clips) {
    total += 1.0 / std::pow(static_cast<double>(count[c.group]), content_balance);
    cumulative_.push_back(total);
  }
  for (double& v : cumulative_) v /= total;
}

size_t CropSampler::pick_clip(std::mt19937_64& rng) const {
  if (cumulative_.empty()) return static_cast<size_t>(uniform_below(rng, set_.clips.size()));
  auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), uniform01(rng));
  return std::min(static_cast<size_t>(it - cumulative_.begin()), cumulative_.size() - 1);
}

Status CropSampler::set_speed_augment(const SpeedAugment& a) {
  if (!(a.prob >= 0.0 && a.prob <= 1.0))
    return error(Errc::kInvalidArgument, "speed augmentation: prob must be in [0, 1]");
  if (!(a.max_speed >= 1.0 && a.max_speed <= 4.0))
    return error(Errc::kInvalidArgument, "speed augmentation: max speed must be in [1, 4]");
  if (a.prob > 0.0) {
    const auto F = static_cast<size_t>(set_.feature_dim);
    if (set_.layout == nullptr || set_.layout->dim != set_.feature_dim || set_.mean.size() != F ||
        set_.stdv.size() != F) {
      return error(Errc::kInvalidArgument,
                   "speed augmentation needs the clips' feature layout and normalisation (a "
                   "dataset cache); this clip set has none");
    }
  }
  speed_ = a;
  return Status::ok();
}

Status CropSampler::set_composition(const Composition& c) {
  if (!(c.prob >= 0.0 && c.prob <= 1.0))
    return error(Errc::kInvalidArgument, "compositions: prob must be in [0, 1]");
  if (c.blend < 0 || c.blend > 100)
    return error(Errc::kInvalidArgument, "compositions: blend must be 0..100 frames");
  if (c.min_segment < 1 || c.min_segment < c.blend / 2)
    return error(Errc::kInvalidArgument,
                 "compositions: min_segment must be at least 1 and half the blend");
  if (c.prob > 0.0) {
    bool two = false;
    for (const auto& k : set_.clips) two = two || k.group != set_.clips.front().group;
    if (!two)
      return error(Errc::kInvalidArgument,
                   "compositions need clips of at least two content labels; this set has one");
  }
  composition_ = c;
  return Status::ok();
}

bool Batch::has_compositions() const {
  for (size_t b = 0; b < splits.size(); ++b)
    if (splits[b] < lengths[b]) return true;
  return false;
}

void CropSampler::compose(Batch& out, int64_t b, std::mt19937_64& rng) const {
  const auto& c = composition_;
  const auto bi = static_cast<size_t>(b);
  const int64_t L = out.lengths[bi];
  if (L < 2 * c.min_segment) return;
  const auto& a = set_.clips[out.clips[bi]];
  size_t pick = 0;
  bool found = false;
  for (int tries = 0; tries < 16 && !found; ++tries) {
    pick = pick_clip(rng);
    found = set_.clips[pick].group != a.group;
  }
  if (!found) return;
  const auto& k = set_.clips[pick];
  const int64_t h = c.blend / 2;
  int64_t split = c.min_segment + static_cast<int64_t>(uniform_below(
                                      rng, static_cast<uint64_t>(L - 2 * c.min_segment + 1)));
  // The second clip covers output frames [split - h, L); a short one moves the split later.
  split = std::max(split, L - k.length + h);
  if (split > L - c.min_segment) return;
  const int64_t first = split - h, n = L - first;
  const int64_t offset =
      static_cast<int64_t>(uniform_below(rng, static_cast<uint64_t>(k.length - n + 1)));
  const int64_t F = set_.feature_dim;
  float* dst = out.x0.data_ptr<float>() + (b * out.x0.size(1) + first) * F;
  const float* src = k.features + offset * F;
  for (int64_t i = 0; i < n; ++i) {
    // Linear in the normalised features is linear in the raw ones: ric positions and root
    // velocities cross-fade as a game engine's two-pose blend would.
    const float w =
        i < 2 * h ? static_cast<float>((static_cast<double>(i) + 0.5) / static_cast<double>(2 * h))
                  : 1.0f;
    for (int64_t f = 0; f < F; ++f)
      dst[i * F + f] = (1.0f - w) * dst[i * F + f] + w * src[i * F + f];
  }
  out.splits[bi] = split;
  out.clips2[bi] = pick;
  out.offsets2[bi] = offset;
  out.texts2[bi] = k.phrases.empty()
                       ? std::string()
                       : k.phrases[static_cast<size_t>(uniform_below(rng, k.phrases.size()))];
}

bool CropSampler::speed_eligible(const TrainingClip& c) const {
  return speed_.contents.empty() || std::find(speed_.contents.begin(), speed_.contents.end(),
                                              c.group) != speed_.contents.end();
}

Batch CropSampler::next(int64_t batch_size, std::mt19937_64& rng) const {
  const int64_t F = set_.feature_dim;
  struct Pick {
    size_t clip;
    int64_t offset, length;
    size_t phrase;
    double speed;
    int64_t span;  // source frames the crop covers
  };
  std::vector<Pick> picks;
  int64_t longest = 1;
  auto below = [&rng](uint64_t n) { return uniform_below(rng, n); };
  // One target length for the whole batch (set_batch_length): drawn first, from the range a
  // full-length clip's crop is drawn from.
  const int64_t target =
      batch_length_
          ? min_crop_ +
                static_cast<int64_t>(below(static_cast<uint64_t>(max_crop_ - min_crop_ + 1)))
          : 0;
  for (int64_t b = 0; b < batch_size; ++b) {
    Pick p{};
    p.clip = pick_clip(rng);
    const auto& c = set_.clips[p.clip];
    p.speed = 1.0;
    int64_t avail = c.length;
    if (speed_.prob > 0.0 && speed_eligible(c) && uniform01(rng) < speed_.prob) {
      const double s = 1.0 + uniform01(rng) * (speed_.max_speed - 1.0);
      const int64_t n = skeleton::retimed_length(c.length, s);
      if (s > 1.0 && n >= 2) {
        p.speed = s;
        avail = n;
      }
    }
    const int64_t hi = std::min(max_crop_, avail);
    const int64_t lo = std::min(min_crop_, hi);
    p.length = batch_length_ ? std::min(target, hi)
                             : lo + static_cast<int64_t>(below(static_cast<uint64_t>(hi - lo + 1)));
    // A retimed crop of L frames reads source frames 0..L*speed (decoded positions), so it
    // spans ceil(L*speed)+1 of them; L <= retimed_length keeps that inside the clip.
    p.span = p.speed > 1.0
                 ? std::min<int64_t>(
                       c.length,
                       static_cast<int64_t>(std::ceil(static_cast<double>(p.length) * p.speed)) + 1)
                 : p.length;
    p.offset = static_cast<int64_t>(below(static_cast<uint64_t>(c.length - p.span + 1)));
    p.phrase = static_cast<size_t>(below(c.phrases.size()));
    longest = std::max(longest, p.length);
    picks.push_back(p);
  }
  Batch out;
  out.x0 = torch::zeros({batch_size, longest, F}, torch::kFloat);
  out.mask = torch::zeros({batch_size, longest}, torch::kBool);
  float* x = out.x0.data_ptr<float>();
  bool* m = out.mask.data_ptr<bool>();
  for (int64_t b = 0; b < batch_size; ++b) {
    auto& p = picks[static_cast<size_t>(b)];
    const auto& c = set_.clips[p.clip];
    float* dst = x + b * longest * F;
    bool retimed = false;
    if (p.speed > 1.0) {
      std::vector<float> src(c.features + p.offset * F, c.features + (p.offset + p.span) * F);
      skeleton::denormalize(src, set_.mean, set_.stdv);
      auto r = skeleton::retime_features(*set_.layout, src.data(), p.span, p.speed, p.length);
      if (r.ok()) {
        skeleton::normalize(*r, set_.mean, set_.stdv);
        std::memcpy(dst, r->data(), sizeof(float) * static_cast<size_t>(p.length * F));
        retimed = true;
      }
    }
    if (!retimed) {
      // As captured (also the fallback should a crop fail to decode: the batch keeps its size).
      p.speed = 1.0;
      std::memcpy(dst, c.features + p.offset * F,
                  sizeof(float) * static_cast<size_t>(p.length * F));
    }
    std::fill(m + b * longest, m + b * longest + p.length, true);
    out.texts.push_back(c.phrases.empty() ? std::string() : c.phrases[p.phrase]);
    out.lengths.push_back(p.length);
    out.speeds.push_back(p.speed);
    out.clips.push_back(p.clip);
    out.offsets.push_back(p.offset);
    out.valid_frames += p.length;
  }
  if (composition_.prob > 0.0) {
    out.splits = out.lengths;
    out.texts2.assign(static_cast<size_t>(batch_size), std::string());
    out.clips2 = out.clips;
    out.offsets2 = out.offsets;
    for (int64_t b = 0; b < batch_size; ++b)
      if (uniform01(rng) < composition_.prob) compose(out, b, rng);
  }
  return out;
}

}  // namespace anim::train
