#pragma once
// Distribution metrics on evaluator embeddings (FID, diversity) and replication statistics.
// Pure C++ + Eigen so the numbers can be unit-tested against closed forms.
#include <cstdint>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::eval {

// Embeddings: n rows of d values, row-major.
struct Embeddings {
  std::vector<float> data;
  int64_t n = 0;
  int64_t d = 0;
  void add(const std::vector<float>& row);
};

// Frechet distance between Gaussian fits: |mu_a - mu_b|^2 + tr(Sa + Sb - 2 (Sa^1/2 Sb Sa^1/2)^1/2).
// Covariances are the unbiased (n-1) estimates, as numpy.cov in the reference. Needs n >= 2.
Result<double> fid(const Embeddings& a, const Embeddings& b);

// Mean L2 distance over `pairs` random pairs (i, j) drawn with a fixed seed (pairs drawn
// with replacement, i != j), like the reference's diversity; pairs is capped by nothing, n >= 2.
Result<double> diversity(const Embeddings& e, int pairs, uint64_t seed);

struct MeanCi {
  double mean = 0.0;
  double ci95 = 0.0;  // 1.96 * std / sqrt(R) (population std, as numpy.std in the reference)
  int n = 0;
};
MeanCi mean_ci(const std::vector<double>& values);

}  // namespace anim::eval
