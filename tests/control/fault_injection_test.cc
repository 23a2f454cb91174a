// Fault injection for every controller (issue: trustworthy under faults):
// a nominal model that returns NaN in the middle of a prediction, a
// singular nominal mass matrix, a learned correction that fails, a
// reference that jumps. Each gives its documented status (model failure
// while the fault lasts), a finite torque within the limits, and the loop
// goes on; once the fault clears, the controller recovers. (Ipopt capped at
// one iteration or a tiny CPU time: tests/ipopt/ipopt_nmpc_test.cc; a GP
// whose training set is degenerate is rejected at set-up:
// tests/gp/gaussian_process_test.cc and below.)
#include <cmath>
#include <limits>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/hybrid_mpc.h"
#include "nmpc/control/pd_id.h"
#include "nmpc/gp/gaussian_process.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

// What the faulty model does while armed.
struct Fault {
  enum Kind { kNone, kNanAtCall, kSingularMass } kind = kNone;
  long calls = 0;    // model evaluations since arming
  long nan_at = 0;   // kNanAtCall: this evaluation returns NaN
};

// The paper's arm (20 % mismatch) with a switchable fault, shared by every
// copy of the model (controllers keep their own copy).
class FaultyArm {
 public:
  static constexpr int kNq = 2, kNx = 4, kNu = 2;
  template <typename T>
  using Vec2 = Eigen::Matrix<T, 2, 1>;

  explicit FaultyArm(std::shared_ptr<Fault> fault)
      : arm_(TwoLinkArmParameters().Scaled(0.2)), fault_(std::move(fault)) {}

  template <typename T>
  Eigen::Matrix<T, 2, 2> MassMatrix(const Vec2<T>& q) const {
    if (fault_->kind == Fault::kSingularMass) return Eigen::Matrix<T, 2, 2>::Zero();
    return arm_.MassMatrix(q);
  }
  template <typename T>
  Vec2<T> Coriolis(const Vec2<T>& q, const Vec2<T>& dq) const {
    return arm_.Coriolis(q, dq);
  }
  template <typename T>
  Vec2<T> Gravity(const Vec2<T>& q) const {
    Vec2<T> g = arm_.Gravity(q);
    if (fault_->kind == Fault::kNanAtCall && ++fault_->calls == fault_->nan_at) {
      g[0] = T(std::numeric_limits<double>::quiet_NaN());
    }
    return g;
  }
  template <typename T>
  Vec2<T> Friction(const Vec2<T>& dq) const {
    return arm_.Friction(dq);
  }
  template <typename T>
  bool operator()(const T* x, const T* u, T* xdot) const {
    return ManipulatorDynamics(*this, x, u, xdot);
  }

 private:
  TwoLinkArm arm_;
  std::shared_ptr<Fault> fault_;
};

struct FaultRun {
  int failures_while_armed = 0, failures_after = 0, messages_while_armed = 0;
  bool finite_and_bounded = true;
  std::vector<Status> statuses;
};

// 300 steps of the torque-limited scenario; the fault is armed (re-armed
// at the start of every step, so each armed step sees it) for steps
// 100 .. 109, with the reference jumping by 1 rad at step 200.
FaultRun Drive(Controller<FaultyArm>* c, Fault* fault, Fault::Kind kind, long nan_at) {
  const TwoLinkArm plant;
  const Discretization plant_d{0.01, 10, IntegrationMethod::kRk4};
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  const Eigen::Vector2d limit = TorqueLimits();
  ReferencePreview<FaultyArm> preview(c->horizon() + 1);
  Eigen::Vector4d x = PaperLoopOptions().x0, next;
  Eigen::Vector2d tau;
  FaultRun run;
  for (int k = 0; k < 300; ++k) {
    for (size_t j = 0; j < preview.size(); ++j) {
      const auto r = ref.Sample(0.01 * (k + static_cast<int>(j)));
      preview[j] = {r.q, r.dq, r.ddq};
      if (k + static_cast<int>(j) >= 200) preview[j].q[0] += 1.0;  // the jump
    }
    const bool armed = k >= 100 && k < 110;
    fault->kind = armed ? kind : Fault::kNone;
    fault->calls = 0;
    fault->nan_at = nan_at;
    c->Prepare(preview);
    const StepSummary s = c->Feedback(x, preview, &tau);
    fault->kind = Fault::kNone;
    run.statuses.push_back(s.status);
    if (IsFailure(s.status)) ++(armed ? run.failures_while_armed : run.failures_after);
    if (armed && s.message[0] != '\0') ++run.messages_while_armed;
    if (!tau.allFinite() || (tau.cwiseAbs().array() > limit.array()).any()) {
      run.finite_and_bounded = false;
    }
    EXPECT_TRUE(Discretize(plant, plant_d, x.data(), tau.data(), next.data()));
    x = next;
  }
  return run;
}

using Factory = std::function<std::unique_ptr<Controller<FaultyArm>>(std::shared_ptr<Fault>)>;

std::vector<std::pair<std::string, Factory>> Controllers() {
  const Eigen::VectorXd limit = TorqueLimits();
  return {
      {"pd_id",
       [=](std::shared_ptr<Fault> f) {
         PdIdOptions o;
         o.torque_limit = limit;
         return std::make_unique<PdId<FaultyArm>>(FaultyArm(f), o);
       }},
      {"mpc",
       [=](std::shared_ptr<Fault> f) {
         HybridMpcOptions o;
         o.torque_limit = limit;
         return std::make_unique<HybridMpc<FaultyArm>>(FaultyArm(f), o);
       }},
      {"nmpc",
       [=](std::shared_ptr<Fault> f) {
         GaussNewtonNmpcOptions o;
         o.torque_limit = limit;
         return std::make_unique<GaussNewtonNmpc<FaultyArm>>(FaultyArm(f), o);
       }},
      {"nmpc_rti",
       [=](std::shared_ptr<Fault> f) {
         GaussNewtonNmpcOptions o;
         o.torque_limit = limit;
         o.real_time_iteration = true;
         return std::make_unique<GaussNewtonNmpc<FaultyArm>>(FaultyArm(f), o);
       }},
  };
}

TEST(FaultInjection, NanInTheMiddleOfThePrediction) {
  for (const auto& [name, make] : Controllers()) {
    auto fault = std::make_shared<Fault>();
    auto c = make(fault);
    // pd_id evaluates the model once a step (at the measured state); the
    // predictive controllers about 40 (10 stages x 4 RK4 stages): call 17
    // is in the middle of the horizon.
    const long at = name == "pd_id" ? 1 : 17;
    const FaultRun run = Drive(c.get(), fault.get(), Fault::kNanAtCall, at);
    EXPECT_TRUE(run.finite_and_bounded) << name;
    if (name == "nmpc_rti") {
      // The NaN falls in the preparation (about x^): the feedback phase
      // linearises at the measured state instead and says so.
      EXPECT_EQ(run.failures_while_armed, 0);
      EXPECT_EQ(run.messages_while_armed, 10);
    } else {
      EXPECT_GT(run.failures_while_armed, 0) << name;
    }
    for (int k = 100; k < 110; ++k) {
      EXPECT_TRUE(run.statuses[k] == Status::kModelFailure || !IsFailure(run.statuses[k]))
          << name << " step " << k << ": " << StatusName(run.statuses[k]);
    }
    // Recovered: no failure after the fault clears, through the jump too.
    for (int k = 112; k < 300; ++k) {
      EXPECT_FALSE(IsFailure(run.statuses[k])) << name << " step " << k;
    }
  }
}

TEST(FaultInjection, SingularNominalMassMatrix) {
  for (const auto& [name, make] : Controllers()) {
    auto fault = std::make_shared<Fault>();
    auto c = make(fault);
    const FaultRun run = Drive(c.get(), fault.get(), Fault::kSingularMass, 0);
    EXPECT_TRUE(run.finite_and_bounded) << name;
    for (int k = 100; k < 110; ++k) {
      // pd_id needs only M v (finite: zero), so it may succeed; the others
      // invert M in their prediction and must report it.
      if (name != "pd_id") {
        EXPECT_EQ(run.statuses[k], Status::kModelFailure) << name << " step " << k;
      }
    }
    for (int k = 112; k < 300; ++k) {
      EXPECT_FALSE(IsFailure(run.statuses[k])) << name << " step " << k;
    }
  }
}

// Learned corrections that fail while armed: the GP controllers' path.
class FailingForward : public VelocityCorrection<TwoLinkArm> {
 public:
  explicit FailingForward(const bool* armed) : armed_(armed) {}
  bool Evaluate(const State&, const Joints&, Joints* eta, Jacobian* jac) const override {
    eta->setZero();
    if (jac) jac->setZero();
    if (*armed_) (*eta)[1] = std::numeric_limits<double>::quiet_NaN();
    return true;
  }

 private:
  const bool* armed_;
};

class FailingInverse : public AccelerationCorrection<TwoLinkArm> {
 public:
  explicit FailingInverse(const bool* armed) : armed_(armed) {}
  bool Evaluate(const State&, const Joints&, Joints* eta) const override {
    eta->setZero();
    return !*armed_;
  }

 private:
  const bool* armed_;
};

TEST(FaultInjection, LearnedCorrectionFails) {
  bool armed = false;
  auto fwd = std::make_shared<FailingForward>(&armed);
  auto inv = std::make_shared<FailingInverse>(&armed);
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  GaussNewtonNmpcOptions rti;
  rti.real_time_iteration = true;
  std::vector<std::unique_ptr<Controller<TwoLinkArm>>> cs;
  cs.push_back(std::make_unique<PdId<TwoLinkArm>>(nominal, PdIdOptions{}, inv));
  cs.push_back(std::make_unique<HybridMpc<TwoLinkArm>>(nominal, HybridMpcOptions{}, fwd, inv));
  cs.push_back(std::make_unique<GaussNewtonNmpc<TwoLinkArm>>(nominal, GaussNewtonNmpcOptions{}, fwd));
  cs.push_back(std::make_unique<GaussNewtonNmpc<TwoLinkArm>>(nominal, rti, fwd));
  for (auto& c : cs) {
    ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), PaperLoopOptions());
    // Armed for the whole run: every step falls back, with finite torques.
    armed = true;
    const auto& bad = loop.Run(c.get());
    EXPECT_EQ(bad.failures, static_cast<int>(bad.steps.size())) << c->name();
    for (const auto& s : bad.steps) {
      ASSERT_TRUE(s.tau.allFinite()) << c->name();
      EXPECT_EQ(s.summary.status, Status::kModelFailure) << c->name();
    }
    armed = false;
    EXPECT_EQ(loop.Run(c.get()).failures, 0) << c->name();
  }
}

// A learned correction whose Jacobian lies: it reverses the torque's effect
// on the velocity (eta = -0.05 tau, five times the nominal dt M^-1 tau) but
// reports a zero Jacobian. The Gauss-Newton direction from the nominal
// sensitivity then raises the true cost at every trial step: the line
// search fails, which the step reports as line_search_failed (not a
// failure: the last accepted plan, here the gravity start, is applied).
class LyingForward : public VelocityCorrection<TwoLinkArm> {
 public:
  bool Evaluate(const State&, const Joints& u, Joints* eta, Jacobian* jac) const override {
    *eta = -0.05 * u;
    if (jac) jac->setZero();
    return true;
  }
};

TEST(FaultInjection, WrongJacobianEndsInAFailedLineSearch) {
  GaussNewtonNmpcOptions o;
  o.cost_resolution = 0.0;  // no early stop: the line search must decide
  GaussNewtonNmpc<TwoLinkArm> c(TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)), o,
                                std::make_shared<LyingForward>());
  ReferencePreview<TwoLinkArm> preview(c.horizon() + 1);
  for (size_t j = 0; j < preview.size(); ++j) preview[j] = PaperReference().Sample(0.01 * j);
  Eigen::Vector2d tau;
  const StepSummary s = c.Step(PaperLoopOptions().x0, preview, &tau);
  EXPECT_EQ(s.status, Status::kLineSearchFailed) << s.message;
  EXPECT_STREQ(StatusName(s.status), "line_search_failed");
  EXPECT_FALSE(IsFailure(s.status));
  EXPECT_EQ(s.linearizations, 1);  // the first direction already fails
  EXPECT_TRUE(tau.allFinite());
}

TEST(FaultInjection, DegenerateGpTrainingSetIsRejectedAtSetUp) {
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(10, 2);  // ten copies of one point
  Eigen::VectorXd y = Eigen::VectorXd::LinSpaced(10, 0.0, 1.0);
  try {
    GaussianProcess::Fit(X, y, GpOptions{});
    ADD_FAILURE() << "a degenerate training set was fitted";
  } catch (const std::invalid_argument& e) {
    // Named: two of the rows, which are the same point.
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("GP data: rows ", 0), 0u) << what;
    EXPECT_NE(what.find(" have identical inputs"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace nmpc
