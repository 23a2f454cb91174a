#include "nmpc/common/status.h"

namespace nmpc {

const char* StatusName(Status status) {
  switch (status) {
    case Status::kSuccess: return "success";
    case Status::kConverged: return "converged";
    case Status::kMaxIterations: return "max_iterations";
    case Status::kLineSearchFailed: return "line_search_failed";
    case Status::kModelFailure: return "model_failure";
    case Status::kInvalidInput: return "invalid_input";
    case Status::kSolverFailure: return "solver_failure";
    case Status::kInfeasible: return "infeasible";
  }
  return "unknown";
}

}  // namespace nmpc
