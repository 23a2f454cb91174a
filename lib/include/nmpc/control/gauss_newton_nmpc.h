// Gauss-Newton NMPC over the torque sequence (paper section IV-A, eqs. 7-14).
//
// Decision variable U = (u_k .. u_{k+p-1}) (torques); the cost is |r(U)|^2
// with r the tracking residual of tracking_residual.h (SCENARIO.md's cost,
// predictions by the nominal RK4 map) and J = dr/dU its condensed
// sensitivity through the whole prediction, from ceres::Jet. Each iteration
// solves the Gauss-Newton system (J'J) dU = -J'r by Cholesky (J'J >= R > 0),
// then backtracks (Armijo) until the cost decreases, and stops when
// |alpha dU|_inf <= step_tolerance (converged) or at max_iterations. The next
// step warm-starts from the solution shifted by one interval, last entry
// repeated; the very first from gravity compensation at the measured q.
//
//   nmpc::GaussNewtonNmpc<nmpc::TwoLinkArm> nmpc(nominal_arm, {});
//   const nmpc::StepSummary s = nmpc.Step(x, preview, &tau);
//
// GP-NMPC (paper V-B): a learned forward correction eta_FD is added to each
// predicted step (eq. 36) and its Jacobian to A_j, B_j (eqs. 37-38).
//
// Set-up allocates every buffer; Step() does not allocate.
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
  // torque_limit bounds the whole plan: each Gauss-Newton step solves its QP
  // with the box bounds (box_qp.h: projected Newton), so every iterate stays
  // within them.

  bool IsValid(int joints, std::string* why) const;
};

template <class Model>
class GaussNewtonNmpc : public Controller<Model> {
 public:
  static constexpr int kNq = Model::kNq, kNx = Model::kNx, kNz = 3 * kNq;
  using typename Controller<Model>::State;
  using typename Controller<Model>::Joints;

  GaussNewtonNmpc(const Model& nominal, const GaussNewtonNmpcOptions& options,
                  std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : nominal_(nominal),
        options_(Validated(options)),
        residual_(nominal, options.horizon, options.discretization, options.weights, forward) {
    this->set_name(forward ? "gp_nmpc" : "nmpc");
    p_ = options.horizon;
    const int nu = kNq * p_, nr = (kNz + kNq) * p_;
    U_.setZero(nu);
    plan_.setZero(nu);
    dU_.setZero(nu);
    trial_.setZero(nu);
    g_.setZero(nu);
    r_.setZero(nr);
    r_trial_.setZero(nr);
    J_.setZero(nr, nu);
    H_.setZero(nu, nu);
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
  }

  const GaussNewtonNmpcOptions& options() const { return options_; }
  // The solved torque sequence of the last step (before shifting).
  const Eigen::VectorXd& plan() const { return plan_; }
  // What the next step starts from (the shifted plan), if it has one.
  const Eigen::VectorXd& warm_start() const { return U_; }
  bool has_warm_start() const { return has_warm_start_; }
  // zeta_k that the next step uses (sum of the measured position errors).
  const Joints& integral_state() const { return zeta_; }

  // r(U) and, if J != nullptr, dr/dU (tracking_residual.h).
  bool Residual(const State& x, const Joints& zeta, const ReferencePreview<Model>& preview,
                const Eigen::VectorXd& U, Eigen::VectorXd* r, Eigen::MatrixXd* J) {
    return residual_.Evaluate(x, zeta, preview, U, r, J);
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
    if (!has_warm_start_) {
      const Joints g = nominal_.Gravity(q).cwiseMax(-limit_).cwiseMin(limit_);
      for (int j = 0; j < p_; ++j) U_.template segment<kNq>(j * kNq) = g;
    }
    s.status = Status::kMaxIterations;
    for (int it = 1; it <= options_.max_iterations; ++it) {
      s.iterations = it;
      ++s.evaluations;
      if (!Residual(x, zeta_, preview, U_, &r_, &J_)) {
        s.status = Status::kModelFailure;
        s.message = "nominal prediction failed or is not finite";
        return Fail(x, preview, tau, s);
      }
      const double cost = r_.squaredNorm();
      s.cost = cost;
      g_.noalias() = J_.transpose() * r_;
      H_.noalias() = J_.transpose() * J_;
      llt_.compute(H_);
      if (llt_.info() != Eigen::Success) {
        s.status = Status::kSolverFailure;
        s.message = "Gauss-Newton matrix is not positive definite";
        return Fail(x, preview, tau, s);
      }
      if (constrained_) {
        // The Gauss-Newton QP within -limit <= U + dU <= limit.
        lo_ = -upper_ - U_;
        hi_ = upper_ - U_;
        dU_.setZero();
        if (!box_qp_.Solve(H_, g_, lo_, hi_, &dU_)) {
          s.status = Status::kSolverFailure;
          s.message = "box-constrained Gauss-Newton QP failed";
          return Fail(x, preview, tau, s);
        }
      } else {
        dU_ = -g_;
        llt_.solveInPlace(dU_);
      }
      const double step = dU_.template lpNorm<Eigen::Infinity>();
      if (step <= options_.step_tolerance) {
        // Below the tolerance the step changes the cost by less than its
        // rounding: take it without a line search and stop.
        U_ += dU_;
        s.status = Status::kConverged;
        break;
      }
      // d cost / d alpha at alpha = 0 is 2 g' dU < 0; a few ulps of slack so
      // that rounding alone never rejects a step.
      const double slope = 2.0 * g_.dot(dU_);
      const double slack = 8.0 * std::numeric_limits<double>::epsilon() * cost;
      double alpha = 1.0;
      bool accepted = false;
      for (int ls = 0; ls <= options_.max_line_search_steps; ++ls, alpha *= 0.5) {
        trial_ = U_ + alpha * dU_;
        ++s.evaluations;
        if (Residual(x, zeta_, preview, trial_, &r_trial_, nullptr)) {
          const double c = r_trial_.squaredNorm();
          if (c <= cost + options_.armijo * alpha * slope + slack) {
            accepted = true;
            s.cost = c;
            break;
          }
        }
      }
      if (!accepted) {
        s.message = "line search found no decrease";
        break;
      }
      U_.swap(trial_);
      if (alpha * step <= options_.step_tolerance) {
        s.status = Status::kConverged;
        break;
      }
    }
    *tau = U_.template head<kNq>().cwiseMax(-limit_).cwiseMin(limit_);
    if (!tau->allFinite()) {
      s.status = Status::kSolverFailure;
      s.message = "solution is not finite";
      return Fail(x, preview, tau, s);
    }
    plan_ = U_;
    zeta_ += preview[0].q - q;
    ShiftPlan<kNq>(&U_);
    has_warm_start_ = true;
    previous_ = *tau;
    has_previous_ = true;
    return s;
  }

 private:
  static const GaussNewtonNmpcOptions& Validated(const GaussNewtonNmpcOptions& o) {
    std::string why;
    if (!o.IsValid(kNq, &why)) throw std::invalid_argument("GaussNewtonNmpcOptions: " + why);
    return o;
  }

  StepSummary Fail(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                   const StepSummary& s) {
    AccumulateError(x, preview, &zeta_);
    has_warm_start_ = false;
    *tau = FallbackTorque(nominal_, Joints(x.template head<kNq>()),
                          has_previous_ ? &previous_ : nullptr)
               .cwiseMax(-limit_)
               .cwiseMin(limit_);
    return s;
  }

  Model nominal_;
  GaussNewtonNmpcOptions options_;
  TrackingResidual<Model> residual_;
  int p_ = 0;
  Eigen::VectorXd U_, plan_, dU_, trial_, g_, r_, r_trial_;
  Eigen::MatrixXd J_, H_;
  BoxQp box_qp_{kNq * options_.horizon};
  bool constrained_ = false;
  Joints limit_;
  Eigen::VectorXd upper_, lo_, hi_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Joints zeta_ = Joints::Zero(), previous_ = Joints::Zero();
  bool has_warm_start_ = false, has_previous_ = false;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_GAUSS_NEWTON_NMPC_H_
