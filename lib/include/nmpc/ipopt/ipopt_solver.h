// A small wall around Ipopt: minimise a smooth function of n variables with
// box bounds, lo <= U <= hi, by Ipopt's interior-point method, with the
// gradient and a Hessian (or Ipopt's limited-memory quasi-Newton) supplied
// by the problem. No Ipopt header is included here: the TNLP adapter lives
// in lib/src/ipopt/ and this header is all the toolkit's other code sees.
//
//   nmpc::IpoptSolver solver(n, options);        // set-up: Ipopt initialised once
//   nmpc::IpoptSolver::Result r = solver.Solve(&problem, lo, hi, &U);  // U: start in, solution out
#ifndef NMPC_IPOPT_IPOPT_SOLVER_H_
#define NMPC_IPOPT_IPOPT_SOLVER_H_

#include <map>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "nmpc/common/status.h"

namespace nmpc {

struct IpoptOptions {
  double tolerance = 1e-8;          // Ipopt "tol": scaled NLP error
  int max_iterations = 100;         // "max_iter"
  double max_cpu_time = 1.0;        // s per solve, "max_cpu_time"
  int print_level = 0;              // "print_level" 0 (silent) .. 12
  std::string linear_solver = "mumps";  // "linear_solver" (Debian's Ipopt has MUMPS)
  // "gauss-newton": the problem's Hessian (for NMPC: 2 J'J); "limited-memory":
  // Ipopt's L-BFGS ("hessian_approximation limited-memory").
  std::string hessian = "gauss-newton";
  // Start from the given U and the previous solve's bound multipliers
  // ("warm_start_init_point yes"); false: Ipopt's default start from U.
  bool warm_start = true;
  // With a warm start: Ipopt's warm_start_bound_push and
  // warm_start_mult_bound_push (how far the start is pushed off the bounds)
  // and its initial barrier parameter mu_init (cold starts keep Ipopt's 0.1).
  // Measured on the torque-limited run: 5.3 -> 4.1 iterations a step.
  double warm_start_push = 1e-9;
  double warm_start_mu = 1e-6;
  // Ipopt's min_refinement_steps (its default 1): iterative refinement of
  // each linear solve only when its residual asks for it. Each MUMPS call
  // costs about 0.1 ms here; measured 13 % faster, same solutions.
  int min_refinement_steps = 0;
  // Stop, converged, at an iterate that Ipopt's line search reached after
  // more than 10 halvings of the step, where the first-order change along
  // the step's direction (Ipopt's barrier gradient times it) is at most
  // cost_resolution |f|, the constraints holding to `tolerance`: a cost
  // whose rounding noise (a GP mean's) hides any further decrease, where
  // Ipopt would backtrack to tiny steps until its watchdog. In the spirit
  // of GaussNewtonNmpcOptions::cost_resolution (which tests the predicted
  // decrease before its line search). In [0, 1e-3); 0 (default): off.
  double cost_resolution = 0.0;
  // Any further Ipopt option by its name (Ipopt's documentation), applied
  // after the ones above; an unknown name or a bad value makes the
  // IpoptSolver constructor throw std::invalid_argument naming it.
  std::map<std::string, std::string> string_options;
  std::map<std::string, double> numeric_options;
  std::map<std::string, int> integer_options;

  bool IsValid(std::string* why) const;
};

// IsValid, and Ipopt itself accepts every option (the linear solver's name,
// each named option and its value), tried on a fresh IpoptApplication
// without a solve: what a scenario file's reader checks at load.
bool IpoptAccepts(const IpoptOptions& options, std::string* why);

// The problem Ipopt solves: f(U), its gradient and (if asked) its Hessian,
// within box bounds on U, and optionally general constraints
// lo_c <= c(U) <= hi_c with their Jacobian (dense). The Hessian passed to
// Ipopt is the problem's alone: for the NMPC the Gauss-Newton 2 J'J,
// without the constraints' curvature (a Gauss-Newton SQP's approximation).
class BoxConstrainedProblem {
 public:
  virtual ~BoxConstrainedProblem() = default;
  // False when f cannot be evaluated at U. `gradient` and `hessian` may be
  // null (the value alone, e.g. at line-search trial points).
  virtual bool Evaluate(const Eigen::VectorXd& U, double* f, Eigen::VectorXd* gradient,
                        Eigen::MatrixXd* hessian) = 0;
  // General constraints: how many (0: bounds only), their bounds, and
  // c(U) with (if jacobian != null) dc/dU, constraint_count() x n.
  virtual int constraint_count() const { return 0; }
  virtual void ConstraintBounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const {
    (void)lower;
    (void)upper;
  }
  virtual bool Constraints(const Eigen::VectorXd& U, Eigen::VectorXd* c,
                           Eigen::MatrixXd* jacobian) {
    (void)U;
    (void)c;
    (void)jacobian;
    return true;
  }
};

// Threads: MUMPS is not thread-safe, so every IpoptSolver of the process
// takes one shared lock around its calls into Ipopt; solvers in parallel
// threads give the same results as alone, one solve at a time. (Ipopt's
// max_cpu_time counts the CPU time of the whole process, other threads'
// included.)
class IpoptSolver {
 public:
  struct Result {
    Status status = Status::kSolverFailure;
    int iterations = 0;
    double cost = 0.0;
    int ipopt_status = 0;        // Ipopt's ApplicationReturnStatus, for logs
    const char* message = "";    // static text naming Ipopt's status
  };

  // Throws std::invalid_argument for bad options or n < 1, std::runtime_error
  // when Ipopt cannot be initialised (e.g. an unknown linear solver).
  IpoptSolver(int n, const IpoptOptions& options);
  ~IpoptSolver();
  IpoptSolver(const IpoptSolver&) = delete;
  IpoptSolver& operator=(const IpoptSolver&) = delete;

  // Solves from *U, writing the solution (or Ipopt's last iterate) to *U.
  // Never throws. Status: kConverged (Ipopt solved, also to its acceptable
  // level), kMaxIterations (iteration or CPU-time cap; *U is Ipopt's last
  // iterate, within the bounds), kModelFailure (Ipopt met an invalid number
  // or the problem failed to evaluate), kSolverFailure (anything else).
  Result Solve(BoxConstrainedProblem* problem, const Eigen::VectorXd& lower,
               const Eigen::VectorXd& upper, Eigen::VectorXd* U);

  // Forget the stored multipliers (the next solve starts cold).
  void ResetWarmStart();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nmpc

#endif  // NMPC_IPOPT_IPOPT_SOLVER_H_
