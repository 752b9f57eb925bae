// Built only while runtime/generate (the FlowMDM bundle loader) is absent from the tree: the
// daemon then refuses to start on a model and says how to run the fake instead.
#include "runtime/engine/model_generator.hpp"

namespace anim::engine {

bool model_generator_available() { return false; }

Result<std::unique_ptr<stream::WindowGenerator>> make_model_generator(const ModelParams& p) {
  return error(Errc::kUnsupported,
               "model bundle " + p.bundle +
                   ": this build has no FlowMDM bundle support (runtime/generate missing); "
                   "use --fake or [model] fake = true for the synthetic generator");
}

}  // namespace anim::engine
