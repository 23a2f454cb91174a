// NMPC through Ipopt: the same cost and prediction as GaussNewtonNmpc (the
// tracking residual of control/tracking_residual.h, |r(U)|^2), with torque
// limits as bounds on U, solved by Ipopt's interior-point method.
//
// Single shooting: the decision variables are the p kNq torques only. The
// horizon is short and the prediction is the one the Gauss-Newton NMPC uses,
// so the problem is small and dense (20 variables for the arm), shares its
// code and derivatives with `nmpc`, and reaches the same optimum; multiple
// shooting would add 4 p state variables and p equality constraints to buy
// sparsity that a 20 x 20 dense Hessian does not need.
//
// Gradient 2 J'r and Gauss-Newton Hessian 2 J'J from ceres::Jet (through the
// residual's condensed sensitivity), or Ipopt's limited-memory quasi-Newton
// (IpoptOptions::hessian). Warm start from the shifted previous solution and
// the previous bound multipliers. On a failed solve the torque is the
// fallback: the shifted previous solution's first torque clipped to the
// limits, else gravity compensation clipped to the limits.
//
// Constraints of your own on the predicted trajectory, written once as a
// functor templated on the scalar (its Jacobian comes from ceres::Jet):
//
//   nmpc::IpoptNmpc<nmpc::TwoLinkArm> c(nominal, options);
//   c.AddStageConstraint<2>(  // |dq_i| <= 2 rad/s at every predicted state
//       [](const auto* x, const auto* u, auto* g) { g[0] = x[2]; g[1] = x[3]; },
//       Eigen::Vector2d(-2, -2), Eigen::Vector2d(2, 2));
//
// Each is lower <= g(x_{k+j}, u_{k+j-1}) <= upper for j = 1 .. p, a general
// constraint of the NLP (dense Jacobian dg/dx S_j + dg/du; the Hessian stays
// the Gauss-Newton one, without the constraints' curvature).
//
// Ipopt allocates inside every solve: this controller, unlike the others,
// makes no no-allocation promise.
#ifndef NMPC_IPOPT_IPOPT_NMPC_H_
#define NMPC_IPOPT_IPOPT_NMPC_H_

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <ceres/jet.h>

#include <Eigen/Core>

#include "nmpc/control/controller.h"
#include "nmpc/control/fallback.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/tracking_residual.h"
#include "nmpc/ipopt/ipopt_solver.h"

namespace nmpc {

struct IpoptNmpcOptions : PredictionOptions {
  // The paper's NMPC tuning, as GaussNewtonNmpcOptions; torque_limit: bounds.
  // Its stop at the cost's resolution too (IpoptOptions::cost_resolution,
  // 1e-10): a GP mean's rounding noise otherwise kept Ipopt backtracking to
  // tiny steps for 10 and more iterations a step (docs/ipopt.md).
  IpoptNmpcOptions() {
    weights = GaussNewtonNmpcOptions{}.weights;
    ipopt.cost_resolution = GaussNewtonNmpcOptions{}.cost_resolution;
  }
  IpoptOptions ipopt;
  // Which class nmpc_compare builds for ipopt_nmpc and gp_ipopt_nmpc on the
  // two-link arm (read by apps/common/comparison.h), and how it transcribes
  // the problem: kCondensed is IpoptNmpc below (single shooting: the
  // torques only, dense); kOcpCondensed and kMultipleShooting are
  // OcpIpoptNmpc (ocp_ipopt_nmpc.h: the optimal-control layer's problem)
  // through OcpIpopt's condensed transcription or its sparse multiple
  // shooting; kAuto (default) is kOcpCondensed on the arm (measured level
  // with IpoptNmpc or faster, docs/ocp.md) and IpoptNmpc on the chains.
  // IpoptNmpc takes kAuto and kCondensed and refuses the others;
  // OcpIpoptNmpc reads kAuto and kCondensed as kOcpCondensed. All reach the
  // same optimum.
  enum class Transcription { kAuto, kCondensed, kMultipleShooting, kOcpCondensed };
  Transcription transcription = Transcription::kAuto;
  // OcpIpoptNmpc's Hessian: the Lagrangian's when true, else Gauss-Newton's.
  // IpoptNmpc refuses true; IsValid refuses it with ipopt.hessian
  // "limited-memory" (Ipopt's own approximation instead).
  bool exact_hessian = false;

  bool IsValid(int joints, std::string* why) const;
};

// The Ipopt options IpoptNmpc and OcpIpoptNmpc solve with: `options`, and
// with a forward correction (a GP mean, whose rounding noise of about 1e-11
// relative hides the last decreases from Ipopt's line search) two more,
// unless `options.integer_options` already names them:
//   acceptable_iter 1: stop at the first iterate within acceptable_tol
//     (Ipopt's 1e-6) rather than going on towards tol;
//   watchdog_shortened_iter_trigger 1: Ipopt's watchdog after one iteration
//     of 34-40 halvings instead of ten.
// Measured on gp_ipopt_nmpc (docs/ipopt.md): 6.7-7.5 -> 3.4-4.1 Ipopt
// iterations a step, p99 39-44 -> 4.5-5.3 ms, the closed loop within 3e-8.
inline IpoptOptions IpoptOptionsForPrediction(IpoptOptions options, bool forward_correction) {
  if (forward_correction) {
    options.integer_options.emplace("acceptable_iter", 1);
    options.integer_options.emplace("watchdog_shortened_iter_trigger", 1);
  }
  return options;
}

template <class Model>
class IpoptNmpc : public Controller<Model> {
 public:
  static constexpr int kNq = Model::kNq;
  using typename Controller<Model>::State;
  using typename Controller<Model>::Joints;

  IpoptNmpc(const Model& nominal, const IpoptNmpcOptions& options,
            std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : nominal_(nominal),
        options_(Validated(options)),
        problem_(nominal, options.horizon, options.discretization, options.weights, forward),
        solver_(kNq * options.horizon, IpoptOptionsForPrediction(options.ipopt, forward != nullptr)) {
    this->set_name(forward ? "gp_ipopt_nmpc" : "ipopt_nmpc");
    p_ = options.horizon;
    const int nu = kNq * p_;
    limit_ = TorqueLimitOrInfinity<kNq>(options.torque_limit);
    upper_ = limit_.replicate(p_, 1);
    lower_ = -upper_;
    U_.setZero(nu);
    plan_.setZero(nu);
    Reset();
  }

  int horizon() const override { return p_; }
  void Reset() override {
    zeta_.setZero();
    has_warm_start_ = false;
    solver_.ResetWarmStart();
  }
  // The solved torque sequence of the last step (before shifting), and what
  // the next step starts from (the shifted plan).
  const Eigen::VectorXd& plan() const { return plan_; }
  const Eigen::VectorXd& warm_start() const { return U_; }
  const Joints& integral_state() const { return zeta_; }

  // Adds lower <= g(x_{k+j}, u_{k+j-1}) <= upper (kNg values) at every
  // predicted stage j = 1 .. p. `g` is callable as g(const T* x, const T* u,
  // T* out) for T = double and ceres::Jet (a generic lambda). Bounds may be
  // -inf / +inf; lower <= upper. Throws std::invalid_argument otherwise.
  template <int kNg, class G>
  void AddStageConstraint(G g, const Eigen::Matrix<double, kNg, 1>& lower,
                          const Eigen::Matrix<double, kNg, 1>& upper) {
    if (!(lower.array() <= upper.array()).all() || lower.hasNaN() || upper.hasNaN()) {
      throw std::invalid_argument("AddStageConstraint: needs lower <= upper, no NaN");
    }
    problem_.Add(StageConstraint{
        kNg, lower, upper,
        [g](const State& x, const Joints& u, double* out, double* jac) {
          using Jet = ceres::Jet<double, kNx + kNq>;
          if (jac == nullptr) {
            g(x.data(), u.data(), out);
            return true;
          }
          Jet xj[kNx], uj[kNq], gj[kNg];
          for (int i = 0; i < kNx; ++i) xj[i] = Jet(x[i], i);
          for (int i = 0; i < kNq; ++i) uj[i] = Jet(u[i], kNx + i);
          g(static_cast<const Jet*>(xj), static_cast<const Jet*>(uj), gj);
          for (int r = 0; r < kNg; ++r) {
            out[r] = gj[r].a;
            for (int c = 0; c < kNx + kNq; ++c) jac[r * (kNx + kNq) + c] = gj[r].v[c];
          }
          return true;
        }});
    solver_.ResetWarmStart();  // the multipliers' count changed
  }

  StepSummary Step(const State& x, const ReferencePreview<Model>& preview,
                   Joints* tau) override {
    StepSummary s;
    const Joints q = x.template head<kNq>();
    if (!IsFiniteInput(x, preview, p_ + 1)) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite state or reference, or preview too short";
      return Fail(x, preview, tau, s);
    }
    if (!has_warm_start_) GravityPlan(nominal_, q, limit_, &U_);
    problem_.Bind(&x, &zeta_, &preview);
    const IpoptSolver::Result r = solver_.Solve(&problem_, lower_, upper_, &U_);
    s.status = r.status;
    s.ipopt_iterations = r.iterations;
    s.evaluations = problem_.evaluations();
    s.cost = r.cost;
    s.message = r.message;
    if (IsFailure(r.status)) return Fail(x, preview, tau, s);
    *tau = U_.template head<kNq>().cwiseMax(-limit_).cwiseMin(limit_);
    zeta_ += preview[0].q - q;
    plan_ = U_;
    ShiftPlan<kNq>(&U_);
    has_warm_start_ = true;
    return s;
  }

 private:
  static constexpr int kNx = Model::kNx;

  struct StageConstraint {
    int size;
    Eigen::VectorXd lower, upper;
    // out (size) = g(x, u) and, if jac != null, [dg/dx dg/du] row-major.
    std::function<bool(const State&, const Joints&, double*, double*)> eval;
  };

  // |r(U)|^2 with gradient 2 J'r and Gauss-Newton Hessian 2 J'J, and the
  // user's stage constraints.
  class Problem : public BoxConstrainedProblem {
   public:
    Problem(const Model& nominal, int horizon, const Discretization& d, const StageWeights& w,
            std::shared_ptr<const VelocityCorrection<Model>> forward)
        : residual_(nominal, horizon, d, w, std::move(forward)) {
      r_.setZero(residual_.residual_size());
      J_.setZero(residual_.residual_size(), residual_.input_size());
      last_U_.setZero(residual_.input_size());
    }
    void Bind(const State* x, const Joints* zeta, const ReferencePreview<Model>* preview) {
      x_ = x;
      zeta_ = zeta;
      preview_ = preview;
      evaluations_ = 0;
      have_prediction_ = false;
    }
    int evaluations() const { return evaluations_; }
    bool Evaluate(const Eigen::VectorXd& U, double* f, Eigen::VectorXd* g,
                  Eigen::MatrixXd* H) override {
      if (!Predict(U, g != nullptr)) return false;
      *f = r_.squaredNorm();
      if (g == nullptr) return true;
      residual_.NormalEquations(J_, r_, H, g);
      *g *= 2.0;
      if (H != nullptr) *H *= 2.0;
      return true;
    }

    void Add(StageConstraint c) {
      residual_.KeepStateSensitivities(true);
      per_stage_ += c.size;
      constraints_.push_back(std::move(c));
    }
    int constraint_count() const override { return per_stage_ * residual_.horizon(); }
    void ConstraintBounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const override {
      int row = 0;
      for (int j = 0; j < residual_.horizon(); ++j) {
        for (const StageConstraint& c : constraints_) {
          lower->segment(row, c.size) = c.lower;
          upper->segment(row, c.size) = c.upper;
          row += c.size;
        }
      }
    }
    bool Constraints(const Eigen::VectorXd& U, Eigen::VectorXd* out,
                     Eigen::MatrixXd* jacobian) override {
      if (!Predict(U, jacobian != nullptr)) return false;
      constexpr int kIn = kNx + kNq;
      Eigen::Matrix<double, Eigen::Dynamic, kIn, Eigen::RowMajor> dg;
      int row = 0;
      for (int j = 0; j < residual_.horizon(); ++j) {
        const State& x = residual_.predicted_state(j + 1);
        const Joints u = U.template segment<kNq>(j * kNq);
        for (const StageConstraint& c : constraints_) {
          dg.resize(c.size, kIn);
          if (!c.eval(x, u, out->data() + row, jacobian ? dg.data() : nullptr)) return false;
          if (jacobian != nullptr) {
            // dg/dU = dg/dx dx_{j+1}/dU + dg/du du_j/dU.
            jacobian->middleRows(row, c.size).noalias() =
                dg.leftCols(kNx) *
                residual_.state_sensitivities().middleRows(j * kNx, kNx);
            jacobian->block(row, j * kNq, c.size, kNq) += dg.rightCols(kNq);
          }
          row += c.size;
        }
      }
      return out->allFinite();
    }

   private:
    // The prediction at U (r_, the predicted states and, if asked, J_ and
    // the state sensitivities). Ipopt asks for the cost and the constraints
    // at the same point: the second call reuses the first's prediction.
    bool Predict(const Eigen::VectorXd& U, bool with_jacobian) {
      if (have_prediction_ && (have_jacobian_ || !with_jacobian) && U == last_U_) return true;
      ++evaluations_;
      have_prediction_ =
          residual_.Evaluate(*x_, *zeta_, *preview_, U, &r_, with_jacobian ? &J_ : nullptr);
      have_jacobian_ = with_jacobian;
      last_U_ = U;
      return have_prediction_;
    }

    TrackingResidual<Model> residual_;
    const State* x_ = nullptr;
    const Joints* zeta_ = nullptr;
    const ReferencePreview<Model>* preview_ = nullptr;
    Eigen::VectorXd r_, last_U_;
    Eigen::MatrixXd J_;
    bool have_prediction_ = false, have_jacobian_ = false;
    int evaluations_ = 0;
    std::vector<StageConstraint> constraints_;
    int per_stage_ = 0;
  };

  static const IpoptNmpcOptions& Validated(const IpoptNmpcOptions& o) {
    std::string why;
    if (!o.IsValid(kNq, &why)) throw std::invalid_argument("IpoptNmpcOptions: " + why);
    if (o.transcription != IpoptNmpcOptions::Transcription::kCondensed &&
        o.transcription != IpoptNmpcOptions::Transcription::kAuto) {
      throw std::invalid_argument(
          "IpoptNmpcOptions: IpoptNmpc is the condensed transcription; multiple shooting and "
          "OcpIpopt's condensed one are OcpIpoptNmpc (ocp_ipopt_nmpc.h)");
    }
    if (o.exact_hessian) {
      throw std::invalid_argument(
          "IpoptNmpcOptions: IpoptNmpc has no exact Hessian; OcpIpoptNmpc has");
    }
    return o;
  }

  StepSummary Fail(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                   const StepSummary& s) {
    const Joints q = x.template head<kNq>();
    AccumulateError(x, preview, &zeta_);
    // The shifted previous solution, if there is one, else gravity compensation.
    const Joints previous = U_.template segment<kNq>(0);
    *tau = FallbackTorque(nominal_, q, has_warm_start_ ? &previous : nullptr, limit_);
    has_warm_start_ = false;
    solver_.ResetWarmStart();
    return s;
  }

  Model nominal_;
  IpoptNmpcOptions options_;
  Problem problem_;
  IpoptSolver solver_;
  int p_ = 0;
  Joints limit_;
  Eigen::VectorXd lower_, upper_, U_, plan_;
  Joints zeta_ = Joints::Zero();
  bool has_warm_start_ = false;
};

}  // namespace nmpc

#endif  // NMPC_IPOPT_IPOPT_NMPC_H_
