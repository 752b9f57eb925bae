#include "runtime/eval/stats.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <random>

namespace anim::eval {

void Embeddings::add(const std::vector<float>& row) {
  if (n == 0) d = static_cast<int64_t>(row.size());
  data.insert(data.end(), row.begin(), row.end());
  ++n;
}

namespace {
using Mat = Eigen::MatrixXd;
Mat to_mat(const Embeddings& e) {
  Mat m(e.n, e.d);
  for (int64_t i = 0; i < e.n; ++i) {
    for (int64_t j = 0; j < e.d; ++j) m(i, j) = e.data[static_cast<size_t>(i * e.d + j)];
  }
  return m;
}
Mat psd_sqrt(const Mat& s) {
  Eigen::SelfAdjointEigenSolver<Mat> es(s);
  Eigen::VectorXd ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}
}  // namespace

Result<double> fid(const Embeddings& a, const Embeddings& b) {
  if (a.n < 2 || b.n < 2)
    return error(Errc::kInvalidArgument, "fid: need at least 2 embeddings on each side");
  if (a.d != b.d || a.d <= 0) return error(Errc::kInvalidArgument, "fid: embedding sizes differ");
  const Mat ma = to_mat(a), mb = to_mat(b);
  const Eigen::RowVectorXd mua = ma.colwise().mean(), mub = mb.colwise().mean();
  const Mat ca = ma.rowwise() - mua, cb = mb.rowwise() - mub;
  const Mat sa = (ca.transpose() * ca) / static_cast<double>(a.n - 1);
  const Mat sb = (cb.transpose() * cb) / static_cast<double>(b.n - 1);
  // tr sqrt(Sa Sb) = tr sqrt(Sa^1/2 Sb Sa^1/2); the symmetric form keeps the eigen solve real.
  const Mat ra = psd_sqrt(sa);
  Mat m = ra * sb * ra;
  m = 0.5 * (m + m.transpose());
  Eigen::SelfAdjointEigenSolver<Mat> es(m, Eigen::EigenvaluesOnly);
  const double tr_sqrt = es.eigenvalues().cwiseMax(0.0).cwiseSqrt().sum();
  const double v = (mua - mub).squaredNorm() + sa.trace() + sb.trace() - 2.0 * tr_sqrt;
  return std::max(0.0, v);
}

Result<double> diversity(const Embeddings& e, int pairs, uint64_t seed) {
  if (e.n < 2 || pairs <= 0)
    return error(Errc::kInvalidArgument, "diversity: need >= 2 embeddings and pairs > 0");
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int64_t> pick(0, e.n - 1);
  double sum = 0.0;
  for (int p = 0; p < pairs; ++p) {
    const int64_t i = pick(rng);
    int64_t j = pick(rng);
    while (j == i) j = pick(rng);
    double d2 = 0.0;
    for (int64_t k = 0; k < e.d; ++k) {
      const double x =
          e.data[static_cast<size_t>(i * e.d + k)] - e.data[static_cast<size_t>(j * e.d + k)];
      d2 += x * x;
    }
    sum += std::sqrt(d2);
  }
  return sum / pairs;
}

MeanCi mean_ci(const std::vector<double>& v) {
  MeanCi r;
  r.n = static_cast<int>(v.size());
  if (v.empty()) return r;
  for (double x : v) r.mean += x;
  r.mean /= static_cast<double>(v.size());
  double var = 0.0;
  for (double x : v) var += (x - r.mean) * (x - r.mean);
  var /= static_cast<double>(v.size());
  r.ci95 = 1.96 * std::sqrt(var) / std::sqrt(static_cast<double>(v.size()));
  return r;
}

}  // namespace anim::eval
