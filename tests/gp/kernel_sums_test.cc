#include "gp/kernel_sums.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace nmpc {
namespace internal {
namespace {

// Training inputs (column-major n x d), |x_i|^2 and weights, at an offset
// into a larger buffer so that the same data can sit at other alignments.
struct Data {
  int n, d;
  std::vector<double> storage;
  int offset = 0;
  const double* xs() const { return storage.data() + offset; }
  const double* sq() const { return xs() + n * d; }
  const double* w() const { return sq() + n; }
};

Data Make(int n, int d, int offset, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Data data{n, d, std::vector<double>(offset + n * d + 2 * n), offset};
  double* xs = data.storage.data() + offset;
  for (int i = 0; i < n * d; ++i) xs[i] = g(rng);
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int j = 0; j < d; ++j) s += xs[j * n + i] * xs[j * n + i];
    xs[n * d + i] = s;
    xs[n * d + n + i] = 1e3 * g(rng);  // large weights of both signs, as fitted GPs have
  }
  return data;
}

// The sums written out, one point at a time.
void Reference(const Data& a, const double* q, double* sum, double* grad) {
  *sum = 0.0;
  for (int j = 0; j < a.d; ++j) grad[j] = 0.0;
  for (int i = 0; i < a.n; ++i) {
    double r2 = 0.0;
    for (int j = 0; j < a.d; ++j) r2 += std::pow(q[j] - a.xs()[j * a.n + i], 2);
    const double wk = a.w()[i] * std::exp(-0.5 * r2);
    *sum += wk;
    for (int j = 0; j < a.d; ++j) grad[j] += a.xs()[j * a.n + i] * wk;
  }
}

TEST(KernelSums, EveryVariantMatchesTheSumWrittenOutAndIgnoresAlignment) {
  std::vector<KernelSumsFn> variants = {&KernelSumsBaseline};
  if (KernelSums() != &KernelSumsBaseline) variants.push_back(KernelSums());
  for (int d : {1, 2, 4, 6, 7}) {
    for (int n : {1, 3, 4, 5, 103}) {
      const Data a = Make(n, d, 0, 11 * n + d), b = Make(n, d, 1, 11 * n + d);
      std::vector<double> q(d, 0.3), ga(d), gb(d), gr(d);
      double sr = 0.0;
      Reference(a, q.data(), &sr, gr.data());
      for (KernelSumsFn fn : variants) {
        double sa = 0.0, sb = 0.0, s_only = 0.0;
        fn(a.xs(), a.sq(), a.w(), n, d, q.data(), &sa, ga.data());
        fn(b.xs(), b.sq(), b.w(), n, d, q.data(), &sb, gb.data());
        fn(a.xs(), a.sq(), a.w(), n, d, q.data(), &s_only, nullptr);
        EXPECT_EQ(sa, sb) << "n " << n << " d " << d;  // 8 bytes apart: same bits
        EXPECT_EQ(ga, gb) << "n " << n << " d " << d;
        EXPECT_EQ(sa, s_only);
        double scale = 1e-12;
        for (int i = 0; i < n; ++i) scale += 1e-12 * std::abs(a.w()[i]);
        EXPECT_NEAR(sa, sr, scale) << "n " << n << " d " << d;
        for (int j = 0; j < d; ++j) EXPECT_NEAR(ga[j], gr[j], 10 * scale) << j;
      }
    }
  }
  std::printf("kernel sums variant on this CPU: %s\n", KernelSumsVariant());
}

}  // namespace
}  // namespace internal
}  // namespace nmpc
