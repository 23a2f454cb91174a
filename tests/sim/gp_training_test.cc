#include "nmpc/sim/gp_training.h"

#include <unistd.h>

#include <cstdio>
#include <stdexcept>

#include <gtest/gtest.h>

#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

constexpr double kDelta = 0.3;

const TwoLinkArm& Nominal() {
  static const TwoLinkArm arm(TwoLinkArmParameters().Scaled(kDelta));
  return arm;
}

// The paper's four GPs at 30 % mismatch. ctest runs each test in its own
// process, so the first one trains and saves them in NMPC_TEST_CACHE_DIR
// (emptied by a ctest fixture at the start of every run; saved under a
// private key, then renamed into place, so that parallel tests never read
// half a file) and the others load them.
const ArmGpModels& Models() {
  static const ArmGpModels m = [] {
    const std::string dir = NMPC_TEST_CACHE_DIR, key = "gp_training_test_models";
    if (ArmGpFilesExist(dir, key)) {
      try {
        return LoadArmGps(dir, key);
      } catch (const std::exception&) {
        // fall through and train
      }
    }
    ArmGpModels trained =
        TrainArmGps(CollectArmTrainingData(TwoLinkArm(), Nominal(), ExcitationOptions{}),
                    PaperGpOptions());
    const std::string mine = key + "_" + std::to_string(::getpid());
    SaveArmGps(trained, dir, mine);
    for (const char* f : {"fd_q1", "fd_q2", "id_q1", "id_q2"}) {
      std::rename((dir + "/" + mine + "_" + f + ".gp").c_str(),
                  (dir + "/" + key + "_" + f + ".gp").c_str());
    }
    return trained;
  }();
  return m;
}

ClosedLoopResult<TwoLinkArm> RunLoop(const std::string& name, const TwoLinkArm& nominal,
                                 const ArmGpModels* gps) {
  auto c = MakeArmController(name, nominal, gps);
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), PaperLoopOptions());
  ClosedLoopResult<TwoLinkArm> r = loop.Run(c.get());
  EXPECT_EQ(r.failures, 0) << name;
  EXPECT_FALSE(r.plant_diverged) << name;
  return r;
}

TEST(GpTraining, DataSetsHaveTheDocumentedShapeAndAreSeeded) {
  ExcitationOptions o;
  o.steps = 200;
  const ArmTrainingData a = CollectArmTrainingData(TwoLinkArm(), Nominal(), o);
  EXPECT_EQ(a.forward_inputs.rows(), 200);
  EXPECT_EQ(a.forward_inputs.cols(), 6);
  EXPECT_EQ(a.inverse_targets.cols(), 2);
  EXPECT_EQ(CollectArmTrainingData(TwoLinkArm(), Nominal(), o).forward_targets,
            a.forward_targets);
  o.seed = 2;
  EXPECT_NE(CollectArmTrainingData(TwoLinkArm(), Nominal(), o).forward_targets,
            a.forward_targets);
  // With a perfect model the forward residual is the plant's RK4 (10
  // substeps) against the model's RK4 (1 step): tiny, not zero.
  const ArmTrainingData exact = CollectArmTrainingData(TwoLinkArm(), TwoLinkArm(), o);
  EXPECT_LT(exact.forward_targets.cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT(exact.forward_targets.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(a.forward_targets.cwiseAbs().maxCoeff(), 1e-2);
  // ... and exactly zero when the prediction map is the plant's, at any
  // number of substeps (3 and 3: the run uses the fields, not 10 and 1).
  ExcitationOptions same = o;
  same.plant_substeps = same.prediction_substeps = 3;
  EXPECT_EQ(CollectArmTrainingData(TwoLinkArm(), TwoLinkArm(), same)
                .forward_targets.cwiseAbs()
                .maxCoeff(),
            0.0);
  same.prediction_substeps = 10;  // 3 against 10 substeps: not zero
  EXPECT_GT(CollectArmTrainingData(TwoLinkArm(), TwoLinkArm(), same)
                .forward_targets.cwiseAbs()
                .maxCoeff(),
            1e-9);
  // The run starts where it is told: the first input is the start state.
  ExcitationOptions moved = o;
  moved.start << 0.4, -0.3, 0.2, 0.1;
  const ArmTrainingData m = CollectArmTrainingData(TwoLinkArm(), Nominal(), moved);
  EXPECT_EQ(m.forward_inputs.row(0).head<4>().transpose(), moved.start);
  EXPECT_EQ(a.forward_inputs.row(0).head<4>().transpose(), Eigen::Vector4d(M_PI / 4, 0, 0, 0));
  // Bad options are refused, naming the field.
  ExcitationOptions bad = o;
  bad.plant_substeps = 0;
  EXPECT_THROW(CollectArmTrainingData(TwoLinkArm(), Nominal(), bad), std::invalid_argument);
}

TEST(GpTraining, ModelsPredictTheResidualsOfAFreshRun) {
  const ArmGpModels& m = Models();
  ASSERT_EQ(m.forward.size(), 2u);
  ASSERT_EQ(m.inverse.size(), 2u);
  // On a fresh excitation run (another seed) the GPs explain most of the
  // residual's variance.
  ExcitationOptions o;
  o.seed = 7;
  o.steps = 300;
  const ArmTrainingData test = CollectArmTrainingData(TwoLinkArm(), Nominal(), o);
  for (int j = 0; j < 2; ++j) {
    double err = 0.0, var = 0.0;
    const Eigen::VectorXd y = test.forward_targets.col(j);
    for (int k = 0; k < y.size(); ++k) {
      const Eigen::VectorXd in = test.forward_inputs.row(k).transpose();
      err += std::pow(m.forward[j].Mean(in) - y[k], 2);
      var += std::pow(y[k] - y.mean(), 2);
    }
    EXPECT_LT(err, 0.1 * var) << "forward GP of joint " << j;
  }
}

TEST(GpTraining, SaveAndLoadRoundTrip) {
  const std::string dir = ::testing::TempDir();
  SaveArmGps(Models(), dir, "gp_training_test");
  ASSERT_TRUE(ArmGpFilesExist(dir, "gp_training_test"));
  const ArmGpModels back = LoadArmGps(dir, "gp_training_test");
  const Eigen::VectorXd x = Models().forward[0].input_mean();
  EXPECT_EQ(back.forward[1].Mean(x), Models().forward[1].Mean(x));
  EXPECT_EQ(back.inverse[0].Mean(x), Models().inverse[0].Mean(x));
  EXPECT_FALSE(ArmGpFilesExist(dir, "no_such_key"));
  EXPECT_THROW(LoadArmGps(dir, "no_such_key"), std::runtime_error);
}

TEST(GpControllers, GpIdAndGpNmpcTrackBetterThanTheirParentsAt30Percent) {
  const double pd = RunLoop("pd_id", Nominal(), nullptr).rmse.mean();
  const double gp_id = RunLoop("gp_id", Nominal(), &Models()).rmse.mean();
  EXPECT_LT(gp_id, 0.5 * pd);
  const double nmpc = RunLoop("nmpc", Nominal(), nullptr).rmse.mean();
  const Eigen::Vector2d gp_nmpc = RunLoop("gp_nmpc", Nominal(), &Models()).rmse;
  EXPECT_LT(gp_nmpc.mean(), 0.8 * nmpc);
  // Its real-time iteration (one Gauss-Newton step a control step) tracks
  // within 0.5 % of it on each joint.
  const Eigen::Vector2d rti = RunLoop("gp_nmpc_rti", Nominal(), &Models()).rmse;
  EXPECT_LT((rti - gp_nmpc).cwiseAbs().maxCoeff(), 0.005 * gp_nmpc.minCoeff())
      << rti.transpose() << " vs " << gp_nmpc.transpose();
}

TEST(GpControllers, GpMpcRemovesTheMismatch) {
  // The hybrid MPC's full-run RMSE at 30 % mismatch is *lower* than with a
  // perfect model (the heavier nominal model makes its first second more
  // aggressive; see docs/gp.md), so "better than its parent" is not the
  // property here: GP-MPC brings the closed loop back to the perfect-model
  // MPC's, and tracks q2 better than the mismatched MPC.
  const auto perfect = RunLoop("mpc", TwoLinkArm(), nullptr).rmse;
  const auto mismatched = RunLoop("mpc", Nominal(), nullptr).rmse;
  const auto gp = RunLoop("gp_mpc", Nominal(), &Models()).rmse;
  EXPECT_LT((gp - perfect).norm(), 0.5 * (mismatched - perfect).norm());
  EXPECT_LT(gp[1], mismatched[1]);
}

TEST(GpControllers, SparseVariantsUseTheSubset) {
  const ArmGpModels sparse = Models().Sparse(100);
  EXPECT_EQ(sparse.forward[0].size(), 100);
  EXPECT_EQ(sparse.inverse[1].size(), 100);
  const auto r = RunLoop("gp_nmpc_sparse", Nominal(), &sparse).rmse.mean();
  const double nmpc = RunLoop("nmpc", Nominal(), nullptr).rmse.mean();
  EXPECT_LT(r, nmpc);
  EXPECT_THROW(MakeArmController("gp_mpc", Nominal(), nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace nmpc
