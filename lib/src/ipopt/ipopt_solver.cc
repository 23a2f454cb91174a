// The Ipopt TNLP behind IpoptSolver. Ipopt headers stay in this file.
#include "nmpc/ipopt/ipopt_solver.h"

#include "ipopt/ipopt_common.h"

#include <cmath>
#include <mutex>
#include <stdexcept>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

namespace nmpc {
namespace {

using Ipopt::Index;
using Ipopt::Number;

// Ipopt's own "infinite" bound.
constexpr double kInfinity = 1e19;

// The sparsity pattern of a dense rows x cols matrix, row by row (only its
// lower triangle when `lower`), and the matching values of m times scale.
void DensePattern(Index rows, Index cols, bool lower, Index* iRow, Index* jCol) {
  Index k = 0;
  for (Index i = 0; i < rows; ++i) {
    for (Index j = 0; j < (lower ? i + 1 : cols); ++j, ++k) {
      iRow[k] = i;
      jCol[k] = j;
    }
  }
}
void DenseValues(const Eigen::MatrixXd& m, bool lower, double scale, Number* values) {
  Index k = 0;
  for (Index i = 0; i < m.rows(); ++i) {
    for (Index j = 0; j < (lower ? i + 1 : m.cols()); ++j, ++k) values[k] = scale * m(i, j);
  }
}

class BoxTnlp : public Ipopt::TNLP {
 public:
  BoxTnlp(int n, bool exact_hessian) : n_(n), exact_hessian_(exact_hessian) {
    U_.setZero(n);
    gradient_.setZero(n);
    hessian_.setZero(n, n);
    z_lower_.setZero(n);
    z_upper_.setZero(n);
  }

  // Set before each solve.
  BoxConstrainedProblem* problem = nullptr;
  const Eigen::VectorXd* lower = nullptr;
  const Eigen::VectorXd* upper = nullptr;
  Eigen::VectorXd start, solution;
  double solution_cost = 0.0;
  bool evaluation_failed = false;
  bool use_multipliers = false;
  bool have_multipliers = false;
  int iterations = 0;
  const IpoptOptions* options = nullptr;
  bool stopped_at_resolution = false;  // the intermediate callback stopped it

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = n_;
    m = m_ = problem->constraint_count();
    nnz_jac_g = m_ * n_;
    c_.setZero(m_);
    c_jacobian_.setZero(m_, n_);
    c_lower_.setZero(m_);
    c_upper_.setZero(m_);
    if (lambda_.size() != m_) {
      lambda_.setZero(m_);
      have_multipliers = false;
    }
    nnz_h_lag = exact_hessian_ ? n_ * (n_ + 1) / 2 : 0;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = std::isfinite((*lower)[i]) ? (*lower)[i] : -kInfinity;
      x_u[i] = std::isfinite((*upper)[i]) ? (*upper)[i] : kInfinity;
    }
    if (m > 0) problem->ConstraintBounds(&c_lower_, &c_upper_);
    for (Index i = 0; i < m; ++i) {
      g_l[i] = std::isfinite(c_lower_[i]) ? c_lower_[i] : -kInfinity;
      g_u[i] = std::isfinite(c_upper_[i]) ? c_upper_[i] : kInfinity;
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L,
                          Number* z_U, Index m, bool init_lambda, Number* lambda) override {
    if (init_x) {
      for (Index i = 0; i < n; ++i) x[i] = start[i];
    }
    if (init_z) {
      if (!have_multipliers) return false;  // Ipopt then asked for what we lack
      for (Index i = 0; i < n; ++i) {
        z_L[i] = z_lower_[i];
        z_U[i] = z_upper_[i];
      }
    }
    if (init_lambda) {
      if (!have_multipliers) return false;
      for (Index i = 0; i < m; ++i) lambda[i] = lambda_[i];
    }
    return true;
  }

  bool eval_f(Index n, const Number* x, bool new_x, Number& obj_value) override {
    if (!Evaluate(n, x, new_x, false)) return false;
    obj_value = cost_;
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* grad_f) override {
    if (!Evaluate(n, x, new_x, true)) return false;
    for (Index i = 0; i < n; ++i) grad_f[i] = gradient_[i];
    return true;
  }
  bool eval_g(Index n, const Number* x, bool new_x, Index m, Number* g) override {
    if (!EvaluateConstraints(n, x, new_x, false)) return false;
    for (Index i = 0; i < m; ++i) g[i] = c_[i];
    return true;
  }
  bool eval_jac_g(Index n, const Number* x, bool new_x, Index m, Index, Index* iRow,
                  Index* jCol, Number* values) override {
    if (values == nullptr) {
      DensePattern(m, n, /*lower=*/false, iRow, jCol);
      return true;
    }
    if (!EvaluateConstraints(n, x, new_x, true)) return false;
    DenseValues(c_jacobian_, /*lower=*/false, 1.0, values);
    return true;
  }
  bool eval_h(Index n, const Number* x, bool new_x, Number obj_factor, Index, const Number*,
              bool, Index, Index* iRow, Index* jCol, Number* values) override {
    if (values == nullptr) {
      DensePattern(n, n, /*lower=*/true, iRow, jCol);
      return true;
    }
    if (!Evaluate(n, x, new_x, true)) return false;
    DenseValues(hessian_, /*lower=*/true, obj_factor, values);
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    solution = Eigen::Map<const Eigen::VectorXd>(x, n);
    solution_cost = obj_value;
    z_lower_ = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    z_upper_ = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    if (m > 0) lambda_ = Eigen::Map<const Eigen::VectorXd>(lambda, m);
    have_multipliers = z_lower_.allFinite() && z_upper_.allFinite() && lambda_.allFinite();
  }

  bool intermediate_callback(Ipopt::AlgorithmMode mode, Index iter, Number, Number inf_pr, Number,
                             Number, Number, Number, Number, Number alpha_pr, Index ls_trials,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities* cq) override {
    iterations = iter;
    stopped_at_resolution =
        StopAtCostResolution(*options, mode, iter, inf_pr, alpha_pr, ls_trials, cq);
    return !stopped_at_resolution;
  }

  void ForgetMultipliers() { have_multipliers = false; }

 private:
  // The value alone at trial points of the line search; value, gradient and
  // Hessian together once Ipopt asks for a derivative at that x.
  bool Evaluate(Index n, const Number* x, bool new_x, bool derivatives) {
    if (new_x) have_value_ = have_derivatives_ = have_c_ = have_c_jacobian_ = false;
    if (have_derivatives_ || (have_value_ && !derivatives)) return true;
    U_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    bool ok = derivatives ? problem->Evaluate(U_, &cost_, &gradient_,
                                              exact_hessian_ ? &hessian_ : nullptr)
                          : problem->Evaluate(U_, &cost_, nullptr, nullptr);
    ok = ok && std::isfinite(cost_) &&
         (!derivatives || (gradient_.allFinite() && (!exact_hessian_ || hessian_.allFinite())));
    if (!ok) {
      evaluation_failed = true;
      return false;
    }
    have_value_ = true;
    have_derivatives_ = derivatives;
    return true;
  }

  // c(U) and, with jacobian, dc/dU, cached per x as the value is.
  bool EvaluateConstraints(Index n, const Number* x, bool new_x, bool jacobian) {
    if (new_x) have_value_ = have_derivatives_ = have_c_ = have_c_jacobian_ = false;
    if (have_c_jacobian_ || (have_c_ && !jacobian)) return true;
    U_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    const bool ok = problem->Constraints(U_, &c_, jacobian ? &c_jacobian_ : nullptr) &&
                    c_.allFinite() && (!jacobian || c_jacobian_.allFinite());
    if (!ok) {
      evaluation_failed = true;
      return false;
    }
    have_c_ = true;
    have_c_jacobian_ = jacobian;
    return true;
  }

  int n_, m_ = 0;
  bool exact_hessian_;
  bool have_value_ = false, have_derivatives_ = false;
  bool have_c_ = false, have_c_jacobian_ = false;
  Eigen::VectorXd c_, c_lower_, c_upper_, lambda_;
  Eigen::MatrixXd c_jacobian_;
  double cost_ = 0.0;
  Eigen::VectorXd U_, gradient_, z_lower_, z_upper_;
  Eigen::MatrixXd hessian_;
};

}  // namespace

bool IpoptOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) return fail("tolerance must be > 0");
  if (max_iterations < 0) return fail("max_iterations must be >= 0");
  if (!(max_cpu_time > 0.0)) return fail("max_cpu_time must be > 0");
  if (print_level < 0 || print_level > 12) return fail("print_level must be in 0 .. 12");
  if (!(warm_start_push > 0.0 && warm_start_push < 0.5)) {
    return fail("warm_start_push must be in (0, 0.5)");
  }
  if (!(warm_start_mu > 0.0) || !std::isfinite(warm_start_mu)) {
    return fail("warm_start_mu must be > 0");
  }
  if (min_refinement_steps < 0) return fail("min_refinement_steps must be >= 0");
  if (!(cost_resolution >= 0.0 && cost_resolution < 1e-3)) {
    return fail("cost_resolution must be in [0, 1e-3)");
  }
  if (hessian != "gauss-newton" && hessian != "limited-memory") {
    return fail("hessian = '" + hessian + "' must be 'gauss-newton' or 'limited-memory'");
  }
  return true;
}

// MUMPS, Debian's (and Ipopt 3.11's only free) linear solver, is not
// thread-safe: two solves at once in one process crash in its set-up
// (seen: "PB allocation in DMUMPS_LOAD_INIT"). Every call that can reach it
// (initialisation, a solve, destruction) holds this lock, as Ipopt 3.14
// itself does; IpoptSolvers in parallel threads then solve one at a time.
std::mutex& MumpsLock() {
  static std::mutex lock;
  return lock;
}

namespace {

// Sets every option of `o` on `app`; false, naming the first option Ipopt
// rejects, when one is.
bool ApplyOptions(Ipopt::IpoptApplication* app, const IpoptOptions& o, std::string* why) {
  auto& opt = *app->Options();
  opt.SetNumericValue("tol", o.tolerance);
  opt.SetIntegerValue("max_iter", o.max_iterations);
  opt.SetNumericValue("max_cpu_time", o.max_cpu_time);
  opt.SetIntegerValue("print_level", o.print_level);
  opt.SetStringValue("sb", "yes");  // no banner
  if (!opt.SetStringValue("linear_solver", o.linear_solver)) {
    *why = "Ipopt rejects linear_solver = '" + o.linear_solver + "'";
    return false;
  }
  opt.SetStringValue("hessian_approximation",
                     o.hessian == "gauss-newton" ? "exact" : "limited-memory");
  opt.SetIntegerValue("min_refinement_steps", o.min_refinement_steps);
  opt.SetNumericValue("warm_start_bound_push", o.warm_start_push);
  opt.SetNumericValue("warm_start_mult_bound_push", o.warm_start_push);
  for (const auto& [name, value] : o.string_options) {
    if (!opt.SetStringValue(name, value)) {
      *why = "Ipopt rejects string option " + name + " = '" + value + "'";
      return false;
    }
  }
  for (const auto& [name, value] : o.numeric_options) {
    if (!opt.SetNumericValue(name, value)) {
      *why = "Ipopt rejects numeric option " + name + " = " + std::to_string(value);
      return false;
    }
  }
  for (const auto& [name, value] : o.integer_options) {
    if (!opt.SetIntegerValue(name, value)) {
      *why = "Ipopt rejects integer option " + name + " = " + std::to_string(value);
      return false;
    }
  }
  return true;
}

}  // namespace

bool IpoptAccepts(const IpoptOptions& o, std::string* why) {
  std::string w;
  if (!o.IsValid(&w)) {
    if (why) *why = w;
    return false;
  }
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  // Ipopt prints each rejected option; the caller reports it instead.
  app->Jnlst()->DeleteAllJournals();
  if (!ApplyOptions(GetRawPtr(app), o, &w)) {
    if (why) *why = w;
    return false;
  }
  return true;
}

void ConfigureAndInitialize(const Ipopt::SmartPtr<Ipopt::IpoptApplication>& app,
                            const IpoptOptions& o) {
  std::string why;
  if (!ApplyOptions(GetRawPtr(app), o, &why)) throw std::invalid_argument("IpoptOptions: " + why);
  std::lock_guard<std::mutex> lock(MumpsLock());
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    throw std::runtime_error("Ipopt could not be initialised (linear_solver '" +
                             o.linear_solver + "'?)");
  }
}

Status MapIpoptStatus(Ipopt::ApplicationReturnStatus s, const char** message) {
  *message = "";
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return Status::kConverged;
    case Ipopt::Solved_To_Acceptable_Level:
      *message = "Ipopt: solved to acceptable level";
      return Status::kConverged;
    case Ipopt::Search_Direction_Becomes_Too_Small:
      // No progress possible from a point that is already optimal to
      // rounding (typical from an exact warm start).
      *message = "Ipopt: search direction too small";
      return Status::kConverged;
    case Ipopt::Maximum_Iterations_Exceeded:
      *message = "Ipopt: maximum iterations";
      return Status::kMaxIterations;
    case Ipopt::Maximum_CpuTime_Exceeded:
      *message = "Ipopt: maximum CPU time";
      return Status::kMaxIterations;
    case Ipopt::Invalid_Number_Detected:
      *message = "Ipopt: invalid number in the problem's values";
      return Status::kModelFailure;
    case Ipopt::Infeasible_Problem_Detected:
      *message = "Ipopt: infeasible problem";
      return Status::kSolverFailure;
    case Ipopt::Diverging_Iterates:
      *message = "Ipopt: diverging iterates";
      return Status::kSolverFailure;
    case Ipopt::Restoration_Failed:
      *message = "Ipopt: restoration failed";
      return Status::kSolverFailure;
    case Ipopt::Error_In_Step_Computation:
      *message = "Ipopt: error in step computation";
      return Status::kSolverFailure;
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      *message = "Ipopt: not enough degrees of freedom";
      return Status::kSolverFailure;
    default:
      *message = "Ipopt: solver error";
      return Status::kSolverFailure;
  }
}

Ipopt::ApplicationReturnStatus OptimizeUnderLock(const Ipopt::SmartPtr<Ipopt::IpoptApplication>& app,
                                                 const Ipopt::SmartPtr<Ipopt::TNLP>& tnlp,
                                                 const IpoptOptions& o, bool warm) {
  app->Options()->SetStringValue("warm_start_init_point", warm ? "yes" : "no");
  app->Options()->SetNumericValue("mu_init", warm ? o.warm_start_mu : 0.1);
  try {
    std::lock_guard<std::mutex> lock(MumpsLock());
    return app->OptimizeTNLP(tnlp);
  } catch (...) {
    return Ipopt::NonIpopt_Exception_Thrown;
  }
}

bool StopAtCostResolution(const IpoptOptions& o, Ipopt::AlgorithmMode mode, int iteration,
                          double inf_pr, double alpha_pr, int ls_trials,
                          Ipopt::IpoptCalculatedQuantities* cq) {
  const double shortest = std::ldexp(1.0, -kCostResolutionHalvings);
  if (!(o.cost_resolution > 0.0) || mode != Ipopt::RegularMode || iteration < 1 ||
      ls_trials <= kCostResolutionHalvings || !(alpha_pr <= shortest) ||
      !(inf_pr <= o.tolerance) || cq == nullptr) {
    return false;
  }
  try {
    const double change = cq->curr_gradBarrTDelta(), f = cq->curr_f();
    const double compl_inf = cq->unscaled_curr_complementarity(0.0, Ipopt::NORM_MAX);
    return std::isfinite(change) && std::abs(change) <= o.cost_resolution * std::abs(f) &&
           compl_inf <= kCostResolutionComplementarity;
  } catch (...) {
    return false;
  }
}

Status StatusOfSolve(Ipopt::ApplicationReturnStatus s, bool evaluation_failed,
                     bool stopped_at_resolution, const char** message) {
  // The stop fires only at an accepted iterate, evaluated and finite: a
  // trial that failed to evaluate earlier in the solve does not matter.
  if (s == Ipopt::User_Requested_Stop && stopped_at_resolution) {
    *message = "Ipopt: stopped at the cost's resolution";
    return Status::kConverged;
  }
  const Status status = MapIpoptStatus(s, message);
  if (evaluation_failed && status != Status::kConverged) {
    *message = "the problem could not be evaluated";
    return Status::kModelFailure;
  }
  return status;
}

class IpoptSolver::Impl {
 public:
  Impl(int n, const IpoptOptions& o)
      : options(o), app(IpoptApplicationFactory()),
        tnlp(new BoxTnlp(n, o.hessian == "gauss-newton")) {
    ConfigureAndInitialize(app, o);
  }

  IpoptOptions options;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<BoxTnlp> tnlp;
};

IpoptSolver::IpoptSolver(int n, const IpoptOptions& options) {
  std::string why;
  if (n < 1) throw std::invalid_argument("IpoptSolver: n must be >= 1");
  if (!options.IsValid(&why)) throw std::invalid_argument("IpoptOptions: " + why);
  impl_ = std::make_unique<Impl>(n, options);
}

IpoptSolver::~IpoptSolver() {
  std::lock_guard<std::mutex> lock(MumpsLock());
  impl_.reset();
}

void IpoptSolver::ResetWarmStart() { impl_->tnlp->ForgetMultipliers(); }

IpoptSolver::Result IpoptSolver::Solve(BoxConstrainedProblem* problem,
                                       const Eigen::VectorXd& lower,
                                       const Eigen::VectorXd& upper, Eigen::VectorXd* U) {
  Result r;
  BoxTnlp& t = *impl_->tnlp;
  t.problem = problem;
  t.lower = &lower;
  t.upper = &upper;
  t.start = U->cwiseMax(lower).cwiseMin(upper);
  t.evaluation_failed = false;
  t.iterations = 0;
  t.solution.resize(0);
  t.options = &impl_->options;
  t.stopped_at_resolution = false;
  const bool warm = impl_->options.warm_start && t.have_multipliers;
  const Ipopt::ApplicationReturnStatus s =
      OptimizeUnderLock(impl_->app, impl_->tnlp, impl_->options, warm);
  r.ipopt_status = static_cast<int>(s);
  r.iterations = t.iterations;
  r.status = StatusOfSolve(s, t.evaluation_failed, t.stopped_at_resolution, &r.message);
  const bool have = t.solution.size() == U->size() && t.solution.allFinite();
  if (have && (r.status == Status::kConverged || r.status == Status::kMaxIterations)) {
    *U = t.solution;
    r.cost = t.solution_cost;
  } else if (r.status == Status::kConverged || r.status == Status::kMaxIterations) {
    r.status = Status::kSolverFailure;
    r.message = "Ipopt returned no finite solution";
  }
  if (IsFailure(r.status)) t.ForgetMultipliers();
  return r;
}

}  // namespace nmpc
