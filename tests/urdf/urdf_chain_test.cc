// Serial chains read from the shipped URDF files, against references that do
// not use the recursions: the hand-derived TwoLinkArm, the mass matrix and
// gravity from a plain forward-kinematics loop over the file's joints (body
// Jacobians by finite differences), the Coriolis terms from the Christoffel
// symbols of M, energy conservation under RK4, and finite-difference
// Jacobians. Then the files the reader must refuse.
#include "nmpc/urdf/urdf_chain.h"

#include <cmath>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "nmpc/check/jacobian_check.h"
#include "nmpc/model/two_link_arm.h"

namespace nmpc {
namespace {

const std::string kDir = NMPC_URDF_DIR;

UrdfChainOptions Tip(const std::string& tip) {
  UrdfChainOptions o;
  o.tip = tip;
  return o;
}

const std::vector<double> kPandaArmature = {0.6057, 0.6057, 0.4625, 0.4625,
                                            0.2055, 0.2055, 0.2055};

SerialChain<7> Panda(bool damping = true) {
  UrdfChainOptions o = Tip("panda_link8");
  o.armature = kPandaArmature;
  SerialChainDescription d = ReadUrdfChain(kDir + "/panda.urdf", o).description;
  if (!damping) {
    for (ChainJoint& j : d.joints) j.damping = 0.0;
  }
  return SerialChain<7>(d);
}

Eigen::Matrix<double, 7, 1> ClassicPose() {
  Eigen::Matrix<double, 7, 1> q;
  q << 0.0, -M_PI / 4, 0.0, -3 * M_PI / 4, 0.0, M_PI / 2, M_PI / 4;
  return q;
}

TEST(UrdfChain, TwoLinkFileEqualsTwoLinkArm) {
  const SerialChain<2> chain = LoadUrdfChain<2>(kDir + "/two_link_arm.urdf", Tip("tip"));
  const TwoLinkArm arm;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector2d q(u(rng), u(rng)), dq(u(rng), u(rng)), tau(u(rng), u(rng));
    EXPECT_LT((chain.MassMatrix<double>(q) - arm.MassMatrix<double>(q)).cwiseAbs().maxCoeff(),
              1e-12);
    EXPECT_LT((chain.Coriolis<double>(q, dq) - arm.Coriolis<double>(q, dq)).cwiseAbs().maxCoeff(),
              1e-12);
    EXPECT_LT((chain.Gravity<double>(q) - arm.Gravity<double>(q)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((chain.Friction<double>(dq) - arm.Friction<double>(dq)).cwiseAbs().maxCoeff(),
              1e-12);
    const Eigen::Vector4d x(q(0), q(1), dq(0), dq(1));
    Eigen::Vector4d a, b;
    ASSERT_TRUE(chain(x.data(), tau.data(), a.data()));
    ASSERT_TRUE(arm(x.data(), tau.data(), b.data()));
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
  }
  // And the Jets' derivatives, at one state.
  using Jet = ceres::Jet<double, 6>;
  const double x[] = {0.4, -0.9, 1.3, -0.2}, t[] = {3.0, -1.0};
  Jet xj[4], tj[2], fa[4], fb[4];
  for (int i = 0; i < 4; ++i) xj[i] = Jet(x[i], i);
  for (int i = 0; i < 2; ++i) tj[i] = Jet(t[i], 4 + i);
  ASSERT_TRUE(chain(xj, tj, fa));
  ASSERT_TRUE(arm(xj, tj, fb));
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(fa[i].a, fb[i].a, 1e-12);
    EXPECT_LT((fa[i].v - fb[i].v).cwiseAbs().maxCoeff(), 1e-11) << i;
  }
  // The tip: the forward kinematics of the plane arm.
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  chain.TipPose<double>(Eigen::Vector2d(0.3, 0.5), &R, &p);
  EXPECT_NEAR(p(0), 0.4 * std::cos(0.3) + 0.4 * std::cos(0.8), 1e-15);
  EXPECT_NEAR(p(2), 0.4 * std::sin(0.3) + 0.4 * std::sin(0.8), 1e-15);
  EXPECT_NEAR(p(1), 0.0, 1e-15);
}

// The two-link arm with link 1 cut in two halves joined by a turned fixed
// joint, and a gripper on a prismatic joint off the path: the same dynamics,
// the gripper left out and said so.
TEST(UrdfChain, FixedLinksMergeAndBranchesAreLeftOut) {
  const std::string xml = R"(<robot name="split">
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="a"/>
    <axis xyz="0 -1 0"/><dynamics damping="1"/></joint>
  <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="1.375"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.06125" iyz="0" izz="0.06125"/></inertial></link>
  <joint name="cut" type="fixed"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0" rpy="0 0 1.5707963267948966"/></joint>
  <link name="b"><inertial><origin xyz="0 -0.1 0"/><mass value="1.375"/>
    <inertia ixx="0.06125" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.06125"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="a"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 -1 0"/><dynamics damping="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="2.75"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.15" iyz="0" izz="0.15"/></inertial></link>
  <joint name="grip" type="prismatic"><parent link="l2"/><child link="finger"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="finger"><inertial><mass value="5"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="nail_joint" type="fixed"><parent link="finger"/><child link="nail"/></joint>
  <link name="nail"/>
</robot>)";
  const UrdfChain read = ParseUrdfChain(xml, "split.urdf", Tip("l2"));
  ASSERT_EQ(read.left_out, (std::vector<std::string>{"finger", "nail"}));
  const SerialChain<2> chain(read.description);
  const TwoLinkArm arm;
  for (const Eigen::Vector2d q : {Eigen::Vector2d(0.3, -1.2), Eigen::Vector2d(2.0, 0.7)}) {
    const Eigen::Vector2d dq(0.5, -2.0);
    EXPECT_LT((chain.MassMatrix<double>(q) - arm.MassMatrix<double>(q)).norm(), 1e-12);
    EXPECT_LT((chain.Coriolis<double>(q, dq) - arm.Coriolis<double>(q, dq)).norm(), 1e-12);
    EXPECT_LT((chain.Gravity<double>(q) - arm.Gravity<double>(q)).norm(), 1e-12);
  }
}

TEST(UrdfChain, PandaLimitsComeFromTheFile) {
  const SerialChain<7> panda = Panda();
  Eigen::Matrix<double, 7, 1> effort, lower, upper;
  effort << 87, 87, 87, 87, 12, 12, 12;
  lower << -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973;
  upper << 2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973;
  EXPECT_EQ(panda.effort_limit(), effort);
  EXPECT_EQ(panda.lower(), lower);
  EXPECT_EQ(panda.upper(), upper);
  EXPECT_EQ(panda.velocity_limit()(0), 2.175);
  EXPECT_EQ(panda.velocity_limit()(6), 2.61);
  EXPECT_EQ(panda.description().joints[3].armature, 0.4625);
  EXPECT_EQ(panda.description().joints[3].damping, 0.1);
  // The flange in the classic pose, against the product of the published
  // joint transforms (../shared/robots/panda_parameters.md's table, typed in
  // here, not read from the file): Trans(xyz) RotX(roll) RotZ(q).
  const double xyz[8][3] = {{0, 0, 0.333}, {0, 0, 0},      {0, -0.316, 0}, {0.0825, 0, 0},
                            {-0.0825, 0.384, 0}, {0, 0, 0}, {0.088, 0, 0},  {0, 0, 0.107}};
  const double roll[8] = {0, -M_PI / 2, M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2, M_PI / 2, 0};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 8; ++i) {
    T = T * Eigen::Translation3d(xyz[i][0], xyz[i][1], xyz[i][2]) *
        Eigen::AngleAxisd(roll[i], Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(i < 7 ? ClassicPose()(i) : 0.0, Eigen::Vector3d::UnitZ());
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  panda.TipPose<double>(ClassicPose(), &R, &p);
  EXPECT_LT((p - T.translation()).norm(), 1e-12) << p.transpose();
  EXPECT_LT((R - T.rotation()).norm(), 1e-12);
}

// Forward kinematics straight from the description's URDF terms: each body
// frame is parent * origin * Rot(axis, q) (or * Trans(axis q)). Returns the
// centres of mass and the rotations of the bodies, and the tip.
struct Kinematics {
  std::vector<Eigen::Vector3d> com;
  std::vector<Eigen::Matrix3d> rotation;
  Eigen::Vector3d tip;
  Eigen::Matrix3d tip_rotation;
};
Kinematics PlainForwardKinematics(const SerialChainDescription& d, const Eigen::VectorXd& q) {
  Kinematics k;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < d.joints.size(); ++i) {
    const ChainJoint& j = d.joints[i];
    p += R * j.translation;
    R = R * j.rotation;
    if (j.type == ChainJoint::Type::kPrismatic) {
      p += R * j.axis.normalized() * q(i);
    } else {
      R = R * Eigen::AngleAxisd(q(i), j.axis.normalized()).toRotationMatrix();
    }
    k.com.push_back(p + R * j.com);
    k.rotation.push_back(R);
  }
  k.tip = p + R * d.tip_translation;
  k.tip_rotation = R * d.tip_rotation;
  return k;
}

// A chain that mixes the joint types: a prismatic joint on the base, a
// revolute one on it, a prismatic one on that moving body (Coriolis terms),
// a revolute one last; turned axes and origins, a rotated fixed link with
// mass in mid-path, a rotated tip, Coulomb friction.
const char* const kMixedChain = R"(<robot name="mixed"><link name="base"/>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/><axis xyz="1 1 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/><dynamics damping="0.5" friction="0.3"/></joint>
  <link name="a"><inertial><origin xyz="0.05 -0.02 0.1" rpy="0.1 0.2 0.3"/><mass value="2"/>
    <inertia ixx="0.03" ixy="0.001" ixz="0" iyy="0.02" iyz="0.002" izz="0.025"/></inertial></link>
  <joint name="turn" type="continuous"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.3 0" rpy="1.0 0 0.4"/><axis xyz="0 0.6 0.8"/><dynamics friction="0.2"/></joint>
  <link name="b"><inertial><origin xyz="0.2 0 0.05"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0.002" iyy="0.03" iyz="0" izz="0.03"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="b"/><child link="b2"/>
    <origin xyz="0.3 0.05 0" rpy="0.2 0.4 -0.3"/></joint>
  <link name="b2"><inertial><origin xyz="0.05 0 0.02" rpy="0 0.5 0"/><mass value="0.7"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.004"/></inertial></link>
  <joint name="slide2" type="prismatic"><parent link="b2"/><child link="c"/>
    <origin xyz="0.1 0 0" rpy="0 0.7 0"/><axis xyz="0 0 -1"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/></joint>
  <link name="c"><inertial><origin xyz="0 0.1 0.1"/><mass value="0.8"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
  <joint name="turn2" type="revolute"><parent link="c"/><child link="d"/>
    <origin xyz="0 0 0.2"/><axis xyz="-1 0 0"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <link name="d"><inertial><origin xyz="0 0.15 0"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial></link>
  <joint name="flange" type="fixed"><parent link="d"/><child link="tip"/>
    <origin xyz="0.05 0.3 -0.1" rpy="0.5 -0.4 1.2"/></joint>
  <link name="tip"/>
</robot>)";

SerialChain<4> Mixed(bool friction = true) {
  SerialChainDescription d = ParseUrdfChain(kMixedChain, "mixed.urdf", Tip("tip")).description;
  if (!friction) {
    for (ChainJoint& j : d.joints) j.damping = j.friction = 0.0;
  }
  return SerialChain<4>(d);
}

// M and G of the recursions against those of the plain kinematics (body
// Jacobians by central differences): M = sum m Jv'Jv + Jw' I Jw + armature,
// G = dV/dq with V = - sum m g . c. Also each column of M from the RNEA, and
// the tip pose.
template <int N>
void ExpectMassAndGravityOfPlainKinematics(const SerialChain<N>& chain,
                                           const Eigen::Matrix<double, N, 1>& centre) {
  using Vec = Eigen::Matrix<double, N, 1>;
  const SerialChainDescription& d = chain.description();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    Vec q = centre;
    for (int i = 0; i < N; ++i) q(i) += 0.5 * u(rng);
    const double h = 1e-6;
    std::vector<Eigen::Matrix<double, 3, N>> Jv(N), Jw(N);
    const Kinematics k0 = PlainForwardKinematics(d, q);
    Eigen::Matrix<double, N, 1> G;
    for (int c = 0; c < N; ++c) {
      Eigen::VectorXd qp = q, qm = q;
      qp(c) += h;
      qm(c) -= h;
      const Kinematics kp = PlainForwardKinematics(d, qp), km = PlainForwardKinematics(d, qm);
      double vp = 0.0, vm = 0.0;
      for (int b = 0; b < N; ++b) {
        Jv[b].col(c) = (kp.com[b] - km.com[b]) / (2 * h);
        const Eigen::Matrix3d W = (kp.rotation[b] - km.rotation[b]) / (2 * h) *
                                  k0.rotation[b].transpose();  // [w]x
        Jw[b].col(c) = Eigen::Vector3d(W(2, 1), W(0, 2), W(1, 0));
        vp -= d.joints[b].mass * d.gravity.dot(kp.com[b]);
        vm -= d.joints[b].mass * d.gravity.dot(km.com[b]);
      }
      G(c) = (vp - vm) / (2 * h);
    }
    Eigen::Matrix<double, N, N> M = Eigen::Matrix<double, N, N>::Zero();
    for (int b = 0; b < N; ++b) {
      const Eigen::Matrix3d I = k0.rotation[b] * d.joints[b].inertia * k0.rotation[b].transpose();
      M += d.joints[b].mass * Jv[b].transpose() * Jv[b] + Jw[b].transpose() * I * Jw[b];
      M(b, b) += d.joints[b].armature;
    }
    const Eigen::Matrix<double, N, N> crba = chain.template MassMatrix<double>(q);
    EXPECT_LT((crba - M).cwiseAbs().maxCoeff(), 1e-8) << "\n" << crba - M;
    for (int c = 0; c < N; ++c) {
      const Vec col = chain.template InverseDynamics<double>(q, Vec::Zero(), Vec::Unit(c)) -
                      chain.template Gravity<double>(q);
      EXPECT_LT((col - crba.col(c)).cwiseAbs().maxCoeff(), 1e-13);
    }
    EXPECT_LT((chain.template Gravity<double>(q) - G).cwiseAbs().maxCoeff(), 1e-7);
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    chain.template TipPose<double>(q, &R, &p);
    EXPECT_LT((p - k0.tip).norm(), 1e-14);
    EXPECT_LT((R - k0.tip_rotation).norm(), 1e-14);
  }
}

TEST(UrdfChain, MassMatrixAndGravityEqualThoseOfPlainKinematics) {
  ExpectMassAndGravityOfPlainKinematics(Panda(), ClassicPose());
  ExpectMassAndGravityOfPlainKinematics(Mixed(), Eigen::Vector4d(0.2, 0.5, -0.3, 1.0));
}

// C_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) dq_j dq_k, and RNEA = M ddq +
// C + G + F.
template <int N>
void ExpectCoriolisOfChristoffelSymbols(const SerialChain<N>& chain,
                                        const Eigen::Matrix<double, N, 1>& q) {
  using Vec = Eigen::Matrix<double, N, 1>;
  Vec dq, ddq;
  for (int i = 0; i < N; ++i) {
    dq(i) = 0.8 * std::sin(1.7 * i + 0.3) + 0.4;
    ddq(i) = 2.0 * std::cos(0.9 * i + 1.0);
  }
  std::array<Eigen::Matrix<double, N, N>, N> dM;
  const double h = 1e-5;
  for (int k = 0; k < N; ++k) {
    Vec qp = q, qm = q;
    qp(k) += h;
    qm(k) -= h;
    dM[k] = (chain.template MassMatrix<double>(qp) - chain.template MassMatrix<double>(qm)) /
            (2 * h);
  }
  Vec C = Vec::Zero();
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < N; ++j) {
      for (int k = 0; k < N; ++k) C(i) += (dM[k](i, j) - 0.5 * dM[i](j, k)) * dq(j) * dq(k);
    }
  }
  EXPECT_LT((chain.template Coriolis<double>(q, dq) - C).cwiseAbs().maxCoeff(), 1e-7)
      << (chain.template Coriolis<double>(q, dq) - C).transpose();
  const Vec tau = chain.template MassMatrix<double>(q) * ddq +
                  chain.template Coriolis<double>(q, dq) + chain.template Gravity<double>(q) +
                  chain.template Friction<double>(dq);
  EXPECT_LT((chain.template InverseDynamics<double>(q, dq, ddq) - tau).cwiseAbs().maxCoeff(),
            1e-12);
}

TEST(UrdfChain, CoriolisEqualsTheChristoffelSymbolsOfM) {
  using Vec7 = Eigen::Matrix<double, 7, 1>;
  ExpectCoriolisOfChristoffelSymbols(Panda(), Vec7(ClassicPose() + 0.3 * Vec7::Ones()));
  ExpectCoriolisOfChristoffelSymbols(Mixed(), Eigen::Vector4d(0.3, -0.7, 0.2, 1.1));
}

// Without damping, friction and torque the energy is conserved; RK4's drift
// falls with the 4th power of the step (a ratio of 16 per halving).
template <int N>
std::vector<double> EnergyDrift(const SerialChain<N>& chain,
                                const Eigen::Matrix<double, 2 * N, 1>& x0) {
  using VecX = Eigen::Matrix<double, 2 * N, 1>;
  using Vec = Eigen::Matrix<double, N, 1>;
  const Vec tau = Vec::Zero();
  const auto f = [&](const VecX& x) {
    VecX xdot;
    EXPECT_TRUE(chain(x.data(), tau.data(), xdot.data()));
    return xdot;
  };
  const auto energy = [&](const VecX& x) {
    const Vec q = x.template head<N>(), dq = x.template tail<N>();
    return chain.template KineticEnergy<double>(q, dq) +
           chain.template PotentialEnergy<double>(q);
  };
  std::vector<double> drift;
  for (int steps : {100, 200, 400}) {
    const double h = 1.0 / steps;
    VecX x = x0;
    for (int s = 0; s < steps; ++s) {
      const VecX k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2),
                 k4 = f(x + h * k3);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    drift.push_back(std::abs(energy(x) - energy(x0)));
  }
  EXPECT_GT(drift[0] / drift[1], 12.0);
  EXPECT_LT(drift[0] / drift[1], 20.0);
  EXPECT_GT(drift[1] / drift[2], 12.0);
  EXPECT_LT(drift[1] / drift[2], 20.0);
  return drift;
}

TEST(UrdfChain, EnergyIsConservedWithFourthOrderDrift) {
  Eigen::Matrix<double, 14, 1> x0;
  x0 << ClassicPose(), 1.0, -0.5, 0.8, 0.6, -1.2, 0.4, 1.5;
  const std::vector<double> panda = EnergyDrift(Panda(/*damping=*/false), x0);
  EXPECT_LT(panda[2], 1e-5);
  std::printf("Panda: energy drift over 1 s at h = 10, 5, 2.5 ms: %.3g %.3g %.3g J\n", panda[0],
              panda[1], panda[2]);
  Eigen::Matrix<double, 8, 1> y0;
  y0 << 0.1, 0.4, -0.2, 0.8, 0.5, -1.0, 0.7, 2.0;
  const std::vector<double> mixed = EnergyDrift(Mixed(/*friction=*/false), y0);
  std::printf("mixed chain: energy drift at h = 10, 5, 2.5 ms: %.3g %.3g %.3g J\n", mixed[0],
              mixed[1], mixed[2]);
}

TEST(UrdfChain, PandaJetJacobianMatchesFiniteDifferences) {
  const SerialChain<7> panda = Panda();
  using Jet = ceres::Jet<double, 21>;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd z(21);
    z << ClassicPose(), Eigen::VectorXd::Zero(14);
    for (int i = 0; i < 21; ++i) z(i) += (i < 7 ? 0.5 : (i < 14 ? 2.0 : 20.0)) * u(rng);
    Jet zj[21], fj[14];
    for (int i = 0; i < 21; ++i) zj[i] = Jet(z(i), i);
    ASSERT_TRUE(panda(zj, zj + 14, fj));
    Eigen::MatrixXd exact(14, 21), fd;
    for (int r = 0; r < 14; ++r) exact.row(r) = fj[r].v.transpose();
    const VectorFunction xdot = [&](const Eigen::VectorXd& x, Eigen::VectorXd* y) {
      y->resize(14);
      return panda(x.data(), x.data() + 14, y->data());
    };
    ASSERT_TRUE(CentralDifference(xdot, z, 14, &fd));
    const JacobianComparison c = CompareJacobians(exact, fd);
    EXPECT_LT(c.max_rel_err, 1e-6) << "row " << c.worst_row << " col " << c.worst_col;
    // operator() on Jets takes the implicit-function path (RNEA on Jets, M^-1
    // in doubles); the plain path pushes the Jets through CRBA and Cholesky.
    Jet plain[14];
    ASSERT_TRUE(panda.ForwardDynamics(zj, zj + 14, plain));
    double value[14];
    ASSERT_TRUE(panda.ForwardDynamics(z.data(), z.data() + 14, value));
    for (int r = 0; r < 14; ++r) {
      EXPECT_EQ(fj[r].a, value[r]) << r;  // the values are the double path's
      EXPECT_NEAR(fj[r].a, plain[r].a, 1e-12 * std::max(1.0, std::abs(value[r]))) << r;
      EXPECT_LT((fj[r].v - plain[r].v).cwiseAbs().maxCoeff(),
                1e-12 * std::max(1.0, plain[r].v.cwiseAbs().maxCoeff()))
          << r;
    }
  }
}

// The step nmpc_check_jacobians --urdf uses (1e-3, one Richardson
// extrapolation), against a larger and a smaller one, at points inside the
// Panda's limits without armature (the hardest case: 1e4 rad/s^2).
TEST(UrdfChain, PandaFiniteDifferenceStepSweep) {
  UrdfChainOptions o = Tip("panda_link8");
  const SerialChain<7> panda(ReadUrdfChain(kDir + "/panda.urdf", o).description);
  using Jet = ceres::Jet<double, 21>;
  std::vector<double> worst;
  for (double step : {3e-3, 1e-3, 1e-4}) {
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    double w = 0.0;
    for (int t = 0; t < 200; ++t) {
      Eigen::VectorXd z(21);
      for (int i = 0; i < 7; ++i) {
        z(i) = panda.lower()(i) + (panda.upper()(i) - panda.lower()(i)) * unit(rng);
        z(7 + i) = (2 * unit(rng) - 1) * panda.velocity_limit()(i);
        z(14 + i) = (2 * unit(rng) - 1) * panda.effort_limit()(i);
      }
      Jet zj[21], fj[14];
      for (int i = 0; i < 21; ++i) zj[i] = Jet(z(i), i);
      ASSERT_TRUE(panda(zj, zj + 14, fj));
      Eigen::MatrixXd exact(14, 21), fd;
      for (int r = 0; r < 14; ++r) exact.row(r) = fj[r].v.transpose();
      const VectorFunction f = [&](const Eigen::VectorXd& x, Eigen::VectorXd* y) {
        y->resize(14);
        return panda(x.data(), x.data() + 14, y->data());
      };
      ASSERT_TRUE(ExtrapolatedCentralDifference(f, z, 14, &fd, step));
      w = std::max(w, CompareJacobians(exact, fd).max_rel_err);
    }
    worst.push_back(w);
  }
  std::printf("worst relative error of f_x, f_u over 200 points at steps 3e-3, 1e-3, 1e-4: "
              "%.2g %.2g %.2g\n", worst[0], worst[1], worst[2]);
  EXPECT_LT(worst[1], 1e-6);
  EXPECT_LT(worst[1], worst[0]);
  EXPECT_LT(worst[1], worst[2]);
}

// The hand-written forward-mode derivatives of the RNEA against the RNEA on
// Jets, on the Panda (revolute) and on a chain with prismatic joints and
// Coulomb friction.
template <int N>
void ExpectDerivativesMatchJets(const SerialChain<N>& chain, std::mt19937* rng) {
  using Jet = ceres::Jet<double, 2 * N>;
  using Vec = Eigen::Matrix<double, N, 1>;
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 20; ++trial) {
    Vec q, dq, ddq;
    for (int i = 0; i < N; ++i) {
      q(i) = u(*rng);
      dq(i) = u(*rng);
      ddq(i) = 5.0 * u(*rng);
    }
    Eigen::Matrix<Jet, N, 1> qj, dqj, ddqj;
    for (int i = 0; i < N; ++i) {
      qj(i) = Jet(q(i), i);
      dqj(i) = Jet(dq(i), N + i);
      ddqj(i) = Jet(ddq(i));
    }
    const Eigen::Matrix<Jet, N, 1> id = chain.InverseDynamics(qj, dqj, ddqj);
    Eigen::Matrix<double, N, 2 * N> by_jets, by_hand;
    for (int i = 0; i < N; ++i) by_jets.row(i) = id(i).v.transpose();
    chain.InverseDynamicsDerivatives(q, dq, ddq, &by_hand);
    EXPECT_LT((by_hand - by_jets).cwiseAbs().maxCoeff(),
              1e-12 * std::max(1.0, by_jets.cwiseAbs().maxCoeff()))
        << "\n" << by_hand - by_jets;
  }
}

TEST(UrdfChain, HandWrittenRneaDerivativesEqualTheJets) {
  std::mt19937 rng(21);
  ExpectDerivativesMatchJets(Panda(), &rng);
  ExpectDerivativesMatchJets(Mixed(), &rng);
}

// ---- Files the reader refuses, each with the element named.

std::string TwoLink(const std::string& link2_inertial, const std::string& extra = "",
                    const std::string& joint2_type = "continuous") {
  return R"(<robot name="t"><link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j2" type=")" + joint2_type + R"("><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/></joint>
  <link name="l2"><inertial>)" + link2_inertial + R"(</inertial></link>)" + extra + "</robot>";
}
const std::string kGoodInertial =
    R"(<mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>)";

void ExpectRefused(const std::string& xml, const UrdfChainOptions& options,
                   const std::string& message) {
  try {
    ParseUrdfChain(xml, "bad.urdf", options);
    ADD_FAILURE() << "accepted; expected: " << message;
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("bad.urdf: ", 0), 0u) << what;
    EXPECT_NE(what.find(message), std::string::npos) << what;
  }
}

TEST(UrdfChainRefuses, FilesThatAreNotAChainOrNotPhysical) {
  EXPECT_NO_THROW(ParseUrdfChain(TwoLink(kGoodInertial), "good.urdf", Tip("l2")));
  ExpectRefused("<robot name=\"x\"", Tip("l2"), "not a valid URDF");
  ExpectRefused(TwoLink(kGoodInertial), Tip("hand"), "there is no link 'hand'");
  UrdfChainOptions reversed = Tip("l1");
  reversed.base = "l2";
  ExpectRefused(TwoLink(kGoodInertial), reversed, "'l2' is not an ancestor of link 'l1'");
  ExpectRefused(TwoLink(R"(<mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>)"),
                Tip("l2"), "link 'l2' <inertial> <mass value=\"-1\">");
  ExpectRefused(TwoLink(R"(<mass value="1"/><inertia ixx="1" ixy="2" ixz="0" iyy="1" iyz="0" izz="1"/>)"),
                Tip("l2"), "link 'l2' <inertial> <inertia> is not positive definite");
  ExpectRefused(TwoLink(R"(<mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="1"/>)"),
                Tip("l2"), "link 'l2' <inertial> <inertia> is not a rigid body's");
  // A joint whose child link is missing.
  ExpectRefused(TwoLink(kGoodInertial, R"(<joint name="j3" type="fixed"><parent link="l2"/><child link="ghost"/></joint>)"),
                Tip("l2"), "ghost");
  // A loop: l1 is also the child of a joint on l2.
  ExpectRefused(TwoLink(kGoodInertial, R"(<joint name="back" type="fixed"><parent link="l2"/><child link="l1"/></joint>)"),
                Tip("l2"), "link 'l1' is the child of two joints ('back' and 'j1')");
  ExpectRefused(TwoLink(kGoodInertial, "", "floating"), Tip("l2"), "joint 'j2' is floating");
  ExpectRefused(TwoLink(kGoodInertial, "", "revolute"), Tip("l2"), "not a valid URDF");
  const std::string zero_effort = R"(<robot name="t"><link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
  <limit lower="-1" upper="1" effort="0" velocity="1"/></joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>)";
  ExpectRefused(zero_effort, Tip("l1"), "joint 'j1' <limit effort> must be > 0");
  // A cycle of fixed joints away from the root (each link has one parent, so
  // urdfdom finds the root elsewhere), reached from a base on it.
  const std::string cycle = R"(<link name="x"/><link name="y"/>
    <joint name="xy" type="fixed"><parent link="x"/><child link="y"/></joint>
    <joint name="yx" type="fixed"><parent link="y"/><child link="x"/></joint>)";
  UrdfChainOptions on_cycle = Tip("y");
  on_cycle.base = "x";
  ExpectRefused(TwoLink(kGoodInertial, cycle), on_cycle, "the tree has a loop through link 'x'");
  on_cycle.tip = "l2";  // a tip elsewhere: the base is not above it
  ExpectRefused(TwoLink(kGoodInertial, cycle), on_cycle, "'x' is not an ancestor of link 'l2'");
  ExpectRefused(TwoLink(kGoodInertial, R"(<link name="y"/>
    <joint name="yy" type="fixed"><parent link="l2"/><child link="y"/></joint>
    <joint name="yl" type="fixed"><parent link="y"/><child link="y2"/></joint><link name="y2"/>
    <joint name="back2" type="fixed"><parent link="y2"/><child link="y"/></joint>)"),
                Tip("l2"), "the child of two joints");
  // A mimic joint: refused, not read as a free one.
  const std::string mimic = R"(<robot name="t"><link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/></joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><mimic joint="j1" multiplier="2"/></joint>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>)";
  ExpectRefused(mimic, Tip("l2"), "joint 'j2' has <mimic>");
  // An axis too large to square is still a direction.
  std::string huge_axis = TwoLink(kGoodInertial);
  huge_axis.replace(huge_axis.rfind("<axis xyz=\"0 0 1\"/>"), 19, "<axis xyz=\"1e200 0 0\"/>");
  const UrdfChain huge = ParseUrdfChain(huge_axis, "huge.urdf", Tip("l2"));
  EXPECT_EQ(huge.description.joints[1].axis, Eigen::Vector3d::UnitX());
  UrdfChainOptions tiny = Tip("l2");
  tiny.friction_velocity = 1e-310;
  ExpectRefused(TwoLink(kGoodInertial), tiny, "friction_velocity must be finite and >= 1e-9");
  // A joint that moves no mass (a massless tool link): named at construction.
  const UrdfChain massless = ParseUrdfChain(
      TwoLink(R"(<mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>)"),
      "massless.urdf", Tip("l2"));
  try {
    SerialChain<2> chain(massless.description);
    ADD_FAILURE() << "a joint that moves no mass was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint 2 ('j2') moves no mass"), std::string::npos)
        << e.what();
  }
  UrdfChainOptions armature = Tip("l2");
  armature.armature = {0.1};
  ExpectRefused(TwoLink(kGoodInertial), armature, "armature has 1 values, the chain has 2");
  UrdfChainOptions no_tip;
  ExpectRefused(TwoLink(kGoodInertial), no_tip, "tip");
  // A value that does not parse as a number: urdfdom's own message.
  ExpectRefused(TwoLink(R"(<mass value="nan"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>)"),
                Tip("l2"), "Could not parse inertial element for Link [l2]");
}

TEST(UrdfChainRefuses, AFileThatIsMissingOrHasAnotherJointCount) {
  try {
    ReadUrdfChain(kDir + "/no_such.urdf", Tip("tip"));
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such.urdf: cannot open"), std::string::npos);
  }
  try {
    LoadUrdfChain<3>(kDir + "/two_link_arm.urdf", Tip("tip"));
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("has 2 moving joints (joint1, joint2), the model was "
                                         "declared with 3"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace nmpc
