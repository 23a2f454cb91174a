#include "nmpc/control/box_qp.h"

#include <cmath>

namespace nmpc {

BoxQp::BoxQp(int n, int max_iterations) : max_iterations_(max_iterations) {
  Hr_.setZero(n, n);
  llt_.compute(Eigen::MatrixXd::Identity(n, n));
  grad_.setZero(n);
  step_.setZero(n);
  trial_.setZero(n);
  free_.setZero(n);
  hd_.setZero(n);
}

BoxQp::Result BoxQp::Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g,
                           const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                           Eigen::VectorXd* d) {
  const int n = static_cast<int>(g.size());
  *d = d->cwiseMax(lo).cwiseMin(hi);
  iterations_ = 0;
  for (int it = 0;; ++it) {
    if (it == max_iterations_) return Result::kMaxIterations;
    iterations_ = it + 1;
    grad_.noalias() = H * *d;
    grad_ += g;
    for (int i = 0; i < n; ++i) {
      const bool at_lo = (*d)[i] <= lo[i] && grad_[i] > 0.0;
      const bool at_hi = (*d)[i] >= hi[i] && grad_[i] < 0.0;
      free_[i] = (at_lo || at_hi) ? 0.0 : 1.0;
    }
    // Newton step on the free variables: H_FF s_F = -grad_F, s_A = 0.
    Hr_ = free_.asDiagonal() * H * free_.asDiagonal();
    Hr_.diagonal() += (1.0 - free_.array()).matrix();
    llt_.compute(Hr_);
    if (llt_.info() != Eigen::Success) return Result::kNotPositiveDefinite;
    step_ = -free_.cwiseProduct(grad_);
    llt_.solveInPlace(step_);
    if (step_.lpNorm<Eigen::Infinity>() <= 1e-13 * (1.0 + d->lpNorm<Eigen::Infinity>())) {
      break;  // KKT point
    }
    // Projected search on the QP value.
    const double q0 = Value(H, g, *d);
    double alpha = 1.0;
    for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
      trial_ = (*d + alpha * step_).cwiseMax(lo).cwiseMin(hi);
      if (Value(H, g, trial_) <= q0) break;
    }
    const double moved = (trial_ - *d).lpNorm<Eigen::Infinity>();
    d->swap(trial_);
    if (moved <= 1e-15 * (1.0 + d->lpNorm<Eigen::Infinity>())) break;
  }
  return Result::kConverged;
}

double BoxQp::Value(const Eigen::MatrixXd& H, const Eigen::VectorXd& g,
                    const Eigen::VectorXd& d) {
  hd_.noalias() = H * d;
  return 0.5 * d.dot(hd_) + g.dot(d);
}

}  // namespace nmpc
