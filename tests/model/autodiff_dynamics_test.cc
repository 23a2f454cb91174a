#include "nmpc/model/autodiff_dynamics.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "nmpc/check/jacobian_check.h"
#include "nmpc/model/pendulum.h"
#include "nmpc/model/two_link_arm.h"

namespace nmpc {
namespace {

template <class Model>
class AutoDiffDynamicsTest : public ::testing::Test {};
using Models = ::testing::Types<TwoLinkArm, Pendulum>;
TYPED_TEST_SUITE(AutoDiffDynamicsTest, Models);

template <class Model>
void RandomPoint(std::mt19937* rng, typename ModelTraits<Model>::State* x,
                 typename ModelTraits<Model>::Input* u) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), rate(-3, 3), torque(-20, 20);
  for (int i = 0; i < Model::kNq; ++i) {
    (*x)[i] = angle(*rng);
    (*x)[Model::kNq + i] = rate(*rng);
  }
  for (int j = 0; j < Model::kNu; ++j) (*u)[j] = torque(*rng);
}

TYPED_TEST(AutoDiffDynamicsTest, JacobiansMatchCentralDifferences) {
  using Model = TypeParam;
  using Dyn = AutoDiffDynamics<Model>;
  constexpr int nx = Model::kNx, nu = Model::kNu;
  for (IntegrationMethod method : {IntegrationMethod::kRk4, IntegrationMethod::kEuler}) {
    Discretization d;
    d.method = method;
    d.substeps = 2;
    Dyn dyn(Model{}, d);
    std::mt19937 rng(5);
    for (int trial = 0; trial < 50; ++trial) {
      typename Dyn::State x, out;
      typename Dyn::Input u;
      RandomPoint<Model>(&rng, &x, &u);
      for (bool discrete : {false, true}) {
        typename Dyn::StateMatrix A;
        typename Dyn::InputMatrix B;
        ASSERT_TRUE(discrete ? dyn.Discrete(x, u, &out, &A, &B)
                             : dyn.Continuous(x, u, &out, &A, &B));
        Eigen::VectorXd xu(nx + nu);
        xu << x, u;
        const VectorFunction f = [&](const Eigen::VectorXd& p, Eigen::VectorXd* y) {
          typename Dyn::State xs = p.head<nx>(), ys;
          typename Dyn::Input us = p.tail<nu>();
          const bool ok = discrete ? dyn.Discrete(xs, us, &ys) : dyn.Continuous(xs, us, &ys);
          *y = ys;
          return ok;
        };
        Eigen::MatrixXd fd;
        ASSERT_TRUE(CentralDifference(f, xu, nx, &fd));
        Eigen::MatrixXd ad(nx, nx + nu);
        ad << A, B;
        const JacobianComparison c = CompareJacobians(ad, fd);
        EXPECT_LT(c.max_rel_err, 1e-6) << "discrete=" << discrete << " trial " << trial;
      }
    }
  }
}

TYPED_TEST(AutoDiffDynamicsTest, DoublePathEqualsJetValuesExactly) {
  using Model = TypeParam;
  using Dyn = AutoDiffDynamics<Model>;
  Dyn dyn(Model{});
  std::mt19937 rng(9);
  for (int trial = 0; trial < 50; ++trial) {
    typename Dyn::State x, plain, with_jet;
    typename Dyn::Input u;
    RandomPoint<Model>(&rng, &x, &u);
    typename Dyn::StateMatrix A;
    ASSERT_TRUE(dyn.Discrete(x, u, &plain));
    ASSERT_TRUE(dyn.Discrete(x, u, &with_jet, &A));
    EXPECT_EQ(plain, with_jet);
    ASSERT_TRUE(dyn.Continuous(x, u, &plain));
    ASSERT_TRUE(dyn.Continuous(x, u, &with_jet, nullptr, nullptr));
    EXPECT_EQ(plain, with_jet);
  }
}

TYPED_TEST(AutoDiffDynamicsTest, NonFiniteInputIsAFailureNotANaN) {
  using Model = TypeParam;
  using Dyn = AutoDiffDynamics<Model>;
  Dyn dyn(Model{});
  typename Dyn::State x = Dyn::State::Zero(), out;
  typename Dyn::Input u = Dyn::Input::Zero();
  typename Dyn::StateMatrix A;
  typename Dyn::InputMatrix B;
  x[0] = NAN;
  EXPECT_FALSE(dyn.Discrete(x, u, &out));
  EXPECT_FALSE(dyn.Discrete(x, u, &out, &A, &B));
  x[0] = 0.0;
  u[0] = INFINITY;
  EXPECT_FALSE(dyn.Continuous(x, u, &out));
  EXPECT_FALSE(dyn.Continuous(x, u, &out, &A, &B));
}

}  // namespace
}  // namespace nmpc
