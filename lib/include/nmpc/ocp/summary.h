// What one solve of an optimal-control problem reports, for every solver of
// the ocp layer (the SQP and its real-time iteration, Ipopt), in the manner
// of Ceres' Solver::Summary.
//
//   const nmpc::OcpSummary& s = solver.Solve(x0);
//   if (IsFailure(s.status)) log(s.BriefReport());
#ifndef NMPC_OCP_SUMMARY_H_
#define NMPC_OCP_SUMMARY_H_

#include <cstdio>
#include <string>

#include "nmpc/common/status.h"

namespace nmpc {

struct OcpSummary {
  Status status = Status::kSuccess;
  const char* message = "";      // static text, empty when converged
  int iterations = 0;            // SQP iterations (linearisations), or Ipopt's
  int qp_iterations = 0;         // interior-point iterations of all QPs (SQP)
  int evaluations = 0;           // passes over the horizon (with or without Jacobians)
  double cost = 0.0;             // 1/2 |r|^2 + soft penalties at the returned iterate
  // KKT residuals at the returned iterate (infinity norms): the Lagrangian's
  // gradient (with the Gauss-Newton multipliers), the dynamics defects and
  // initial value, the inequality violation, the complementarity.
  double stationarity = 0.0, equality = 0.0, inequality = 0.0, complementarity = 0.0;
  double max_soft_violation = 0.0;  // the largest softened violation (0: none)
  // Wall-clock time per phase, seconds.
  double linearization_time = 0.0, qp_time = 0.0, line_search_time = 0.0, total_time = 0.0;

  // One line: status, iterations, cost, residuals (the softened violation
  // when there is one), time.
  std::string BriefReport() const {
    char soft[32] = "";
    if (max_soft_violation > 0.0) std::snprintf(soft, sizeof(soft), " soft %.1e", max_soft_violation);
    char buf[352];
    std::snprintf(buf, sizeof(buf),
                  "%s: %d it (%d qp), cost %.6e, stat %.1e eq %.1e ineq %.1e comp %.1e%s, %.3f ms%s%s",
                  StatusName(status), iterations, qp_iterations, cost, stationarity, equality,
                  inequality, complementarity, soft, 1e3 * total_time, message[0] ? ": " : "",
                  message);
    return buf;
  }
};

}  // namespace nmpc

#endif  // NMPC_OCP_SUMMARY_H_
