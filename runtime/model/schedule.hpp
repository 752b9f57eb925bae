#pragma once
// The reference noise schedule (cosine, float64), free of torch.
#include <cstdint>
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

// The reference's number of steps: the network's timestep input, the BPE rule and the
// attention window's lowest t are on its 0..999 scale whatever a model's T is.
inline constexpr int kReferenceSteps = 1000;

// Step t of a T-step chain on the 0..999 scale: alpha_bar of step t of cosine(T) is
// f((t + 1) / T) / f(0) for the cosine's f, which is alpha_bar of step (t + 1) * 1000 / T - 1
// of cosine(1000) (equal to within 1e-6 for T = 50, only the 0.999 beta cap differs; the
// plain rescale t * 1000 / T is off by 0.03 in alpha_bar at T = 50: one step of cosine(T) too
// little noise). T = 1000 is the identity. Fractional when T does not divide 1000.
inline double network_timestep(int64_t t, int steps) {
  if (steps == kReferenceSteps) return static_cast<double>(t);
  return static_cast<double>(t + 1) * kReferenceSteps / steps - 1.0;
}

}  // namespace anim::diffusion
