#include "nmpc/sim/metrics.h"

#include <cmath>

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

// Hand-computed: 1..5 has mean 3, s = sqrt(10 / 4); type-7 positions
// h = 4 p / 100: p5 at 0.2 -> 1.2, p50 at 2 -> 3, p95 at 3.8 -> 4.8.
TEST(ComputeSampleStats, MeanSampleStdAndInterpolatedPercentiles) {
  const SampleStats s = ComputeSampleStats({5, 3, 1, 4, 2});
  EXPECT_EQ(s.n, 5);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(2.5));
  EXPECT_DOUBLE_EQ(s.p5, 1.2);
  EXPECT_DOUBLE_EQ(s.p50, 3.0);
  EXPECT_DOUBLE_EQ(s.p95, 4.8);
  const SampleStats one = ComputeSampleStats({7});
  EXPECT_EQ(one.std, 0.0);
  EXPECT_EQ(one.p5, 7.0);
  EXPECT_EQ(one.p95, 7.0);
  EXPECT_EQ(ComputeSampleStats({}).n, 0);
  // Independent of the order of the samples, bit for bit.
  const SampleStats a = ComputeSampleStats({0.1, 0.7, 0.2, 1e-9, 3.3});
  const SampleStats b = ComputeSampleStats({3.3, 1e-9, 0.2, 0.7, 0.1});
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.std, b.std);
  EXPECT_EQ(a.p95, b.p95);
}

}  // namespace
}  // namespace nmpc
