// An independent check of the predictive controllers' cost: a plain-double
// reference written from docs/paper_scenario.md ("The predictive controllers'
// cost") alone, with its own textbook RK4 and only the arm's public dynamics
// call, against |r|^2 of TrackingResidual<TwoLinkArm>::Evaluate.
#include "nmpc/control/tracking_residual.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "nmpc/control/controller.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/sim/paper_scenario.h"
#include "nmpc/sim/reference.h"

namespace nmpc {
namespace {

constexpr double kDt = 0.01;  // s, the control period of the spec

// Tolerance of the comparison, relative to the cost. Both sides evaluate the
// same formula in doubles, only with operations in a different order (the
// library's own discretisation vs. this file's RK4 loop; sqrt(Q) z then
// squared vs. Q z^2). Each RK4 step then differs by a few ulps of the state
// (~1e-16 relative); over p <= 10 steps of dt = 0.01 s the map's Lipschitz
// factor per step is about 1 + L dt, close to 1, so the states agree to
// ~1e-15, and the cost, a sum of squares with positive weights, to a few
// 1e-15 relative (measured: below 1e-15). 1e-12 leaves a factor of ~1000 for
// unlucky cancellation in e = q_ref - q, and is still more than four orders of
// magnitude below the smallest change any off-by-one in zeta or in the stage
// index makes here (about 4e-8 relative, zeta accumulated from e_{k+j+1} with
// the nmpc weights at p = 3; see
// ReferenceCost.IsSensitiveToOffByOnesInZetaAndStageIndex).
constexpr double kRelTol = 1e-12;

// How the reference orders zeta and the stages: the spec's order, and three
// off-by-one variants used only to show that the comparison would catch them.
enum class ZetaOrder {
  kSpec,            // zeta_{k+j+1} = zeta_{k+j} + e_{k+j}; z_{k+j+1} holds zeta_{k+j+1}
  kStaleInStage,    // z_{k+j+1} holds zeta_{k+j} (zeta updated after the stage is scored)
  kErrorAfterStep,  // zeta_{k+j+1} = zeta_{k+j} + e_{k+j+1} (e of the predicted state)
  kStagesFromZero   // scores z_{k+j}, j = 0 .. p-1, instead of z_{k+j+1}
};

using Vec4 = Eigen::Vector4d;

// xdot = f(x, u) of the model, through its public dynamics call only.
Vec4 Xdot(const TwoLinkArm& model, const Vec4& x, const Eigen::Vector2d& u) {
  Vec4 xd;
  const bool ok = model(x.data(), u.data(), xd.data());
  EXPECT_TRUE(ok);
  return xd;
}

// Classical RK4 from the textbook: `substeps` equal steps of h = dt / substeps
// with u held constant.
Vec4 Rk4(const TwoLinkArm& model, const Vec4& x0, const Eigen::Vector2d& u, double dt,
         int substeps) {
  const double h = dt / substeps;
  Vec4 x = x0;
  for (int s = 0; s < substeps; ++s) {
    const Vec4 k1 = Xdot(model, x, u);
    const Vec4 k2 = Xdot(model, x + 0.5 * h * k1, u);
    const Vec4 k3 = Xdot(model, x + 0.5 * h * k2, u);
    const Vec4 k4 = Xdot(model, x + h * k3, u);
    x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return x;
}

// The cost of docs/paper_scenario.md, "The predictive controllers' cost", in
// plain doubles: from the measured x_k and zeta_k, for j = 0 .. p-1
//   zeta_{k+j+1} = zeta_{k+j} + e_{k+j}      (e_{k+j} = q_ref(t_{k+j}) - q_{k+j})
//   x_{k+j+1}    = RK4(x_{k+j}, u_{k+j})
//   z_{k+j+1}    = (q_ref(t_{k+j+1}) - q_{k+j+1}, dq_ref(t_{k+j+1}) - dq_{k+j+1}, zeta_{k+j+1})
//   cost += z_{k+j+1}' Q z_{k+j+1} + u_{k+j}' R u_{k+j}
// with Q, R diagonal. preview[j] is the reference at t_k + j dt, j = 0 .. p.
double ReferenceCost(const TwoLinkArm& model, const Vec4& xk, const Eigen::Vector2d& zeta_k,
                     const ReferencePreview<TwoLinkArm>& preview, const Eigen::VectorXd& plan,
                     const Eigen::Matrix<double, 6, 1>& q_diag, const Eigen::Vector2d& r_diag,
                     int p, double dt, int substeps, ZetaOrder order = ZetaOrder::kSpec) {
  Vec4 x = xk;
  Eigen::Vector2d zeta = zeta_k;
  double cost = 0.0;
  for (int j = 0; j < p; ++j) {
    const Eigen::Vector2d u = plan.segment<2>(2 * j);
    const Eigen::Vector2d e_j = preview[j].q - x.head<2>();
    const Eigen::Vector2d zeta_before = zeta;
    if (order == ZetaOrder::kStagesFromZero) {
      Eigen::Matrix<double, 6, 1> z0;
      z0 << e_j, preview[j].dq - x.tail<2>(), zeta;
      for (int i = 0; i < 6; ++i) cost += q_diag[i] * z0[i] * z0[i];
    }
    if (order != ZetaOrder::kErrorAfterStep) zeta += e_j;
    x = Rk4(model, x, u, dt, substeps);
    const Eigen::Vector2d e_next = preview[j + 1].q - x.head<2>();
    if (order == ZetaOrder::kErrorAfterStep) zeta += e_next;
    Eigen::Matrix<double, 6, 1> z;
    z.head<2>() = e_next;
    z.segment<2>(2) = preview[j + 1].dq - x.tail<2>();
    z.tail<2>() = order == ZetaOrder::kStaleInStage ? zeta_before : zeta;
    if (order != ZetaOrder::kStagesFromZero) {
      for (int i = 0; i < 6; ++i) cost += q_diag[i] * z[i] * z[i];
    }
    for (int i = 0; i < 2; ++i) cost += r_diag[i] * u[i] * u[i];
  }
  return cost;
}

struct Weights {
  Eigen::Matrix<double, 6, 1> q;
  Eigen::Vector2d r;
};

// The hybrid mpc's tuning of the spec: Q = diag(1, 1, 4, 4, 3, 3),
// R = diag(0.002, 0.002).
Weights PaperMpcWeights() {
  Weights w;
  w.q << 1, 1, 4, 4, 3, 3;
  w.r << 0.002, 0.002;
  return w;
}

// The nmpc's tuning of the spec: Q = diag(5000, 5000, 20, 20, 0.5, 0.5),
// R = diag(0.1, 0.1).
Weights PaperNmpcWeights() {
  Weights w;
  w.q << 5000, 5000, 20, 20, 0.5, 0.5;
  w.r << 0.1, 0.1;
  return w;
}

// A random positive set, Q entries in [0.1, 10], R entries in [1e-3, 1].
Weights RandomWeights(std::mt19937* rng) {
  std::uniform_real_distribution<double> lq(std::log(0.1), std::log(10.0));
  std::uniform_real_distribution<double> lr(std::log(1e-3), std::log(1.0));
  Weights w;
  for (int i = 0; i < 6; ++i) w.q[i] = std::exp(lq(*rng));
  for (int i = 0; i < 2; ++i) w.r[i] = std::exp(lr(*rng));
  return w;
}

StageWeights ToStageWeights(const Weights& w) {
  StageWeights s;
  s.state = w.q;
  s.input = w.r;
  return s;
}

// One random evaluation point: x_k, zeta_k, t_k, and a torque plan.
struct Sample {
  Vec4 x;
  Eigen::Vector2d zeta;
  double t = 0.0;
  Eigen::VectorXd plan;
};

Sample RandomSample(int p, std::mt19937* rng) {
  std::uniform_real_distribution<double> q(-M_PI, M_PI), dq(-2.0, 2.0), zeta(-5.0, 5.0),
      t(0.0, 10.0), tau(-20.0, 20.0);
  Sample s;
  s.x << q(*rng), q(*rng), dq(*rng), dq(*rng);
  s.zeta << zeta(*rng), zeta(*rng);
  s.t = t(*rng);
  s.plan.resize(2 * p);
  for (int i = 0; i < 2 * p; ++i) s.plan[i] = tau(*rng);
  return s;
}

// The paper reference at t_k + j dt, j = 0 .. p.
ReferencePreview<TwoLinkArm> PaperPreview(double t_k, int p) {
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  ReferencePreview<TwoLinkArm> preview(p + 1);
  for (int j = 0; j <= p; ++j) preview[j] = ref.Sample(t_k + j * kDt);
  return preview;
}

// |r|^2 of TrackingResidual::Evaluate at a sample.
double LibraryCost(TrackingResidual<TwoLinkArm>* residual, const Sample& s,
                   const ReferencePreview<TwoLinkArm>& preview) {
  Eigen::VectorXd r(residual->residual_size());
  Eigen::MatrixXd J(residual->residual_size(), residual->input_size());
  EXPECT_TRUE(residual->Evaluate(s.x, s.zeta, preview, s.plan, &r, &J));
  return r.squaredNorm();
}

std::string Scientific(double v) {
  std::ostringstream os;
  os.precision(3);
  os << std::scientific << v;
  return os.str();
}

double RelativeDifference(double a, double b) {
  return std::abs(a - b) / std::max(std::abs(a), std::abs(b));
}

// The largest relative difference of all comparisons in this file (reported
// as a test property).
double g_max_rel_diff = 0.0;

// Reference vs. library over `samples` random points for one model, horizon,
// substep count and weights; returns the largest relative difference.
double CompareAtRandomPoints(const TwoLinkArm& model, int p, int substeps, const Weights& w,
                             unsigned seed, int samples) {
  std::mt19937 rng(seed);
  Discretization d;
  d.dt = kDt;
  d.substeps = substeps;
  TrackingResidual<TwoLinkArm> residual(model, p, d, ToStageWeights(w));
  EXPECT_EQ(residual.residual_size(), 8 * p);
  EXPECT_EQ(residual.input_size(), 2 * p);
  double worst = 0.0;
  for (int n = 0; n < samples; ++n) {
    const Sample s = RandomSample(p, &rng);
    const ReferencePreview<TwoLinkArm> preview = PaperPreview(s.t, p);
    const double lib = LibraryCost(&residual, s, preview);
    const double ref = ReferenceCost(model, s.x, s.zeta, preview, s.plan, w.q, w.r, p, kDt,
                                     substeps);
    const double rel = RelativeDifference(lib, ref);
    EXPECT_LE(rel, kRelTol) << "p = " << p << ", substeps = " << substeps << ", sample " << n
                            << ": library " << lib << ", reference " << ref;
    // The predicted states too, so that a disagreement says where it is.
    Vec4 x = s.x;
    for (int j = 0; j < p; ++j) {
      x = Rk4(model, x, s.plan.segment<2>(2 * j), kDt, substeps);
      EXPECT_LE((residual.predicted_state(j + 1) - x).norm(), 1e-13 * (1.0 + x.norm()))
          << "p = " << p << ", substeps = " << substeps << ", sample " << n << ", j = " << j + 1;
    }
    worst = std::max(worst, rel);
  }
  g_max_rel_diff = std::max(g_max_rel_diff, worst);
  ::testing::Test::RecordProperty("max_relative_difference", Scientific(g_max_rel_diff));
  return worst;
}

// The reference itself, by hand: with Q = 0 the cost is sum_j u_j' R u_j.
TEST(ReferenceCost, WithZeroStateWeightIsTheInputCost) {
  Weights w;
  w.q.setZero();
  w.r << 0.5, 2.0;
  const TwoLinkArm model;
  Eigen::VectorXd plan(4);
  plan << 1.0, -2.0, 3.0, 4.0;
  const ReferencePreview<TwoLinkArm> preview = PaperPreview(0.0, 2);
  const double cost = ReferenceCost(model, Vec4(0.3, -0.2, 0.1, 0.4), Eigen::Vector2d(1, 2),
                                    preview, plan, w.q, w.r, 2, kDt, 1);
  EXPECT_DOUBLE_EQ(cost, 0.5 * 1 + 2.0 * 4 + 0.5 * 9 + 2.0 * 16);
}

// The zeta recursion of the reference by hand: p = 1, only the zeta weight,
// zeta_{k+1} = zeta_k + (q_ref(t_k) - q_k).
TEST(ReferenceCost, IntegralStateIncludesTheMeasuredError) {
  Weights w;
  w.q << 0, 0, 0, 0, 1, 1;
  w.r << 1e-300, 1e-300;
  const TwoLinkArm model;
  const ReferencePreview<TwoLinkArm> preview = PaperPreview(1.0, 1);
  const Vec4 x(0.3, -0.2, 0.1, 0.4);
  const Eigen::Vector2d zeta(1.0, 2.0);
  const Eigen::Vector2d zeta1 = zeta + preview[0].q - x.head<2>();
  const double cost = ReferenceCost(model, x, zeta, preview, Eigen::VectorXd::Zero(2), w.q,
                                    w.r, 1, kDt, 1);
  EXPECT_NEAR(cost, zeta1.squaredNorm(), 1e-14);
}

// Exact model (Table I), paper mpc weights, horizon 10 and 3, one RK4 step
// per period (the controllers' default) and two substeps.
TEST(PredictiveCostReference, MatchesTrackingResidualExactModelPaperWeights) {
  const TwoLinkArm model;
  for (int p : {10, 3}) {
    for (int substeps : {1, 2}) {
      EXPECT_LE(CompareAtRandomPoints(model, p, substeps, PaperMpcWeights(),
                                      100 * p + substeps, 50),
                kRelTol);
    }
  }
}

// The paper's nominal model (delta = 0.2 on the ten parameters): the residual
// must use the model it is given, not the plant's.
TEST(PredictiveCostReference, MatchesTrackingResidualMismatchedModel) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  for (int p : {10, 3, 1}) {
    for (int substeps : {1, 2}) {
      EXPECT_LE(CompareAtRandomPoints(nominal, p, substeps, PaperMpcWeights(),
                                      200 * p + substeps, 50),
                kRelTol);
      EXPECT_LE(CompareAtRandomPoints(nominal, p, substeps, PaperNmpcWeights(),
                                      300 * p + substeps, 50),
                kRelTol);
    }
  }
}

// Random positive weights (each entry of Q and R different), both models, so
// that no entry's weight is matched to the wrong entry of z or u by chance.
TEST(PredictiveCostReference, MatchesTrackingResidualRandomWeights) {
  std::mt19937 rng(7);
  for (double delta : {0.0, 0.2}) {
    const TwoLinkArm model(TwoLinkArmParameters().Scaled(delta));
    for (int p : {10, 3}) {
      for (int substeps : {1, 2}) {
        const Weights w = RandomWeights(&rng);
        EXPECT_LE(CompareAtRandomPoints(model, p, substeps, w, rng(), 30), kRelTol);
      }
    }
  }
}

// The comparison is sensitive to the bugs it is meant to catch: a reference
// with zeta one step stale in z (z_{k+j+1} holding zeta_{k+j}), with zeta
// accumulated from the predicted error e_{k+j+1} instead of e_{k+j}, or with
// the stages z_{k+j}, j = 0 .. p-1, scored instead of j = 1 .. p, differs from
// |r|^2 by more than 1000 kRelTol at every sample (by 4e-8 .. 4e-2 relative,
// i.e. 4e4 .. 4e10 kRelTol), while the spec's order agrees within kRelTol.
TEST(ReferenceCost, IsSensitiveToOffByOnesInZetaAndStageIndex) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  const std::pair<const char*, Weights> tunings[2] = {{"mpc", PaperMpcWeights()},
                                                      {"nmpc", PaperNmpcWeights()}};
  for (const auto& [tuning, w] : tunings) {
    for (int p : {10, 3}) {
      std::mt19937 rng(40 + p);
      TrackingResidual<TwoLinkArm> residual(nominal, p, Discretization{}, ToStageWeights(w));
      double smallest[3] = {1e300, 1e300, 1e300};
      for (int n = 0; n < 50; ++n) {
        const Sample s = RandomSample(p, &rng);
        const ReferencePreview<TwoLinkArm> preview = PaperPreview(s.t, p);
        const double lib = LibraryCost(&residual, s, preview);
        EXPECT_LE(RelativeDifference(lib, ReferenceCost(nominal, s.x, s.zeta, preview, s.plan,
                                                        w.q, w.r, p, kDt, 1)),
                  kRelTol);
        const ZetaOrder wrong[3] = {ZetaOrder::kStaleInStage, ZetaOrder::kErrorAfterStep,
                                    ZetaOrder::kStagesFromZero};
        for (int v = 0; v < 3; ++v) {
          const double off = ReferenceCost(nominal, s.x, s.zeta, preview, s.plan, w.q, w.r, p,
                                           kDt, 1, wrong[v]);
          smallest[v] = std::min(smallest[v], RelativeDifference(lib, off));
        }
      }
      for (int v = 0; v < 3; ++v) {
        EXPECT_GT(smallest[v], 1e3 * kRelTol)
            << "variant " << v << ", " << tuning << " weights, p = " << p;
        ::testing::Test::RecordProperty(
            std::string("smallest_off_by_one_difference_variant") + std::to_string(v) + "_" +
                tuning + "_p" + std::to_string(p),
            Scientific(smallest[v]));
      }
    }
  }
}

}  // namespace
}  // namespace nmpc
