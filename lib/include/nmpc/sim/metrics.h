// Metrics of a closed-loop run (SCENARIO.md "Errors and metrics"):
//   RMSE_j = sqrt((1/N) sum_{k=0}^{N-1} e_{k,j}^2), e_k sampled at t_k before
//   the control of step k (so k = 0 counts);
// control-time statistics: mean, median, 99th percentile (nearest rank:
// the ceil(0.99 N)-th smallest) and maximum.
#ifndef NMPC_SIM_METRICS_H_
#define NMPC_SIM_METRICS_H_

#include <vector>

namespace nmpc {

struct TimingStats {
  double mean = 0.0, median = 0.0, p99 = 0.0, max = 0.0;
};

// Statistics of `samples` (any unit); zeros for an empty list. The median of
// an even count is the mean of the two middle values.
TimingStats ComputeTimingStats(std::vector<double> samples);

}  // namespace nmpc

#endif  // NMPC_SIM_METRICS_H_
