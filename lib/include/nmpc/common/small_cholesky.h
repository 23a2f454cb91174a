// A Cholesky factorisation for small fixed sizes, by plain loops.
//
// At these sizes Eigen's LLT costs more than the arithmetic, at run time
// and at compile time: it instantiates its blocked level-3 code (matrix
// kernels, triangular solves with a matrix right-hand side) even for a
// 2 x 2 matrix, in every file that uses it (docs/ocp.md, "Known limits",
// has what that cost a problem file). Used by the serial chain's mass
// matrix and the fixed-size Riccati engine (ocp/riccati_qp.h).
#ifndef NMPC_COMMON_SMALL_CHOLESKY_H_
#define NMPC_COMMON_SMALL_CHOLESKY_H_

#include <cmath>

#include <Eigen/Core>

namespace nmpc {
namespace internal {

// M = L L^T for a small symmetric positive definite M in doubles, and
// M^{-1} applied by substitution: at these sizes Eigen's LLT (blocked code
// for any size) and its triangular solves cost more than the arithmetic.
template <int N>
class SmallCholesky {
 public:
  // False when M is not positive definite or not finite.
  bool Factor(const Eigen::Matrix<double, N, N>& M) {
    for (int j = 0; j < N; ++j) {
      double d = M(j, j);
      for (int k = 0; k < j; ++k) d -= L_(j, k) * L_(j, k);
      if (!(d > 0.0) || !std::isfinite(d)) return false;
      L_(j, j) = std::sqrt(d);
      inverse_diagonal_(j) = 1.0 / L_(j, j);
      for (int i = j + 1; i < N; ++i) {
        double v = M(i, j);
        for (int k = 0; k < j; ++k) v -= L_(i, k) * L_(j, k);
        L_(i, j) = v * inverse_diagonal_(j);
      }
    }
    return true;
  }
  // B to M^{-1} B, in place, on whole rows (a vector is one column).
  template <class Rows>
  void SolveInPlace(Rows* rows) const {
    Rows& B = *rows;
    for (int r = 0; r < N; ++r) {
      for (int k = 0; k < r; ++k) B.row(r) -= L_(r, k) * B.row(k);
      B.row(r) *= inverse_diagonal_(r);
    }
    for (int r = N - 1; r >= 0; --r) {
      for (int k = r + 1; k < N; ++k) B.row(r) -= L_(k, r) * B.row(k);
      B.row(r) *= inverse_diagonal_(r);
    }
  }

 private:
  Eigen::Matrix<double, N, N> L_;  // lower triangle
  Eigen::Matrix<double, N, 1> inverse_diagonal_;
};

}  // namespace internal
}  // namespace nmpc

#endif  // NMPC_COMMON_SMALL_CHOLESKY_H_
