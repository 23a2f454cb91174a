#include "nmpc/sim/metrics.h"

#include <gtest/gtest.h>

namespace nmpc {
namespace {

TEST(ComputeTimingStats, MeanMedianNearestRankP99AndMax) {
  std::vector<double> v;
  for (int i = 200; i >= 1; --i) v.push_back(i);  // 1 .. 200, unsorted
  const TimingStats t = ComputeTimingStats(v);
  EXPECT_DOUBLE_EQ(t.mean, 100.5);
  EXPECT_DOUBLE_EQ(t.median, 100.5);
  EXPECT_DOUBLE_EQ(t.p99, 198.0);  // ceil(0.99 * 200) = 198th smallest
  EXPECT_DOUBLE_EQ(t.max, 200.0);
  const TimingStats odd = ComputeTimingStats({3.0, 1.0, 2.0});
  EXPECT_DOUBLE_EQ(odd.median, 2.0);
  EXPECT_DOUBLE_EQ(odd.p99, 3.0);
  EXPECT_DOUBLE_EQ(ComputeTimingStats({}).max, 0.0);
}

}  // namespace
}  // namespace nmpc
