// Metrics of a closed-loop run (SCENARIO.md "Errors and metrics"):
//   RMSE_j = sqrt((1/N) sum_{k=0}^{N-1} e_{k,j}^2), e_k sampled at t_k before
//   the control of step k (so k = 0 counts);
// control-time statistics: mean, median, 99th percentile (nearest rank:
// the ceil(0.99 N)-th smallest) and maximum.
// Statistics over the runs of a sweep: mean, sample standard deviation
//   s = sqrt(sum (x_i - mean)^2 / (n - 1))   (0 for n = 1),
// and percentiles by linear interpolation between order statistics: the
// p-th percentile of the sorted x_0 <= ... <= x_{n-1} sits at position
// h = (n - 1) p / 100, x_floor(h) + (h - floor(h)) (x_floor(h)+1 - x_floor(h))
// (numpy's default, Hyndman and Fan's type 7).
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

struct SampleStats {
  int n = 0;
  double mean = 0.0, std = 0.0, p5 = 0.0, p50 = 0.0, p95 = 0.0;
};

// Statistics of `samples`, summed in sorted order so that the result does
// not depend on the order they come in; zeros for an empty list.
SampleStats ComputeSampleStats(std::vector<double> samples);
// The p-th percentile (0..100) of sorted samples, as above.
double Percentile(const std::vector<double>& sorted, double p);

}  // namespace nmpc

#endif  // NMPC_SIM_METRICS_H_
