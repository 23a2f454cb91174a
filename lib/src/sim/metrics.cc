#include "nmpc/sim/metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace nmpc {

TimingStats ComputeTimingStats(std::vector<double> samples) {
  TimingStats t;
  if (samples.empty()) return t;
  std::sort(samples.begin(), samples.end());
  const size_t n = samples.size();
  t.mean = std::accumulate(samples.begin(), samples.end(), 0.0) / static_cast<double>(n);
  t.median = n % 2 == 1 ? samples[n / 2] : 0.5 * (samples[n / 2 - 1] + samples[n / 2]);
  const size_t rank = static_cast<size_t>(std::ceil(0.99 * static_cast<double>(n)));
  t.p99 = samples[std::max<size_t>(rank, 1) - 1];
  t.max = samples.back();
  return t;
}

}  // namespace nmpc
