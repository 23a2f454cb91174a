// The toolkit's controllers take a URDF chain unchanged: the paper's arm read
// from urdf/two_link_arm.urdf, under pd_id, mpc, nmpc (converged and
// real-time iteration, condensed and on the OCP layer's Riccati SQP), gives
// the closed loop of the hand-written TwoLinkArm. Both nominal models carry
// the same 10 % mismatch: masses, centres of mass, inertias and friction
// (SerialChainDescription::Scaled keeps the link lengths, so TwoLinkArm's
// l1, l2 stay too).
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/hybrid_mpc.h"
#include "nmpc/control/ocp_nmpc.h"
#include "nmpc/control/pd_id.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/sim/closed_loop.h"
#include "nmpc/sim/paper_scenario.h"
#include "nmpc/urdf/urdf_chain.h"

namespace nmpc {
namespace {

using Chain = SerialChain<2>;

SerialChainDescription TwoLinkFile() {
  UrdfChainOptions o;
  o.tip = "tip";
  return ReadUrdfChain(std::string(NMPC_URDF_DIR) + "/two_link_arm.urdf", o).description;
}

TwoLinkArmParameters ScaledDynamics(double delta) {
  TwoLinkArmParameters p;
  for (double* v : {&p.m1, &p.m2, &p.lc1, &p.lc2, &p.I1, &p.I2, &p.b1, &p.b2}) *v *= 1 + delta;
  return p;
}

template <class Model>
ClosedLoopResult<Model> RunLoop(const Model& plant, Controller<Model>* c, const Eigen::Vector2d& limit) {
  const ClosedLoopOptions<TwoLinkArm> paper = PaperLoopOptions();
  ClosedLoopOptions<Model> o;
  o.dt = paper.dt;
  o.steps = 300;
  o.plant_substeps = paper.plant_substeps;
  o.x0 = paper.x0;
  o.torque_limit = limit;
  SinusoidReference<Model> r;
  r.amplitude = PaperReference().amplitude;
  ClosedLoop<Model> loop(plant, r, o);
  return loop.Run(c);
}

void ExpectSameLoop(const ClosedLoopResult<TwoLinkArm>& arm, const ClosedLoopResult<Chain>& urdf,
                    const std::string& name) {
  ASSERT_EQ(arm.steps.size(), urdf.steps.size()) << name;
  EXPECT_EQ(arm.failures, 0) << name;
  EXPECT_EQ(urdf.failures, 0) << name;
  double worst = 0.0;
  for (size_t k = 0; k < arm.steps.size(); ++k) {
    worst = std::max(worst, (arm.steps[k].tau - urdf.steps[k].tau).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-6) << name << ": torques differ by up to " << worst << " N m";
  EXPECT_NEAR(arm.rmse[0], urdf.rmse[0], 1e-9) << name;
  EXPECT_NEAR(arm.rmse[1], urdf.rmse[1], 1e-9) << name;
  EXPECT_GT(arm.rmse[0], 1e-4) << name;  // a loop that tracks, not one at rest
}

TEST(UrdfControllers, TheUrdfArmGivesTheHandWrittenArmsClosedLoop) {
  const SerialChainDescription file = TwoLinkFile();
  const TwoLinkArm arm_plant, arm_nominal(ScaledDynamics(0.1));
  const Chain urdf_plant(file), urdf_nominal(file.Scaled(0.1));
  const Eigen::Vector2d none = Eigen::Vector2d::Constant(INFINITY);
  {
    PdIdOptions o;
    PdId<TwoLinkArm> a(arm_nominal, o);
    PdId<Chain> b(urdf_nominal, o);
    ExpectSameLoop(RunLoop(arm_plant, &a, none), RunLoop(urdf_plant, &b, none), "pd_id");
  }
  {
    HybridMpcOptions o;
    HybridMpc<TwoLinkArm> a(arm_nominal, o);
    HybridMpc<Chain> b(urdf_nominal, o);
    ExpectSameLoop(RunLoop(arm_plant, &a, none), RunLoop(urdf_plant, &b, none), "mpc");
  }
  for (bool rti : {false, true}) {
    GaussNewtonNmpcOptions o;
    o.real_time_iteration = rti;
    GaussNewtonNmpc<TwoLinkArm> a(arm_nominal, o);
    GaussNewtonNmpc<Chain> b(urdf_nominal, o);
    ExpectSameLoop(RunLoop(arm_plant, &a, none), RunLoop(urdf_plant, &b, none),
                   rti ? "nmpc_rti" : "nmpc");
  }
  {
    // The OCP layer (multiple shooting, Riccati), with the torque limits.
    GaussNewtonNmpcOptions o;
    o.torque_limit = TorqueLimits();
    OcpNmpc<TwoLinkArm> a(arm_nominal, o);
    OcpNmpc<Chain> b(urdf_nominal, o);
    ExpectSameLoop(RunLoop(arm_plant, &a, TorqueLimits()), RunLoop(urdf_plant, &b, TorqueLimits()),
                   "ocp nmpc, torque-limited");
  }
}

}  // namespace
}  // namespace nmpc
