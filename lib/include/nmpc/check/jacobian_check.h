// Checking Jacobians against central finite differences (for tests and the
// nmpc_check_jacobians app only: the library's derivatives come from Jets).
//
//   J_fd(:, j) = (f(x + h_j e_j) - f(x - h_j e_j)) / (2 h_j),
//   h_j = step * max(1, |x_j|)
// with the default step 1e-6 (about cbrt(machine epsilon) scaled down, since
// the dynamics' third derivatives are large). The comparison reports
//   abs_err = max_ij |J_ad - J_fd|,
//   rel_err = max_ij |J_ad - J_fd| / max(abs_floor, |J_fd|)
// so entries smaller than abs_floor (default 1) are held to an absolute error.
#ifndef NMPC_CHECK_JACOBIAN_CHECK_H_
#define NMPC_CHECK_JACOBIAN_CHECK_H_

#include <algorithm>
#include <cmath>
#include <functional>

#include <Eigen/Core>

namespace nmpc {

// f: R^n -> R^m. Returns false when f fails at some perturbed point.
using VectorFunction =
    std::function<bool(const Eigen::VectorXd& x, Eigen::VectorXd* y)>;

inline bool CentralDifference(const VectorFunction& f, const Eigen::VectorXd& x,
                              int output_size, Eigen::MatrixXd* jacobian,
                              double step = 1e-6) {
  jacobian->resize(output_size, x.size());
  Eigen::VectorXd xp = x, yp(output_size), ym(output_size);
  for (int j = 0; j < x.size(); ++j) {
    const double h = step * std::max(1.0, std::abs(x[j]));
    xp[j] = x[j] + h;
    if (!f(xp, &yp)) return false;
    xp[j] = x[j] - h;
    if (!f(xp, &ym)) return false;
    xp[j] = x[j];
    jacobian->col(j) = (yp - ym) / (2.0 * h);
  }
  return true;
}

// One Richardson extrapolation of the central difference:
//   J = (4 D(h / 2) - D(h)) / 3,
// whose truncation error is O(h^4) instead of O(h^2). For functions with
// rounding noise (a GP mean), where small steps are too noisy and large
// ones too coarse.
inline bool ExtrapolatedCentralDifference(const VectorFunction& f, const Eigen::VectorXd& x,
                                          int output_size, Eigen::MatrixXd* jacobian,
                                          double step) {
  Eigen::MatrixXd coarse;
  if (!CentralDifference(f, x, output_size, &coarse, step)) return false;
  if (!CentralDifference(f, x, output_size, jacobian, 0.5 * step)) return false;
  *jacobian = (4.0 * *jacobian - coarse) / 3.0;
  return true;
}

struct JacobianComparison {
  double max_abs_err = 0.0;
  double max_rel_err = 0.0;
  int worst_row = -1, worst_col = -1;  // entry of the largest relative error

  // Keeps the worse of this and `other`.
  void Merge(const JacobianComparison& other) {
    max_abs_err = std::max(max_abs_err, other.max_abs_err);
    if (other.max_rel_err > max_rel_err || worst_row < 0) {
      max_rel_err = other.max_rel_err;
      worst_row = other.worst_row;
      worst_col = other.worst_col;
    }
  }
};

inline JacobianComparison CompareJacobians(const Eigen::MatrixXd& exact,
                                           const Eigen::MatrixXd& approx,
                                           double abs_floor = 1.0) {
  JacobianComparison c;
  for (int j = 0; j < exact.cols(); ++j) {
    for (int i = 0; i < exact.rows(); ++i) {
      const double err = std::abs(exact(i, j) - approx(i, j));
      const double rel = err / std::max(abs_floor, std::abs(approx(i, j)));
      // NaN compares false: make it the worst error, never a pass.
      const bool worse = !(rel <= c.max_rel_err) || c.worst_row < 0;
      c.max_abs_err = std::isnan(err) ? err : std::max(c.max_abs_err, err);
      if (worse) {
        c.max_rel_err = std::isnan(rel) ? INFINITY : rel;
        c.worst_row = i;
        c.worst_col = j;
      }
    }
  }
  return c;
}

}  // namespace nmpc

#endif  // NMPC_CHECK_JACOBIAN_CHECK_H_
