// A box-constrained QP, 1/2 d'Hd + g'd, as a problem for IpoptSolver: to
// compare Ipopt with the toolkit's box QP on the same problems.
#ifndef NMPC_TESTS_COMMON_QUADRATIC_PROBLEM_H_
#define NMPC_TESTS_COMMON_QUADRATIC_PROBLEM_H_

#include <Eigen/Core>

#include "common/recorded_qps.h"
#include "nmpc/ipopt/ipopt_solver.h"

namespace nmpc {
namespace testing {

class QuadraticProblem : public BoxConstrainedProblem {
 public:
  explicit QuadraticProblem(const RecordedQp* qp) : qp_(qp) {}
  bool Evaluate(const Eigen::VectorXd& d, double* f, Eigen::VectorXd* gradient,
                Eigen::MatrixXd* hessian) override {
    const Eigen::VectorXd hd = qp_->H * d;
    *f = 0.5 * d.dot(hd) + qp_->g.dot(d);
    if (gradient != nullptr) *gradient = hd + qp_->g;
    if (hessian != nullptr) *hessian = qp_->H;
    return true;
  }

 private:
  const RecordedQp* qp_;
};

}  // namespace testing
}  // namespace nmpc

#endif  // NMPC_TESTS_COMMON_QUADRATIC_PROBLEM_H_
