// Closed-loop simulation of any plant against an optimal-control solver of
// the ocp layer (ocp/sqp_solver.h, ipopt/ocp_ipopt.h).
//
// At t_k = k dt, k = 0 .. steps-1: the parameter source fills p_0 .. p_N of
// the solver for stages at t_k + j h (h: the problem's prediction step), the
// solver runs on the measured x_k (Prepare, then Feedback for a real-time
// iteration; Solve otherwise), its command is held while the plant advances
// by dt, and the solver shifts its warm start.
//
//   The plant is any callable  bool(const State& x, const Input& u, State* next)
//   over one period (its own type: a richer model than the solver's, with
//   mismatch or extra dynamics; PlantFromModel below integrates a model);
//   the parameters any callable  bool(double t, int stage, Parameter* p),
//   returning false when it has no value for t (a recorded trajectory too
//   short): the step then fails safely (status kInvalidInput, the solver's
//   fallback command).
//
//   nmpc::OcpLoopOptions o;  o.dt = 0.05;  o.steps = 160;
//   auto run = nmpc::SimulateOcpLoop(&sqp, nmpc::PlantFromModel(CartPole{}, {0.05, 10}),
//                                    nmpc::NoParameters(), x0, o);
//
// The solver is any with problem(), horizon(), SetParameter, Solve,
// command() and ShiftWarmStart (SqpSolver, OcpIpopt); one whose options()
// have real_time_iteration set runs Prepare, then Feedback. A step whose
// source had no value leaves p_0 not finite in the solver (set it before
// solving again outside the loop).
//
// If the problem declares `double dt() const` (its prediction step), the
// loop checks that it equals the loop's period and throws
// std::invalid_argument naming both otherwise (a different step would
// shift the warm start by the wrong amount); set
// OcpLoopOptions::allow_different_prediction_step to run anyway. Without
// dt() the parameters are sampled at the loop's period and nothing is
// checked: OcpLoopResult::prediction_step_checked says which.
#ifndef NMPC_SIM_OCP_CLOSED_LOOP_H_
#define NMPC_SIM_OCP_CLOSED_LOOP_H_

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include "nmpc/model/integrator.h"
#include "nmpc/ocp/summary.h"
#include "nmpc/sim/metrics.h"

namespace nmpc {

struct OcpLoopOptions {
  double dt = 0.01;  // s, control period
  int steps = 1000;
  bool allow_different_prediction_step = false;

  bool IsValid(std::string* why) const {
    if (!(dt > 0.0) || !std::isfinite(dt)) {
      if (why) *why = "dt must be finite and > 0";
      return false;
    }
    if (steps < 1) {
      if (why) *why = "steps must be >= 1";
      return false;
    }
    return true;
  }
};

template <class State, class Input>
struct OcpLoopStep {
  double t = 0.0;
  State x;            // measured at t
  Input u;            // held over [t, t + dt)
  OcpSummary summary;
  // The step's parameters, Prepare, Feedback (or Solve) and ShiftWarmStart;
  // Feedback (or Solve) alone.
  double control_ms = 0.0, feedback_ms = 0.0;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

template <class State, class Input>
struct OcpLoopResult {
  std::vector<OcpLoopStep<State, Input>, Eigen::aligned_allocator<OcpLoopStep<State, Input>>> steps;
  State final_state;
  TimingStats control_ms, feedback_ms;
  int failures = 0;         // steps whose status IsFailure()
  bool plant_failed = false;  // the plant returned false or non-finite: run cut short
  // The problem's dt() was compared with the loop's period (false: it has
  // none, or allow_different_prediction_step let a different one run).
  bool prediction_step_checked = false;
};

// One period of a continuous model (model.h) by RK4 with substeps.
template <class Model>
auto PlantFromModel(const Model& model, const Discretization& d) {
  return [model, d](const Eigen::Matrix<double, Model::kNx, 1>& x,
                    const Eigen::Matrix<double, Model::kNu, 1>& u,
                    Eigen::Matrix<double, Model::kNx, 1>* next) {
    return Discretize(model, d, x.data(), u.data(), next->data()) && next->allFinite();
  };
}

// The parameter source of a problem without parameters.
struct NoParameters {
  template <class P>
  bool operator()(double, int, P*) const {
    return true;
  }
};

namespace ocp_detail {
template <class P, class = void>
struct HasDt : std::false_type {};
template <class P>
struct HasDt<P, std::void_t<decltype(std::declval<const P&>().dt())>> : std::true_type {};
// Solvers with a real-time iteration (Prepare / Feedback): SqpSolver.
template <class S, class = void>
struct HasRealTimeIteration : std::false_type {};
template <class S>
struct HasRealTimeIteration<S, std::void_t<decltype(std::declval<const S&>().options().real_time_iteration)>>
    : std::true_type {};

// One solve at the measured x: Prepare, then Feedback for a real-time
// iteration, else Solve; *measured is when the state is known.
template <class Solver>
OcpSummary SolveAt(Solver* solver, const typename Solver::State& x,
                   std::chrono::steady_clock::time_point* measured) {
  if constexpr (HasRealTimeIteration<Solver>::value) {
    if (solver->options().real_time_iteration) {
      solver->Prepare();
      *measured = std::chrono::steady_clock::now();
      return solver->Feedback(x);
    }
  }
  *measured = std::chrono::steady_clock::now();
  return solver->Solve(x);
}
}  // namespace ocp_detail

template <class Solver, class Plant, class Parameters>
OcpLoopResult<typename Solver::State, typename Solver::Input> SimulateOcpLoop(
    Solver* solver, Plant&& plant, Parameters&& parameters, const typename Solver::State& x0,
    const OcpLoopOptions& options) {
  using State = typename Solver::State;
  using Input = typename Solver::Input;
  using Clock = std::chrono::steady_clock;
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("OcpLoopOptions: " + why);
  double h = options.dt;
  using Problem = std::decay_t<decltype(solver->problem())>;
  OcpLoopResult<State, Input> out;
  if constexpr (ocp_detail::HasDt<Problem>::value) {
    h = solver->problem().dt();
    const bool same = std::abs(h - options.dt) <= 1e-12 * options.dt;
    if (!same && !options.allow_different_prediction_step) {
      throw std::invalid_argument(
          "SimulateOcpLoop: the problem's prediction step dt() = " + std::to_string(h) +
          " s differs from the loop's period " + std::to_string(options.dt) +
          " s (the warm start shifts by one prediction step per period); set "
          "allow_different_prediction_step to run anyway");
    }
    out.prediction_step_checked = same;
  }
  out.steps.resize(options.steps);
  std::vector<double> control, feedback;
  control.reserve(options.steps);
  feedback.reserve(options.steps);
  typename Solver::Parameter p;
  State x = x0, next;
  int n = 0;
  for (int k = 0; k < options.steps; ++k) {
    const double t = k * options.dt;
    auto& rec = out.steps[n++];
    rec.t = t;
    rec.x = x;
    const auto start = Clock::now();
    bool have = true;
    for (int j = 0; j <= solver->horizon() && have; ++j) {
      p.setZero();
      have = parameters(t + j * h, j, &p);
      if (have) solver->SetParameter(j, p);
    }
    if (!have) {
      // No parameters for this step: the solver's own safe command.
      typename Solver::Parameter bad = Solver::Parameter::Constant(NAN);
      solver->SetParameter(0, bad);
    }
    Clock::time_point measured;
    rec.summary = ocp_detail::SolveAt(solver, x, &measured);
    rec.u = solver->command();
    if (!have) {
      rec.summary.status = Status::kInvalidInput;
      rec.summary.message = "the parameter source had no value for this step";
    }
    const auto stop = Clock::now();
    // The shift (and what a real-time feedback left of its step) is the
    // step's work too, done after the command is out.
    solver->ShiftWarmStart();
    const auto shifted = Clock::now();
    rec.control_ms = std::chrono::duration<double, std::milli>(shifted - start).count();
    rec.feedback_ms = std::chrono::duration<double, std::milli>(stop - measured).count();
    control.push_back(rec.control_ms);
    feedback.push_back(rec.feedback_ms);
    if (IsFailure(rec.summary.status)) ++out.failures;
    if (!plant(x, rec.u, &next) || !next.allFinite()) {
      out.plant_failed = true;
      break;
    }
    x = next;
  }
  out.steps.resize(n);
  out.final_state = x;
  out.control_ms = ComputeTimingStats(control);
  out.feedback_ms = ComputeTimingStats(feedback);
  return out;
}

}  // namespace nmpc

#endif  // NMPC_SIM_OCP_CLOSED_LOOP_H_
