// The paper's NMPC through Ipopt as an instance of the general
// optimal-control layer: TrackingProblem (control/tracking_problem.h, the
// same problem OcpNmpc solves by the Riccati SQP) transcribed by OcpIpopt
// (ipopt/ocp_ipopt.h): condensed (the default; the torques the only
// variables, the Gauss-Newton Hessian) or by multiple shooting (sparse, with
// the Gauss-Newton Hessian or the exact Hessian of the Lagrangian), behind
// the manipulator Controller interface. nmpc_compare's ipopt_nmpc and
// gp_ipopt_nmpc on the two-link arm run it, condensed, by default.
//
//   nmpc::IpoptNmpcOptions o;  // the paper's tuning; condensed
//   o.transcription = nmpc::IpoptNmpcOptions::Transcription::kMultipleShooting;
//   o.exact_hessian = true;    // multiple shooting only; else Gauss-Newton
//   nmpc::OcpIpoptNmpc<nmpc::TwoLinkArm> c(nominal_arm, o);
//   const nmpc::StepSummary s = c.Step(x, preview, &tau);
//
// IpoptNmpc (ipopt_nmpc.h) solves the same optimum by its own single
// shooting; multiple shooting here carries the states and the integral
// state as variables and their dynamics as equality constraints. Per step:
// the preview gives p_k = (q_ref, dq_ref), x_0 = (x, zeta), a warm start
// from the shifted solution with Ipopt's multipliers where the last solve
// left them (OcpIpoptOptions::shift_multipliers false; the first step from
// gravity compensation and the held state); torque limits are input bounds. A failed step returns
// FallbackTorque (fallback.h), clipped, and the next one starts cold.
// Ipopt allocates inside every solve, as for IpoptNmpc.
#ifndef NMPC_IPOPT_OCP_IPOPT_NMPC_H_
#define NMPC_IPOPT_OCP_IPOPT_NMPC_H_

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/fallback.h"
#include "nmpc/control/tracking_problem.h"
#include "nmpc/ipopt/ipopt_nmpc.h"
#include "nmpc/ipopt/ocp_ipopt.h"

namespace nmpc {

template <class Model>
class OcpIpoptNmpc : public Controller<Model> {
 public:
  static constexpr int kNq = Model::kNq, kNx = Model::kNx;
  using typename Controller<Model>::State;
  using typename Controller<Model>::Joints;
  using Problem = TrackingProblem<Model>;
  using Solver = OcpIpopt<Problem>;
  using Hessian = OcpIpoptOptions::Hessian;

  // The transcription: options.transcription, kAuto (the default),
  // kCondensed or kOcpCondensed (all three OcpIpopt's single shooting, the
  // torques and no states as variables) or kMultipleShooting; the Hessian:
  // options.exact_hessian (the Lagrangian's, multiple shooting only) or the
  // Gauss-Newton one. Throws
  // std::invalid_argument naming a bad option.
  OcpIpoptNmpc(const Model& nominal, const IpoptNmpcOptions& options,
               std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : nominal_(nominal),
        options_(Validated(options)),
        solver_(Problem(nominal, options.discretization, options.weights, forward),
                TrackingTorqueBounds<Model>(options.torque_limit),
                SolverOptions(options, forward != nullptr)) {
    this->set_name(std::string(forward ? "gp_ipopt_nmpc" : "ipopt_nmpc") + "_ocp" +
                   (Condensed(options) ? "_condensed" : "") +
                   (options.exact_hessian ? "_exact" : ""));
    limit_ = TorqueLimitOrInfinity<kNq>(options.torque_limit);
    Reset();
  }

  int horizon() const override { return options_.horizon; }
  void Reset() override {
    zeta_.setZero();
    has_previous_ = false;
    cold_ = true;  // the next step starts from ColdStart's guess
  }
  // The solver, for inspection between steps: its condensed state() may
  // evaluate the model (not beside a Step, nor from another thread), and
  // its dynamics_multiplier() stays zero here (dynamics_multipliers false).
  const Solver& solver() const { return solver_; }
  const Joints& integral_state() const { return zeta_; }

  StepSummary Step(const State& x, const ReferencePreview<Model>& preview, Joints* tau) override {
    StepSummary s;
    const int n = options_.horizon;
    if (!IsFiniteInput(x, preview, n + 1)) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite state or reference, or preview too short";
      return Fail(x, preview, tau, s);
    }
    SetTrackingParameters(preview, n, &solver_);
    typename Solver::State x0;
    x0.template head<kNx>() = x;
    x0.template tail<kNq>() = zeta_;
    if (cold_) ColdStart(x0);
    const OcpSummary r = solver_.Solve(x0);
    s.status = r.status;
    s.message = r.message;
    s.ipopt_iterations = r.iterations;
    s.evaluations = r.evaluations;
    s.cost = 2.0 * r.cost;  // |r|^2, OcpNmpc's convention
    if (IsFailure(r.status)) return Fail(x, preview, tau, s);
    // u_0 clipped to the torque limits (the solver's input bounds), finite
    // whenever the status is not a failure.
    *tau = solver_.command();
    zeta_ += preview[0].q - x.template head<kNq>();
    previous_ = *tau;
    has_previous_ = true;
    cold_ = false;
    solver_.ShiftWarmStart();
    return s;
  }

 private:
  static const IpoptNmpcOptions& Validated(const IpoptNmpcOptions& o) {
    std::string why;
    if (!o.IsValid(kNq, &why)) throw std::invalid_argument("IpoptNmpcOptions: " + why);
    if (o.exact_hessian && Condensed(o)) {
      throw std::invalid_argument(
          "IpoptNmpcOptions: exact_hessian needs transcription kMultipleShooting");
    }
    return o;
  }
  static bool Condensed(const IpoptNmpcOptions& o) {
    return o.transcription != IpoptNmpcOptions::Transcription::kMultipleShooting;
  }
  static OcpIpoptOptions SolverOptions(const IpoptNmpcOptions& o, bool forward_correction) {
    OcpIpoptOptions s;
    s.horizon = o.horizon;
    s.ipopt = IpoptOptionsForPrediction(o.ipopt, forward_correction);
    s.hessian = o.exact_hessian ? Hessian::kExact : Hessian::kGaussNewton;
    s.transcription = Condensed(o) ? OcpIpoptOptions::Transcription::kCondensed
                                   : OcpIpoptOptions::Transcription::kMultipleShooting;
    // IpoptNmpc's warm start: the multipliers where the last solve left
    // them; measured fewer iterations (OcpIpoptOptions::shift_multipliers).
    s.shift_multipliers = false;
    // Nothing here reads the dynamics' multipliers.
    s.dynamics_multipliers = false;
    return s;
  }

  // The first step's start, and the one after a failure: gravity
  // compensation at the measured q (clipped) on every stage, every state at
  // x0.
  void ColdStart(const typename Solver::State& x0) {
    const int n = options_.horizon;
    Joints g = nominal_.Gravity(Joints(x0.template head<kNq>())).cwiseMax(-limit_).cwiseMin(limit_);
    if (!g.allFinite()) g.setZero();
    states_.assign(n + 1, x0);
    inputs_.assign(n, g);
    solver_.SetInitialGuess(states_, inputs_);
  }

  StepSummary Fail(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                   const StepSummary& s) {
    AccumulateError(x, preview, &zeta_);
    cold_ = true;
    *tau = FallbackTorque(nominal_, Joints(x.template head<kNq>()),
                          has_previous_ ? &previous_ : nullptr, limit_);
    return s;
  }

  Model nominal_;
  IpoptNmpcOptions options_;
  Solver solver_;
  std::vector<typename Solver::State> states_;
  std::vector<typename Solver::Input> inputs_;
  Joints limit_, zeta_ = Joints::Zero(), previous_ = Joints::Zero();
  bool cold_ = true, has_previous_ = false;
};

}  // namespace nmpc

#endif  // NMPC_IPOPT_OCP_IPOPT_NMPC_H_
