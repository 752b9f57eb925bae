#pragma once
// Checkpoint averaging: one bundle whose weights are the mean of several bundles (or training
// checkpoints, which are bundle folders too) of one run. The content-balanced fine-tune swings
// between checkpoints a few hundred steps apart (bow shown in 6 of 8 seeds at one, 0 of 8 at
// the next; models/MODEL_CARD.md); the mean of nearby checkpoints is a cheap stand-in for the
// weight averaging (EMA) the trainer does not do.
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::generate {

// Every input must have the same model and text-encoder configuration, vocabulary, feature
// layout and normalisation; the first one's sampling defaults and provenance are kept, plus
// `averaged_from` (the inputs) and `averaged_steps` (their training steps). Floating-point
// parameters and buffers are averaged; any other tensor must be equal in every input.
Status average_bundles(const std::vector<std::string>& dirs, const std::string& out_dir);

}  // namespace anim::generate
