// Gauss-Newton SQP over multiple shooting (or single shooting on the same
// stages: SqpOptions::shooting) for the optimal-control problem of
// problem.h, its QPs solved by a Riccati recursion (riccati_qp.h), so that
// the work per iteration grows linearly with the horizon.
//
// Variables w = (x_0 .. x_N, u_0 .. u_{N-1}). Each iteration linearises every
// stage with Jets (stage_evaluator.h): A_k, B_k, the defect
// b_k = f(x_k, u_k, p_k) - x_{k+1}, the residual r_k and its Jacobian J_k
// (Gauss-Newton Hessian J'J, gradient J'r; a constant J is taken once,
// problem.h kConstantResidualJacobian), and the constraints; the QP in
// the step (dx, du) keeps dx_0 = x0 - x_0, the linearised dynamics and the
// linearised inequalities (soft ones with slacks). The step is accepted by a
// backtracking line search that weighs the cost against the infeasibility
//   theta(w) = |x0 - x_0|_1 + |defects|_1 + |hard violations|_1
// as a filter does (Waechter and Biegler 2005, with the current iterate as
// the only entry): near feasibility Armijo's condition on the cost against
// the decrease the QP model predicts; away from it a decrease of theta or
// of the cost by a fraction of theta; never theta above a cap. (An exact
// L1 merit was tried first: with the paper's weights its penalty, above
// multipliers of 1e4, rejected the full steps whose defects are second
// order, and took a third more iterations.) Stops when the step is below
// step_tolerance, or the KKT residuals (summary.h) are below their
// tolerances, or the predicted decrease is below the cost's resolution
// (converged), or at max_iterations.
//
// Real-time iteration (options.real_time_iteration): one QP per control
// step, split as in acados:
//   Prepare():     linearise at the warm start (x_0 = the state predicted
//                  from the last measurement and command: f(x_0, u_0), or
//                  with SqpOptions::shift_ends = kCopy the last plan's x_1),
//                  factorise;
//   Feedback(x0):  dx_0 = x0 - x_0; without inequality rows u_0 from the
//                  feedback law u_0 + K_0 dx_0 + k_0 (microseconds); the
//                  rest of the step (the other stages' states, inputs and
//                  multipliers) waits for the next call that reads or
//                  changes the plan, as the shift and the next Prepare do
//                  (at once with condensing or rti_residuals; its time
//                  counts in the next summary); with rows the QP.
//
//   nmpc::SqpSolver<CartPoleSwingUp> sqp(problem, constraints, options);
//   for each control step:
//     sqp.SetParameter(k, p_k) ...;          // k = 0 .. N, if kNp > 0
//     const nmpc::OcpSummary& s = sqp.Solve(x);  // never throws
//     apply(sqp.command());                  // safe on failure too
//     sqp.ShiftWarmStart();
//
// The constructor validates and allocates; no solve allocates.
#ifndef NMPC_OCP_SQP_SOLVER_H_
#define NMPC_OCP_SQP_SOLVER_H_

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include "nmpc/common/small_products.h"
#include "nmpc/ocp/constraints.h"
#include "nmpc/ocp/problem.h"
#include "nmpc/ocp/riccati_qp.h"
#include "nmpc/ocp/safe_command.h"
#include "nmpc/ocp/stage_evaluator.h"
#include "nmpc/ocp/summary.h"

namespace nmpc {

// One SQP iteration, for SqpOptions::log.
struct SqpIteration {
  int iteration = 0;
  double cost = 0.0;           // at the iterate before the step
  double infeasibility = 0.0;  // |defects|_1 + |hard violations|_1 there
  double step = 0.0;           // |dw|_inf of the QP's step
  double alpha = 0.0;          // accepted step length (0: none)
  double predicted = 0.0;      // the merit decrease the QP model predicts
  int qp_iterations = 0;
};

struct SqpOptions {
  int horizon = 10;                  // N intervals
  int max_iterations = 50;           // SQP iterations per solve (converged mode)
  double step_tolerance = 1e-8;      // converged when |alpha dw|_inf <= this
  // Also converged when, at a new linearisation, every KKT residual
  // (summary.h, with the last QP's multipliers) is below its tolerance.
  double stationarity_tolerance = 1e-9;
  double equality_tolerance = 1e-10;
  double inequality_tolerance = 1e-9;
  int max_line_search_steps = 10;    // halvings of the step before giving up
  double armijo = 1e-4;              // sufficient-decrease constant, in (0, 0.5)
  // Also converged when the predicted change of the cost is below this
  // times the cost: its resolution. Gauss-Newton converges linearly on a
  // problem with large residuals, where 1e-10 stops at steps of about 1e-5;
  // a learned model's rounding noise (GP-NMPC: 1e-10) makes a line search
  // fail below it.
  double cost_resolution = 1e-14;
  // One QP per control step (max_iterations and the line search unused).
  bool real_time_iteration = false;
  // How a converged solve starts from the shifted solution: kShift keeps
  // its states (multiple shooting: the QP embeds the measured x0 through
  // dx_0); kSimulate recomputes them from x0 with the shifted inputs (a
  // dynamically feasible start, single shooting's). Measured on the paper's
  // arm: the same iterations at horizon 10, 3.0 against 3.9 at 80 for
  // kShift; an unstable open loop over a long horizon makes kSimulate's
  // start worse still. The real-time iteration always keeps the states.
  enum class WarmStart { kShift, kSimulate } warm_start = WarmStart::kShift;
  // What a converged solve's iterates are. kMultiple (default): multiple
  // shooting, the states variables of their own; the QP's step moves them,
  // and the defects x_{k+1} - f(x_k, u_k) close as the SQP converges.
  // kSingle: single shooting on the same stages; every iterate's states are
  // the simulation of its inputs from the measured x0, written as each stage
  // is linearised (no evaluation more), so every iterate is dynamically
  // feasible; each QP is still solved over the stages (dx_0 = 0), and
  // warm_start and a guess's states are then unused. A solve that stops on a
  // small step takes it without a new linearisation: the plan's states are
  // then the QP step's (defects second order in it). Single shooting needs
  // no iteration to close the defects that multiple shooting's first step
  // leaves (the paper's arm at horizon 10, 1000 steps: 2.98 against 3.02
  // iterations a step, 2.66 against 3.00 with its torque limits), and
  // suffers where the open loop is unstable over a long horizon (docs/ocp.md).
  // The real-time iteration always keeps the states (it linearises before
  // x0 is known).
  enum class Shooting { kMultiple, kSingle } shooting = Shooting::kMultiple;
  // How ShiftWarmStart fills the two ends of the shifted states under
  // multiple shooting (single shooting always copies). kEvaluate (default):
  // x_0 <- f(x_0, u_0, p_0), the state predicted from this step's measured
  // state and command, and x_N <- f(x_N, u_{N-1}, p_{N-1}): two evaluations
  // of the dynamics. kCopy: x_0 <- x_1 and x_N kept (acados' shift), no
  // evaluation; the next QP's dx_0 = x0 - x_0 still embeds the measurement,
  // and the first step's defects at the ends are then larger. On the paper's
  // arm with a GP in the dynamics the two evaluations were 7 % of a
  // real-time step's instructions and 9 % of its time (docs/ocp.md), and
  // the closed loop was the same to 6 digits; TrackingSqpOptions takes
  // kCopy for the real-time iteration.
  enum class ShiftEnds { kEvaluate, kCopy } shift_ends = ShiftEnds::kEvaluate;
  RiccatiQpOptions qp;
  // The QP method when the only inequalities are hard input bounds:
  // projected Newton on the Riccati recursion (riccati_qp.h SolveInputBox:
  // one Riccati pass per Newton step; the held set usually settles in a
  // few) or the interior point (an iteration is a Riccati pass too, and it
  // takes more of them). Other inequalities always use the interior point.
  enum class InputBoxQp { kProjectedNewton, kInteriorPoint } input_box_qp =
      InputBoxQp::kProjectedNewton;
  // Condense each QP (riccati_qp.h EnableCondensing): eliminate the states
  // and solve the dense QP in the N kNu inputs, the same step. Its work
  // grows with the cube of the horizon against the Riccati recursion's
  // linear growth; on the paper's problem it was slower at every horizon
  // measured but 3 with the torque limits (docs/ocp.md). Default false.
  bool condensing = false;
  // When a QP with hard state, path or terminal rows fails (the linearised
  // rows are infeasible), it is solved once more with those rows soft at
  // this L1 weight (0: off), so that the step reduces their violation
  // instead of the loop standing still; a solve whose hard rows stay
  // violated then returns Status::kInfeasible with the least-violating
  // plan's command (OcpSummary::inequality says how far). Without it such a
  // step fails (kSolverFailure) and returns the fallback.
  double elastic_penalty = 1e4;
  // Real-time iteration: also compute the KKT residuals in Feedback (a few
  // small products per stage after the command is known, and the step over
  // the whole horizon before Feedback returns; off, they are 0).
  bool rti_residuals = false;
  // Time the phases into the summary (OcpSummary's *_time). Each reading of
  // the clock costs about 20 ns on this project's machine, against about
  // 100 ns for the whole real-time feedback without rows, which reads it
  // four times (0.19 against 0.09 us at horizon 10, docs/ocp.md); false
  // reads no clock and leaves the times 0. Default true.
  bool measure_time = true;
  // The command after a failed solve: if set and it returns true with a
  // finite input u[0 .. kNu), that input (clipped to the hard input bounds);
  // otherwise the warm start's first input (the previous plan shifted),
  // clipped (safe_command.h). Called with the measured state x[0 .. kNx);
  // must not throw.
  OcpFallback fallback;
  // Called after each SQP iteration of a converged solve, if set (logging;
  // must not throw).
  std::function<void(const SqpIteration&)> log;

  bool IsValid(std::string* why) const {
    auto fail = [why](const char* m) {
      if (why) *why = m;
      return false;
    };
    if (horizon < 1) return fail("horizon must be >= 1");
    if (max_iterations < 1) return fail("max_iterations must be >= 1");
    if (!(step_tolerance > 0.0)) return fail("step_tolerance must be > 0");
    if (!(stationarity_tolerance > 0.0) || !(equality_tolerance > 0.0) ||
        !(inequality_tolerance > 0.0)) {
      return fail("KKT tolerances must be > 0");
    }
    if (max_line_search_steps < 0) return fail("max_line_search_steps must be >= 0");
    if (!(armijo > 0.0 && armijo < 0.5)) return fail("armijo must be in (0, 0.5)");
    if (!(cost_resolution >= 0.0)) return fail("cost_resolution must be >= 0");
    if (!(elastic_penalty >= 0.0) || !std::isfinite(elastic_penalty)) {
      return fail("elastic_penalty must be finite and >= 0");
    }
    return qp.IsValid(why);
  }
};

template <class Problem>
class SqpSolver {
 public:
  using Traits = OcpTraits<Problem>;
  static constexpr int kNx = Traits::kNx, kNu = Traits::kNu, kNr = Traits::kNr,
                       kNrN = Traits::kNrN, kNp = Traits::kNp, kNh = Traits::kNh,
                       kNhN = Traits::kNhN;
  // QP rows per stage: inputs, states, then path (k < N) or terminal (k = N).
  static constexpr int kRowU = 0, kRowX = kNu, kRowH = kNu + kNx;
  static constexpr int kNg = kNu + kNx + (kNh > kNhN ? kNh : kNhN);
  using State = typename Traits::State;
  using Input = typename Traits::Input;
  using Parameter = typename Traits::Parameter;
  using Evaluator = StageEvaluator<Problem>;
  using Qp = RiccatiQp<kNx, kNu, kNg>;
  // Per QP row, its lower and upper side.
  using RowSides = Eigen::Matrix<double, kNg, 2>;

  SqpSolver(const Problem& problem, const OcpConstraints<Problem>& constraints,
            const SqpOptions& options)
      : options_(Validated(options, constraints)),
        constraints_(constraints),
        eval_(problem),
        n_(options.horizon),
        qp_(options.horizon) {
    if (options_.condensing) qp_.EnableCondensing();
    x_.assign(n_ + 1, State::Zero());
    u_.assign(n_, Input::Zero());
    x_trial_ = x_;
    u_trial_ = u_;
    x_saved_ = x_;
    u_saved_ = u_;
    p_.assign(n_ + 1, Parameter::Zero());
    lin_.resize(n_ + 1);
    lin_trial_.resize(n_ + 1);
    pi_.assign(n_ + 1, State::Zero());
    lam_.assign(n_ + 1, RowSides::Zero());
    rows_.resize(n_ + 1);
    bool only_hard_inputs = true;
    for (int k = 0; k <= n_; ++k) {
      ListRows(k);
      SetRowStructure(k);
      for (const Row& r : rows_[k]) {
        has_rows_ = true;
        const bool soft = Bound(r).soft;
        only_hard_inputs &= r.kind == Row::kInput && !soft;
        has_hard_state_rows_ |= r.kind != Row::kInput && !soft;
      }
    }
    input_box_only_ = has_rows_ && only_hard_inputs &&
                      options_.input_box_qp == SqpOptions::InputBoxQp::kProjectedNewton;
    input_box_ = InputBox<kNu>::Of(constraints_);
  }

  int horizon() const { return n_; }
  const SqpOptions& options() const { return options_; }
  const Problem& problem() const { return eval_.problem(); }
  // The problem, to change its own data between solves (weights, a target).
  // A constant residual Jacobian's blocks are built again at the next QP:
  // call this for every change, not once to keep the reference.
  Problem& mutable_problem() {
    blocks_built_ = false;
    jacobian_held_ = false;
    return eval_.mutable_problem();
  }

  // p_k for k = 0 .. N. Throws std::out_of_range for another k.
  void SetParameter(int k, const Parameter& p) {
    if (k < 0 || k > n_) throw std::out_of_range("SqpSolver::SetParameter: stage " + std::to_string(k));
    p_[k] = p;
  }
  const Parameter& parameter(int k) const { return p_[k]; }

  // A user's initial guess: x_0 .. x_N and u_0 .. u_{N-1} (single shooting
  // uses the inputs only). Throws std::invalid_argument on wrong sizes.
  void SetInitialGuess(const std::vector<State>& x, const std::vector<Input>& u) {
    Settle();
    if (static_cast<int>(x.size()) != n_ + 1 || static_cast<int>(u.size()) != n_) {
      throw std::invalid_argument("SqpSolver::SetInitialGuess: needs N + 1 states and N inputs");
    }
    for (int k = 0; k <= n_; ++k) x_[k] = x[k];
    for (int k = 0; k < n_; ++k) u_[k] = input_box_.Clip(u[k]);
    has_guess_ = true;
    prepared_ = false;
  }
  // A constant input guess; the states follow by simulation at the next solve.
  void SetInitialGuess(const Input& u) {
    Settle();
    for (int k = 0; k < n_; ++k) u_[k] = input_box_.Clip(u);
    has_guess_ = false;
    rollout_pending_ = true;
    prepared_ = false;
  }
  // Forget the warm start (the next solve starts from u = 0, simulated).
  void Reset() {
    Settle();
    for (auto& u : u_) u.setZero();
    for (auto& p : pi_) p.setZero();
    has_guess_ = false;
    rollout_pending_ = false;
    prepared_ = false;
  }

  // The plan and the multipliers. After a real-time Feedback they complete
  // its step first, so that even these const reads must not run in two
  // threads at once.
  const State& state(int k) const {
    Settle();
    return x_[k];
  }
  const Input& input(int k) const {
    Settle();
    return u_[k];
  }
  // Multipliers of the last QP: pi_k (k >= 1: of the dynamics of interval
  // k-1), and per QP row its lower/upper side's (rows: inputs, states, then
  // path or terminal).
  const State& dynamics_multiplier(int k) const {
    Settle();
    return pi_[k];
  }
  const RowSides& inequality_multipliers(int k) const {
    Settle();
    return lam_[k];
  }
  // Whether a real-time Prepare() has linearised for the next Feedback().
  bool prepared() const { return prepared_; }
  // The command of the last solve: u_0 of the solution, or the fallback.
  const Input& command() const { return command_; }
  const OcpSummary& summary() const { return summary_; }

  // Shifts the solution by one interval for the next control step: u_k <-
  // u_{k+1} (last repeated), x_k <- x_{k+1} for k >= 1, x_0 <- f(x_0, u_0, p_0)
  // (the state predicted from this step's measurement and command; the old
  // x_1 if that evaluation fails), x_N by one more step of the dynamics
  // (kept if that fails). Single shooting (converged) simulates nothing:
  // x_k <- x_{k+1} for k < N, x_N kept, since the next solve simulates the
  // states from its x0 anyway; nor does SqpOptions::shift_ends = kCopy under
  // multiple shooting (x_0 is then the plan's x_1: the prediction of the
  // last QP step, linearised).
  void ShiftWarmStart() {
    Settle();
    if (SingleShooting() || options_.shift_ends == SqpOptions::ShiftEnds::kCopy) {
      // Single shooting: the next solve simulates the states from its x0,
      // and the shifted ones (x_N kept) are only the plan shown until then.
      // kCopy: the next QP starts from these states as they are.
      for (int k = 0; k < n_; ++k) x_[k] = x_[k + 1];
    } else {
      State x0_next, xn;
      const bool ok0 = eval_.Dynamics(x_[0], u_[0], ParameterData(0), &x0_next);
      x_[0] = ok0 ? x0_next : x_[1];  // (x_1 before the shift moves it)
      for (int k = 1; k < n_; ++k) x_[k] = x_[k + 1];
      // (u_{N-1}, repeated below, is the last interval's input either way.)
      if (eval_.Dynamics(x_[n_], u_[n_ - 1], ParameterData(n_ - 1), &xn)) x_[n_] = xn;
    }
    for (int k = 0; k + 1 < n_; ++k) u_[k] = u_[k + 1];
    for (int k = 0; k < n_; ++k) pi_[k] = pi_[k + 1];
    prepared_ = false;
  }

  // Converged SQP from the warm start, or (real_time_iteration) Prepare()
  // and Feedback(x0). Never throws.
  const OcpSummary& Solve(const State& x0) {
    Settle();
    if (options_.real_time_iteration) {
      Prepare();
      return Feedback(x0);
    }
    const auto start = Now();
    summary_ = OcpSummary();
    elastic_used_ = false;
    x_measured_ = x0;
    if (!BeginSolve(x0, SingleShooting())) return Finish(start);
    // Multiple shooting: x_0 stays the warm start's (the state predicted at
    // the last step, ShiftWarmStart): the QP's dx_0 = x0 - x_0 embeds the
    // measurement, and the linearised dynamics carry it along the whole
    // trajectory in the first step. Single shooting: x_0 = x0, and the
    // first linearisation simulates the states from it.
    summary_.status = Status::kMaxIterations;
    const auto t_lin = Now();
    ++summary_.evaluations;
    if (!Linearize(&x_, u_, &lin_, SingleShooting())) {
      summary_.linearization_time += Seconds(t_lin);
      return Fail(Status::kModelFailure, "a functor failed or is not finite", start);
    }
    summary_.linearization_time += Seconds(t_lin);
    // The line search's bounds on infeasibility (Waechter and Biegler's
    // filter line search, with the current iterate as the only filter entry):
    // never above theta_max; cost-decrease (Armijo) steps while below
    // theta_min.
    // m0: the merit at the iterate (after a step, the accepted trial's).
    Merit m0 = MeritOf(lin_, x_, u_, x0);
    const double theta_max = 1e4 * std::max(1.0, m0.infeasibility);
    const double theta_min = 1e-4 * std::max(1.0, m0.infeasibility);
    double last_step = INFINITY;
    for (int it = 1; it <= options_.max_iterations; ++it) {
      summary_.iterations = it;
      summary_.cost = m0.cost;
      // The KKT test once the steps are small (far from a solution it
      // cannot pass, and it costs a pass over the stages).
      if (it > 1 && last_step <= 1e-4) {
        Kkt(lin_, x0);
        if (summary_.stationarity <= options_.stationarity_tolerance &&
            summary_.equality <= options_.equality_tolerance &&
            summary_.inequality <= options_.inequality_tolerance &&
            summary_.complementarity <= options_.inequality_tolerance) {
          summary_.status = Status::kConverged;
          summary_.iterations = it - 1;
          return Accept(start);
        }
      }
      // QP at the current linearisation.
      const auto t_qp = Now();
      BuildQp(lin_, x0);
      const RiccatiQpInfo qi = SolveQp();
      summary_.qp_iterations += qi.iterations;
      summary_.qp_time += Seconds(t_qp);
      if (!qi.converged) return Fail(Status::kSolverFailure, qi.message, start);
      CopyMultipliers();
      // The cost decrease the QP model predicts (its infeasibility is 0).
      const double phi0 = m0.cost;
      const double pred = phi0 - ModelValue(lin_);
      const double step = StepNorm();
      SqpIteration record;
      record.iteration = it;
      record.cost = m0.cost;
      record.infeasibility = m0.infeasibility;
      record.step = step;
      record.predicted = pred;
      record.qp_iterations = qi.iterations;
      // Nearly feasible: the full step, whose defects are second order, makes
      // the defects at most about their square (Newton on the dynamics).
      const bool feasible = m0.infeasibility <= std::sqrt(options_.equality_tolerance);
      if (step <= options_.step_tolerance ||
          (feasible && std::abs(pred) <= options_.cost_resolution * std::abs(phi0))) {
        // A step below the tolerance, or one whose predicted change of the
        // cost is below what the cost resolves: take it without a line
        // search and stop (the residuals reported are those at the last
        // linearisation).
        Apply(1.0, &x_, &u_);
        summary_.status = Status::kConverged;
        record.alpha = 1.0;
        if (options_.log) options_.log(record);
        break;
      }
      // Backtracking (trial points with their Jacobians: the accepted one is
      // the next linearisation; each trial writes its A and B into the QP's
      // stages, kJacobiansInQp, once this QP is solved). A trial is accepted
      // when its infeasibility theta stays below theta_max and either (nearly
      // feasible, the model predicting a decrease) the cost decreases by
      // Armijo's condition, or theta or the cost decreases by a fraction of
      // theta.
      const bool cost_step = m0.infeasibility <= theta_min && pred > 0.0;
      const auto t_ls = Now();
      double alpha = 1.0;
      bool accepted = false;
      Merit mt;
      for (int ls = 0; ls <= options_.max_line_search_steps; ++ls, alpha *= 0.5) {
        x_trial_ = x_;
        u_trial_ = u_;
        Apply(alpha, &x_trial_, &u_trial_);
        ++summary_.evaluations;
        if (!Linearize(&x_trial_, u_trial_, &lin_trial_, SingleShooting())) continue;
        mt = MeritOf(lin_trial_, x_trial_, u_trial_, x0);
        // A few ulps of slack so that rounding alone never rejects a step.
        const double slack = 8.0 * std::numeric_limits<double>::epsilon() * std::abs(phi0);
        const double theta = m0.infeasibility;
        if (mt.infeasibility > theta_max) continue;
        if (cost_step) {
          accepted = mt.cost <= phi0 - options_.armijo * alpha * pred + slack;
        } else {
          constexpr double kGamma = 1e-5;
          accepted = mt.infeasibility <= (1.0 - kGamma) * theta ||
                     mt.cost <= phi0 - kGamma * theta + slack;
        }
        if (accepted) break;
      }
      summary_.line_search_time += Seconds(t_ls);
      record.alpha = accepted ? alpha : 0.0;
      if (options_.log) options_.log(record);
      if (!accepted) {
        summary_.status = Status::kLineSearchFailed;
        summary_.message = "line search found no decrease";
        // The QP's A and B are the last trial's (kJacobiansInQp): the
        // iterate's again, for the residuals below (counted and timed as
        // the others; it linearised before, so a failure now is the
        // functors').
        if (kJacobiansInQp) {
          const auto t_lin = Now();
          ++summary_.evaluations;
          const bool ok = Linearize(&x_, u_, &lin_, SingleShooting());
          summary_.linearization_time += Seconds(t_lin);
          if (!ok) return Fail(Status::kModelFailure, "a functor failed or is not finite", start);
        }
        break;
      }
      x_.swap(x_trial_);
      u_.swap(u_trial_);
      lin_.swap(lin_trial_);
      m0 = mt;
      last_step = alpha * step;
      if (alpha * step <= options_.step_tolerance) {
        summary_.status = Status::kConverged;
        break;
      }
    }
    Kkt(lin_, x0);
    return Accept(start);
  }

  // Real-time iteration, preparation: linearise at the warm start and, with
  // no inequality rows, factorise the QP. Needs the parameters of this step.
  void Prepare() {
    Settle();
    const auto start = Now();
    prepared_ = false;
    prepare_time_ = TakeDeferredTime();
    // Nothing to linearise about before the first measurement: Feedback
    // then linearises at it.
    if (!has_guess_ || rollout_pending_ || !ParametersFinite()) return;
    if (!Linearize(&x_, u_, &lin_, false)) return;
    BuildQp(lin_, x_[0]);
    if (!has_rows_) {
      if (!qp_.Factorize(options_.qp)) return;
    } else if (input_box_only_) {
      // The held set at the predicted state and its factorisation: the
      // feedback's first iteration reuses it when the measurement leaves
      // that set as it is.
      SetInputBox();
      qp_.PrepareInputBox(options_.qp);
    }
    prepared_ = true;
    prepare_time_ += Seconds(start);
  }

  // Real-time iteration, feedback: the QP step from the measured x0.
  const OcpSummary& Feedback(const State& x0) {
    Settle();
    const auto start = Now();
    x_measured_ = x0;
    summary_ = OcpSummary();
    elastic_used_ = false;
    summary_.iterations = 1;
    summary_.linearization_time = prepare_time_;
    if (!prepared_) {
      // Nothing prepared (first step, or the preparation failed):
      // linearise at the measurement now.
      if (!BeginSolve(x0, false)) return Finish(start);
      x_[0] = x0;
      const auto t = Now();
      ++summary_.evaluations;
      if (!Linearize(&x_, u_, &lin_, false)) {
        return Fail(Status::kModelFailure, "a functor failed or is not finite", start);
      }
      BuildQp(lin_, x0);
      if (!has_rows_ && !qp_.Factorize(options_.qp)) {
        return Fail(Status::kSolverFailure, "Riccati factorisation failed", start);
      }
      summary_.linearization_time += Seconds(t);
    } else {
      ++summary_.evaluations;
      SaveWarmStart();  // before anything can fail: Fail() restores it
      if (!x0.allFinite()) return Fail(Status::kInvalidInput, "non-finite state", start);
    }
    prepared_ = false;
    const auto t_qp = Now();
    const State dx0 = x0 - x_[0];
    if (!has_rows_) {
      summary_.qp_iterations = 1;
      if (!qp_.condensing() && !options_.rti_residuals) {
        // The feedback law for u_0 only (the value the forward pass gives
        // it, to the bit); the rest of the step waits (Settle).
        Input du0;
        qp_.FeedbackInput(dx0, &du0);
        pending_dx0_ = dx0;
        pending_x0_ = x0;
        step_pending_ = true;
        summary_.qp_time = Seconds(t_qp);
        summary_.status = Status::kSuccess;
        return AcceptCommand(u_[0] + du0, start);
      }
      // The feedback law for the whole step (the forward pass, or the
      // condensed QP's expansion).
      qp_.Expand(dx0);
    } else {
      qp_.initial_state() = dx0;
      const RiccatiQpInfo qi = SolveQp();
      summary_.qp_iterations = qi.iterations;
      if (!qi.converged) {
        summary_.qp_time = Seconds(t_qp);
        return Fail(Status::kSolverFailure, qi.message, start);
      }
    }
    summary_.qp_time = Seconds(t_qp);
    CopyMultipliers();
    if (options_.rti_residuals) {
      summary_.cost = MeritOf(lin_, x_, u_, x_[0]).cost;
      Kkt(lin_, x_[0]);  // at the linearisation point, with the new multipliers
    }
    Apply(1.0, &x_, &u_);
    x_[0] = x0;
    summary_.status = Status::kSuccess;
    return Accept(start);
  }

 private:
  // Converged solves by single shooting (the real-time iteration keeps its
  // states whatever the option says).
  bool SingleShooting() const {
    return options_.shooting == SqpOptions::Shooting::kSingle && !options_.real_time_iteration;
  }

  using Clock = std::chrono::steady_clock;
  // The clock, or nothing when the options say not to measure time.
  Clock::time_point Now() const {
    return options_.measure_time ? Clock::now() : Clock::time_point();
  }
  double Seconds(Clock::time_point since) const {
    if (!options_.measure_time) return 0.0;
    return std::chrono::duration<double>(Clock::now() - since).count();
  }

  // A constant residual Jacobian is held once (JacobianX, JacobianU), not
  // per stage.
  static constexpr bool kHeldJacobian = Traits::kConstantResidualJacobian;
  struct NoBlock {};
  template <class M>
  using PerStage = std::conditional_t<kHeldJacobian, NoBlock, M>;
  // A and B are written into the QP's stages (fixed-size engines, whose
  // stage matrices are the evaluator's types), not copied there: the QP
  // stage then holds the Jacobians of the last point linearised, which is
  // the iterate's but after a line search that rejects every trial
  // (Solve linearises the iterate again then) or a failed solve (the next
  // one linearises anew). Otherwise each linearisation keeps its own.
  static constexpr bool kJacobiansInQp =
      std::is_same_v<decltype(Qp::Stage::A), typename Evaluator::StateMatrix> &&
      std::is_same_v<decltype(Qp::Stage::B), typename Evaluator::InputMatrix>;
  template <class M>
  using OwnAB = std::conditional_t<kJacobiansInQp, NoBlock, M>;

  // One stage's linearisation (k = N: only the terminal parts).
  struct Linearization {
    State f;                                     // f(x_k, u_k, p_k)
    OwnAB<typename Evaluator::StateMatrix> A;
    OwnAB<typename Evaluator::InputMatrix> B;
    typename Evaluator::Residual r;
    PerStage<typename Evaluator::ResidualX> Jx;
    PerStage<typename Evaluator::ResidualU> Ju;
    typename Evaluator::Path h;
    typename Evaluator::PathX Hx;
    typename Evaluator::PathU Hu;
    typename Evaluator::TerminalResidual rN;
    typename Evaluator::TerminalResidualX JxN;
    typename Evaluator::Terminal hN;
    typename Evaluator::TerminalX HxN;
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  };
  using Linearizations = std::vector<Linearization, Eigen::aligned_allocator<Linearization>>;
  using States = std::vector<State, Eigen::aligned_allocator<State>>;
  using Inputs = std::vector<Input, Eigen::aligned_allocator<Input>>;

  struct Merit {
    double cost = 0.0;           // 1/2 |r|^2 + soft penalties
    double infeasibility = 0.0;  // |defects|_1 + |hard violations|_1
  };

  static const SqpOptions& Validated(const SqpOptions& o, const OcpConstraints<Problem>& c) {
    std::string why;
    if (!o.IsValid(&why)) throw std::invalid_argument("SqpOptions: " + why);
    if (!c.IsValid(&why)) throw std::invalid_argument("OcpConstraints: " + why);
    return o;
  }

  const double* ParameterData(int k) const { return kNp > 0 ? p_[k].data() : nullptr; }
  bool ParametersFinite() const {
    for (const Parameter& p : p_) {
      if (!p.allFinite()) return false;
    }
    return true;
  }

  // One active inequality of a stage: which kind, which component, its
  // row in the stage's QP rows (inputs, states, then path or terminal).
  struct Row {
    enum Kind { kInput, kState, kPath, kTerminal } kind;
    int index, qp_row;
  };

  const InequalityBound& Bound(const Row& r) const {
    switch (r.kind) {
      case Row::kInput: return constraints_.input()[r.index];
      case Row::kState: return constraints_.state()[r.index];
      case Row::kPath: return constraints_.path()[r.index];
      default: return constraints_.terminal()[r.index];
    }
  }

  // The active rows of stage k, once at set-up: inputs for k < N, states for
  // k >= 1 (x_0 is the measurement), path rows for k < N, terminal at N.
  void ListRows(int k) {
    auto add = [&](typename Row::Kind kind, int count, int first_row) {
      for (int i = 0; i < count; ++i) {
        const Row r{kind, i, first_row + i};
        if (Bound(r).active()) rows_[k].push_back(r);
      }
    };
    if (k < n_) add(Row::kInput, kNu, kRowU);
    if (k > 0) add(Row::kState, kNx, kRowX);
    if (k < n_) add(Row::kPath, kNh, kRowH);
    if (k == n_) add(Row::kTerminal, kNhN, kRowH);
  }

  // The rows' fixed structure: unit rows for the bounds, softness, and
  // infinite sides but on the active rows (BuildQp writes only those).
  void SetRowStructure(int k) {
    typename Qp::Stage& st = qp_.stage(k);
    st.C.setZero();
    st.D.setZero();
    st.lo.setConstant(-INFINITY);
    st.hi.setConstant(INFINITY);
    if (k < n_) st.D.template middleRows<kNu>(kRowU).setIdentity();
    if (k > 0) st.C.template middleRows<kNx>(kRowX).setIdentity();
    SetSoftness(k, /*elastic=*/false);
  }

  // Each row's softness as the constraints say or, elastic, with the hard
  // state, path and terminal rows soft at the elastic weight.
  void SetSoftness(int k, bool elastic) {
    typename Qp::Stage& st = qp_.stage(k);
    st.soft.setConstant(false);
    st.l1.setZero();
    st.l2.setZero();
    for (const Row& r : rows_[k]) {
      const InequalityBound& b = Bound(r);
      if (b.soft) {
        st.soft[r.qp_row] = true;
        st.l1[r.qp_row] = b.l1;
        st.l2[r.qp_row] = b.l2;
      } else if (elastic && r.kind != Row::kInput) {
        st.soft[r.qp_row] = true;
        st.l1[r.qp_row] = options_.elastic_penalty;
      }
    }
  }

  // Every active row's value g at w (for the merit and the QP's bounds):
  // calls fn(qp_row, g, bound) for the rows of stage k.
  template <class Fn>
  void ForEachRow(const Linearization& l, const States& x, const Inputs& u, int k, Fn&& fn) const {
    for (const Row& r : rows_[k]) {
      double g = 0.0;
      switch (r.kind) {
        case Row::kInput: g = u[k][r.index]; break;
        case Row::kState: g = x[k][r.index]; break;
        case Row::kPath: g = l.h[r.index]; break;
        case Row::kTerminal: g = l.hN[r.index]; break;
      }
      fn(r.qp_row, g, Bound(r));
    }
  }

  static double Violation(double g, const InequalityBound& b) {
    return std::max({0.0, b.enforced_lo() - g, g - b.enforced_hi()});
  }

  // simulate (single shooting): x_{k+1} = f(x_k, u_k) from x_0 on, each set
  // once its stage is evaluated; otherwise x is only read.
  bool Linearize(States* xs, const Inputs& u, Linearizations* lin, bool simulate) {
    States& x = *xs;
    for (int k = 0; k < n_; ++k) {
      Linearization& l = (*lin)[k];
      typename Evaluator::ResidualX* jx = nullptr;
      typename Evaluator::ResidualU* ju = nullptr;
      if constexpr (kHeldJacobian) {
        // Once (until mutable_problem()), at the first stage evaluated.
        if (!jacobian_held_) {
          jx = &jx_held_;
          ju = &ju_held_;
        }
      } else {
        jx = &l.Jx;
        ju = &l.Ju;
      }
      typename Evaluator::StateMatrix* A;
      typename Evaluator::InputMatrix* B;
      if constexpr (kJacobiansInQp) {
        typename Qp::Stage& st = qp_.stage(k);
        A = &st.A;
        B = &st.B;
      } else {
        A = &l.A;
        B = &l.B;
      }
      if (!eval_.Evaluate(x[k], u[k], ParameterData(k), &l.f, &l.r, &l.h, A, B, jx, ju, &l.Hx,
                          &l.Hu)) {
        return false;
      }
      if constexpr (kHeldJacobian) jacobian_held_ = true;
      if (simulate) x[k + 1] = l.f;
    }
    Linearization& l = (*lin)[n_];
    return eval_.EvaluateTerminal(x[n_], ParameterData(n_), &l.rN, &l.hN, &l.JxN, &l.HxN);
  }

  // The stage residual's Jacobian: the stage's own, or the one held.
  const typename Evaluator::ResidualX& JacobianX(const Linearization& l) const {
    if constexpr (kHeldJacobian) {
      return jx_held_;
    } else {
      return l.Jx;
    }
  }
  const typename Evaluator::ResidualU& JacobianU(const Linearization& l) const {
    if constexpr (kHeldJacobian) {
      return ju_held_;
    } else {
      return l.Ju;
    }
  }

  // Stage k's A and B: in the QP's stage, or the linearisation's own.
  const typename Evaluator::StateMatrix& DynamicsJacobianX(int k, const Linearization& l) const {
    if constexpr (kJacobiansInQp) {
      return std::as_const(qp_).stage(k).A;
    } else {
      return l.A;
    }
  }
  const typename Evaluator::InputMatrix& DynamicsJacobianU(int k, const Linearization& l) const {
    if constexpr (kJacobiansInQp) {
      return std::as_const(qp_).stage(k).B;
    } else {
      return l.B;
    }
  }

  Merit MeritOf(const Linearizations& lin, const States& x, const Inputs& u,
               const State& x0) const {
    Merit m;
    m.infeasibility = (x0 - x[0]).template lpNorm<1>();
    for (int k = 0; k <= n_; ++k) {
      const Linearization& l = lin[k];
      if (k < n_) {
        m.cost += 0.5 * l.r.squaredNorm();
        m.infeasibility += (l.f - x[k + 1]).template lpNorm<1>();
      } else if (kNrN > 0) {
        m.cost += 0.5 * l.rN.squaredNorm();
      }
      ForEachRow(l, x, u, k, [&](int, double g, const InequalityBound& b) {
        const double v = Violation(g, b);
        if (b.soft) {
          m.cost += b.l1 * v + 0.5 * b.l2 * v * v;
        } else {
          m.infeasibility += v;
        }
      });
    }
    return m;
  }

  // The QP model's value at its solution: the Gauss-Newton cost of the
  // linearised residuals plus the soft penalties of the linearised rows.
  double ModelValue(const Linearizations& lin) const {
    double v = 0.0;
    for (int k = 0; k <= n_; ++k) {
      const Linearization& l = lin[k];
      if (k < n_) {
        typename Evaluator::Residual r = l.r;
        internal::AddAx(1.0, JacobianX(l), qp_.x(k), r);
        internal::AddAx(1.0, JacobianU(l), qp_.u(k), r);
        v += 0.5 * r.squaredNorm();
      } else if (kNrN > 0) {
        typename Evaluator::TerminalResidual r = l.rN;
        internal::AddAx(1.0, l.JxN, qp_.x(k), r);
        v += 0.5 * r.squaredNorm();
      }
      const typename Qp::Stage& st = std::as_const(qp_).stage(k);
      for (int i = 0; i < kNg; ++i) {
        if (!st.soft[i]) continue;
        double g = st.C.row(i).dot(qp_.x(k));
        if (k < n_) g += st.D.row(i).dot(qp_.u(k));
        const double s = std::max({0.0, st.lo[i] - g, g - st.hi[i]});
        v += st.l1[i] * s + 0.5 * st.l2[i] * s * s;
      }
    }
    return v;
  }

  // *G = J'J from its lower triangle (column dot products), mirrored.
  template <class Jacobian, class Gram>
  static void SetGram(const Jacobian& J, Gram* G) {
    for (int j = 0; j < J.cols(); ++j) {
      for (int i = j; i < J.cols(); ++i) (*G)(i, j) = (*G)(j, i) = J.col(i).dot(J.col(j));
    }
  }

  // The QP of the step at the linearisation, dx_0 = x0 - x_0.
  void BuildQp(const Linearizations& lin, const State& x0) {
    box_current_ = false;
    qp_.initial_state() = x0 - x_[0];
    for (int k = 0; k <= n_; ++k) {
      typename Qp::Stage& st = qp_.stage(k);
      const Linearization& l = lin[k];
      if (k < n_) {
        if constexpr (!kJacobiansInQp) {
          st.A = l.A;
          st.B = l.B;
        }
        st.b = l.f - x_[k + 1];
        // Lazy (coefficient-based) products: fixed small sizes, no GEMM
        // set-up; Q's lower triangle, mirrored. Kept from the first QP when
        // the problem declares its residual's Jacobian constant.
        const auto& Jx = JacobianX(l);
        const auto& Ju = JacobianU(l);
        if (!Traits::kConstantResidualJacobian || !blocks_built_) {
          SetGram(Jx, &st.Q);
          st.S.noalias() = Ju.transpose().lazyProduct(Jx);
          st.R.noalias() = Ju.transpose().lazyProduct(Ju);
        }
        st.q.setZero();
        internal::AddAtx(1.0, Jx, l.r, st.q);
        st.r.setZero();
        internal::AddAtx(1.0, Ju, l.r, st.r);
        for (int i = 0; i < kNh; ++i) {
          st.C.row(kRowH + i) = l.Hx.row(i);
          st.D.row(kRowH + i) = l.Hu.row(i);
        }
      } else {
        if constexpr (kNrN > 0) {
          SetGram(l.JxN, &st.Q);
          st.q.setZero();
          internal::AddAtx(1.0, l.JxN, l.rN, st.q);
        } else {
          st.Q.setZero();
          st.q.setZero();
        }
        for (int i = 0; i < kNhN; ++i) st.C.row(kRowH + i) = l.HxN.row(i);
      }
      // (The other rows' sides stay infinite from SetRowStructure.)
      ForEachRow(l, x_, u_, k, [&](int row, double g, const InequalityBound& b) {
        st.lo[row] = b.enforced_lo() - g;
        st.hi[row] = b.enforced_hi() - g;
      });
    }
    blocks_built_ = true;
  }

  double StepNorm() const {
    double s = 0.0;
    for (int k = 0; k <= n_; ++k) {
      s = std::max(s, qp_.x(k).template lpNorm<Eigen::Infinity>());
      if (k < n_) s = std::max(s, qp_.u(k).template lpNorm<Eigen::Infinity>());
    }
    return s;
  }
  void Apply(double alpha, States* x, Inputs* u) const {
    for (int k = 0; k <= n_; ++k) {
      (*x)[k] += alpha * qp_.x(k);
      if (k < n_) (*u)[k] += alpha * qp_.u(k);
    }
  }
  void CopyMultipliers() const {
    for (int k = 0; k <= n_; ++k) {
      pi_[k] = qp_.pi(k);
      if (rows_[k].empty()) continue;  // lam_[k] stays 0, as the QP's is
      if (input_box_only_ && box_multipliers_valid_) {
        lam_[k].setZero();
        if (k < n_) lam_[k].template middleRows<kNu>(kRowU) = qp_.box_multipliers(k);
      } else {
        lam_[k] = qp_.multipliers(k);
      }
    }
  }

  // The QP of BuildQp by the method the rows allow.
  RiccatiQpInfo SolveQp() {
    if (!input_box_only_) {
      const RiccatiQpInfo qi = qp_.Solve(options_.qp);
      if (qi.converged || !has_hard_state_rows_ || !(options_.elastic_penalty > 0.0)) return qi;
      // The elastic QP: the hard non-input rows soft for this solve.
      for (int k = 0; k <= n_; ++k) SetSoftness(k, /*elastic=*/true);
      RiccatiQpInfo elastic = qp_.Solve(options_.qp);
      for (int k = 0; k <= n_; ++k) SetSoftness(k, /*elastic=*/false);
      elastic.iterations += qi.iterations;
      if (elastic.converged) {
        elastic_used_ = true;
        elastic.message = "hard rows relaxed (elastic QP): locally infeasible";
      }
      return elastic;
    }
    box_multipliers_valid_ = true;
    if (!box_current_) SetInputBox();  // (a real-time Prepare set it)
    const RiccatiQpInfo box = qp_.SolveInputBox(options_.qp, /*warm=*/false);
    if (box.converged) return box;
    // Projected Newton can cycle between held sets (a long horizon of an
    // unstable system, measured on the cart-pole at N = 40): the interior
    // point then solves the same QP.
    box_multipliers_valid_ = false;
    RiccatiQpInfo ipm = qp_.Solve(options_.qp);
    ipm.iterations += box.iterations;
    return ipm;
  }
  // The input box of the QP's rows (read through a const reference: a
  // writable stage access would end a prepared factorisation).
  void SetInputBox() {
    const Qp& qp = qp_;
    for (int k = 0; k < n_; ++k) {
      qp_.box_lo(k) = qp.stage(k).lo.template segment<kNu>(kRowU);
      qp_.box_hi(k) = qp.stage(k).hi.template segment<kNu>(kRowU);
    }
    box_current_ = true;
  }
  // After a solve that needed the elastic QP: kInfeasible while hard rows
  // stay violated.
  void MarkInfeasible() {
    if (elastic_used_ && summary_.inequality > options_.inequality_tolerance &&
        !IsFailure(summary_.status)) {
      summary_.status = Status::kInfeasible;
      summary_.message = "hard rows violated: the least-violating plan (elastic QP)";
    }
  }

  // One side of a row: its multiplier lam >= 0 and gap = g - bound (>= 0
  // where that side holds). A hard side: lam gap. A soft one, with its
  // slack at the optimum for g, s = max(0, -gap): lam (gap + s), and the
  // slack's own pair, s against its bound's multiplier l1 + l2 s - lam.
  static double Complementarity(double lam, double gap, const InequalityBound& b) {
    if (!b.soft) return std::abs(lam * gap);
    const double s = std::max(0.0, -gap);
    return std::max(std::abs(lam) * std::max(0.0, gap), std::abs((b.l1 + b.l2 * s - lam) * s));
  }

  // KKT residuals of the NLP at the linearisation `lin` (of x_, u_ before
  // the last step in RTI) with the multipliers of the last QP.
  void Kkt(const Linearizations& lin, const State& x0) {
    double stat = 0.0, eq = (x0 - x_[0]).template lpNorm<Eigen::Infinity>(), ineq = 0.0,
           comp = 0.0, soft = 0.0;
    for (int k = 0; k <= n_; ++k) {
      const Linearization& l = lin[k];
      const typename Qp::Stage& st = std::as_const(qp_).stage(k);
      // The rows' term (C'mult, D'mult); a stage without rows has none.
      const bool rows = !rows_[k].empty();
      Eigen::Matrix<double, kNg, 1> mult = Eigen::Matrix<double, kNg, 1>::Zero();
      if (rows) mult = lam_[k].col(0) - lam_[k].col(1);
      if (k < n_) {
        State gx = -pi_[k];
        internal::AddAtx(1.0, JacobianX(l), l.r, gx);
        internal::AddAtx(1.0, DynamicsJacobianX(k, l), pi_[k + 1], gx);
        if (rows) internal::AddAtx(-1.0, st.C, mult, gx);
        Input gu = Input::Zero();
        internal::AddAtx(1.0, JacobianU(l), l.r, gu);
        internal::AddAtx(1.0, DynamicsJacobianU(k, l), pi_[k + 1], gu);
        if (rows) internal::AddAtx(-1.0, st.D, mult, gu);
        if (k > 0) stat = std::max(stat, gx.template lpNorm<Eigen::Infinity>());
        stat = std::max(stat, gu.template lpNorm<Eigen::Infinity>());
        eq = std::max(eq, (l.f - x_[k + 1]).template lpNorm<Eigen::Infinity>());
      } else {
        State gx = -pi_[k];
        if constexpr (kNrN > 0) internal::AddAtx(1.0, l.JxN, l.rN, gx);
        if (rows) internal::AddAtx(-1.0, st.C, mult, gx);
        stat = std::max(stat, gx.template lpNorm<Eigen::Infinity>());
      }
      ForEachRow(l, x_, u_, k, [&](int row, double g, const InequalityBound& b) {
        const double v = Violation(g, b);
        if (b.soft) {
          soft = std::max(soft, v);
        } else {
          ineq = std::max(ineq, v);
        }
        if (std::isfinite(b.lo)) comp = std::max(comp, Complementarity(lam_[k](row, 0), g - b.enforced_lo(), b));
        if (std::isfinite(b.hi)) comp = std::max(comp, Complementarity(lam_[k](row, 1), b.enforced_hi() - g, b));
      });
    }
    summary_.stationarity = stat;
    summary_.equality = eq;
    summary_.inequality = ineq;
    summary_.complementarity = comp;
    summary_.max_soft_violation = soft;
  }

  // Input checks and the starting plan (states by simulation when there is
  // no guess). False: the summary holds the failure, the command is safe.
  // simulated_by_linearisation: the caller's first Linearize simulates the
  // states (converged single shooting), so only x_0 = x0 is set here.
  bool BeginSolve(const State& x0, bool simulated_by_linearisation) {
    if (!x0.allFinite()) {
      SetFailure(Status::kInvalidInput, "non-finite state", x0);
      return false;
    }
    if (!ParametersFinite()) {
      SetFailure(Status::kInvalidInput, "non-finite parameter", x0);
      return false;
    }
    SaveWarmStart();
    const bool simulate = !options_.real_time_iteration && options_.warm_start == SqpOptions::WarmStart::kSimulate;
    if (simulated_by_linearisation || !has_guess_ || rollout_pending_ || simulate) {
      x_[0] = x0;
      if (!simulated_by_linearisation) {
        for (int k = 0; k < n_; ++k) {
          if (!eval_.Dynamics(x_[k], u_[k], ParameterData(k), &x_[k + 1])) x_[k + 1] = x_[k];
        }
      }
      has_guess_ = true;
      rollout_pending_ = false;
    }
    return true;
  }

  // The real-time step that Feedback left pending: its expansion over the
  // horizon, the multipliers, and the plan moved by it, x_0 the measured
  // state (as Feedback does when it does not defer). What it writes is
  // mutable, so that the const accessors may complete it. Its time counts
  // in the next summary (TakeDeferredTime).
  void Settle() const {
    if (!step_pending_) return;
    const auto start = Now();
    step_pending_ = false;
    qp_.Expand(pending_dx0_);
    CopyMultipliers();
    Apply(1.0, &x_, &u_);
    x_[0] = pending_x0_;
    deferred_time_ += Seconds(start);
  }
  double TakeDeferredTime() {
    const double t = deferred_time_;
    deferred_time_ = 0.0;
    return t;
  }

  void SaveWarmStart() {
    x_saved_ = x_;
    u_saved_ = u_;
  }

  const OcpSummary& Accept(Clock::time_point start) {
    if (elastic_used_ && options_.real_time_iteration && !options_.rti_residuals) {
      Kkt(lin_, x_[0]);  // the violation at the linearisation
    }
    MarkInfeasible();
    return AcceptCommand(u_[0], start);
  }
  const OcpSummary& AcceptCommand(const Input& u0, Clock::time_point start) {
    command_ = input_box_.Clip(u0);
    if (!command_.allFinite()) {
      return Fail(Status::kSolverFailure, "solution is not finite", start);
    }
    return Finish(start);
  }

  const OcpSummary& Fail(Status status, const char* why, Clock::time_point start) {
    // Back to the warm start the solve began from, so that the next step
    // starts from something sane.
    x_ = x_saved_;
    u_ = u_saved_;
    SetFailure(status, why, x_measured_);  // the fallback gets the measurement
    return Finish(start);
  }

  void SetFailure(Status status, const char* why, const State& x0) {
    summary_.status = status;
    summary_.message = why;
    prepared_ = false;
    step_pending_ = false;
    command_ = input_box_.SafeCommand(u_[0], options_.fallback, x0.data());
  }

  const OcpSummary& Finish(Clock::time_point start) {
    summary_.total_time = Seconds(start) + (options_.real_time_iteration ? prepare_time_ : 0.0) +
                          TakeDeferredTime();
    return summary_;
  }

  SqpOptions options_;
  State x_measured_ = State::Zero();  // the x0 of the last Solve or Feedback
  OcpConstraints<Problem> constraints_;
  Evaluator eval_;
  int n_;
  // mutable: a pending real-time step (Settle) writes qp_'s solution, the
  // plan and the multipliers from the const accessors.
  mutable Qp qp_;
  mutable States x_;
  States x_trial_, x_saved_;
  mutable Inputs u_;
  Inputs u_trial_, u_saved_;
  std::vector<Parameter, Eigen::aligned_allocator<Parameter>> p_;
  Linearizations lin_, lin_trial_;
  mutable States pi_;
  mutable std::vector<RowSides, Eigen::aligned_allocator<RowSides>> lam_;
  InputBox<kNu> input_box_;  // the command's clip
  Input command_ = Input::Zero();
  std::vector<std::vector<Row>> rows_;  // per stage, fixed at set-up
  bool has_rows_ = false, input_box_only_ = false, box_multipliers_valid_ = false;
  bool has_hard_state_rows_ = false, elastic_used_ = false;
  bool box_current_ = false;  // the input box is that of the last BuildQp
  bool blocks_built_ = false;  // the stages' J'J blocks (kConstantResidualJacobian)
  // The residual's Jacobian, held once (kHeldJacobian): computed at the
  // first stage linearised, again after mutable_problem().
  typename Evaluator::ResidualX jx_held_ = Evaluator::ResidualX::Zero();
  typename Evaluator::ResidualU ju_held_ = Evaluator::ResidualU::Zero();
  bool jacobian_held_ = false;
  bool has_guess_ = false, rollout_pending_ = false, prepared_ = false;
  // A real-time step of which only u_0 is computed (Settle), and the time
  // of the last one completed, for the next summary.
  mutable bool step_pending_ = false;
  mutable double deferred_time_ = 0.0;
  State pending_dx0_ = State::Zero(), pending_x0_ = State::Zero();
  double prepare_time_ = 0.0;
  OcpSummary summary_;
};

}  // namespace nmpc

#endif  // NMPC_OCP_SQP_SOLVER_H_
