#include "nmpc/control/ocp_nmpc.h"

namespace nmpc {

SqpOptions TrackingSqpOptions(const GaussNewtonNmpcOptions& o) {
  SqpOptions s;
  s.horizon = o.horizon;
  s.max_iterations = o.max_iterations;
  s.step_tolerance = o.step_tolerance;
  s.max_line_search_steps = o.max_line_search_steps;
  s.armijo = o.armijo;
  s.cost_resolution = o.cost_resolution;
  s.real_time_iteration = o.real_time_iteration;
  // Converged solves by single shooting up to horizon 40 (every iterate's
  // states simulated from the measured state: no iteration to close the
  // defects that multiple shooting's first step leaves), by multiple
  // shooting beyond. Instructions over the first 200 steps (callgrind on
  // nmpc_horizon_bench --one riccati,converged,..., docs/ocp.md), single
  // against multiple: paper 62.7 / 66.3 M at horizon 10, 124 / 142 M at 20,
  // 247 / 266 M at 40, 513 / 496 M at 80; torque-limited 79.9 / 85.0,
  // 258 / 375, 587 / 700, 1379 / 1374 M. The real-time iteration keeps its
  // states (SqpOptions::shooting).
  s.shooting = !o.real_time_iteration && o.horizon <= 40 ? SqpOptions::Shooting::kSingle
                                                         : SqpOptions::Shooting::kMultiple;
  // (Multiple shooting's warm start: the shifted states, not re-simulated:
  // measured 3.0 against 3.9 iterations a step at horizon 80.)
  s.warm_start = SqpOptions::WarmStart::kShift;
  // The real-time iteration copies the shifted ends instead of evaluating
  // the dynamics there (SqpOptions::shift_ends; with a GP in the dynamics
  // the two evaluations were 7 % of the step's instructions, docs/ocp.md).
  s.shift_ends = o.real_time_iteration ? SqpOptions::ShiftEnds::kCopy
                                       : SqpOptions::ShiftEnds::kEvaluate;
  s.condensing = o.condensed_qp;
  // StepSummary has no times (the closed loop times each step from
  // outside): no clock in the step, which was about 0.1 us of the 0.19 us
  // real-time feedback at horizon 10 (docs/ocp.md). solver().summary()'s
  // times are 0.
  s.measure_time = false;
  return s;
}

template class SqpSolver<TrackingProblem<TwoLinkArm>>;
template class OcpNmpc<TwoLinkArm>;

}  // namespace nmpc
