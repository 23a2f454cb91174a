#include "nmpc/model/pendulum.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "nmpc/model/integrator.h"

namespace nmpc {
namespace {

TEST(Pendulum, HoldingTorqueKeepsItStill) {
  const Pendulum pendulum;
  const PendulumParameters& p = pendulum.parameters();
  const double q = 0.3;
  double x[2] = {q, 0.0}, next[2];
  const double tau[1] = {p.mass * p.g * p.length * std::cos(q)};
  ASSERT_TRUE(Discretize(pendulum, Discretization{}, x, tau, next));
  EXPECT_NEAR(next[0], q, 1e-15);
  EXPECT_NEAR(next[1], 0.0, 1e-15);
}

TEST(Pendulum, HangingPendulumOscillatesAtItsNaturalFrequency) {
  // Small oscillation about q = -pi/2 (hanging): omega^2 = m g l / (m l^2 + I).
  PendulumParameters p;
  p.damping = 0.0;
  const Pendulum pendulum(p);
  const double omega = std::sqrt(p.mass * p.g * p.length /
                                 (p.mass * p.length * p.length + p.inertia));
  const double period = 2 * M_PI / omega;
  Discretization d;
  d.dt = period / 2000;
  double x[2] = {-M_PI / 2 + 1e-4, 0.0}, next[2];
  const double tau[1] = {0.0};
  for (int k = 0; k < 2000; ++k) {
    ASSERT_TRUE(Discretize(pendulum, d, x, tau, next));
    x[0] = next[0];
    x[1] = next[1];
  }
  EXPECT_NEAR(x[0], -M_PI / 2 + 1e-4, 1e-9);
}

TEST(Pendulum, RejectsBadParameters) {
  PendulumParameters p;
  p.mass = -1.0;
  std::string why;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_NE(why.find("mass"), std::string::npos);
  EXPECT_THROW(Pendulum{p}, std::invalid_argument);
}

}  // namespace
}  // namespace nmpc
