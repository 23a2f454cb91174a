#include "nmpc/control/tracking_residual.h"

#include <cmath>

#include <gtest/gtest.h>

#include "nmpc/check/jacobian_check.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

struct Problem {
  TrackingResidual<TwoLinkArm> residual{TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)), 10,
                                        Discretization{}, GaussNewtonNmpcOptions{}.weights};
  Eigen::Vector4d x{0.5, -0.2, 0.7, -1.1};
  Eigen::Vector2d zeta{0.3, -0.1};
  ReferencePreview<TwoLinkArm> preview;
  Eigen::VectorXd U = Eigen::VectorXd(20);

  Problem() {
    const SinusoidReference<TwoLinkArm> ref = PaperReference();
    for (int j = 0; j <= 10; ++j) preview.push_back(ref.Sample(1.0 + 0.01 * j));
    for (int i = 0; i < 20; ++i) U[i] = 10.0 * std::sin(0.7 * i) + (i % 2 ? 2.0 : 15.0);
  }
};

TEST(TrackingResidual, InitialValueSensitivityMatchesCentralDifferences) {
  Problem p;
  Eigen::VectorXd r(80);
  Eigen::MatrixXd J(80, 20);
  TrackingResidual<TwoLinkArm>::StateJacobian Jx(80, 4);
  ASSERT_TRUE(p.residual.Evaluate(p.x, p.zeta, p.preview, p.U, &r, &J, &Jx));
  const VectorFunction f = [&](const Eigen::VectorXd& x, Eigen::VectorXd* out) {
    out->resize(80);
    return p.residual.Evaluate(Eigen::Vector4d(x), p.zeta, p.preview, p.U, out, nullptr);
  };
  Eigen::MatrixXd fd;
  ASSERT_TRUE(CentralDifference(f, Eigen::VectorXd(p.x), 80, &fd));
  const JacobianComparison c = CompareJacobians(Jx, fd);
  EXPECT_LT(c.max_rel_err, 1e-6) << "worst (" << c.worst_row << ", " << c.worst_col << ")";
  // The input rows do not depend on x; the first stage's do.
  EXPECT_EQ(Jx.bottomRows(20).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(Jx.topRows(6).cwiseAbs().maxCoeff(), 1.0);
}

TEST(TrackingResidual, StructuredNormalEquationsEqualTheDenseProducts) {
  Problem p;
  Eigen::VectorXd r(80), g(20);
  Eigen::MatrixXd J(80, 20), H(20, 20);
  TrackingResidual<TwoLinkArm>::StateJacobian Jx(80, 4);
  TrackingResidual<TwoLinkArm>::InitialValueGain K(20, 4);
  // Stale values in the outputs must not leak into the results.
  J.setConstant(7.0);
  H.setConstant(-3.0);
  ASSERT_TRUE(p.residual.Evaluate(p.x, p.zeta, p.preview, p.U, &r, &J, &Jx));
  EXPECT_EQ(J.block(0, 2, 6, 18).cwiseAbs().maxCoeff(), 0.0);  // causality
  p.residual.NormalEquations(J, r, &H, &g);
  p.residual.CrossTerm(J, Jx, &K);
  const Eigen::MatrixXd H_dense = J.transpose() * J;
  const Eigen::VectorXd g_dense = J.transpose() * r;
  const Eigen::MatrixXd K_dense = J.transpose() * Jx;
  EXPECT_LT((H - H_dense).cwiseAbs().maxCoeff(), 1e-12 * H_dense.cwiseAbs().maxCoeff());
  EXPECT_LT((g - g_dense).cwiseAbs().maxCoeff(), 1e-12 * g_dense.cwiseAbs().maxCoeff());
  EXPECT_LT((K - K_dense).cwiseAbs().maxCoeff(), 1e-12 * K_dense.cwiseAbs().maxCoeff());
  EXPECT_EQ(H, H.transpose());
  // The gradient alone gives the same g.
  Eigen::VectorXd g_only(20);
  p.residual.NormalEquations(J, r, nullptr, &g_only);
  EXPECT_EQ(g_only, g);
}

}  // namespace
}  // namespace nmpc
