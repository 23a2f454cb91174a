#include "nmpc/model/two_link_arm.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <ceres/jet.h>
#include <gtest/gtest.h>

namespace nmpc {
namespace {

using Vec2 = Eigen::Vector2d;

TEST(TwoLinkArmParameters, DefaultsAreTableI) {
  const TwoLinkArmParameters p;
  EXPECT_EQ(p.m1, 2.75);
  EXPECT_EQ(p.m2, 2.75);
  EXPECT_EQ(p.l1, 0.4);
  EXPECT_EQ(p.lc2, 0.2);
  EXPECT_EQ(p.I1, 0.15);
  EXPECT_EQ(p.b2, 1.0);
  EXPECT_EQ(p.g, 9.81);
  EXPECT_TRUE(p.IsValid(nullptr));
}

TEST(TwoLinkArmParameters, ScaledMultipliesTenParametersButNotGravity) {
  const TwoLinkArmParameters p = TwoLinkArmParameters().Scaled(0.2);
  EXPECT_DOUBLE_EQ(p.m1, 2.75 * 1.2);
  EXPECT_DOUBLE_EQ(p.l2, 0.4 * 1.2);
  EXPECT_DOUBLE_EQ(p.lc1, 0.2 * 1.2);
  EXPECT_DOUBLE_EQ(p.I2, 0.15 * 1.2);
  EXPECT_DOUBLE_EQ(p.b1, 1.2);
  EXPECT_EQ(p.g, 9.81);
  EXPECT_THROW(TwoLinkArmParameters().Scaled(-1.0), std::invalid_argument);
  EXPECT_THROW(TwoLinkArmParameters().Scaled(NAN), std::invalid_argument);
}

TEST(TwoLinkArmParameters, InvalidFieldsAreNamed) {
  struct Case {
    double TwoLinkArmParameters::*field;
    double value;
    const char* name;
  };
  const Case cases[] = {{&TwoLinkArmParameters::m1, 0.0, "m1"},
                        {&TwoLinkArmParameters::m2, -1.0, "m2"},
                        {&TwoLinkArmParameters::I1, 0.0, "I1"},
                        {&TwoLinkArmParameters::I2, NAN, "I2"},
                        {&TwoLinkArmParameters::l1, -0.4, "l1"},
                        {&TwoLinkArmParameters::lc2, 0.0, "lc2"},
                        {&TwoLinkArmParameters::b1, -0.1, "b1"},
                        {&TwoLinkArmParameters::g, INFINITY, "g"}};
  for (const Case& c : cases) {
    TwoLinkArmParameters p;
    p.*c.field = c.value;
    std::string why;
    EXPECT_FALSE(p.IsValid(&why)) << c.name;
    EXPECT_EQ(why.rfind(c.name, 0), 0u) << why;
    try {
      TwoLinkArm arm(p);
      ADD_FAILURE() << "constructor accepted " << c.name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.name), std::string::npos);
    }
  }
}

TEST(TwoLinkArm, MassMatrixIsSymmetricPositiveDefinite) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (double delta : {0.0, 0.3}) {
    const TwoLinkArm arm(TwoLinkArmParameters().Scaled(delta));
    for (int i = 0; i < 500; ++i) {
      const Vec2 q(angle(rng), angle(rng));
      const Eigen::Matrix2d M = arm.MassMatrix(q);
      EXPECT_EQ(M(0, 1), M(1, 0));
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(M);
      EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    }
  }
}

TEST(TwoLinkArm, TermsMatchHandCalculationAtOnePoint) {
  // q = (0, pi/2), dq = (1, 2): cos q2 = 0, sin q2 = 1, cos(q1+q2) = 0.
  const TwoLinkArm arm;
  const Vec2 q(0.0, M_PI / 2), dq(1.0, 2.0);
  const Eigen::Matrix2d M = arm.MassMatrix(q);
  // m1 lc1^2 + I1 + m2 (l1^2 + lc2^2) + I2 = 0.11 + 0.15 + 2.75*0.2 + 0.15
  EXPECT_NEAR(M(0, 0), 0.11 + 0.15 + 0.55 + 0.15, 1e-12);
  EXPECT_NEAR(M(0, 1), 0.11 + 0.15, 1e-12);
  EXPECT_NEAR(M(1, 1), 0.11 + 0.15, 1e-12);
  const double a = 2.75 * 0.4 * 0.2;  // m2 l1 lc2
  const Vec2 C = arm.Coriolis(q, dq);
  EXPECT_NEAR(C(0), -a * (2 * 1 * 2 + 4), 1e-12);
  EXPECT_NEAR(C(1), a * 1, 1e-12);
  const Vec2 G = arm.Gravity(q);
  EXPECT_NEAR(G(0), (2.75 * 0.2 + 2.75 * 0.4) * 9.81, 1e-12);
  EXPECT_NEAR(G(1), 0.0, 1e-12);
  EXPECT_EQ(arm.Friction(dq), dq);
}

TEST(TwoLinkArm, ForwardAndInverseDynamicsInvertEachOther) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  const TwoLinkArm arm(TwoLinkArmParameters().Scaled(0.1));
  for (int i = 0; i < 200; ++i) {
    const Vec2 q(u(rng), u(rng)), dq(u(rng), u(rng)), v(u(rng), u(rng));
    const Vec2 tau = TorqueFromAcceleration(arm, q, dq, v);
    Vec2 ddq;
    ASSERT_TRUE(AccelerationFromTorque(arm, q, dq, tau, &ddq));
    EXPECT_LT((ddq - v).norm(), 1e-10 * (1.0 + v.norm()));
  }
}

TEST(TwoLinkArm, JetAndDoubleAgreeExactlyInValues) {
  using Jet = ceres::Jet<double, 6>;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  const TwoLinkArm arm;
  for (int i = 0; i < 100; ++i) {
    double x[4], tau[2], xdot[4];
    Jet xj[4], tj[2], xdotj[4];
    for (int k = 0; k < 4; ++k) xj[k] = Jet(x[k] = u(rng), k);
    for (int k = 0; k < 2; ++k) tj[k] = Jet(tau[k] = 4 * u(rng), 4 + k);
    ASSERT_TRUE(arm(x, tau, xdot));
    ASSERT_TRUE(arm(xj, tj, xdotj));
    for (int k = 0; k < 4; ++k) EXPECT_EQ(xdot[k], xdotj[k].a);
  }
}

}  // namespace
}  // namespace nmpc
