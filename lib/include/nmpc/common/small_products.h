// Matrix-vector products y += alpha A x and y += alpha A' x by plain loops,
// for the small matrices of the Riccati recursion and the SQP (internal).
//
// Each Eigen product expression instantiates a dozen class templates for
// its shape and its variant (transposed, assigned, added, subtracted), a
// few milliseconds of compile time apiece in every file that holds a
// problem; these are one function template per pair of types. With sizes
// fixed at compile time g++ unrolls the loops at -O3 and vectorises
// AddAx's column updates; AddAtx's sums stay in order (no reassociation
// without -ffast-math), so it is slower than Eigen's A'x where the
// columns are long (instructions: docs/ocp.md). The matrix-matrix products
// of the recursion stay Eigen's, which are faster there.
#ifndef NMPC_COMMON_SMALL_PRODUCTS_H_
#define NMPC_COMMON_SMALL_PRODUCTS_H_

#include <Eigen/Core>

namespace nmpc {
namespace internal {

// y += alpha A x. y must not alias x.
template <class MatA, class VecX, class VecY>
inline void AddAx(double alpha, const MatA& A, const VecX& x, VecY&& y) {
  const Eigen::Index m = A.rows(), n = A.cols();
  for (Eigen::Index j = 0; j < n; ++j) {
    const double s = alpha * x[j];
    for (Eigen::Index i = 0; i < m; ++i) y[i] += A(i, j) * s;
  }
}

// y = A x. y must not alias x.
template <class MatA, class VecX, class VecY>
inline void SetAx(const MatA& A, const VecX& x, VecY&& y) {
  for (Eigen::Index i = 0; i < A.rows(); ++i) y[i] = 0.0;
  AddAx(1.0, A, x, y);
}

// y += alpha A' x. y must not alias x.
template <class MatA, class VecX, class VecY>
inline void AddAtx(double alpha, const MatA& A, const VecX& x, VecY&& y) {
  const Eigen::Index m = A.rows(), n = A.cols();
  for (Eigen::Index j = 0; j < n; ++j) {
    double s = 0.0;
    for (Eigen::Index i = 0; i < m; ++i) s += A(i, j) * x[i];
    y[j] += alpha * s;
  }
}

}  // namespace internal
}  // namespace nmpc

#endif  // NMPC_COMMON_SMALL_PRODUCTS_H_
