// A small dense QP with box bounds, for the torque-limited Gauss-Newton NMPC:
//
//   minimise  1/2 d' H d + g' d   subject to  lo <= d <= hi,   H > 0,
//
// by projected Newton with an active set (Bertsekas 1982): at each iteration
// the variables at a bound whose gradient points outward are held, a Newton
// step on the free variables is taken (H restricted to them, by replacing
// the held rows and columns with the identity so that one fixed-size
// Cholesky serves), and the step is projected back onto the box with a
// backtracking search on the QP's value. Stops when the free step vanishes
// (then the free gradient is zero and every held variable's gradient points
// out of the box: the KKT conditions), or after max_iterations.
//
// Buffers are sized by the constructor: Solve() does not allocate.
#ifndef NMPC_CONTROL_BOX_QP_H_
#define NMPC_CONTROL_BOX_QP_H_

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace nmpc {

class BoxQp {
 public:
  enum class Result {
    kConverged,            // a KKT point (or no further move possible)
    kMaxIterations,        // stopped at max_iterations: *d is feasible, not optimal
    kNotPositiveDefinite,  // H is not positive definite on the free variables
  };

  explicit BoxQp(int n, int max_iterations = 50) : max_iterations_(max_iterations) {
    Hr_.setZero(n, n);
    llt_.compute(Eigen::MatrixXd::Identity(n, n));
    grad_.setZero(n);
    step_.setZero(n);
    trial_.setZero(n);
    free_.setZero(n);
    hd_.setZero(n);
  }

  // d: in, a starting point (projected onto the box); out, the solution
  // (for kMaxIterations the last iterate, inside the box).
  Result Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& lo,
             const Eigen::VectorXd& hi, Eigen::VectorXd* d) {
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

  int iterations() const { return iterations_; }
  void set_max_iterations(int n) { max_iterations_ = n; }

 private:
  double Value(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& d) {
    hd_.noalias() = H * d;
    return 0.5 * d.dot(hd_) + g.dot(d);
  }

  int max_iterations_;
  int iterations_ = 0;
  Eigen::MatrixXd Hr_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd grad_, step_, trial_, free_, hd_;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_BOX_QP_H_
