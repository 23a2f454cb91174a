// One status type for every solve and every control step.
//
// A control step never throws and never prints: what went wrong is a Status
// plus a short static message, and the torque it returns is always finite
// (a documented fallback when the status is a failure, see control/fallback.h).
#ifndef NMPC_COMMON_STATUS_H_
#define NMPC_COMMON_STATUS_H_

namespace nmpc {

enum class Status {
  kSuccess,        // computed (controllers without iterations)
  kConverged,      // iterative solve met its tolerance
  kMaxIterations,  // iteration cap reached; best iterate used (not a failure)
  kLineSearchFailed,  // no step along the search direction decreased the
                      // merit; the last accepted iterate is used (not a
                      // failure)
  kModelFailure,   // the model returned false or a non-finite value
  kInvalidInput,   // non-finite state or reference
  kSolverFailure,  // factorization or solver failed
  kInfeasible,     // hard constraints could not be met: the command is the
                   // least-violating plan's (not a failure; the summary
                   // says how far they are violated)
};

// "success", "converged", "max_iterations", "model_failure", ...
const char* StatusName(Status status);

// True for the statuses whose torque is the fallback, not a solution.
inline bool IsFailure(Status status) {
  return status == Status::kModelFailure || status == Status::kInvalidInput ||
         status == Status::kSolverFailure;
}

}  // namespace nmpc

#endif  // NMPC_COMMON_STATUS_H_
