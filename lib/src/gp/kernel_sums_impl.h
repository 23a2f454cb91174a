// The body of the kernel sums (kernel_sums.h), included by
// kernel_sums.cc and kernel_sums_avx2.cc with NMPC_KERNEL_SUMS_NAME set.
//
// Blocks of four training points in fixed-size Eigen types: unaligned
// loads, the same vectorised exp() for every point (the last block padded
// with zero weights), and partial sums kept by index. So the result does not
// depend on where the buffers happen to be in memory (Eigen's dynamic-size
// loops peel a few unaligned entries with scalar code, whose number depends
// on the address), and a GP gives bit-identical means wherever it lives.
// The input dimension is a template parameter for the common sizes.
#include <algorithm>

#include <Eigen/Core>

namespace nmpc {
namespace internal {
namespace {

template <int D>
void Sums(const double* xs, const double* xs_sqnorm, const double* weights, int n, int d,
          const double* xq, double* sum, double* gradient_part) {
  constexpr int kMax = D == Eigen::Dynamic ? kKernelSumsMaxDim : D;
  using Block = Eigen::Matrix<double, 4, D, Eigen::ColMajor, 4, kMax>;
  using Query = Eigen::Matrix<double, D, 1, Eigen::ColMajor, kMax, 1>;
  using A4 = Eigen::Array4d;
  const Eigen::Map<const Query> q(xq, d);
  const double q2 = q.squaredNorm();
  A4 acc = A4::Zero();
  Block acc_g = Block::Zero(4, d);
  // One block of four points: x (4 x d), |x_r|^2 and the weights.
  const auto add = [&](const auto& x, const A4& sq, const A4& w) {
    const A4 dot = (x * q).array();
    // |xq - xs_i|^2 = |xq|^2 + |xs_i|^2 - 2 xq.xs_i, clamped against rounding.
    const A4 wk = w * ((sq - 2.0 * dot + q2).max(0.0) * -0.5).exp();
    acc += wk;
    if (gradient_part != nullptr) acc_g.array() += x.array().colwise() * wk;
  };
  const int full = n - n % 4;
  for (int i = 0; i < full; i += 4) {
    add(Eigen::Map<const Block, Eigen::Unaligned, Eigen::OuterStride<>>(xs + i, 4, d,
                                                                        Eigen::OuterStride<>(n)),
        Eigen::Map<const A4>(xs_sqnorm + i), Eigen::Map<const A4>(weights + i));
  }
  if (full < n) {
    Block x = Block::Zero(4, d);
    A4 sq = A4::Zero(), w = A4::Zero();  // padded points carry no weight
    for (int r = 0; full + r < n; ++r) {
      for (int j = 0; j < d; ++j) x(r, j) = xs[j * n + full + r];
      sq[r] = xs_sqnorm[full + r];
      w[r] = weights[full + r];
    }
    add(x, sq, w);
  }
  *sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
  if (gradient_part == nullptr) return;
  for (int j = 0; j < d; ++j) {
    gradient_part[j] = (acc_g(0, j) + acc_g(1, j)) + (acc_g(2, j) + acc_g(3, j));
  }
}

}  // namespace

void NMPC_KERNEL_SUMS_NAME(const double* xs, const double* xs_sqnorm, const double* weights,
                           int n, int d, const double* xq, double* sum,
                           double* gradient_part) {
  switch (d) {
    case 2: return Sums<2>(xs, xs_sqnorm, weights, n, d, xq, sum, gradient_part);
    case 4: return Sums<4>(xs, xs_sqnorm, weights, n, d, xq, sum, gradient_part);
    case 6: return Sums<6>(xs, xs_sqnorm, weights, n, d, xq, sum, gradient_part);
    default: return Sums<Eigen::Dynamic>(xs, xs_sqnorm, weights, n, d, xq, sum, gradient_part);
  }
}

}  // namespace internal
}  // namespace nmpc
