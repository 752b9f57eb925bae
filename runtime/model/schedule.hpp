#pragma once
// The reference noise schedule (cosine, float64), free of torch.
#include <vector>

namespace anim::diffusion {

// float64 arrays [steps], index = timestep t, named like the reference fixture files.
struct Schedule {
  int steps = 0;
  std::vector<double> betas, alphas_cumprod, alphas_cumprod_prev, posterior_variance,
      posterior_log_variance_clipped, posterior_mean_coef1, posterior_mean_coef2,
      sqrt_alphas_cumprod, sqrt_one_minus_alphas_cumprod;
  static Schedule cosine(int steps = 1000);
};

}  // namespace anim::diffusion
