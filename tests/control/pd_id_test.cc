#include "nmpc/control/pd_id.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "nmpc/sim/closed_loop.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

// The paper scenario with PD-ID and a perfect model, written out with plain
// doubles and no toolkit code: arm terms from SCENARIO.md, RK4 with 10
// substeps of 1 ms, v = Kp e + Kd de + ddq_ref, tau = M v + C + G + F.
struct PlainArm {
  double m1 = 2.75, m2 = 2.75, l1 = 0.4, lc1 = 0.2, lc2 = 0.2, I1 = 0.15, I2 = 0.15,
         b1 = 1, b2 = 1, g = 9.81;
  void Terms(const double* x, double M[2][2], double h[2]) const {
    const double c2 = std::cos(x[1]), s2 = std::sin(x[1]);
    M[0][0] = m1 * lc1 * lc1 + I1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c2) + I2;
    M[0][1] = M[1][0] = m2 * (lc2 * lc2 + l1 * lc2 * c2) + I2;
    M[1][1] = m2 * lc2 * lc2 + I2;
    const double a = m2 * l1 * lc2 * s2;
    const double g12 = m2 * lc2 * g * std::cos(x[0] + x[1]);
    h[0] = -a * (2 * x[2] * x[3] + x[3] * x[3]) + (m1 * lc1 + m2 * l1) * g * std::cos(x[0]) +
           g12 + b1 * x[2];
    h[1] = a * x[2] * x[2] + g12 + b2 * x[3];
  }
  void Deriv(const double* x, const double* tau, double* xd) const {
    double M[2][2], h[2];
    Terms(x, M, h);
    const double r0 = tau[0] - h[0], r1 = tau[1] - h[1];
    const double det = M[0][0] * M[1][1] - M[0][1] * M[1][0];
    xd[0] = x[2];
    xd[1] = x[3];
    xd[2] = (M[1][1] * r0 - M[0][1] * r1) / det;
    xd[3] = (M[0][0] * r1 - M[1][0] * r0) / det;
  }
};

double PlainPdIdRmse(int joint) {
  const PlainArm arm;
  double x[4] = {M_PI / 4, 0, 0, 0};
  const double kp = 9.0, kd = 6.0, dt = 0.01, h = 0.001;
  double sum[2] = {0, 0};
  for (int k = 0; k < 1000; ++k) {
    const double t = k * dt;
    const double a[2] = {M_PI / 3, M_PI / 6};
    double v[2], e[2];
    for (int i = 0; i < 2; ++i) {
      e[i] = a[i] * std::sin(t) - x[i];
      const double de = a[i] * std::cos(t) - x[2 + i];
      v[i] = kp * e[i] + kd * de - a[i] * std::sin(t);
      sum[i] += e[i] * e[i];
    }
    double M[2][2], hh[2];
    arm.Terms(x, M, hh);
    const double tau[2] = {M[0][0] * v[0] + M[0][1] * v[1] + hh[0],
                           M[1][0] * v[0] + M[1][1] * v[1] + hh[1]};
    for (int s = 0; s < 10; ++s) {
      double k1[4], k2[4], k3[4], k4[4], y[4];
      arm.Deriv(x, tau, k1);
      for (int i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k1[i];
      arm.Deriv(y, tau, k2);
      for (int i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k2[i];
      arm.Deriv(y, tau, k3);
      for (int i = 0; i < 4; ++i) y[i] = x[i] + h * k3[i];
      arm.Deriv(y, tau, k4);
      for (int i = 0; i < 4; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
  }
  return std::sqrt(sum[joint] / 1000);
}

TEST(PdId, PaperScenarioRmseMatchesAnIndependentImplementation) {
  PdId<TwoLinkArm> pd(TwoLinkArm(), PdIdOptions{});
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), PaperLoopOptions());
  const auto& run = loop.Run(&pd);
  EXPECT_NEAR(run.rmse[0], PlainPdIdRmse(0), 1e-9);
  EXPECT_NEAR(run.rmse[1], PlainPdIdRmse(1), 1e-9);
  EXPECT_EQ(run.failures, 0);
}

TEST(PdId, PerfectModelGivesCriticallyDampedErrorDynamics) {
  // With an exact model the arm's acceleration is v, so dde = -Kp e - Kd de.
  // Reference at rest at 0, arm at rest at q: ddq = v = -Kp q.
  const TwoLinkArm arm;
  PdId<TwoLinkArm> pd(arm, PdIdOptions{});
  Eigen::Vector4d x(0.3, -0.2, 0.0, 0.0);
  ReferencePreview<TwoLinkArm> preview(1);
  preview[0].q.setZero();
  preview[0].dq.setZero();
  preview[0].ddq.setZero();
  Eigen::Vector2d tau;
  ASSERT_EQ(pd.Step(x, preview, &tau).status, Status::kSuccess);
  Eigen::Vector2d ddq;
  const Eigen::Vector2d q = x.head<2>(), dq = x.tail<2>();
  ASSERT_TRUE(AccelerationFromTorque(arm, q, dq, tau, &ddq));
  EXPECT_NEAR(ddq[0], -9.0 * 0.3, 1e-12);
  EXPECT_NEAR(ddq[1], -9.0 * -0.2, 1e-12);
}

TEST(PdId, NonFiniteInputGivesStatusAndAFiniteTorque) {
  PdId<TwoLinkArm> pd(TwoLinkArm(), PdIdOptions{});
  ReferencePreview<TwoLinkArm> preview(1);
  preview[0].q.setZero();
  preview[0].dq.setZero();
  preview[0].ddq.setZero();
  Eigen::Vector2d tau;
  Eigen::Vector4d x(NAN, 0, 0, 0);
  const StepSummary s = pd.Step(x, preview, &tau);
  EXPECT_EQ(s.status, Status::kInvalidInput);
  EXPECT_TRUE(tau.allFinite());
  // With a good previous command the fallback is that command.
  x << 0.1, 0.2, 0, 0;
  ASSERT_EQ(pd.Step(x, preview, &tau).status, Status::kSuccess);
  const Eigen::Vector2d good = tau;
  preview[0].q[1] = INFINITY;
  EXPECT_EQ(pd.Step(x, preview, &tau).status, Status::kInvalidInput);
  EXPECT_EQ(tau, good);
}

TEST(PdIdOptions, RejectsNonPositiveGains) {
  PdIdOptions o;
  o.natural_frequency = 0.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("natural_frequency"), std::string::npos);
  EXPECT_THROW(PdId<TwoLinkArm>(TwoLinkArm(), o), std::invalid_argument);
  o = PdIdOptions{};
  o.damping_ratio = NAN;
  EXPECT_FALSE(o.IsValid(&why));
}

}  // namespace
}  // namespace nmpc
