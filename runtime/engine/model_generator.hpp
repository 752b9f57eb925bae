#pragma once
// The real WindowGenerator: the FlowMDM bundle (model + text encoder + normalisation +
// skeleton/feature layout) driven by the fast sampler with inpainting of the committed context.
#include <memory>

#include "runtime/core/status.hpp"
#include "runtime/engine/params.hpp"
#include "runtime/stream/window_generator.hpp"

namespace anim::engine {

// Loads p.bundle. Errors name the bundle path and what is missing.
Result<std::unique_ptr<stream::WindowGenerator>> make_model_generator(const ModelParams& p);

// Whether this build links the model path (false while runtime/generate is not available).
bool model_generator_available();

}  // namespace anim::engine
