// The torque coordinates of the torque-limited hybrid MPC (hybrid_mpc.h,
// "Torque limits"): W = T V + c, T = blockdiag(M^(q^_j)), c_j = tau^_j - M^_j v^_j,
// frozen at the states q^_j, dq^_j predicted from the warm start V^.
//
// T and c are what HybridMpc::Predict(x, zeta, preview, V^, &Z, &T, &c)
// returns (public), and Step builds its QP from exactly that call
// (Predict(x, zeta_, preview, V_, &Z_, &T_, &c_), with zeta_ and V_ the
// integral_state() and warm_start() before the step), so the test repeats
// the call with the same arguments and gets the controller's own T and c.
//
// What is checked against what:
//  1. DirectTorques below: the torque the controller applies along its
//     prediction for accelerations V, computed here from the nominal model's
//     public terms only, tau_j = M^(q_j) v_j + C^(q_j, dq_j) + G^(q_j) + F^(dq_j),
//     with x_{j+1} from an RK4 roll-out written here (the controller's
//     discretization, ddq = M^-1 (tau - C - G - F)): no TorqueFromAcceleration,
//     no Discretize. Against it:
//     (a) W(V^) = T V^ + c equals DirectTorques(V^) at every stage
//         (|diff| <= 1e-10 (1 + |tau|): the same arithmetic up to rounding);
//     (b) dW/dV = T against central differences of DirectTorques at V^:
//         the diagonal blocks d tau_j / d v_j = M^(q^_j) (exact: tau_j is
//         affine in v_j, q_j does not depend on v_j), and the whole first
//         block row (tau_0 depends on v_0 alone, from the measured state);
//         |error| <= 1e-6 max |M^|. Below the block diagonal, T is zero by
//         construction and the direct map is not (v_i moves the states that
//         tau_j, j > i, is evaluated at): the documented approximation
//         ("M^ and c_j frozen at the predicted states"). Its size is printed,
//         and asserted to be a coupling of order dt (< 0.1 max |M^|; friction
//         alone gives b dt = 0.013 N m s^2 against max |M^| ~ 2.8 kg m^2, and
//         measured 0.01 max |M^| with the Coriolis terms), so that a change
//         that made the frozen model badly wrong would show.
//     (c) First-stage exactness at any V, not just V^: W_0(V) = DirectTorques(V)_0.
//  2. The QP in a closed loop of the torque-limited scenario (limits active):
//     (a) Hw = qp_hessian() against T^-T H T^-1 and gw = qp_gradient() against
//         -T^-T H e, e = T^-1 c + V*, with H = M'QM + R from prediction_matrix()
//         and the weights, and V* the unconstrained optimum solved here by LDLT
//         from the normal equations (relative 1e-9);
//     (b) the QP solution W = qp_solution() lies within the limits, and maps back
//         to the V the controller keeps: T_j v_j + c_j = W_j for j = 1 .. p-1
//         with v_j read from the shifted warm_start() after the step;
//     (c) the torque returned equals W_0 (the first stage is exact, so the
//         final clip changes nothing) and is within the limits.
//
// Tolerances: the values are the same floating-point operations in another
// order: 1e-10 relative (measured: 7e-15 N m for W(V^), 2e-15 for the
// mapped-back plan, 5e-16 for the applied torque); 1e-9 for the QP data,
// which go through 2 x 2 inverses and an LDLT solve of H (condition ~10;
// measured 5e-16). The central differences use h = 1e-6 max(1, |V_i|); on
// the affine blocks their error is rounding only, eps |tau| / h <=
// 1e-16 * 50 / 1e-6 = 5e-9 N m s^2 against max |M^| = 0.9 .. 2.8 kg m^2, far
// inside 1e-6 max |M^| (measured 8e-10 max |M^|). One entry of T off by
// 1e-3 must fail the same comparison.
#include "nmpc/control/hybrid_mpc.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

using Mpc = HybridMpc<TwoLinkArm>;
using TorqueMatrix = Eigen::Matrix<double, 2, Eigen::Dynamic>;

ReferencePreview<TwoLinkArm> Preview(double t, double dt, int p) {
  ReferencePreview<TwoLinkArm> preview(p + 1);
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  for (int j = 0; j <= p; ++j) preview[j] = ref.Sample(t + j * dt);
  return preview;
}

// xdot of the arm from the model's four public terms.
Eigen::Vector4d ArmRate(const TwoLinkArm& m, const Eigen::Vector4d& x, const Eigen::Vector2d& tau) {
  const Eigen::Vector2d q = x.head<2>(), dq = x.tail<2>();
  const Eigen::Matrix2d M = m.MassMatrix<double>(q);
  const Eigen::Vector2d rhs =
      tau - m.Coriolis<double>(q, dq) - m.Gravity<double>(q) - m.Friction<double>(dq);
  Eigen::Vector4d xdot;
  xdot << dq, M.ldlt().solve(rhs);
  return xdot;
}

// The torques along the prediction for accelerations V (see the header).
Eigen::VectorXd DirectTorques(const TwoLinkArm& m, const Discretization& d,
                              const Eigen::Vector4d& x0, const Eigen::VectorXd& V) {
  EXPECT_EQ(d.method, IntegrationMethod::kRk4);
  const int p = static_cast<int>(V.size()) / 2;
  Eigen::VectorXd tau(V.size());
  Eigen::Vector4d x = x0;
  const double h = d.dt / d.substeps;
  for (int j = 0; j < p; ++j) {
    const Eigen::Vector2d q = x.head<2>(), dq = x.tail<2>();
    const Eigen::Vector2d t = m.MassMatrix<double>(q) * V.segment<2>(2 * j) +
                              m.Coriolis<double>(q, dq) + m.Gravity<double>(q) +
                              m.Friction<double>(dq);
    tau.segment<2>(2 * j) = t;
    for (int s = 0; s < d.substeps; ++s) {
      const Eigen::Vector4d k1 = ArmRate(m, x, t), k2 = ArmRate(m, x + 0.5 * h * k1, t),
                            k3 = ArmRate(m, x + 0.5 * h * k2, t), k4 = ArmRate(m, x + h * k3, t);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
  }
  return tau;
}

// W = T V + c, block by block.
Eigen::VectorXd Transform(const TorqueMatrix& T, const Eigen::VectorXd& c,
                          const Eigen::VectorXd& V) {
  Eigen::VectorXd W(V.size());
  for (int j = 0; j < V.size() / 2; ++j) {
    W.segment<2>(2 * j) = T.middleCols<2>(2 * j) * V.segment<2>(2 * j) + c.segment<2>(2 * j);
  }
  return W;
}

Eigen::MatrixXd BlockDiagonal(const TorqueMatrix& T) {
  const int n = static_cast<int>(T.cols());
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < n / 2; ++j) D.block<2, 2>(2 * j, 2 * j) = T.middleCols<2>(2 * j);
  return D;
}

constexpr double kRelativeStep = 1e-6;
constexpr double kTolerance = 1e-6;  // times max |M^|

Eigen::MatrixXd CentralDifferences(const TwoLinkArm& m, const Discretization& d,
                                   const Eigen::Vector4d& x, const Eigen::VectorXd& V) {
  const int n = static_cast<int>(V.size());
  Eigen::MatrixXd D(n, n);
  Eigen::VectorXd Vp = V;
  for (int i = 0; i < n; ++i) {
    const double h = kRelativeStep * std::max(1.0, std::abs(V[i]));
    Vp[i] = V[i] + h;
    const double hp = Vp[i] - V[i];
    const Eigen::VectorXd plus = DirectTorques(m, d, x, Vp);
    Vp[i] = V[i] - h;
    const double hm = V[i] - Vp[i];
    const Eigen::VectorXd minus = DirectTorques(m, d, x, Vp);
    Vp[i] = V[i];
    D.col(i) = (plus - minus) / (hp + hm);
  }
  return D;
}

// The part of the direct map's Jacobian dW/dV = T claims: the block
// diagonal and the first block row. Max |D - T| there.
double ClaimedBlocksError(const Eigen::MatrixXd& D, const Eigen::MatrixXd& Tfull) {
  const int n = static_cast<int>(D.rows());
  double worst = (D.topRows(2) - Tfull.topRows(2)).cwiseAbs().maxCoeff();
  for (int j = 0; j < n / 2; ++j) {
    worst = std::max(worst,
                     (D.block<2, 2>(2 * j, 2 * j) - Tfull.block<2, 2>(2 * j, 2 * j)).cwiseAbs().maxCoeff());
  }
  return worst;
}

// Max |D| strictly below the block diagonal (what the frozen model leaves out).
double BelowBlockDiagonal(const Eigen::MatrixXd& D) {
  double worst = 0.0;
  for (int j = 1; j < D.rows() / 2; ++j) {
    worst = std::max(worst, D.block(2 * j, 0, 2, 2 * j).cwiseAbs().maxCoeff());
  }
  return worst;
}

TEST(HybridMpcTransform, TorqueCoordinatesAreTheTorqueAlongThePrediction) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.3));
  HybridMpcOptions o;
  o.torque_limit = TorqueLimits();
  const Mpc mpc(nominal, o);
  const int p = o.horizon, n = 2 * p;
  const Discretization& d = o.discretization;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  double worst_value = 0.0, worst_fd = 0.0, worst_coupling = 0.0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE(trial);
    const Eigen::Vector4d x(0.8 * unit(rng), 0.6 * unit(rng), 2.0 * unit(rng), 2.0 * unit(rng));
    const Eigen::Vector2d zeta(0.3 * unit(rng), 0.3 * unit(rng));
    const auto preview = Preview(0.41 * trial, d.dt, p);
    Eigen::VectorXd Vhat(n);  // accelerations up to 30 rad/s^2, as in the transient
    for (int i = 0; i < n; ++i) Vhat[i] = 30.0 * unit(rng);
    Eigen::VectorXd Z(6 * p), c(n);
    TorqueMatrix T(2, n);
    ASSERT_TRUE(mpc.Predict(x, zeta, preview, Vhat, &Z, &T, &c));

    // (a) The value at the linearisation point.
    const Eigen::VectorXd direct = DirectTorques(nominal, d, x, Vhat);
    const Eigen::VectorXd W = Transform(T, c, Vhat);
    const double value_error = (W - direct).cwiseAbs().maxCoeff();
    EXPECT_LE(value_error, 1e-10 * (1.0 + direct.cwiseAbs().maxCoeff()))
        << "W   " << W.transpose() << "\ntau " << direct.transpose();
    worst_value = std::max(worst_value, value_error);

    // (b) The derivative.
    const Eigen::MatrixXd D = CentralDifferences(nominal, d, x, Vhat);
    const Eigen::MatrixXd Tfull = BlockDiagonal(T);
    const double scale = Tfull.cwiseAbs().maxCoeff();
    const double fd_error = ClaimedBlocksError(D, Tfull);
    EXPECT_LE(fd_error, kTolerance * scale) << "dW/dV =\n" << Tfull << "\nfd =\n" << D;
    Eigen::MatrixXd off = Tfull;
    off(2 * (p - 1) + 1, 2 * (p - 1)) += 1e-3;  // one entry of the last block
    EXPECT_GT(ClaimedBlocksError(D, off), kTolerance * scale);
    worst_fd = std::max(worst_fd, fd_error / scale);
    const double coupling = BelowBlockDiagonal(D) / scale;
    EXPECT_GT(coupling, 0.0);  // the finite differences do see the states move
    EXPECT_LT(coupling, 0.1);
    worst_coupling = std::max(worst_coupling, coupling);

    // (c) The first stage at another plan: exact, not linearised.
    Eigen::VectorXd V = Vhat;
    for (int i = 0; i < n; ++i) V[i] += 10.0 * unit(rng);
    const Eigen::Vector2d w0 = Transform(T, c, V).head<2>();
    const Eigen::Vector2d t0 = DirectTorques(nominal, d, x, V).head<2>();
    EXPECT_LE((w0 - t0).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + t0.cwiseAbs().maxCoeff()));
  }
  std::printf(
      "W(V^) vs direct torque: max |diff| %.3g N m; dW/dV (claimed blocks) vs central "
      "differences: max error %.3g of max|M^| (tolerance %.0e); neglected coupling below the "
      "block diagonal: up to %.3g of max|M^|\n",
      worst_value, worst_fd, kTolerance, worst_coupling);
}

TEST(HybridMpcTransform, ActiveLimitQpMapsBackToTheControllersPlan) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.3));
  HybridMpcOptions o;
  o.torque_limit = TorqueLimits();
  const Eigen::Vector2d L = TorqueLimits();
  Mpc mpc(nominal, o);
  const int p = o.horizon, n = 2 * p;
  const Discretization& d = o.discretization;
  // H = M'QM + R, independently of the controller's gains.
  const Eigen::MatrixXd& Mz = mpc.prediction_matrix();
  const Eigen::VectorXd qd = o.weights.state.replicate(p, 1);
  const Eigen::VectorXd rd = o.weights.input.replicate(p, 1);
  Eigen::MatrixXd H = Mz.transpose() * qd.asDiagonal() * Mz;
  H.diagonal() += rd;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);

  const ClosedLoopOptions<TwoLinkArm> lo = ScenarioLoopOptions("torque_limited");
  const TwoLinkArm plant;
  const Discretization plant_d{lo.dt, lo.plant_substeps, IntegrationMethod::kRk4};
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  ReferencePreview<TwoLinkArm> preview(p + 1);
  Eigen::Vector4d x = lo.x0, next;
  int active = 0, at_bound = 0;
  double worst_qp = 0.0, worst_map = 0.0, worst_tau = 0.0, worst_excess = 0.0;
  for (int k = 0; k < 200; ++k) {
    SCOPED_TRACE(k);
    for (int j = 0; j <= p; ++j) preview[j] = ref.Sample(lo.dt * (k + j));
    const Eigen::VectorXd Vhat = mpc.warm_start();
    const Eigen::Vector2d zeta = mpc.integral_state();
    Eigen::VectorXd Z(6 * p), c(n);
    TorqueMatrix T(2, n);
    ASSERT_TRUE(mpc.Predict(x, zeta, preview, Vhat, &Z, &T, &c));
    Eigen::Vector2d tau;
    const StepSummary s = mpc.Step(x, preview, &tau);
    // kMaxIterations: the box QP stopped at its cap with a feasible iterate;
    // the checks below hold for any W the controller keeps.
    ASSERT_TRUE(s.status == Status::kSuccess || s.status == Status::kMaxIterations)
        << static_cast<int>(s.status) << " " << s.message;
    EXPECT_TRUE((tau.cwiseAbs().array() <= L.array()).all()) << tau.transpose();
    if (mpc.qp_active()) {
      ++active;
      // (a) The QP data from T, c and the unconstrained optimum.
      const Eigen::VectorXd Vstar =
          Vhat + ldlt.solve(-(Mz.transpose() * qd.asDiagonal() * Z + rd.cwiseProduct(Vhat)));
      Eigen::MatrixXd Tinv = Eigen::MatrixXd::Zero(n, n);
      for (int j = 0; j < p; ++j) {
        Tinv.block<2, 2>(2 * j, 2 * j) = T.middleCols<2>(2 * j).inverse();
      }
      const Eigen::VectorXd e = Tinv * c + Vstar;
      const Eigen::MatrixXd Hw = Tinv.transpose() * H * Tinv;
      const Eigen::VectorXd gw = -(Tinv.transpose() * (H * e));
      const double eh = (mpc.qp_hessian() - Hw).cwiseAbs().maxCoeff() / Hw.cwiseAbs().maxCoeff();
      const double eg = (mpc.qp_gradient() - gw).cwiseAbs().maxCoeff() / gw.cwiseAbs().maxCoeff();
      EXPECT_LE(eh, 1e-9);
      EXPECT_LE(eg, 1e-9);
      worst_qp = std::max({worst_qp, eh, eg});
      // (b) The solution within the box, and mapped back to the kept plan:
      // warm_start() is the step's V shifted, so block j-1 is v_j.
      const Eigen::VectorXd& W = mpc.qp_solution();
      for (int j = 0; j < p; ++j) {
        EXPECT_TRUE((W.segment<2>(2 * j).cwiseAbs().array() <= L.array()).all()) << "stage " << j;
      }
      Eigen::VectorXd Vnew(n);
      Vnew.tail(n - 2) = mpc.warm_start().head(n - 2);
      Vnew.head<2>() = T.leftCols<2>().inverse() * (W.head<2>() - c.head<2>());  // not kept
      const Eigen::VectorXd Wback = Transform(T, c, Vnew);
      const double em = (Wback - W).tail(n - 2).cwiseAbs().maxCoeff() / (1.0 + L.maxCoeff());
      EXPECT_LE(em, 1e-10);
      worst_map = std::max(worst_map, em);
      // (c) The applied torque is the QP's first stage.
      const double et = (tau - W.head<2>()).cwiseAbs().maxCoeff() / (1.0 + L.maxCoeff());
      EXPECT_LE(et, 1e-10) << "tau " << tau.transpose() << " W_0 " << W.head<2>().transpose();
      worst_tau = std::max(worst_tau, et);
      if (((W.head<2>().cwiseAbs() - L).array() >= -1e-12).any()) ++at_bound;
      // Measured, not asserted: how far the direct torque of the kept plan
      // (states re-predicted, not frozen) leaves the box at later stages.
      const Eigen::VectorXd direct = DirectTorques(nominal, d, x, Vnew);
      for (int j = 0; j < p; ++j) {
        worst_excess = std::max(
            worst_excess, (direct.segment<2>(2 * j).cwiseAbs() - L).maxCoeff());
      }
    }
    Discretize(plant, plant_d, x.data(), tau.data(), next.data());
    x = next;
  }
  EXPECT_GT(active, 10);    // the transient drives the limits
  EXPECT_GT(at_bound, 0);   // ... and the applied torque sits on one
  std::printf(
      "%d active QPs (%d with tau_0 on a limit): Hw, gw vs T^-T H T^-1, -T^-T H e: %.3g; "
      "T V + c vs W: %.3g; tau vs W_0: %.3g; direct torque of the kept plan beyond the "
      "limits: up to %.3g N m (frozen-state linearisation)\n",
      active, at_bound, worst_qp, worst_map, worst_tau, worst_excess);
}

}  // namespace
}  // namespace nmpc
