#pragma once
// The output parameterisations of FlowMDMConfig::prediction as coefficients on the cosine
// schedule: x0 = skip[t] x_t + out[t] F for the head's output F. One place for the model (which
// applies them) and the trainer (whose "edm" loss weight is 1 / out[t]^2).
#include <vector>

#include "runtime/model/config.hpp"

namespace anim::model {

struct OutputCoefficients {
  std::vector<double> skip, out;  // [diffusion_steps] each; x0: skip = 0, out = 1
};

OutputCoefficients output_coefficients(const FlowMDMConfig& c);

}  // namespace anim::model
