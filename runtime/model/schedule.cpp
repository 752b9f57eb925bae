#include "runtime/model/schedule.hpp"

#include <algorithm>
#include <cmath>

namespace anim::diffusion {

namespace {

double alpha_bar(double tau) {
  const double x = std::cos((tau + 0.008) / 1.008 * M_PI / 2);
  return x * x;
}

std::vector<double> cumprod_one_minus(const std::vector<double>& betas) {
  std::vector<double> ac(betas.size());
  double acc = 1.0;
  for (size_t i = 0; i < betas.size(); ++i) {
    acc *= 1.0 - betas[i];
    ac[i] = acc;
  }
  return ac;
}

}  // namespace

Schedule Schedule::cosine(int steps) {
  const auto n = static_cast<size_t>(steps);
  std::vector<double> base(n);
  for (size_t i = 0; i < n; ++i) {
    const double t1 = double(i) / steps, t2 = double(i + 1) / steps;
    base[i] = std::min(1.0 - alpha_bar(t2) / alpha_bar(t1), 0.999);
  }
  // The reference's SpacedDiffusion (every step kept) re-derives the betas from the cumulative
  // product; reproduce that so the arrays agree to the last bit rather than to 1e-16.
  const auto base_ac = cumprod_one_minus(base);
  Schedule s;
  s.steps = steps;
  s.betas.resize(n);
  double last = 1.0;
  for (size_t i = 0; i < n; ++i) {
    s.betas[i] = 1.0 - base_ac[i] / last;
    last = base_ac[i];
  }
  s.alphas_cumprod = cumprod_one_minus(s.betas);
  s.alphas_cumprod_prev.resize(n);
  s.posterior_variance.resize(n);
  s.posterior_log_variance_clipped.resize(n);
  s.posterior_mean_coef1.resize(n);
  s.posterior_mean_coef2.resize(n);
  s.sqrt_alphas_cumprod.resize(n);
  s.sqrt_one_minus_alphas_cumprod.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double ac = s.alphas_cumprod[i];
    const double acp = i == 0 ? 1.0 : s.alphas_cumprod[i - 1];
    const double b = s.betas[i];
    s.alphas_cumprod_prev[i] = acp;
    s.sqrt_alphas_cumprod[i] = std::sqrt(ac);
    s.sqrt_one_minus_alphas_cumprod[i] = std::sqrt(1.0 - ac);
    s.posterior_variance[i] = b * (1.0 - acp) / (1.0 - ac);
    s.posterior_mean_coef1[i] = b * std::sqrt(acp) / (1.0 - ac);
    s.posterior_mean_coef2[i] = (1.0 - acp) * std::sqrt(1.0 - b) / (1.0 - ac);
  }
  for (size_t i = 0; i < n; ++i) {
    // Variance at t=0 is 0; the reference clips its log with the t=1 value.
    const double v = (i == 0 && n > 1) ? s.posterior_variance[1] : s.posterior_variance[i];
    s.posterior_log_variance_clipped[i] = std::log(v);
  }
  return s;
}

}  // namespace anim::diffusion
