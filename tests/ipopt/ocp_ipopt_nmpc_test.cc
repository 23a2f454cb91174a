// ipopt_nmpc on the OCP layer (OcpIpoptNmpc: TrackingProblem through
// OcpIpopt's multiple-shooting transcription) against figures from outside
// this code: the closed-loop RMSE that CasADi + Ipopt and acados give for the
// converged NMPC (issues 13 and 14), with the exact Hessian; and against
// the single-shooting IpoptNmpc, torque by torque, with the Gauss-Newton one.
#include "nmpc/ipopt/ocp_ipopt_nmpc.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "common/independent_figures.h"
#include "nmpc/sim/gp_training.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

void ExpectIndependentFigures(bool exact_hessian, const char* label) {
  testing::ExpectIndependentFigures(
      [exact_hessian](const TwoLinkArm& nominal, const Eigen::VectorXd& limit) {
        IpoptNmpcOptions o;
        o.torque_limit = limit;
        o.exact_hessian = exact_hessian;
        o.transcription = IpoptNmpcOptions::Transcription::kMultipleShooting;
        return std::make_unique<OcpIpoptNmpc<TwoLinkArm>>(nominal, o);
      },
      label);
}

TEST(OcpIpoptNmpc, ClosedLoopMatchesTwoIndependentSolvers) {
  ExpectIndependentFigures(true, "exact Hessian");
}

// The same with the Gauss-Newton Hessian, in the Release build only: under
// the sanitizers these three closed loops take minutes (that build compares
// the Gauss-Newton transcription with IpoptNmpc step by step, below).
#if !defined(__SANITIZE_ADDRESS__)
TEST(OcpIpoptNmpc, GaussNewtonClosedLoopMatchesTwoIndependentSolvers) {
  ExpectIndependentFigures(false, "Gauss-Newton Hessian");
}
#endif

// The OCP layer's two transcriptions of the problem and IpoptNmpc's own
// single shooting give the same torque every step (each converged to
// Ipopt's tolerance), in both scenarios; here with the Gauss-Newton
// Hessian.
TEST(OcpIpoptNmpc, EqualsTheSingleShootingIpoptNmpcStepByStep) {
  using T = IpoptNmpcOptions::Transcription;
  for (const auto& [scenario, transcription] :
       {std::pair("paper", T::kMultipleShooting), std::pair("torque_limited", T::kMultipleShooting),
        std::pair("paper", T::kOcpCondensed), std::pair("torque_limited", T::kOcpCondensed)}) {
    SCOPED_TRACE(scenario);
    IpoptNmpcOptions o;
    o.torque_limit = ScenarioTorqueLimit(scenario);
    o.transcription = transcription;
    const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
    OcpIpoptNmpc<TwoLinkArm> ocp(nominal, o);  // Gauss-Newton Hessian
    o.transcription = T::kCondensed;
    IpoptNmpc<TwoLinkArm> dense(nominal, o);
    EXPECT_EQ(ocp.name(), transcription == T::kOcpCondensed ? "ipopt_nmpc_ocp_condensed"
                                                         : "ipopt_nmpc_ocp");
    const auto a = testing::RunScenarioLoop(&ocp, scenario, 300);
    const auto b = testing::RunScenarioLoop(&dense, scenario, 300);
    ASSERT_EQ(a.steps.size(), b.steps.size());
    double worst = 0.0;
    for (size_t k = 0; k < a.steps.size(); ++k) {
      worst = std::max(worst, (a.steps[k].tau - b.steps[k].tau).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-4) << scenario;
    EXPECT_EQ(a.failures + b.failures, 0);
  }
}

TEST(OcpIpoptNmpc, BadInputGivesAStatusAndAFallbackWithinLimits) {
  IpoptNmpcOptions o;
  o.torque_limit = Eigen::Vector2d(25.0, 7.0);
  OcpIpoptNmpc<TwoLinkArm> c(TwoLinkArm(), o);
  ReferencePreview<TwoLinkArm> preview(o.horizon + 1);
  for (auto& s : preview) s = PaperReference().Sample(0.0);
  Eigen::Vector4d x(0.1, 0.2, 0.0, 0.0);
  Eigen::Vector2d tau;
  x[0] = std::nan("");
  const StepSummary s = c.Step(x, preview, &tau);
  EXPECT_EQ(s.status, Status::kInvalidInput);
  EXPECT_TRUE(tau.allFinite());
  EXPECT_LE(std::abs(tau[0]), 25.0);
  EXPECT_LE(std::abs(tau[1]), 7.0);
  x[0] = 0.1;
  EXPECT_EQ(c.Step(x, ReferencePreview<TwoLinkArm>(3), &tau).status, Status::kInvalidInput);
  EXPECT_EQ(c.Step(x, preview, &tau).status, Status::kConverged);
  IpoptNmpcOptions bad;
  bad.horizon = 0;
  EXPECT_THROW(OcpIpoptNmpc<TwoLinkArm>(TwoLinkArm(), bad), std::invalid_argument);
}

// The exact Hessian is OcpIpoptNmpc's: IpoptNmpc refuses it and the
// multiple-shooting transcription, naming the class to use; the exact
// Hessian and Ipopt's limited-memory one exclude each other.
TEST(OcpIpoptNmpc, OptionsNameTheClassThatHasThem) {
  auto message = [](const IpoptNmpcOptions& o) {
    try {
      IpoptNmpc<TwoLinkArm> c(TwoLinkArm(), o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(nothing thrown)");
  };
  IpoptNmpcOptions exact;
  exact.exact_hessian = true;
  EXPECT_NE(message(exact).find("no exact Hessian; OcpIpoptNmpc has"), std::string::npos)
      << message(exact);
  IpoptNmpcOptions shooting;
  shooting.transcription = IpoptNmpcOptions::Transcription::kMultipleShooting;
  EXPECT_NE(message(shooting).find("multiple shooting and OcpIpopt's condensed one are OcpIpoptNmpc"),
            std::string::npos)
      << message(shooting);
  IpoptNmpcOptions ocp_condensed;
  ocp_condensed.transcription = IpoptNmpcOptions::Transcription::kOcpCondensed;
  EXPECT_NE(message(ocp_condensed).find("are OcpIpoptNmpc"), std::string::npos)
      << message(ocp_condensed);
  EXPECT_EQ(OcpIpoptNmpc<TwoLinkArm>(TwoLinkArm(), ocp_condensed).name(),
            "ipopt_nmpc_ocp_condensed");
  // ... and OcpIpoptNmpc has it with multiple shooting only.
  try {
    OcpIpoptNmpc<TwoLinkArm> c(TwoLinkArm(), exact);
    ADD_FAILURE() << "the exact Hessian with the condensed transcription was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("exact_hessian needs transcription kMultipleShooting"),
              std::string::npos)
        << e.what();
  }
  exact.transcription = IpoptNmpcOptions::Transcription::kMultipleShooting;
  OcpIpoptNmpc<TwoLinkArm> c(TwoLinkArm(), exact);
  EXPECT_EQ(c.name(), "ipopt_nmpc_ocp_exact");
  IpoptNmpcOptions both = exact;
  both.ipopt.hessian = "limited-memory";
  EXPECT_THROW(OcpIpoptNmpc<TwoLinkArm>(TwoLinkArm(), both), std::invalid_argument);
}

// How often a step evaluates the GP (its values alone, and with its
// Jacobian), by the condensed OcpIpoptNmpc and by IpoptNmpc, counted by a
// wrapper around a 300-sample GP over 300 steps of each scenario at 20 %
// (printed for docs/ocp.md). The OCP layer's step evaluates it within 10 %
// as often (its values 1.35x as often before the condensed transcription
// stopped simulating outside Ipopt's passes), with the same closed loop.
// Release build only (under the sanitizers the GP's 600 steps take long).
#if !defined(__SANITIZE_ADDRESS__)
TEST(OcpIpoptNmpc, EvaluatesTheGpAboutAsOftenAsIpoptNmpc) {
  struct Counting : VelocityCorrection<TwoLinkArm> {
    std::shared_ptr<const VelocityCorrection<TwoLinkArm>> inner;
    mutable long values = 0, jacobians = 0;
    bool Evaluate(const State& x, const Joints& u, Joints* eta, Jacobian* J) const override {
      ++(J ? jacobians : values);
      return inner->Evaluate(x, u, eta, J);
    }
  };
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  ExcitationOptions e;
  e.steps = 300;
  const ArmGpModels gps =
      TrainArmGps(CollectArmTrainingData(TwoLinkArm(), nominal, e), PaperGpOptions());
  for (const char* scenario : {"paper", "torque_limited"}) {
    SCOPED_TRACE(scenario);
    IpoptNmpcOptions o;
    o.torque_limit = ScenarioTorqueLimit(scenario);
    auto ocp_gp = std::make_shared<Counting>(), dense_gp = std::make_shared<Counting>();
    ocp_gp->inner = dense_gp->inner = gps.ForwardCorrection();
    OcpIpoptNmpc<TwoLinkArm> ocp(nominal, o, ocp_gp);
    IpoptNmpc<TwoLinkArm> dense(nominal, o, dense_gp);
    const int steps = 300;
    const auto a = testing::RunScenarioLoop(&ocp, scenario, steps);
    const auto b = testing::RunScenarioLoop(&dense, scenario, steps);
    std::printf("%s: GP values / Jacobians a step: OcpIpoptNmpc %.2f / %.2f, IpoptNmpc %.2f / %.2f\n",
                scenario, double(ocp_gp->values) / steps, double(ocp_gp->jacobians) / steps,
                double(dense_gp->values) / steps, double(dense_gp->jacobians) / steps);
    EXPECT_EQ(a.failures + b.failures, 0);
    EXPECT_LT((a.rmse - b.rmse).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LE(ocp_gp->values, 1.1 * dense_gp->values);
    EXPECT_LE(ocp_gp->jacobians, 1.1 * dense_gp->jacobians);
  }
}
#endif

}  // namespace
}  // namespace nmpc
