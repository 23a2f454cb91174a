#include "nmpc/sim/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "nmpc/control/pd_id.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

// A controller that records what it was given and returns a constant torque.
class Recorder : public Controller<TwoLinkArm> {
 public:
  Recorder() { set_name("recorder"); }
  int horizon() const override { return 3; }
  void Reset() override { ++resets; }
  StepSummary Step(const State& x, const ReferencePreview<TwoLinkArm>& preview,
                   Joints* tau) override {
    last_x = x;
    last_preview = preview;
    *tau = Joints(1.0, -0.5);
    StepSummary s;
    s.linearizations = 2;
    s.qp_iterations = 5;
    s.ipopt_iterations = 3;
    s.status = steps++ == 4 ? Status::kSolverFailure : Status::kSuccess;
    return s;
  }
  int resets = 0, steps = 0;
  State last_x;
  ReferencePreview<TwoLinkArm> last_preview;
};

TEST(ClosedLoop, RecordsStepsPreviewAndMetrics) {
  ClosedLoopOptions<TwoLinkArm> o = PaperLoopOptions();
  o.steps = 10;
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), o);
  Recorder rec;
  const auto& run = loop.Run(&rec);
  ASSERT_EQ(run.steps.size(), 10u);
  EXPECT_EQ(rec.resets, 1);
  EXPECT_EQ(run.failures, 1);
  EXPECT_DOUBLE_EQ(run.linearizations_mean, 2.0);
  EXPECT_DOUBLE_EQ(run.qp_iterations_mean, 5.0);
  EXPECT_DOUBLE_EQ(run.ipopt_iterations_mean, 3.0);
  // Preview of the last step: t = 0.09 .. 0.12.
  ASSERT_EQ(rec.last_preview.size(), 4u);
  EXPECT_DOUBLE_EQ(rec.last_preview[3].q[0], M_PI / 3 * std::sin(0.12));
  EXPECT_DOUBLE_EQ(rec.last_preview[3].ddq[1], -M_PI / 6 * std::sin(0.12));
  EXPECT_EQ(run.steps[0].x, o.x0);
  EXPECT_EQ(run.steps[9].x, rec.last_x);
  // RMSE from the records, e sampled before each step's control.
  double s0 = 0, s1 = 0;
  for (const auto& st : run.steps) {
    s0 += std::pow(st.ref.q[0] - st.x[0], 2);
    s1 += std::pow(st.ref.q[1] - st.x[1], 2);
  }
  EXPECT_NEAR(run.rmse[0], std::sqrt(s0 / 10), 1e-15);
  EXPECT_NEAR(run.rmse[1], std::sqrt(s1 / 10), 1e-15);
  EXPECT_EQ(run.max_abs_tau, Eigen::Vector2d(1.0, 0.5));
  // The timing statistics are those of the recorded per-step times: the
  // median of 10 is the mean of the 5th and 6th smallest.
  std::vector<double> ms;
  for (const auto& st : run.steps) ms.push_back(st.control_ms);
  std::sort(ms.begin(), ms.end());
  EXPECT_DOUBLE_EQ(run.control_ms.median, 0.5 * (ms[4] + ms[5]));
  EXPECT_DOUBLE_EQ(run.control_ms.max, ms[9]);
}

TEST(ClosedLoop, RunsAreRepeatable) {
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), PaperLoopOptions());
  PdId<TwoLinkArm> pd(TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)), PdIdOptions{});
  const Eigen::Vector2d first = loop.Run(&pd).rmse;
  EXPECT_EQ(loop.Run(&pd).rmse, first);
}

TEST(ClosedLoop, RejectsBadOptions) {
  ClosedLoopOptions<TwoLinkArm> o = PaperLoopOptions();
  o.dt = 0.0;
  EXPECT_THROW(ClosedLoop<TwoLinkArm>(TwoLinkArm(), PaperReference(), o), std::invalid_argument);
  o = PaperLoopOptions();
  o.steps = 0;
  EXPECT_THROW(ClosedLoop<TwoLinkArm>(TwoLinkArm(), PaperReference(), o), std::invalid_argument);
  o = PaperLoopOptions();
  o.x0[2] = NAN;
  EXPECT_THROW(ClosedLoop<TwoLinkArm>(TwoLinkArm(), PaperReference(), o), std::invalid_argument);
}

}  // namespace
}  // namespace nmpc
