// SerialChain from a description written by hand (no URDF): a cart on a
// prismatic joint carrying a pole on a revolute one, against its equations of
// motion derived by Lagrange's method on paper; and the description's
// checks.
#include "nmpc/model/serial_chain.h"

#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Geometry>
#include <ceres/jet.h>
#include <gtest/gtest.h>

namespace nmpc {
namespace {

constexpr double kCart = 1.0, kPole = 0.1, kLength = 0.5, kPoleInertia = 0.004, kG = 9.81;

// Cart along base x; pole about the cart's y axis, hanging down (-z) at
// theta = 0, its point of mass kLength from the pivot.
SerialChainDescription CartPole() {
  SerialChainDescription d;
  ChainJoint cart;
  cart.name = "cart";
  cart.type = ChainJoint::Type::kPrismatic;
  cart.axis = Eigen::Vector3d::UnitX();
  cart.mass = kCart;
  cart.inertia = 0.01 * Eigen::Matrix3d::Identity();
  cart.damping = 0.3;
  ChainJoint pole;
  pole.name = "pole";
  pole.axis = Eigen::Vector3d::UnitY();
  pole.translation = Eigen::Vector3d(0.0, 0.0, 0.05);  // pivot above the cart's origin
  pole.mass = kPole;
  pole.com = Eigen::Vector3d(0.0, 0.0, -kLength);
  pole.inertia = Eigen::Vector3d(kPoleInertia, kPoleInertia, 1e-5).asDiagonal();
  pole.damping = 0.02;
  pole.armature = 0.001;
  d.joints = {cart, pole};
  d.gravity = Eigen::Vector3d(0.0, 0.0, -kG);
  return d;
}

// Lagrange, with p = (x - l sin th, -l cos th) the pole's centre of mass:
//   M = [[mc + mp, -mp l cos th], [-mp l cos th, mp l^2 + I + armature]]
//   C = (mp l sin th dth^2, 0),  G = (0, mp g l sin th),  F = (b1 dx, b2 dth)
struct PaperCartPole {
  Eigen::Matrix2d M(double th) const {
    Eigen::Matrix2d m;
    m << kCart + kPole, -kPole * kLength * std::cos(th), -kPole * kLength * std::cos(th),
        kPole * kLength * kLength + kPoleInertia + 0.001;
    return m;
  }
  Eigen::Vector2d C(double th, double dth) const {
    return {kPole * kLength * std::sin(th) * dth * dth, 0.0};
  }
  Eigen::Vector2d G(double th) const { return {0.0, kPole * kG * kLength * std::sin(th)}; }
};

TEST(SerialChain, PrismaticAndRevoluteJointsGiveTheCartPolesLagrangian) {
  const SerialChain<2> chain(CartPole());
  const PaperCartPole paper;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector2d q(u(rng), u(rng)), dq(u(rng), u(rng)), ddq(u(rng), u(rng));
    const double th = q(1);
    EXPECT_LT((chain.MassMatrix<double>(q) - paper.M(th)).norm(), 1e-13);
    EXPECT_LT((chain.Coriolis<double>(q, dq) - paper.C(th, dq(1))).norm(), 1e-13);
    EXPECT_LT((chain.Gravity<double>(q) - paper.G(th)).norm(), 1e-13);
    EXPECT_LT((chain.Friction<double>(dq) - Eigen::Vector2d(0.3 * dq(0), 0.02 * dq(1))).norm(),
              1e-15);
    const Eigen::Vector2d tau = paper.M(th) * ddq + paper.C(th, dq(1)) + paper.G(th) +
                                Eigen::Vector2d(0.3 * dq(0), 0.02 * dq(1));
    EXPECT_LT((chain.InverseDynamics<double>(q, dq, ddq) - tau).norm(), 1e-12);
    // Forward dynamics inverts it.
    const Eigen::Vector4d x(q(0), q(1), dq(0), dq(1));
    Eigen::Vector4d xdot;
    ASSERT_TRUE(chain(x.data(), tau.data(), xdot.data()));
    EXPECT_LT((xdot.tail<2>() - ddq).norm(), 1e-11);
    EXPECT_EQ(xdot.head<2>(), dq);
  }
}

TEST(SerialChain, TipPoseAndPotentialEnergyFollowTheGeometry) {
  SerialChainDescription d = CartPole();
  d.tip_translation = Eigen::Vector3d(0.0, 0.0, -2.0 * kLength);
  const SerialChain<2> chain(d);
  const Eigen::Vector2d q(0.3, 0.7);
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  chain.TipPose<double>(q, &R, &p);
  const double l = 2.0 * kLength;
  EXPECT_LT((p - Eigen::Vector3d(0.3 - l * std::sin(0.7), 0.0, 0.05 - l * std::cos(0.7))).norm(),
            1e-15);
  EXPECT_LT((R - Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix()).norm(),
            1e-15);
  // Only the pole rises: V = mp g (0.05 - l cos th) (the cart stays at z = 0).
  EXPECT_NEAR(chain.PotentialEnergy<double>(q), kPole * kG * (0.05 - kLength * std::cos(0.7)),
              1e-15);
}

TEST(SerialChain, CoulombFrictionIsASmoothedSign) {
  SerialChainDescription d = CartPole();
  d.joints[1].friction = 0.2;
  d.friction_velocity = 0.05;
  const SerialChain<2> chain(d);
  EXPECT_NEAR(chain.Friction<double>(Eigen::Vector2d(0.0, 1.0))(1), 0.02 + 0.2 * std::tanh(20.0),
              1e-15);
  EXPECT_NEAR(chain.Friction<double>(Eigen::Vector2d(0.0, -0.05))(1),
              -0.001 - 0.2 * std::tanh(1.0), 1e-15);
}

TEST(SerialChain, JetValuesEqualDoubles) {
  const SerialChain<2> chain(CartPole());
  using Jet = ceres::Jet<double, 6>;
  const double x[] = {0.2, -1.1, 0.4, 2.0}, u[] = {1.5, -0.3};
  Jet xj[4], uj[2], fj[4];
  for (int i = 0; i < 4; ++i) xj[i] = Jet(x[i], i);
  for (int i = 0; i < 2; ++i) uj[i] = Jet(u[i], 4 + i);
  double f[4];
  ASSERT_TRUE(chain(x, u, f));
  ASSERT_TRUE(chain(xj, uj, fj));
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(fj[i].a, f[i]);
}

// A Jet of one derivative (a directional derivative, as a user's check
// might seed it) compiles and gives the central difference along that
// direction.
TEST(SerialChain, OneDerivativeJetIsTheDirectionalDerivative) {
  const SerialChain<2> chain(CartPole());
  using Jet = ceres::Jet<double, 1>;
  const double x[] = {0.2, -1.1, 0.4, 2.0}, u[] = {1.5, -0.3};
  const double dx[] = {0.3, -0.7, 0.2, 0.5}, du[] = {-0.4, 0.9};
  Jet xj[4], uj[2], fj[4];
  for (int i = 0; i < 4; ++i) xj[i] = Jet(x[i]), xj[i].v[0] = dx[i];
  for (int i = 0; i < 2; ++i) uj[i] = Jet(u[i]), uj[i].v[0] = du[i];
  ASSERT_TRUE(chain(xj, uj, fj));
  const double h = 1e-6;
  double xp[4], xm[4], up[2], um[2], fp[4], fm[4];
  for (int i = 0; i < 4; ++i) xp[i] = x[i] + h * dx[i], xm[i] = x[i] - h * dx[i];
  for (int i = 0; i < 2; ++i) up[i] = u[i] + h * du[i], um[i] = u[i] - h * du[i];
  ASSERT_TRUE(chain(xp, up, fp));
  ASSERT_TRUE(chain(xm, um, fm));
  for (int i = 0; i < 4; ++i) {
    const double fd = (fp[i] - fm[i]) / (2.0 * h);
    EXPECT_NEAR(fj[i].v[0], fd, 1e-6 * (1.0 + std::abs(fd))) << "row " << i;
  }
  EXPECT_GT(std::abs(fj[3].v[0]), 1e-3);  // a direction that moves the pole
}

TEST(SerialChainDescription, BadValuesAreRefusedNamingTheJoint) {
  struct Case {
    void (*edit)(SerialChainDescription*);
    const char* message;
  };
  const Case cases[] = {
      {[](SerialChainDescription* d) { d->joints[1].mass = -1.0; }, "joint 2 ('pole') mass"},
      {[](SerialChainDescription* d) { d->joints[1].inertia(0, 0) = -0.1; },
       "'pole') inertia is not positive definite"},
      {[](SerialChainDescription* d) {
         d->joints[1].inertia = Eigen::Vector3d(0.001, 0.001, 0.01).asDiagonal();
       },
       "triangle inequality"},
      {[](SerialChainDescription* d) { d->joints[0].axis.setZero(); }, "'cart') axis is zero"},
      {[](SerialChainDescription* d) { d->joints[0].translation(2) = NAN; }, "not finite"},
      {[](SerialChainDescription* d) { d->joints[1].rotation(0, 1) = 0.5; }, "not a rotation"},
      {[](SerialChainDescription* d) { d->joints[0].damping = -0.1; }, "'cart') damping"},
      {[](SerialChainDescription* d) {
         d->joints[1].lower = 1.0;
         d->joints[1].upper = -1.0;
       },
       "lower > upper"},
      {[](SerialChainDescription* d) { d->joints[1].effort = 0.0; }, "effort limit"},
      {[](SerialChainDescription* d) { d->friction_velocity = 0.0; }, "friction_velocity"},
      {[](SerialChainDescription* d) { d->joints.clear(); }, "no moving joint"},
  };
  for (const Case& c : cases) {
    SerialChainDescription d = CartPole();
    c.edit(&d);
    std::string why;
    EXPECT_FALSE(d.IsValid(&why)) << c.message;
    EXPECT_NE(why.find(c.message), std::string::npos) << why;
  }
  // A joint that moves nothing: M(0) singular, refused at construction.
  SerialChainDescription d = CartPole();
  d.joints[1].mass = 0.0;
  d.joints[1].com.setZero();
  d.joints[1].inertia.setZero();
  d.joints[1].armature = 0.0;
  EXPECT_TRUE(d.IsValid(nullptr));
  EXPECT_THROW(SerialChain<2>{d}, std::invalid_argument);
  EXPECT_THROW(SerialChain<3>{CartPole()}, std::invalid_argument);
}

TEST(SerialChainDescription, ScaledChangesTheDynamicsNotTheGeometry) {
  const SerialChainDescription d = CartPole().Scaled(0.1);
  EXPECT_DOUBLE_EQ(d.joints[1].mass, 1.1 * kPole);
  EXPECT_DOUBLE_EQ(d.joints[1].com(2), -1.1 * kLength);
  EXPECT_DOUBLE_EQ(d.joints[1].inertia(0, 0), 1.1 * kPoleInertia);
  EXPECT_DOUBLE_EQ(d.joints[0].damping, 1.1 * 0.3);
  EXPECT_DOUBLE_EQ(d.joints[1].armature, 1.1 * 0.001);
  EXPECT_EQ(d.joints[1].translation, CartPole().joints[1].translation);
  EXPECT_THROW(CartPole().Scaled(-1.0), std::invalid_argument);
}

// The forward dynamics' own Cholesky factorisation against Eigen's LLT on
// random symmetric positive definite matrices, and its refusals.
TEST(SmallCholesky, SolvesAsEigensLltAndRefusesWhatIsNotPositiveDefinite) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::Matrix<double, 5, 5> A;
    for (int i = 0; i < 25; ++i) A(i) = uniform(rng);
    const Eigen::Matrix<double, 5, 5> M =
        A * A.transpose() + 0.1 * Eigen::Matrix<double, 5, 5>::Identity();
    Eigen::Matrix<double, 5, 3, Eigen::RowMajor> B;
    for (int i = 0; i < 15; ++i) B(i) = uniform(rng);
    const Eigen::Matrix<double, 5, 3> expected = M.llt().solve(Eigen::Matrix<double, 5, 3>(B));
    internal::SmallCholesky<5> cholesky;
    ASSERT_TRUE(cholesky.Factor(M));
    cholesky.SolveInPlace(&B);
    EXPECT_LT((B - expected).norm(), 1e-10 * expected.norm());
    Eigen::Matrix<double, 5, 1> v = expected.col(0);
    cholesky.SolveInPlace(&v);
    EXPECT_LT((M * v - expected.col(0)).norm(), 1e-10 * expected.col(0).norm());
  }
  internal::SmallCholesky<2> cholesky;
  Eigen::Matrix2d M;
  M << 1.0, 2.0, 2.0, 1.0;  // eigenvalues 3 and -1
  EXPECT_FALSE(cholesky.Factor(M));
  M << 1.0, 0.0, 0.0, 0.0;  // singular
  EXPECT_FALSE(cholesky.Factor(M));
  M << 1.0, std::nan(""), std::nan(""), 1.0;
  EXPECT_FALSE(cholesky.Factor(M));
  M << 1.0, 0.0, 0.0, std::numeric_limits<double>::infinity();
  EXPECT_FALSE(cholesky.Factor(M));
  M << 4.0, 2.0, 2.0, 5.0;
  EXPECT_TRUE(cholesky.Factor(M));
}

}  // namespace
}  // namespace nmpc
