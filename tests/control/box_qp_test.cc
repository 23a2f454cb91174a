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
  ASSERT_TRUE(qp.Solve(H, g, Eigen::VectorXd::Constant(6, -1e6), Eigen::VectorXd::Constant(6, 1e6), &d));
  EXPECT_LT((d - H.llt().solve(-g)).norm(), 1e-10);
}

TEST(BoxQp, ActiveBoundsSatisfyKkt) {
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  BoxQp qp(20);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::MatrixXd A(20, 20);
    for (int i = 0; i < 400; ++i) A(i) = n(rng);
    const Eigen::MatrixXd H = A * A.transpose() + 0.1 * Eigen::MatrixXd::Identity(20, 20);
    Eigen::VectorXd g(20);
    for (int i = 0; i < 20; ++i) g[i] = 5.0 * n(rng);
    const Eigen::VectorXd lo = Eigen::VectorXd::Constant(20, -0.3), hi = Eigen::VectorXd::Constant(20, 0.5);
    Eigen::VectorXd d = Eigen::VectorXd::Zero(20);
    ASSERT_TRUE(qp.Solve(H, g, lo, hi, &d));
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

}  // namespace
}  // namespace nmpc
