// Gauss-Newton NMPC over the torque sequence (paper section IV-A, eqs. 7-14).
//
// Decision variable U = (u_k .. u_{k+p-1}) (torques); the cost is |r(U)|^2
// with r the tracking residual of tracking_residual.h (SCENARIO.md's cost,
// predictions by the nominal RK4 map) and J = dr/dU its condensed
// sensitivity through the whole prediction, from ceres::Jet. Each iteration
// solves the Gauss-Newton system (J'J) dU = -J'r by Cholesky (J'J >= R > 0),
// then backtracks (Armijo) until the cost decreases, and stops when
// |alpha dU|_inf <= step_tolerance or the predicted decrease is below the
// cost's resolution (converged), or at max_iterations (max_iterations), or
// when the line search finds no decrease (line_search_failed; the last
// accepted plan is used); with torque limits, a box QP stopped at its own
// cap makes a converged step max_iterations. The next
// step warm-starts from the solution shifted by one interval, last entry
// repeated; the very first from gravity compensation at the measured q.
//
//   nmpc::GaussNewtonNmpc<nmpc::TwoLinkArm> nmpc(nominal_arm, {});
//   const nmpc::StepSummary s = nmpc.Step(x, preview, &tau);
//
// Real-time iteration (options.real_time_iteration, "nmpc_rti"): one full
// Gauss-Newton step per control step, split in two (docs/controllers.md):
//   Prepare(preview): predicts x^_k = Phi^(x_{k-1}, tau_{k-1}) and linearises
//     about (x^_k, shifted plan): r^, J, Jx = dr/dx, H = J'J, g^ = J'r^,
//     K = J'Jx, the Cholesky factor of H and (without limits) the affine
//     feedback law dU = -H^-1 (g^ + K dx);
//   Feedback(x, preview, &tau): dx = x_k - x^_k, dU from the law (with limits:
//     the box QP with gradient g^ + K dx), U += dU, tau = u_k.
// Step() is Prepare() then Feedback(), bit for bit. A step with nothing
// prepared (the first, after a failure, or when the preparation's
// prediction failed: then its message says so) linearises at the measured x.
//
// GP-NMPC (paper V-B): a learned forward correction eta_FD is added to each
// predicted step (eq. 36) and its Jacobian to A_j, B_j (eqs. 37-38).
//
// Set-up allocates every buffer; no phase of a step allocates.
#ifndef NMPC_CONTROL_GAUSS_NEWTON_NMPC_H_
#define NMPC_CONTROL_GAUSS_NEWTON_NMPC_H_

#include <memory>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "nmpc/control/box_qp.h"
#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/fallback.h"
#include "nmpc/control/tracking_residual.h"

namespace nmpc {

struct GaussNewtonNmpcOptions : PredictionOptions {
  // Paper tuning: Q = diag(5000, 5000, 20, 20, 0.5, 0.5), R = diag(0.1, 0.1) on tau.
  GaussNewtonNmpcOptions() {
    weights = {Diagonal({5000, 5000, 20, 20, 0.5, 0.5}), Diagonal({0.1, 0.1})};
  }
  int max_iterations = 50;        // Gauss-Newton iterations per control step
  double step_tolerance = 1e-8;   // N m: converged when |alpha dU|_inf <= this
  int max_line_search_steps = 10; // halvings of the step before giving up
  double armijo = 1e-4;           // sufficient-decrease constant, in (0, 0.5)
  // Also converged when the predicted decrease -2 g'dU is at most this times
  // the cost: below the cost's resolution (about 1e-11 relative with a GP in
  // the prediction), a line search only sees rounding.
  double cost_resolution = 1e-10;
  // One Gauss-Newton step per control step, prepared before the state is
  // known (real-time iteration; max_iterations and the line search unused).
  bool real_time_iteration = false;
  // torque_limit bounds the whole plan: each Gauss-Newton step solves its QP
  // with the box bounds (box_qp.h: projected Newton), so every iterate stays
  // within them.
  // How MakeArmController (sim/paper_scenario.h) transcribes the problem:
  // kCondensed is this class (single shooting, a dense Gauss-Newton system:
  // its work grows with the cube of the horizon); kMultipleShooting is
  // OcpNmpc (control/ocp_nmpc.h: the OCP layer's SQP on a Riccati
  // recursion, linear in the horizon; its converged solves are single
  // shooting on those stages up to horizon 40, SqpOptions::shooting); kAuto
  // takes OcpNmpc from horizon 20 on, and on the two-link arm for the
  // real-time iteration (with or without a GP) from horizon 10 on, the
  // condensed one below, where each measured faster (nmpc_horizon_bench and
  // callgrind, docs/ocp.md; other models, such as the URDF chains, were not
  // measured for the second rule). The two give the same closed loop to 6
  // digits.
  enum class Transcription { kAuto, kCondensed, kMultipleShooting };
  Transcription transcription = Transcription::kAuto;
  // OcpNmpc only: condense each of its QPs (SqpOptions::condensing: the
  // same steps, the dense QP in the inputs instead of the Riccati
  // recursion). Default false.
  bool condensed_qp = false;
  // two_link_arm: the model is nmpc::TwoLinkArm, where the real-time rule
  // was measured.
  bool UsesMultipleShooting(bool two_link_arm) const {
    if (transcription != Transcription::kAuto) {
      return transcription == Transcription::kMultipleShooting;
    }
    return horizon >= 20 || (two_link_arm && real_time_iteration && horizon >= 10);
  }

  bool IsValid(int joints, std::string* why) const;
};

template <class Model>
class GaussNewtonNmpc : public Controller<Model> {
 public:
  static constexpr int kNq = Model::kNq, kNx = Model::kNx, kNz = 3 * kNq;
  using typename Controller<Model>::State;
  using typename Controller<Model>::Joints;
  using TrackingResidualType = TrackingResidual<Model>;

  GaussNewtonNmpc(const Model& nominal, const GaussNewtonNmpcOptions& options,
                  std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : nominal_(nominal),
        options_(Validated(options)),
        residual_(nominal, options.horizon, options.discretization, options.weights, forward),
        predictor_(nominal, options.discretization),
        forward_(std::move(forward)) {
    this->set_name(std::string(forward_ ? "gp_nmpc" : "nmpc") +
                   (options.real_time_iteration ? "_rti" : ""));
    p_ = options.horizon;
    const int nu = kNq * p_, nr = (kNz + kNq) * p_;
    U_.setZero(nu);
    plan_.setZero(nu);
    dU_.setZero(nu);
    trial_.setZero(nu);
    g_.setZero(nu);
    g_dx_.setZero(nu);
    r_.setZero(nr);
    r_trial_.setZero(nr);
    J_.setZero(nr, nu);
    J_trial_.setZero(nr, nu);
    Jx_.setZero(nr, kNx);
    K_.setZero(nu, kNx);
    H_.setZero(nu, nu);
    law_offset_.setZero(nu);
    law_gain_.setZero(nu, kNx);
    llt_.compute(Eigen::MatrixXd::Identity(nu, nu));  // sizes its storage once
    limit_ = TorqueLimitOrInfinity<kNq>(options.torque_limit);
    constrained_ = options.torque_limit.size() != 0;
    upper_ = limit_.replicate(p_, 1);
    lo_.setZero(nu);
    hi_.setZero(nu);
    Reset();
  }

  int horizon() const override { return p_; }
  void Reset() override {
    zeta_.setZero();
    has_warm_start_ = false;
    has_previous_ = false;
    preparation_ = Preparation::kNone;
  }

  const GaussNewtonNmpcOptions& options() const { return options_; }
  // The solved torque sequence of the last step (before shifting).
  const Eigen::VectorXd& plan() const { return plan_; }
  // What the next step starts from (the shifted plan), if it has one.
  const Eigen::VectorXd& warm_start() const { return U_; }
  bool has_warm_start() const { return has_warm_start_; }
  // zeta_k that the next step uses (sum of the measured position errors).
  const Joints& integral_state() const { return zeta_; }

  // r(U) and, if J != nullptr, dr/dU, and if Jx != nullptr too, dr/dx
  // (tracking_residual.h).
  bool Residual(const State& x, const Joints& zeta, const ReferencePreview<Model>& preview,
                const Eigen::VectorXd& U, Eigen::VectorXd* r, Eigen::MatrixXd* J,
                typename TrackingResidual<Model>::StateJacobian* Jx = nullptr) {
    return residual_.Evaluate(x, zeta, preview, U, r, J, Jx);
  }

  // One real-time iteration on a fixed problem: linearises at (x, *U) and
  // takes the full Gauss-Newton step (within the limits, if any), without
  // shifting or touching the controller's state. Iterated, it converges to
  // the converged controller's plan. False on a model or solver failure.
  bool RealTimeIteration(const State& x, const Joints& zeta, const ReferencePreview<Model>& preview,
                         Eigen::VectorXd* U) {
    U_.swap(*U);
    const bool ok = Linearize(x, zeta, preview) && FeedbackStep(State::Zero()) == nullptr;
    U_.swap(*U);
    preparation_ = Preparation::kNone;
    return ok;
  }

  void Prepare(const ReferencePreview<Model>& preview) override {
    preparation_ = Preparation::kNone;
    if (!options_.real_time_iteration || !has_warm_start_ || !has_previous_) return;
    preparation_ = Preparation::kFailed;  // until it succeeds
    // x^_k from the last measured state and command, by the prediction model.
    if (!predictor_.Discrete(last_x_, previous_, &x_hat_)) return;
    if (forward_) {
      Joints eta;
      if (!forward_->Evaluate(last_x_, previous_, &eta, nullptr)) return;
      x_hat_.template tail<kNq>() += eta;
    }
    if (!x_hat_.allFinite() || !IsFiniteInput(x_hat_, preview, p_ + 1)) return;
    if (Linearize(x_hat_, zeta_, preview)) preparation_ = Preparation::kReady;
  }

  StepSummary Feedback(const State& x, const ReferencePreview<Model>& preview,
                       Joints* tau) override {
    if (!options_.real_time_iteration) return Converged(x, preview, tau);
    StepSummary s;
    qp_iterations_ = 0;
    qp_capped_ = false;
    s.linearizations = 1;
    s.evaluations = 1;
    if (!IsFiniteInput(x, preview, p_ + 1)) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite state or reference, or preview too short";
      return Fail(x, preview, tau, s);
    }
    if (!has_warm_start_) GravityPlan(nominal_, Joints(x.template head<kNq>()), limit_, &U_);
    if (preparation_ != Preparation::kReady) {
      // Nothing prepared: linearise at the measured state (dx = 0).
      if (preparation_ == Preparation::kFailed) {
        s.message = "preparation failed (prediction not finite): linearised at the measured state";
        ++s.evaluations;
      }
      x_hat_ = x;
      if (!Linearize(x, zeta_, preview)) {
        s.status = Status::kModelFailure;
        s.message = "nominal prediction failed or is not finite";
        return Fail(x, preview, tau, s);
      }
    }
    preparation_ = Preparation::kNone;
    s.cost = r_.squaredNorm();
    if (const char* why = FeedbackStep(x - x_hat_)) {
      s.status = Status::kSolverFailure;
      s.message = why;
      return Fail(x, preview, tau, s);
    }
    return Accept(x, preview, tau, s);
  }

  StepSummary Step(const State& x, const ReferencePreview<Model>& preview,
                   Joints* tau) override {
    Prepare(preview);
    return Feedback(x, preview, tau);
  }

 private:
  static const GaussNewtonNmpcOptions& Validated(const GaussNewtonNmpcOptions& o) {
    std::string why;
    if (!o.IsValid(kNq, &why)) throw std::invalid_argument("GaussNewtonNmpcOptions: " + why);
    return o;
  }

  // The Gauss-Newton iterations to convergence from the warm start. Trial
  // points of the line search are evaluated with their Jacobian: an accepted
  // one (almost every first trial) is the next iteration's linearisation.
  StepSummary Converged(const State& x, const ReferencePreview<Model>& preview, Joints* tau) {
    StepSummary s;
    qp_iterations_ = 0;
    qp_capped_ = false;
    if (!IsFiniteInput(x, preview, p_ + 1)) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite state or reference, or preview too short";
      return Fail(x, preview, tau, s);
    }
    if (!has_warm_start_) GravityPlan(nominal_, Joints(x.template head<kNq>()), limit_, &U_);
    s.evaluations = 1;
    if (!residual_.Evaluate(x, zeta_, preview, U_, &r_, &J_)) {
      s.status = Status::kModelFailure;
      s.message = "nominal prediction failed or is not finite";
      return Fail(x, preview, tau, s);
    }
    s.status = Status::kMaxIterations;
    for (int it = 1; it <= options_.max_iterations; ++it) {
      s.linearizations = it;
      const double cost = r_.squaredNorm();
      s.cost = cost;
      residual_.NormalEquations(J_, r_, &H_, &g_);
      if (const char* why = SolveStep(g_)) {
        s.status = Status::kSolverFailure;
        s.message = why;
        return Fail(x, preview, tau, s);
      }
      const double step = dU_.template lpNorm<Eigen::Infinity>();
      // d cost / d alpha at alpha = 0 is 2 g' dU < 0.
      const double slope = 2.0 * g_.dot(dU_);
      if (step <= options_.step_tolerance || -slope <= options_.cost_resolution * cost) {
        // A step below the tolerance, or whose predicted decrease is below
        // what the cost resolves (a GP mean's rounding noise makes a line
        // search fail there): take it without a line search and stop.
        U_ += dU_;
        s.status = Status::kConverged;
        break;
      }
      // A few ulps of slack so that rounding alone never rejects a step.
      const double slack = 8.0 * std::numeric_limits<double>::epsilon() * cost;
      double alpha = 1.0;
      bool accepted = false;
      for (int ls = 0; ls <= options_.max_line_search_steps; ++ls, alpha *= 0.5) {
        trial_ = U_ + alpha * dU_;
        ++s.evaluations;
        if (residual_.Evaluate(x, zeta_, preview, trial_, &r_trial_, &J_trial_)) {
          const double c = r_trial_.squaredNorm();
          if (c <= cost + options_.armijo * alpha * slope + slack) {
            accepted = true;
            s.cost = c;
            break;
          }
        }
      }
      if (!accepted) {
        s.status = Status::kLineSearchFailed;
        s.message = "line search found no decrease";
        break;
      }
      U_.swap(trial_);
      r_.swap(r_trial_);
      J_.swap(J_trial_);
      if (alpha * step <= options_.step_tolerance) {
        s.status = Status::kConverged;
        break;
      }
    }
    return Accept(x, preview, tau, s);
  }

  // r, J, Jx = dr/dx, H = J'J, g = J'r and K = J'Jx at (x, U_) and,
  // without limits, the feedback law (with limits the feedback phase solves
  // the box QP, which factors H itself).
  bool Linearize(const State& x, const Joints& zeta, const ReferencePreview<Model>& preview) {
    if (!residual_.Evaluate(x, zeta, preview, U_, &r_, &J_, &Jx_)) return false;
    residual_.NormalEquations(J_, r_, &H_, &g_);
    residual_.CrossTerm(J_, Jx_, &K_);
    if (constrained_) return true;
    llt_.compute(H_);
    if (llt_.info() != Eigen::Success) return false;
    law_offset_ = -g_;
    llt_.solveInPlace(law_offset_);
    law_gain_ = -K_;
    llt_.solveInPlace(law_gain_);
    return true;
  }

  // The step of the linearised problem at x^ + dx: U_ += dU_. Null on
  // success, else why not.
  const char* FeedbackStep(const State& dx) {
    if (constrained_) {
      g_dx_.noalias() = K_ * dx;
      g_dx_ += g_;
      if (const char* why = SolveStep(g_dx_)) return why;
    } else {
      dU_.noalias() = law_gain_ * dx;
      dU_ += law_offset_;
    }
    U_ += dU_;
    return nullptr;
  }

  // dU_ from H_ dU = -g, or with limits the box QP within
  // -limit <= U + dU <= limit (which rejects an H that is not positive
  // definite on its free variables). Null on success.
  const char* SolveStep(const Eigen::VectorXd& g) {
    if (constrained_) {
      lo_ = -upper_ - U_;
      hi_ = upper_ - U_;
      dU_.setZero();
      const BoxQp::Result r = box_qp_.Solve(H_, g, lo_, hi_, &dU_);
      qp_iterations_ += box_qp_.iterations();
      if (r == BoxQp::Result::kNotPositiveDefinite) return "box-constrained Gauss-Newton QP failed";
      qp_capped_ = r == BoxQp::Result::kMaxIterations;  // the last QP's
      return nullptr;
    }
    llt_.compute(H_);
    if (llt_.info() != Eigen::Success) return "Gauss-Newton matrix is not positive definite";
    dU_ = -g;
    llt_.solveInPlace(dU_);
    return nullptr;
  }

  // Returns u_k of the solved plan U_ and moves on to the next step.
  StepSummary Accept(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                     StepSummary s) {
    s.qp_iterations = qp_iterations_;
    if (qp_capped_ && (s.status == Status::kConverged || s.status == Status::kSuccess)) {
      // The last step was the box QP's feasible iterate, not its solution
      // (a converged solve, or the real-time iteration's one QP).
      s.status = Status::kMaxIterations;
      s.message = "a box-constrained QP stopped at its iteration cap";
    }
    *tau = U_.template head<kNq>().cwiseMax(-limit_).cwiseMin(limit_);
    if (!tau->allFinite()) {
      s.status = Status::kSolverFailure;
      s.message = "solution is not finite";
      return Fail(x, preview, tau, s);
    }
    plan_ = U_;
    zeta_ += preview[0].q - x.template head<kNq>();
    ShiftPlan<kNq>(&U_);
    has_warm_start_ = true;
    previous_ = *tau;
    has_previous_ = true;
    last_x_ = x;
    return s;
  }

  StepSummary Fail(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                   const StepSummary& s) {
    AccumulateError(x, preview, &zeta_);
    has_warm_start_ = false;
    preparation_ = Preparation::kNone;
    *tau = FallbackTorque(nominal_, Joints(x.template head<kNq>()),
                          has_previous_ ? &previous_ : nullptr, limit_);
    return s;
  }

  Model nominal_;
  GaussNewtonNmpcOptions options_;
  TrackingResidualType residual_;
  AutoDiffDynamics<Model> predictor_;  // x^_k for the real-time iteration
  std::shared_ptr<const VelocityCorrection<Model>> forward_;
  int p_ = 0;
  Eigen::VectorXd U_, plan_, dU_, trial_, g_, g_dx_, r_, r_trial_;
  Eigen::MatrixXd J_, J_trial_, H_;
  typename TrackingResidualType::StateJacobian Jx_;
  typename TrackingResidualType::InitialValueGain K_, law_gain_;
  Eigen::VectorXd law_offset_;
  BoxQp box_qp_{kNq * options_.horizon};
  int qp_iterations_ = 0;   // of the step so far
  bool qp_capped_ = false;  // the step's last QP stopped at its cap
  bool constrained_ = false;
  Joints limit_;
  Eigen::VectorXd upper_, lo_, hi_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Joints zeta_ = Joints::Zero(), previous_ = Joints::Zero();
  State last_x_ = State::Zero(), x_hat_ = State::Zero();
  bool has_warm_start_ = false, has_previous_ = false;
  // What Prepare() left for the next Feedback(): nothing (not a real-time
  // iteration, no warm start yet, or already used), a linearisation about
  // x^, or a failed attempt (then Feedback linearises at x and says so).
  enum class Preparation { kNone, kReady, kFailed } preparation_ = Preparation::kNone;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_GAUSS_NEWTON_NMPC_H_
