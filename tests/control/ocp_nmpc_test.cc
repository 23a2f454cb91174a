// The paper's NMPC as an instance of the OCP layer (OcpNmpc) against figures
// from outside this code: the closed-loop RMSE that CasADi + Ipopt and
// acados give for the converged NMPC (issues 13 and 14), and the condensed
// single-shooting GaussNewtonNmpc (a different transcription of the same
// optimum) with a learned correction.
#include "nmpc/control/ocp_nmpc.h"

#include <gtest/gtest.h>

#include "common/independent_figures.h"
#include "nmpc/sim/gp_training.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

TEST(OcpNmpc, ClosedLoopMatchesTwoIndependentSolvers) {
  testing::ExpectIndependentFigures(
      [](const TwoLinkArm& nominal, const Eigen::VectorXd& limit) {
        GaussNewtonNmpcOptions o;
        o.torque_limit = limit;
        return std::make_unique<OcpNmpc<TwoLinkArm>>(nominal, o);
      },
      "OcpNmpc");
}

// The same with each QP condensed (SqpOptions::condensing): the dense QP in
// the inputs instead of the Riccati recursion, the same figures; and its
// real-time iteration within 1e-4 rad of them.
TEST(OcpNmpc, CondensedQpsGiveTheSameClosedLoop) {
  testing::ExpectIndependentFigures(
      [](const TwoLinkArm& nominal, const Eigen::VectorXd& limit) {
        GaussNewtonNmpcOptions o;
        o.torque_limit = limit;
        o.condensed_qp = true;
        return std::make_unique<OcpNmpc<TwoLinkArm>>(nominal, o);
      },
      "OcpNmpc, condensed QPs");
  for (const char* scenario : {"paper", "torque_limited"}) {
    GaussNewtonNmpcOptions o;
    o.torque_limit = ScenarioTorqueLimit(scenario);
    o.real_time_iteration = true;
    o.condensed_qp = true;
    OcpNmpc<TwoLinkArm> rti(TwoLinkArm(TwoLinkArmParameters().Scaled(0.1)), o);
    const auto run = testing::RunScenarioLoop(&rti, scenario);
    EXPECT_EQ(run.failures, 0);
    const testing::IndependentFigure& f =
        testing::kIndependentFigures[scenario[0] == 'p' ? 0 : 2];
    EXPECT_NEAR(run.rmse[0], f.rmse_q1, 1e-4) << scenario;
    EXPECT_NEAR(run.rmse[1], f.rmse_q2, 1e-4) << scenario;
  }
}

// One QP a step tracks within 1e-4 rad of the converged controller (the
// README's figures agree to their 4 printed digits).
TEST(OcpNmpc, RealTimeIterationTracksLikeTheConvergedController) {
  for (const char* scenario : {"paper", "torque_limited"}) {
    GaussNewtonNmpcOptions o;
    o.torque_limit = ScenarioTorqueLimit(scenario);
    o.real_time_iteration = true;
    OcpNmpc<TwoLinkArm> rti(TwoLinkArm(TwoLinkArmParameters().Scaled(0.1)), o);
    EXPECT_EQ(rti.name(), "nmpc_rti");
    const auto run = testing::RunScenarioLoop(&rti, scenario);
    EXPECT_EQ(run.failures, 0);
    // The converged loop's figures (delta = 0.1) of this scenario.
    const testing::IndependentFigure& f =
        testing::kIndependentFigures[scenario[0] == 'p' ? 0 : 2];
    const double q1 = f.rmse_q1, q2 = f.rmse_q2;
    EXPECT_NEAR(run.rmse[0], q1, 1e-4) << scenario;
    EXPECT_NEAR(run.rmse[1], q2, 1e-4) << scenario;
    EXPECT_GT(std::abs(run.rmse[0] - q1), 1e-7) << "one QP a step is not the converged loop";
  }
}

// OcpNmpc's real-time iteration against the SQP driven as its header
// shows (parameters, Solve, command, ShiftWarmStart at once), written here:
// OcpNmpc shifts in the next Prepare and its Feedback leaves the rest of
// the step to the solver's next call; the closed loops are the same to the
// bit, with and without torque limits.
class ShiftAtOnce : public Controller<TwoLinkArm> {
 public:
  using Solver = SqpSolver<TrackingProblem<TwoLinkArm>>;
  ShiftAtOnce(const TwoLinkArm& nominal, const GaussNewtonNmpcOptions& o)
      : ShiftAtOnce(nominal, o, TrackingSqpOptions(o)) {}
  ShiftAtOnce(const TwoLinkArm& nominal, const GaussNewtonNmpcOptions& o, const SqpOptions& s)
      : nominal_(nominal),
        o_(o),
        limit_(TorqueLimitOrInfinity<2>(o.torque_limit)),
        solver_(TrackingProblem<TwoLinkArm>(nominal, o.discretization, o.weights),
                TrackingTorqueBounds<TwoLinkArm>(o.torque_limit), s) {}
  int horizon() const override { return o_.horizon; }
  void Reset() override {}
  StepSummary Step(const State& x, const ReferencePreview<TwoLinkArm>& preview,
                   Joints* tau) override {
    SetTrackingParameters(preview, o_.horizon, &solver_);
    if (first_) {
      solver_.SetInitialGuess(Joints(
          nominal_.Gravity(Joints(x.head<2>())).cwiseMax(-limit_).cwiseMin(limit_)));
      first_ = false;
    }
    Solver::State x0;
    x0 << x, zeta_;
    StepSummary s;
    s.status = solver_.Solve(x0).status;
    *tau = solver_.command().cwiseMax(-limit_).cwiseMin(limit_);
    zeta_ += preview[0].q - x.head<2>();
    solver_.ShiftWarmStart();
    return s;
  }

 private:
  TwoLinkArm nominal_;
  GaussNewtonNmpcOptions o_;
  Joints limit_, zeta_ = Joints::Zero();
  Solver solver_;
  bool first_ = true;
};

// OcpNmpc's converged solves are single shooting at horizon 10
// (TrackingSqpOptions); multiple shooting, which it uses beyond horizon 40,
// reaches the same figures of the two independent solvers at this horizon.
TEST(OcpNmpc, ConvergedMultipleShootingMatchesTwoIndependentSolvers) {
  testing::ExpectIndependentFigures(
      [](const TwoLinkArm& nominal, const Eigen::VectorXd& limit) {
        GaussNewtonNmpcOptions o;
        o.torque_limit = limit;
        SqpOptions s = TrackingSqpOptions(o);
        EXPECT_EQ(s.shooting, SqpOptions::Shooting::kSingle);
        s.shooting = SqpOptions::Shooting::kMultiple;
        return std::make_unique<ShiftAtOnce>(nominal, o, s);
      },
      "SqpSolver by multiple shooting");
}

TEST(OcpNmpc, RealTimeIterationEqualsTheSolverShiftedAtOnce) {
  for (const char* scenario : {"paper", "torque_limited"}) {
    GaussNewtonNmpcOptions o;
    o.torque_limit = ScenarioTorqueLimit(scenario);
    o.real_time_iteration = true;
    const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.1));
    OcpNmpc<TwoLinkArm> rti(nominal, o);
    ShiftAtOnce reference(nominal, o);
    const auto a = testing::RunScenarioLoop(&rti, scenario, 300);
    const auto b = testing::RunScenarioLoop(&reference, scenario, 300);
    EXPECT_EQ(a.failures, 0) << scenario;
    EXPECT_EQ(a.rmse[0], b.rmse[0]) << scenario;
    EXPECT_EQ(a.rmse[1], b.rmse[1]) << scenario;
    EXPECT_EQ(a.max_abs_tau, b.max_abs_tau) << scenario;
  }
}

// With a learned forward correction (small GPs), OcpNmpc (single shooting
// on the stages at this horizon) and the condensed GaussNewtonNmpc converge
// to the same optimum each step: the same closed loop.
TEST(OcpNmpc, GpNmpcEqualsTheCondensedSolver) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  ExcitationOptions e;
  e.steps = 300;
  const ArmGpModels gps =
      TrainArmGps(CollectArmTrainingData(TwoLinkArm(), nominal, e), PaperGpOptions());
  OcpNmpc<TwoLinkArm> ocp(nominal, {}, gps.ForwardCorrection());
  GaussNewtonNmpc<TwoLinkArm> condensed(nominal, {}, gps.ForwardCorrection());
  EXPECT_EQ(ocp.name(), "gp_nmpc");
  const auto a = testing::RunScenarioLoop(&ocp, "paper", 300);
  const auto b = testing::RunScenarioLoop(&condensed, "paper", 300);
  EXPECT_EQ(a.failures, 0);
  EXPECT_LT((a.rmse - b.rmse).cwiseAbs().maxCoeff(), 1e-6);
  // ... and the GP changes the loop (the correction is really used).
  OcpNmpc<TwoLinkArm> plain(nominal, {});
  const auto c = testing::RunScenarioLoop(&plain, "paper", 300);
  EXPECT_GT((a.rmse - c.rmse).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(OcpNmpc, BadInputGivesAStatusAndTheFallback) {
  OcpNmpc<TwoLinkArm> c(TwoLinkArm(), {});
  ReferencePreview<TwoLinkArm> preview(11);
  for (auto& r : preview) r.q = r.dq = r.ddq = Eigen::Vector2d::Zero();
  Eigen::Vector2d tau;
  const Eigen::Vector4d x(0.3, 0.1, 0.0, 0.0);
  EXPECT_FALSE(IsFailure(c.Step(x, preview, &tau).status));
  const Eigen::Vector2d good = tau;
  preview[4].q[0] = NAN;
  const StepSummary s = c.Step(x, preview, &tau);
  EXPECT_EQ(s.status, Status::kInvalidInput);
  EXPECT_EQ(tau, good);  // the previous command
  preview.resize(5);
  EXPECT_EQ(c.Step(x, preview, &tau).status, Status::kInvalidInput);
}

}  // namespace
}  // namespace nmpc
