#include "nmpc/check/jacobian_check.h"

#include <cmath>

#include <gtest/gtest.h>

namespace nmpc {
namespace {

TEST(CentralDifference, IsExactForQuadratics) {
  // f(x) = (x0^2 + 3 x1, x0 x1): Jacobian [[2 x0, 3], [x1, x0]].
  const VectorFunction f = [](const Eigen::VectorXd& x, Eigen::VectorXd* y) {
    *y = Eigen::Vector2d(x[0] * x[0] + 3 * x[1], x[0] * x[1]);
    return true;
  };
  Eigen::MatrixXd J;
  ASSERT_TRUE(CentralDifference(f, Eigen::Vector2d(1.5, -2.0), 2, &J));
  Eigen::Matrix2d expected;
  expected << 3.0, 3.0, -2.0, 1.5;
  EXPECT_LT((J - expected).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(CompareJacobians, ReportsTheWorstEntryWithTheAbsoluteFloor) {
  Eigen::Matrix2d a, b;
  a << 1.0, 100.0, 0.001, 5.0;
  b << 1.0, 101.0, 0.002, 5.0;
  const JacobianComparison c = CompareJacobians(a, b);
  EXPECT_DOUBLE_EQ(c.max_abs_err, 1.0);
  EXPECT_DOUBLE_EQ(c.max_rel_err, 1.0 / 101.0);  // 0.001 / max(1, 0.002) is smaller
  EXPECT_EQ(c.worst_row, 0);
  EXPECT_EQ(c.worst_col, 1);
}

TEST(CompareJacobians, NaNIsNeverAPass) {
  Eigen::Matrix2d a = Eigen::Matrix2d::Zero(), b = Eigen::Matrix2d::Zero();
  a(1, 0) = NAN;
  const JacobianComparison c = CompareJacobians(a, b);
  EXPECT_FALSE(c.max_rel_err <= 1.0);
}

}  // namespace
}  // namespace nmpc
