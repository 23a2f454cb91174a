// The Ipopt TNLP behind SparseIpoptSolver. Ipopt headers stay in this file.
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>

#include <IpIpoptApplication.hpp>
#include <IpIpoptCalculatedQuantities.hpp>
#include <IpTNLP.hpp>

#include "ipopt/ipopt_common.h"
#include "nmpc/ipopt/sparse_nlp.h"

namespace nmpc {
namespace {

using Ipopt::Index;
using Ipopt::Number;

// Ipopt's own "infinite" bound (nlp_lower_bound_inf / nlp_upper_bound_inf).
constexpr double kInfinity = 1e19;
double ToIpopt(double bound) {
  return std::isfinite(bound) ? bound : (bound > 0 ? kInfinity : -kInfinity);
}

class SparseTnlp : public Ipopt::TNLP {
 public:
  // Set before each solve.
  SparseNlp* nlp = nullptr;
  Eigen::VectorXd start, solution;
  double solution_cost = 0.0;
  bool evaluation_failed = false;
  bool use_multipliers = false;  // start from `multipliers`
  int iterations = 0;
  const IpoptOptions* options = nullptr;
  bool stopped_at_resolution = false;  // the intermediate callback stopped it
  double dual_infeasibility = 0.0, constraint_violation = 0.0, complementarity = 0.0;
  SparseIpoptSolver::Multipliers multipliers;  // in: warm start; out: the solve's
  bool have_solution_multipliers = false;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    const SparseNlpStructure& s = nlp->structure();
    n = s.n();
    m = s.m();
    nnz_jac_g = static_cast<Index>(s.jacobian_rows.size());
    nnz_h_lag = static_cast<Index>(s.hessian_rows.size());
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    const SparseNlpStructure& s = nlp->structure();
    for (Index i = 0; i < n; ++i) {
      x_l[i] = ToIpopt(s.x_lower[i]);
      x_u[i] = ToIpopt(s.x_upper[i]);
    }
    for (Index j = 0; j < m; ++j) {
      g_l[j] = ToIpopt(s.g_lower[j]);
      g_u[j] = ToIpopt(s.g_upper[j]);
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L,
                          Number* z_U, Index m, bool init_lambda, Number* lambda) override {
    if (init_x) {
      for (Index i = 0; i < n; ++i) x[i] = start[i];
    }
    // Ipopt asks for multipliers only with warm_start_init_point, which
    // Solve sets only when they are there and of the right sizes.
    if (init_z) {
      if (!use_multipliers) return false;
      for (Index i = 0; i < n; ++i) {
        z_L[i] = multipliers.z_lower[i];
        z_U[i] = multipliers.z_upper[i];
      }
    }
    if (init_lambda) {
      if (!use_multipliers) return false;
      for (Index j = 0; j < m; ++j) lambda[j] = multipliers.lambda[j];
    }
    return true;
  }

  bool eval_f(Index, const Number* x, bool new_x, Number& obj_value) override {
    return Check(nlp->EvalF(x, new_x, &obj_value) && std::isfinite(obj_value));
  }
  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* grad_f) override {
    return Check(nlp->EvalGradF(x, new_x, grad_f) && Finite(grad_f, n));
  }
  bool eval_g(Index, const Number* x, bool new_x, Index m, Number* g) override {
    return Check(nlp->EvalG(x, new_x, g) && Finite(g, m));
  }
  bool eval_jac_g(Index, const Number* x, bool new_x, Index, Index nele_jac, Index* iRow,
                  Index* jCol, Number* values) override {
    if (values == nullptr) {
      const SparseNlpStructure& s = nlp->structure();
      for (Index k = 0; k < nele_jac; ++k) {
        iRow[k] = s.jacobian_rows[k];
        jCol[k] = s.jacobian_cols[k];
      }
      return true;
    }
    return Check(nlp->EvalJacobian(x, new_x, values) && Finite(values, nele_jac));
  }
  bool eval_h(Index, const Number* x, bool new_x, Number obj_factor, Index,
              const Number* lambda, bool, Index nele_hess, Index* iRow, Index* jCol,
              Number* values) override {
    if (values == nullptr) {
      const SparseNlpStructure& s = nlp->structure();
      for (Index k = 0; k < nele_hess; ++k) {
        iRow[k] = s.hessian_rows[k];
        jCol[k] = s.hessian_cols[k];
      }
      return true;
    }
    return Check(nlp->EvalHessian(x, new_x, obj_factor, lambda, values) &&
                 Finite(values, nele_hess));
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities* ip_cq) override {
    solution = Eigen::Map<const Eigen::VectorXd>(x, n);
    solution_cost = obj_value;
    multipliers.z_lower = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    multipliers.z_upper = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    multipliers.lambda = m > 0 ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(lambda, m))
                               : Eigen::VectorXd();
    have_solution_multipliers = multipliers.z_lower.allFinite() &&
                                multipliers.z_upper.allFinite() && multipliers.lambda.allFinite();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    dual_infeasibility = constraint_violation = complementarity = nan;
    if (ip_cq != nullptr) {
      // Ipopt computes these on its internal (fixed variables removed)
      // problem; any exception there only loses the statistics.
      try {
        dual_infeasibility = ip_cq->unscaled_curr_dual_infeasibility(Ipopt::NORM_MAX);
        constraint_violation = ip_cq->unscaled_curr_nlp_constraint_violation(Ipopt::NORM_MAX);
        complementarity = ip_cq->unscaled_curr_complementarity(0.0, Ipopt::NORM_MAX);
      } catch (...) {
      }
    }
  }

  bool intermediate_callback(Ipopt::AlgorithmMode mode, Index iter, Number, Number inf_pr, Number,
                             Number, Number, Number, Number, Number alpha_pr, Index ls_trials,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities* cq) override {
    iterations = iter;
    stopped_at_resolution =
        StopAtCostResolution(*options, mode, iter, inf_pr, alpha_pr, ls_trials, cq);
    return !stopped_at_resolution;
  }

 private:
  static bool Finite(const Number* v, Index size) {
    for (Index i = 0; i < size; ++i) {
      if (!std::isfinite(v[i])) return false;
    }
    return true;
  }
  // Ipopt treats a false as "cut the step" (in the line search) or gives up;
  // either way the status then says the model was at fault.
  bool Check(bool ok) {
    if (!ok) evaluation_failed = true;
    return ok;
  }
};

}  // namespace

bool SparseNlpStructure::IsValid(std::string* why) const {
  auto fail = [why](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  const int nn = n(), mm = m();
  if (x_upper.size() != nn) return fail("x_lower and x_upper differ in size");
  if (g_upper.size() != mm) return fail("g_lower and g_upper differ in size");
  if (nn < 1) return fail("n must be >= 1");
  for (int i = 0; i < nn; ++i) {
    if (std::isnan(x_lower[i]) || std::isnan(x_upper[i]) || x_lower[i] > x_upper[i]) {
      return fail("variable " + std::to_string(i) + ": bound NaN or lower > upper");
    }
  }
  for (int j = 0; j < mm; ++j) {
    if (std::isnan(g_lower[j]) || std::isnan(g_upper[j]) || g_lower[j] > g_upper[j]) {
      return fail("constraint " + std::to_string(j) + ": bound NaN or lower > upper");
    }
  }
  if (jacobian_rows.size() != jacobian_cols.size()) {
    return fail("jacobian_rows and jacobian_cols differ in size");
  }
  for (size_t k = 0; k < jacobian_rows.size(); ++k) {
    if (jacobian_rows[k] < 0 || jacobian_rows[k] >= mm || jacobian_cols[k] < 0 ||
        jacobian_cols[k] >= nn) {
      return fail("Jacobian entry " + std::to_string(k) + " out of range");
    }
  }
  if (hessian_rows.size() != hessian_cols.size()) {
    return fail("hessian_rows and hessian_cols differ in size");
  }
  for (size_t k = 0; k < hessian_rows.size(); ++k) {
    if (hessian_cols[k] < 0 || hessian_rows[k] >= nn || hessian_rows[k] < hessian_cols[k]) {
      return fail("Hessian entry " + std::to_string(k) + " out of range or above the diagonal");
    }
  }
  return true;
}

class SparseIpoptSolver::Impl {
 public:
  explicit Impl(const IpoptOptions& o) : options(o), app(IpoptApplicationFactory()),
                                         tnlp(new SparseTnlp) {
    // The same settings as IpoptSolver's: one IpoptOptions means the same in both.
    ConfigureAndInitialize(app, o);
  }

  IpoptOptions options;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<SparseTnlp> tnlp;
  Multipliers multipliers;  // kept between solves
  bool have_multipliers = false;
};

SparseIpoptSolver::SparseIpoptSolver(const IpoptOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("IpoptOptions: " + why);
  impl_ = std::make_unique<Impl>(options);
}

SparseIpoptSolver::~SparseIpoptSolver() {
  std::lock_guard<std::mutex> lock(MumpsLock());
  impl_.reset();
}

bool SparseIpoptSolver::has_multipliers() const { return impl_->have_multipliers; }
const SparseIpoptSolver::Multipliers& SparseIpoptSolver::multipliers() const {
  return impl_->multipliers;
}
void SparseIpoptSolver::SetMultipliers(const Multipliers& multipliers) {
  impl_->multipliers = multipliers;
  impl_->have_multipliers = multipliers.lambda.allFinite() && multipliers.z_lower.allFinite() &&
                            multipliers.z_upper.allFinite() &&
                            multipliers.z_lower.size() == multipliers.z_upper.size();
}
void SparseIpoptSolver::ResetWarmStart() { impl_->have_multipliers = false; }

SparseIpoptSolver::Result SparseIpoptSolver::Solve(SparseNlp* nlp, Eigen::VectorXd* x) {
  Result r;
  const SparseNlpStructure& s = nlp->structure();
  std::string why;
  if (!s.IsValid(&why)) {
    r.status = Status::kInvalidInput;
    r.message = "SparseNlp: invalid structure";
    return r;
  }
  if (x->size() != s.n() || !x->allFinite()) {
    r.status = Status::kInvalidInput;
    r.message = "SparseIpoptSolver: start of the wrong size or not finite";
    return r;
  }
  SparseTnlp& t = *impl_->tnlp;
  t.nlp = nlp;
  t.start = x->cwiseMax(s.x_lower).cwiseMin(s.x_upper);
  t.evaluation_failed = false;
  t.iterations = 0;
  t.solution.resize(0);
  t.have_solution_multipliers = false;
  t.options = &impl_->options;
  t.stopped_at_resolution = false;
  const Multipliers& mult = impl_->multipliers;
  const bool warm = impl_->options.warm_start && impl_->have_multipliers &&
                    mult.lambda.size() == s.m() && mult.z_lower.size() == s.n();
  t.use_multipliers = warm;
  if (warm) t.multipliers = mult;
  const Ipopt::ApplicationReturnStatus st =
      OptimizeUnderLock(impl_->app, impl_->tnlp, impl_->options, warm);
  r.ipopt_status = static_cast<int>(st);
  r.iterations = t.iterations;
  r.status = StatusOfSolve(st, t.evaluation_failed, t.stopped_at_resolution, &r.message);
  const bool have = t.solution.size() == x->size() && t.solution.allFinite();
  if (have && (r.status == Status::kConverged || r.status == Status::kMaxIterations)) {
    *x = t.solution;
    r.cost = t.solution_cost;
    r.dual_infeasibility = t.dual_infeasibility;
    r.constraint_violation = t.constraint_violation;
    r.complementarity = t.complementarity;
  } else if (r.status == Status::kConverged || r.status == Status::kMaxIterations) {
    r.status = Status::kSolverFailure;
    r.message = "Ipopt returned no finite solution";
  }
  if (IsFailure(r.status) || !t.have_solution_multipliers) {
    impl_->have_multipliers = false;
  } else {
    impl_->multipliers = t.multipliers;
    impl_->have_multipliers = true;
  }
  return r;
}

}  // namespace nmpc
