#include "nmpc/model/manipulator.h"

#include <gtest/gtest.h>

#include "nmpc/model/autodiff_dynamics.h"

namespace nmpc {
namespace {

// Three decoupled joints with masses that the test sets: exercises the
// general (LLT) path and the singular-mass failure.
struct ThreeJoints {
  static constexpr int kNq = 3, kNx = 6, kNu = 3;
  Eigen::Vector3d mass = Eigen::Vector3d(1.0, 2.0, 4.0);
  template <typename T> using V = Eigen::Matrix<T, 3, 1>;
  template <typename T> Eigen::Matrix<T, 3, 3> MassMatrix(const V<T>&) const {
    return mass.cast<T>().asDiagonal();
  }
  template <typename T> V<T> Coriolis(const V<T>&, const V<T>&) const { return V<T>::Zero(); }
  template <typename T> V<T> Gravity(const V<T>&) const { return V<T>::Constant(T(1.0)); }
  template <typename T> V<T> Friction(const V<T>& dq) const { return T(0.5) * dq; }
  template <typename T> bool operator()(const T* x, const T* u, T* xdot) const {
    return ManipulatorDynamics(*this, x, u, xdot);
  }
};

TEST(Manipulator, GeneralPathSolvesTheMassMatrix) {
  const ThreeJoints m;
  const Eigen::Vector3d q(0.1, 0.2, 0.3), dq(1.0, -1.0, 2.0), tau(3.0, 2.0, 1.0);
  Eigen::Vector3d ddq;
  ASSERT_TRUE(AccelerationFromTorque(m, q, dq, tau, &ddq));
  // (tau - 1 - 0.5 dq) / mass, by hand.
  EXPECT_NEAR(ddq(0), (3.0 - 1.0 - 0.5) / 1.0, 1e-14);
  EXPECT_NEAR(ddq(1), (2.0 - 1.0 + 0.5) / 2.0, 1e-14);
  EXPECT_NEAR(ddq(2), (1.0 - 1.0 - 1.0) / 4.0, 1e-14);
  EXPECT_LT((TorqueFromAcceleration(m, q, dq, ddq) - tau).norm(), 1e-14);
}

TEST(Manipulator, SingularMassMatrixFailsCleanly) {
  ThreeJoints m;
  m.mass(1) = 0.0;
  const Eigen::Vector3d z = Eigen::Vector3d::Zero();
  Eigen::Vector3d ddq = Eigen::Vector3d::Constant(7.0);
  EXPECT_FALSE(AccelerationFromTorque(m, z, z, z, &ddq));
  EXPECT_EQ(ddq, Eigen::Vector3d::Constant(7.0));
  AutoDiffDynamics<ThreeJoints> dyn(m);
  AutoDiffDynamics<ThreeJoints>::State x = AutoDiffDynamics<ThreeJoints>::State::Zero(), out;
  AutoDiffDynamics<ThreeJoints>::StateMatrix A;
  EXPECT_FALSE(dyn.Discrete(x, Eigen::Vector3d::Zero(), &out));
  EXPECT_FALSE(dyn.Discrete(x, Eigen::Vector3d::Zero(), &out, &A));
}

}  // namespace
}  // namespace nmpc
