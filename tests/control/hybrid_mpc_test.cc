#include "nmpc/control/hybrid_mpc.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "common/recorded_qps.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

ReferencePreview<TwoLinkArm> Preview(double t, double dt, int p) {
  ReferencePreview<TwoLinkArm> preview(p + 1);
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  for (int j = 0; j <= p; ++j) preview[j] = ref.Sample(t + j * dt);
  return preview;
}

// The linear model of the error state, written out: ddq = v_j held over each
// interval (a double integrator), zeta_{j+1} = zeta_j + e_j.
Eigen::VectorXd LinearPrediction(const Eigen::Vector4d& x, const ReferencePreview<TwoLinkArm>& r,
                                 const Eigen::VectorXd& V, double dt) {
  const int p = static_cast<int>(V.size()) / 2;
  Eigen::VectorXd Z(6 * p);
  Eigen::Vector2d q = x.head<2>(), dq = x.tail<2>(), zeta = Eigen::Vector2d::Zero();
  for (int j = 0; j < p; ++j) {
    const Eigen::Vector2d v = V.segment<2>(2 * j);
    zeta += r[j].q - q;
    q += dt * dq + 0.5 * dt * dt * v;
    dq += dt * v;
    Z.segment<2>(6 * j) = r[j + 1].q - q;
    Z.segment<2>(6 * j + 2) = r[j + 1].dq - dq;
    Z.segment<2>(6 * j + 4) = zeta;
  }
  return Z;
}

// Largest difference between the controller's nonlinear prediction (perfect
// nominal model) and the linear model, over a horizon of 10 intervals of dt.
double PredictionGap(double dt) {
  HybridMpcOptions o;
  o.discretization.dt = dt;
  const HybridMpc<TwoLinkArm> mpc(TwoLinkArm(), o);
  const Eigen::Vector4d x(0.4, -0.3, 1.2, -0.8);
  const auto preview = Preview(0.5, dt, o.horizon);
  Eigen::VectorXd V(2 * o.horizon);
  for (int j = 0; j < o.horizon; ++j) V.segment<2>(2 * j) << 3.0 - 0.5 * j, -2.0 + 0.3 * j;
  Eigen::VectorXd Z(6 * o.horizon);
  EXPECT_TRUE(mpc.Predict(x, Eigen::Vector2d::Zero(), preview, V, &Z));
  return (Z - LinearPrediction(x, preview, V, dt)).cwiseAbs().maxCoeff();
}

TEST(HybridMpc, PerfectModelPredictionIsTheLinearModelUpToTheTorqueHold) {
  const double gap = PredictionGap(0.01), half = PredictionGap(0.005);
  EXPECT_GT(gap, 0.0);        // torque held, not acceleration: not exact ...
  EXPECT_LT(gap, 2e-2);       // ... but close
  EXPECT_LE(half, 0.5 * gap); // and vanishing with dt
  EXPECT_LE(PredictionGap(0.0025), 0.5 * half);
}

TEST(HybridMpc, PredictionMatrixIsTheLinearModelSensitivity) {
  HybridMpcOptions o;
  const HybridMpc<TwoLinkArm> mpc(TwoLinkArm(), o);
  const double dt = o.discretization.dt;
  const Eigen::Vector4d x(0.1, 0.2, 0.3, 0.4);
  const auto preview = Preview(0.0, dt, o.horizon);
  Eigen::VectorXd V = Eigen::VectorXd::Zero(2 * o.horizon);
  const Eigen::VectorXd Z0 = LinearPrediction(x, preview, V, dt);
  for (int i = 0; i < V.size(); ++i) {
    V.setZero();
    V[i] = 1.0;  // linear: a unit change gives column i exactly
    const Eigen::VectorXd col = LinearPrediction(x, preview, V, dt) - Z0;
    EXPECT_LT((col - mpc.prediction_matrix().col(i)).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
}

TEST(HybridMpc, StepMinimisesTheLinearisedCost) {
  // The step's dV zeroes the gradient of (Z^ + M dV)' Q (Z^ + M dV) + V' R V.
  const HybridMpcOptions o;
  HybridMpc<TwoLinkArm> mpc(TwoLinkArm(), o);
  const Eigen::Vector4d x(0.7, 0.1, 0.0, 0.0);
  const auto preview = Preview(0.0, o.discretization.dt, o.horizon);
  Eigen::VectorXd V0 = mpc.warm_start(), Z(6 * o.horizon);
  ASSERT_TRUE(mpc.Predict(x, mpc.integral_state(), preview, V0, &Z));
  Eigen::Vector2d tau;
  ASSERT_EQ(mpc.Step(x, preview, &tau).status, Status::kSuccess);
  // V* from the normal equations, solved here independently: the applied
  // torque and the shifted warm start (V*(1..p-1), V*(p-1)) must match it.
  const Eigen::MatrixXd& M = mpc.prediction_matrix();
  const Eigen::VectorXd q = o.weights.state.replicate(o.horizon, 1);
  const Eigen::VectorXd r = o.weights.input.replicate(o.horizon, 1);
  Eigen::MatrixXd H = M.transpose() * q.asDiagonal() * M;
  H.diagonal() += r;
  const Eigen::VectorXd dV =
      H.ldlt().solve(-(M.transpose() * q.asDiagonal() * Z + r.cwiseProduct(V0)));
  const Eigen::VectorXd V = V0 + dV;
  const Eigen::Vector2d expected =
      TorqueFromAcceleration<TwoLinkArm, double>(TwoLinkArm(), x.head<2>(), x.tail<2>(),
                                                 V.head<2>());
  EXPECT_LT((tau - expected).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((mpc.warm_start().head(V.size() - 2) - V.tail(V.size() - 2)).norm(), 1e-9);
}

TEST(HybridMpc, BadInputAndOptions) {
  HybridMpc<TwoLinkArm> mpc(TwoLinkArm(), HybridMpcOptions{});
  auto preview = Preview(0.0, 0.01, 10);
  Eigen::Vector2d tau;
  Eigen::Vector4d x(0.1, 0.0, 0.0, 0.0);
  preview[7].dq[0] = NAN;
  EXPECT_EQ(mpc.Step(x, preview, &tau).status, Status::kInvalidInput);
  EXPECT_TRUE(tau.allFinite());
  EXPECT_EQ(mpc.Step(x, Preview(0.0, 0.01, 4), &tau).status, Status::kInvalidInput);

  HybridMpcOptions o;
  o.horizon = 0;
  EXPECT_THROW(HybridMpc<TwoLinkArm>(TwoLinkArm(), o), std::invalid_argument);
  o = HybridMpcOptions{};
  o.weights.input[1] = 0.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(2, &why));
  EXPECT_NE(why.find("R(1)"), std::string::npos);
  o = HybridMpcOptions{};
  o.weights.state = Diagonal({1, 1, 1});
  EXPECT_FALSE(o.IsValid(2, &why));
  EXPECT_NE(why.find("expected 6"), std::string::npos);
  o = HybridMpcOptions{};
  o.discretization.dt = -0.01;
  EXPECT_THROW(HybridMpc<TwoLinkArm>(TwoLinkArm(), o), std::invalid_argument);
}

TEST(HybridMpcTorqueLimits, KeepsTheArmWhereSaturationAloneLosesIt) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.3));
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(),
                              ScenarioLoopOptions("torque_limited"));
  HybridMpcOptions o;
  o.torque_limit = TorqueLimits();
  HybridMpc<TwoLinkArm> constrained(nominal, o);
  const auto& run = loop.Run(&constrained);
  EXPECT_EQ(run.failures, 0);
  EXPECT_LE(run.max_abs_tau[0], 25.0);
  EXPECT_LE(run.max_abs_tau[1], 7.0);
  // Measured 0.186 rad (q1) at 30 %: within 10 %.
  EXPECT_NEAR(run.rmse.maxCoeff(), 0.186, 0.0186) << run.rmse.transpose();
  EXPECT_GT(run.qp_iterations_mean, 0.0);  // the QP was active
  EXPECT_EQ(run.linearizations_mean, 0.0);
  // The unconstrained MPC with its output clipped (what the plant does to
  // it) loses the arm in the transient.
  HybridMpc<TwoLinkArm> clipped(nominal, HybridMpcOptions{});
  EXPECT_GT(loop.Run(&clipped).rmse[0], 1.0);
}

TEST(HybridMpcTorqueLimits, InactiveLimitsChangeNothing) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), PaperLoopOptions());
  HybridMpcOptions o;
  HybridMpc<TwoLinkArm> free(nominal, o);
  o.torque_limit = Eigen::Vector2d(1e4, 1e4);
  HybridMpc<TwoLinkArm> limited(nominal, o);
  const Eigen::Vector2d a = loop.Run(&free).rmse;
  const auto& run = loop.Run(&limited);
  EXPECT_EQ(run.rmse, a);
  EXPECT_EQ(run.qp_iterations_mean, 0.0);
}

TEST(HybridMpcTorqueLimits, EveryRecordedQpSolutionSatisfiesTheKktConditions) {
  const std::vector<testing::RecordedQp> qps = testing::RecordHybridMpcQps(0.3);
  ASSERT_GT(qps.size(), 20u);
  for (size_t k = 0; k < qps.size(); ++k) {
    const testing::RecordedQp& qp = qps[k];
    const Eigen::VectorXd grad = qp.H * qp.solution + qp.g;
    const double scale = 1.0 + qp.g.cwiseAbs().maxCoeff();
    int active = 0;
    for (int i = 0; i < grad.size(); ++i) {
      const double w = qp.solution[i];
      ASSERT_GE(w, qp.lo[i]);
      ASSERT_LE(w, qp.hi[i]);
      if (w <= qp.lo[i]) {
        EXPECT_GE(grad[i], -1e-9 * scale) << "qp " << k << " entry " << i;  // multiplier >= 0
        ++active;
      } else if (w >= qp.hi[i]) {
        EXPECT_LE(grad[i], 1e-9 * scale) << "qp " << k << " entry " << i;
        ++active;
      } else {
        EXPECT_LT(std::abs(grad[i]), 1e-9 * scale) << "qp " << k << " entry " << i;
      }
    }
    EXPECT_GT(active, 0) << "qp " << k;
  }
}

TEST(HybridMpcTorqueLimits, RejectsBadQpOptions) {
  HybridMpcOptions o;
  o.max_qp_iterations = 0;
  try {
    HybridMpc<TwoLinkArm> bad(TwoLinkArm(), o);
    ADD_FAILURE() << "max_qp_iterations = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_qp_iterations"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace nmpc
