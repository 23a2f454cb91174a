#include "nmpc/control/box_qp.h"

#include <random>

#include <gtest/gtest.h>

namespace nmpc {
namespace {

TEST(BoxQp, InactiveBoundsGiveTheNewtonStep) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd A(6, 6);
  for (int i = 0; i < 36; ++i) A(i) = n(rng);
  const Eigen::MatrixXd H = A * A.transpose() + Eigen::MatrixXd::Identity(6, 6);
  Eigen::VectorXd g(6);
  for (int i = 0; i < 6; ++i) g[i] = n(rng);
  BoxQp qp(6);
  Eigen::VectorXd d = Eigen::VectorXd::Zero(6);
  ASSERT_EQ(qp.Solve(H, g, Eigen::VectorXd::Constant(6, -1e6), Eigen::VectorXd::Constant(6, 1e6), &d),
            BoxQp::Result::kConverged);
  EXPECT_LT((d - H.llt().solve(-g)).norm(), 1e-10);
}

// A random 20-variable QP whose box [-0.3, 0.5] binds: H = A A' + 0.1 I, g ~ 5 N(0, 1).
struct RandomQp {
  Eigen::MatrixXd H;
  Eigen::VectorXd g, lo, hi;
};
RandomQp MakeRandomQp(std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd A(20, 20);
  for (int i = 0; i < 400; ++i) A(i) = n(*rng);
  RandomQp qp;
  qp.H = A * A.transpose() + 0.1 * Eigen::MatrixXd::Identity(20, 20);
  qp.g.resize(20);
  for (int i = 0; i < 20; ++i) qp.g[i] = 5.0 * n(*rng);
  qp.lo = Eigen::VectorXd::Constant(20, -0.3);
  qp.hi = Eigen::VectorXd::Constant(20, 0.5);
  return qp;
}

TEST(BoxQp, ActiveBoundsSatisfyKkt) {
  std::mt19937 rng(2);
  BoxQp qp(20);
  for (int trial = 0; trial < 50; ++trial) {
    const RandomQp r = MakeRandomQp(&rng);
    const Eigen::MatrixXd& H = r.H;
    const Eigen::VectorXd &g = r.g, &lo = r.lo, &hi = r.hi;
    Eigen::VectorXd d = Eigen::VectorXd::Zero(20);
    ASSERT_EQ(qp.Solve(H, g, lo, hi, &d), BoxQp::Result::kConverged);
    const Eigen::VectorXd grad = H * d + g;
    int active = 0;
    for (int i = 0; i < 20; ++i) {
      ASSERT_GE(d[i], lo[i]);
      ASSERT_LE(d[i], hi[i]);
      if (d[i] == lo[i]) {
        EXPECT_GE(grad[i], -1e-9) << trial << " " << i;
        ++active;
      } else if (d[i] == hi[i]) {
        EXPECT_LE(grad[i], 1e-9) << trial << " " << i;
        ++active;
      } else {
        EXPECT_NEAR(grad[i], 0.0, 1e-9) << trial << " " << i;
      }
    }
    EXPECT_GT(active, 0);
  }
}

// A cap too small for the active set to settle is reported, with a feasible
// iterate no worse than the start; the same problem converges uncapped.
TEST(BoxQp, ReportsItsIterationCap) {
  std::mt19937 rng(3);
  const RandomQp r = MakeRandomQp(&rng);
  const Eigen::MatrixXd& H = r.H;
  const Eigen::VectorXd &g = r.g, &lo = r.lo, &hi = r.hi;
  const auto value = [&](const Eigen::VectorXd& d) { return 0.5 * d.dot(H * d) + g.dot(d); };
  BoxQp full(20);
  Eigen::VectorXd best = Eigen::VectorXd::Zero(20);
  ASSERT_EQ(full.Solve(H, g, lo, hi, &best), BoxQp::Result::kConverged);
  ASSERT_GT(full.iterations(), 2);  // the problem needs more than the cap below
  BoxQp capped(20, 1);
  Eigen::VectorXd d = Eigen::VectorXd::Zero(20);
  EXPECT_EQ(capped.Solve(H, g, lo, hi, &d), BoxQp::Result::kMaxIterations);
  EXPECT_EQ(capped.iterations(), 1);
  EXPECT_TRUE((d.array() >= lo.array()).all() && (d.array() <= hi.array()).all());
  EXPECT_LE(value(d), value(Eigen::VectorXd::Zero(20)));
  EXPECT_GT(value(d), value(best) + 1e-6);  // not the solution
}

TEST(BoxQp, ReportsAnIndefiniteHessian) {
  Eigen::MatrixXd H(2, 2);
  H << 1.0, 0.0, 0.0, -1.0;
  Eigen::VectorXd d = Eigen::VectorXd::Zero(2);
  BoxQp qp(2);
  EXPECT_EQ(qp.Solve(H, Eigen::VectorXd::Ones(2), Eigen::VectorXd::Constant(2, -1.0),
                     Eigen::VectorXd::Constant(2, 1.0), &d),
            BoxQp::Result::kNotPositiveDefinite);
}

}  // namespace
}  // namespace nmpc
