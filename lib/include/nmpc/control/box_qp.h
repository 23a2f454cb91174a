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
// Buffers are sized by the constructor: Solve() does not allocate. Compiled
// once in the library (src/control/box_qp.cc): its dynamic-size Cholesky
// would otherwise be instantiated in every file that includes this header.
#ifndef NMPC_CONTROL_BOX_QP_H_
#define NMPC_CONTROL_BOX_QP_H_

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

  explicit BoxQp(int n, int max_iterations = 50);

  // d: in, a starting point (projected onto the box); out, the solution
  // (for kMaxIterations the last iterate, inside the box).
  Result Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& lo,
               const Eigen::VectorXd& hi, Eigen::VectorXd* d);

  int iterations() const { return iterations_; }
  void set_max_iterations(int n) { max_iterations_ = n; }

 private:
  double Value(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& d);

  int max_iterations_;
  int iterations_ = 0;
  Eigen::MatrixXd Hr_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd grad_, step_, trial_, free_, hd_;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_BOX_QP_H_
