// A sparse nonlinear program and its Ipopt solver, behind a wall like
// ipopt_solver.h's (no Ipopt header here; the TNLP adapter lives in
// lib/src/ipopt/sparse_ipopt_solver.cc):
//
//   minimise f(x)  over x in R^n
//   subject to  x_lower <= x <= x_upper,   g_lower <= g(x) <= g_upper  (g in R^m)
//
// The sparsity of the constraint Jacobian dg/dx and of the Hessian of the
// Lagrangian
//   L(x, lambda) = obj_factor f(x) + lambda' g(x)
// (its lower triangle, row >= col) is fixed: the problem states it once, in
// its structure(), as (row, col) triplets; the evaluation functions then fill
// values in that order. Bounds may change between solves (e.g. the measured
// state of an MPC); the pattern may not. An equality is g_lower = g_upper, an
// absent bound is +-infinity.
//
// Ipopt's sign convention for the multipliers, returned and used for warm
// starts:
//   grad f + J' lambda - z_lower + z_upper = 0,   z_lower, z_upper >= 0,
// so lambda_j > 0 pushes against g_upper, lambda_j < 0 against g_lower.
//
//   class MyNlp : public nmpc::SparseNlp { ... };
//   nmpc::SparseIpoptSolver solver(options);        // Ipopt initialised once
//   Eigen::VectorXd x = start;
//   nmpc::SparseIpoptSolver::Result r = solver.Solve(&nlp, &x);  // warm-starts the next
#ifndef NMPC_IPOPT_SPARSE_NLP_H_
#define NMPC_IPOPT_SPARSE_NLP_H_

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nmpc/common/status.h"
#include "nmpc/ipopt/ipopt_solver.h"

namespace nmpc {

struct SparseNlpStructure {
  Eigen::VectorXd x_lower, x_upper;  // n each; -inf / +inf for no bound
  Eigen::VectorXd g_lower, g_upper;  // m each
  // Nonzeros of dg/dx (m x n) and of the Lagrangian's Hessian (n x n, lower
  // triangle: hessian_rows[k] >= hessian_cols[k]); zero-based, no duplicates
  // expected (Ipopt would sum them).
  std::vector<int> jacobian_rows, jacobian_cols;
  std::vector<int> hessian_rows, hessian_cols;

  int n() const { return static_cast<int>(x_lower.size()); }
  int m() const { return static_cast<int>(g_lower.size()); }
  // False (with a reason) for mismatched sizes, an index out of range, a
  // Hessian entry above the diagonal, a NaN bound or lower > upper.
  bool IsValid(std::string* why) const;
};

// The problem. `x` has n entries. `new_x` false promises the same x as in
// the previous call of any of these (Ipopt's hint; an implementation may
// cache on it or compare x itself; callers outside Ipopt pass true). Each
// returns false when it cannot evaluate at x.
class SparseNlp {
 public:
  virtual ~SparseNlp() = default;
  virtual const SparseNlpStructure& structure() const = 0;
  virtual bool EvalF(const double* x, bool new_x, double* f) = 0;
  virtual bool EvalGradF(const double* x, bool new_x, double* grad_f) = 0;   // n
  virtual bool EvalG(const double* x, bool new_x, double* g) = 0;            // m
  // Values of dg/dx in the order of structure().jacobian_rows/cols.
  virtual bool EvalJacobian(const double* x, bool new_x, double* values) = 0;
  // Values of obj_factor Hess f + sum_j lambda_j Hess g_j (or the problem's
  // approximation of it) in the order of structure().hessian_rows/cols.
  virtual bool EvalHessian(const double* x, bool new_x, double obj_factor, const double* lambda,
                           double* values) = 0;
};

// Solves SparseNlps with Ipopt (interior point, MUMPS). Takes
// IpoptOptions: its tolerance, caps, print level, warm-start settings and
// extra named options apply as in IpoptSolver; hessian "gauss-newton" means
// the problem's EvalHessian (whatever it computes), "limited-memory"
// Ipopt's L-BFGS (EvalHessian is then never called).
//
// Warm start: after a solve that is not a failure the multipliers are kept
// and the next solve starts from them and the given x
// ("warm_start_init_point yes", mu_init = warm_start_mu), if
// IpoptOptions::warm_start and the problem has the same n and m. They can
// also be set (SetMultipliers, e.g. shifted by an MPC) or forgotten.
//
// Threads: every call into Ipopt holds the process-wide MUMPS lock that
// IpoptSolver holds (MUMPS is not thread-safe).
class SparseIpoptSolver {
 public:
  struct Multipliers {
    Eigen::VectorXd lambda;             // m, of g
    Eigen::VectorXd z_lower, z_upper;   // n, of the variable bounds (>= 0)
  };
  struct Result {
    Status status = Status::kSolverFailure;
    int iterations = 0;
    double cost = 0.0;           // f at the returned x
    int ipopt_status = 0;        // Ipopt's ApplicationReturnStatus, for logs
    const char* message = "";    // static text naming Ipopt's status
    // Ipopt's final unscaled statistics (infinity norms; NaN when Ipopt gave
    // none): dual infeasibility (the Lagrangian's gradient), constraint
    // violation, complementarity (at mu = 0).
    double dual_infeasibility = 0.0, constraint_violation = 0.0, complementarity = 0.0;
  };

  // Throws std::invalid_argument for bad options (IpoptOptions::IsValid or
  // an option Ipopt rejects), std::runtime_error when Ipopt cannot be
  // initialised.
  explicit SparseIpoptSolver(const IpoptOptions& options);
  ~SparseIpoptSolver();
  SparseIpoptSolver(const SparseIpoptSolver&) = delete;
  SparseIpoptSolver& operator=(const SparseIpoptSolver&) = delete;

  // Solves from *x (clipped to the bounds), writing the solution (or
  // Ipopt's last iterate) to *x. Never throws. Status: kConverged (solved,
  // also to Ipopt's acceptable level or when the search direction became
  // too small), kMaxIterations (iteration or CPU-time cap; *x is Ipopt's
  // last iterate), kModelFailure (an evaluation failed or gave a non-finite
  // number), kInvalidInput (structure invalid, or *x of the wrong size or
  // not finite; *x untouched), kSolverFailure (infeasible, restoration
  // failed, ...; *x untouched).
  Result Solve(SparseNlp* nlp, Eigen::VectorXd* x);

  // The multipliers of the last solve that was not a failure (for the
  // warm start and for KKT checks).
  bool has_multipliers() const;
  const Multipliers& multipliers() const;
  // Start the next solve from these (sizes must match the next problem's n
  // and m, else they are ignored); ResetWarmStart forgets them.
  void SetMultipliers(const Multipliers& multipliers);
  void ResetWarmStart();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nmpc

#endif  // NMPC_IPOPT_SPARSE_NLP_H_
