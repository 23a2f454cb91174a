// The paper's NMPC (section IV-A) and GP-NMPC (V-B) as instances of the
// general optimal-control layer: TrackingProblem (tracking_problem.h)
// solved by the Gauss-Newton SQP on its stages (ocp/sqp_solver.h: the
// converged solves by single shooting up to horizon 40, otherwise multiple
// shooting; TrackingSqpOptions), converged or as a real-time iteration,
// behind the manipulator Controller
// interface. Options are GaussNewtonNmpc's (the paper's tuning); torque
// limits become input bounds of the QP.
//
//   nmpc::OcpNmpc<nmpc::TwoLinkArm> nmpc(nominal_arm, {});   // "nmpc"
//   const nmpc::StepSummary s = nmpc.Step(x, preview, &tau);
//
// Per step: the preview gives p_k = (q_ref, dq_ref) at t_k + k dt, the
// measured x and the controller's integral state zeta form x_0 = (x, zeta);
// the first step (and the one after a failure) starts from gravity
// compensation at the measured q, simulated; the others from the shifted
// solution. A failed step returns FallbackTorque (fallback.h), clipped.
// No step allocates.
#ifndef NMPC_CONTROL_OCP_NMPC_H_
#define NMPC_CONTROL_OCP_NMPC_H_

#include <memory>
#include <stdexcept>
#include <string>

#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/fallback.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/tracking_problem.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/ocp/sqp_solver.h"

namespace nmpc {

// The SQP options of the paper's NMPC from GaussNewtonNmpc's options.
SqpOptions TrackingSqpOptions(const GaussNewtonNmpcOptions& options);

template <class Model>
class OcpNmpc : public Controller<Model> {
 public:
  static constexpr int kNq = Model::kNq, kNx = Model::kNx;
  using typename Controller<Model>::State;
  using typename Controller<Model>::Joints;
  using Problem = TrackingProblem<Model>;
  using Solver = SqpSolver<Problem>;

  OcpNmpc(const Model& nominal, const GaussNewtonNmpcOptions& options,
          std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : nominal_(nominal),
        options_(Validated(options)),
        solver_(Problem(nominal, options.discretization, options.weights, forward),
                TrackingTorqueBounds<Model>(options.torque_limit), TrackingSqpOptions(options)) {
    this->set_name(std::string(forward ? "gp_nmpc" : "nmpc") +
                   (options.real_time_iteration ? "_rti" : ""));
    limit_ = TorqueLimitOrInfinity<kNq>(options.torque_limit);
    Reset();
  }

  int horizon() const override { return options_.horizon; }
  void Reset() override {
    shift_pending_ = false;
    zeta_.setZero();
    has_warm_start_ = false;
    has_previous_ = false;
    solver_.Reset();
  }
  // The solver (its plan between real-time steps is the last step's,
  // unshifted: the shift runs in the next Prepare; its summary's times are
  // 0, SqpOptions::measure_time false).
  const Solver& solver() const { return solver_; }
  const Joints& integral_state() const { return zeta_; }

  void Prepare(const ReferencePreview<Model>& preview) override {
    if (!options_.real_time_iteration || !has_warm_start_) return;
    ShiftIfPending();  // with the last step's parameters
    if (!SetParameters(preview)) return;
    solver_.Prepare();
  }

  StepSummary Feedback(const State& x, const ReferencePreview<Model>& preview,
                       Joints* tau) override {
    if (!options_.real_time_iteration) return Step(x, preview, tau);
    return Run(x, preview, tau, /*feedback=*/true);
  }

  StepSummary Step(const State& x, const ReferencePreview<Model>& preview, Joints* tau) override {
    if (options_.real_time_iteration) {
      Prepare(preview);
      return Feedback(x, preview, tau);
    }
    return Run(x, preview, tau, /*feedback=*/false);
  }

 private:
  static const GaussNewtonNmpcOptions& Validated(const GaussNewtonNmpcOptions& o) {
    std::string why;
    if (!o.IsValid(kNq, &why)) throw std::invalid_argument("GaussNewtonNmpcOptions: " + why);
    return o;
  }
  bool SetParameters(const ReferencePreview<Model>& preview) {
    return SetTrackingParameters(preview, options_.horizon, &solver_);
  }

  StepSummary Run(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                  bool feedback) {
    StepSummary s;
    if (!IsFiniteInput(x, preview, options_.horizon + 1)) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite state or reference, or preview too short";
      return Fail(x, preview, tau, s);
    }
    ShiftIfPending();
    // A prepared feedback needs no parameters: the law holds them.
    if (!feedback || !solver_.prepared()) SetParameters(preview);
    if (!has_warm_start_) {
      // Gravity compensation at the measured q, as GravityPlan.
      guess_ = nominal_.Gravity(Joints(x.template head<kNq>())).cwiseMax(-limit_).cwiseMin(limit_);
      if (!guess_.allFinite()) guess_.setZero();
      solver_.SetInitialGuess(guess_);
    }
    x0_.template head<kNx>() = x;
    x0_.template tail<kNq>() = zeta_;
    const OcpSummary& r = feedback ? solver_.Feedback(x0_) : solver_.Solve(x0_);
    s.status = r.status;
    s.message = r.message;
    s.linearizations = r.iterations;
    s.qp_iterations = r.qp_iterations;
    s.evaluations = r.evaluations;
    s.cost = 2.0 * r.cost;  // |r|^2, GaussNewtonNmpc's convention
    if (IsFailure(r.status)) return Fail(x, preview, tau, s);
    *tau = solver_.command().cwiseMax(-limit_).cwiseMin(limit_);
    zeta_ += preview[0].q - x.template head<kNq>();
    previous_ = *tau;
    has_previous_ = true;
    has_warm_start_ = true;
    // The real-time iteration shifts in the next Prepare, so that the
    // feedback is the law for u_0 alone (SqpSolver::Feedback).
    if (feedback) {
      shift_pending_ = true;
    } else {
      solver_.ShiftWarmStart();
    }
    return s;
  }
  void ShiftIfPending() {
    if (shift_pending_) solver_.ShiftWarmStart();
    shift_pending_ = false;
  }

  StepSummary Fail(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                   const StepSummary& s) {
    AccumulateError(x, preview, &zeta_);
    has_warm_start_ = false;
    *tau = FallbackTorque(nominal_, Joints(x.template head<kNq>()),
                          has_previous_ ? &previous_ : nullptr, limit_);
    return s;
  }

  Model nominal_;
  GaussNewtonNmpcOptions options_;
  Solver solver_;
  Joints limit_, zeta_ = Joints::Zero(), previous_ = Joints::Zero(), guess_ = Joints::Zero();
  typename Solver::State x0_ = Solver::State::Zero();
  bool has_warm_start_ = false, has_previous_ = false, shift_pending_ = false;
};

// Compiled once for the toolkit's arm (lib/src/control/ocp_nmpc.cc).
extern template class SqpSolver<TrackingProblem<TwoLinkArm>>;
extern template class OcpNmpc<TwoLinkArm>;

}  // namespace nmpc

#endif  // NMPC_CONTROL_OCP_NMPC_H_
