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
  // The shifted states (not re-simulated): measured 3.0 against 3.9
  // iterations a step at horizon 80, the same at 10 (nmpc_horizon_bench).
  s.warm_start = SqpOptions::WarmStart::kShift;
  s.condensing = o.condensed_qp;
  // StepSummary has no times (the closed loop times each step from
  // outside): no clock in the step, which is about 0.06 us of the 0.16 us
  // real-time feedback at horizon 10 (docs/ocp.md). solver().summary()'s
  // times are 0.
  s.measure_time = false;
  return s;
}

template class SqpSolver<TrackingProblem<TwoLinkArm>>;
template class OcpNmpc<TwoLinkArm>;

}  // namespace nmpc
