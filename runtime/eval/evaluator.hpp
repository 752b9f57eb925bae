#pragma once
// The evaluation network: a motion encoder trained on the real training split to recognise
// content and style (ACTOR / Action2Motion practice), whose penultimate layer is the embedding
// for FID and diversity. It replaces the reference's text-motion matching network (not available
// for our data) and never sees generated motion. Input: features in the dataset normalisation.
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::data {
class MotionDataset;
}

namespace anim::eval {

struct EvaluatorConfig {
  int feature_dim = 0;
  int conv_channels = 96;
  int gru_hidden = 96;
  int embed_dim = 64;
  std::vector<std::string> contents;  // class index -> canonical content name
  std::vector<std::string> styles;
  std::string dataset_layout;  // feature layout the evaluator was trained on
  // Normalisation the evaluator was trained with (the dataset's), kept so generated features
  // from any model are mapped the same way: mean.npy / std.npy beside the weights.
  std::vector<float> mean, std;
};

struct Recognition {
  std::vector<float> embedding;
  int content = -1;
  int style = -1;
};

// A normalised feature sequence [frames, F] (not owned). frames >= 8.
struct FeatureView {
  const float* data = nullptr;
  int64_t frames = 0;
};

class Evaluator {
 public:
  Evaluator();
  ~Evaluator();
  Evaluator(Evaluator&&) noexcept;
  Evaluator& operator=(Evaluator&&) noexcept;

  // DIR/evaluator.json (config, labels) + DIR/evaluator.pt (weights).
  static Result<Evaluator> load(const std::string& dir);
  Status save(const std::string& dir) const;

  const EvaluatorConfig& config() const;
  int content_index(const std::string& name) const;  // -1 if unknown
  int style_index(const std::string& name) const;

  Result<std::vector<Recognition>> run(const std::vector<FeatureView>& motions) const;
  // Denormalised (raw) features [frames, F] -> the evaluator's normalisation.
  std::vector<float> normalise(const float* raw, int64_t frames) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend struct EvaluatorTrainer;
};

struct TrainEvaluatorOptions {
  int steps = 1200;
  int batch = 48;
  double lr = 2e-3;
  int min_len = 30;
  int max_len = 160;
  uint64_t seed = 20240611;
  int threads = 1;
};

struct EvaluatorReport {
  double content_acc_test = 0, style_acc_test = 0;                // whole real test clips
  double content_acc_test_crop30 = 0, style_acc_test_crop30 = 0;  // random 30-frame crops
  double content_acc_train = 0, style_acc_train = 0;
  int64_t test_clips = 0, train_clips = 0;
  double seconds = 0;
  double chance_content = 0, chance_style = 0;
};

// Trains on the dataset's "train" split and writes DIR (evaluator.json, evaluator.pt, and the
// measured accuracies into the report returned).
Result<EvaluatorReport> train_evaluator(const data::MotionDataset& ds,
                                        const TrainEvaluatorOptions& opt,
                                        const std::string& out_dir, std::ostream& log);

// Accuracy of `ev` on whole clips of `split` (and 30-frame crops, seed fixed).
Result<EvaluatorReport> evaluate_on_split(const Evaluator& ev, const data::MotionDataset& ds,
                                          const std::string& split);

}  // namespace anim::eval
