#include "nmpc/model/integrator.h"

#include <cmath>

#include <gtest/gtest.h>

#include "nmpc/model/two_link_arm.h"

namespace nmpc {
namespace {

// Total energy of the arm, written out here from first principles (kinetic
// energy of each link's centre of mass and rotation, potential of the centres
// of mass), independent of the library's M(q) and G(q).
double ArmEnergy(const TwoLinkArmParameters& p, const double* x) {
  const double q1 = x[0], q2 = x[1], w1 = x[2], w2 = x[3];
  // Centre-of-mass velocities.
  const double v1x = -p.lc1 * std::sin(q1) * w1, v1y = p.lc1 * std::cos(q1) * w1;
  const double v2x = -p.l1 * std::sin(q1) * w1 - p.lc2 * std::sin(q1 + q2) * (w1 + w2);
  const double v2y = p.l1 * std::cos(q1) * w1 + p.lc2 * std::cos(q1 + q2) * (w1 + w2);
  const double kinetic = 0.5 * p.m1 * (v1x * v1x + v1y * v1y) + 0.5 * p.I1 * w1 * w1 +
                         0.5 * p.m2 * (v2x * v2x + v2y * v2y) +
                         0.5 * p.I2 * (w1 + w2) * (w1 + w2);
  const double potential = p.g * (p.m1 * p.lc1 * std::sin(q1) +
                                  p.m2 * (p.l1 * std::sin(q1) + p.lc2 * std::sin(q1 + q2)));
  return kinetic + potential;
}

TEST(Discretize, Rk4ConservesEnergyOfTheFrictionlessArm) {
  TwoLinkArmParameters p;
  p.b1 = p.b2 = 0.0;
  const TwoLinkArm arm(p);
  Discretization d;
  d.dt = 0.001;
  double x[4] = {M_PI / 4, 0.3, 0.5, -1.0}, next[4];
  const double tau[2] = {0.0, 0.0};
  const double e0 = ArmEnergy(p, x);
  double worst = 0.0;
  for (int k = 0; k < 10000; ++k) {  // 10 s
    ASSERT_TRUE(Discretize(arm, d, x, tau, next));
    std::copy(next, next + 4, x);
    worst = std::max(worst, std::abs(ArmEnergy(p, x) - e0));
  }
  EXPECT_LT(worst / std::abs(e0), 1e-6);
}

TEST(Discretize, FrictionDissipatesEnergy) {
  const TwoLinkArmParameters p;
  const TwoLinkArm arm(p);
  double x[4] = {M_PI / 4, 0.3, 0.5, -1.0}, next[4];
  const double tau[2] = {0.0, 0.0};
  const double e0 = ArmEnergy(p, x);
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(Discretize(arm, Discretization{}, x, tau, next));
    std::copy(next, next + 4, x);
  }
  EXPECT_LT(ArmEnergy(p, x), e0);
}

TEST(Discretize, EulerIsFirstOrderAndRk4FourthOrder) {
  const TwoLinkArm arm;
  const double x0[4] = {0.2, -0.4, 1.0, 0.5}, tau[2] = {3.0, -1.0};
  auto run = [&](IntegrationMethod m, int substeps, double* out) {
    Discretization d;
    d.dt = 0.1;
    d.substeps = substeps;
    d.method = m;
    ASSERT_TRUE(Discretize(arm, d, x0, tau, out));
  };
  double ref[4], a[4], b[4];
  run(IntegrationMethod::kRk4, 2000, ref);
  auto err = [&](const double* y) {
    double e = 0;
    for (int i = 0; i < 4; ++i) e = std::max(e, std::abs(y[i] - ref[i]));
    return e;
  };
  run(IntegrationMethod::kEuler, 50, a);
  run(IntegrationMethod::kEuler, 100, b);
  EXPECT_NEAR(err(a) / err(b), 2.0, 0.2);
  run(IntegrationMethod::kRk4, 10, a);
  run(IntegrationMethod::kRk4, 20, b);
  EXPECT_NEAR(err(a) / err(b), 16.0, 3.0);
}

TEST(Discretization, RejectsBadStepAndSubsteps) {
  std::string why;
  Discretization d;
  EXPECT_TRUE(d.IsValid(&why));
  d.dt = 0.0;
  EXPECT_FALSE(d.IsValid(&why));
  EXPECT_NE(why.find("dt"), std::string::npos);
  d.dt = NAN;
  EXPECT_FALSE(d.IsValid(&why));
  d.dt = 0.01;
  d.substeps = 0;
  EXPECT_FALSE(d.IsValid(&why));
  EXPECT_NE(why.find("substeps"), std::string::npos);
}

}  // namespace
}  // namespace nmpc
