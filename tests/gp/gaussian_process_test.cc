#include "nmpc/gp/gaussian_process.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include <ceres/jet.h>
#include <gtest/gtest.h>

namespace nmpc {
namespace {

double Truth(double a, double b) { return std::sin(a) + 0.5 * std::cos(0.7 * b) + 0.1 * a * b; }

void MakeData(int n, double noise, unsigned seed, Eigen::MatrixXd* X, Eigen::VectorXd* y) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::normal_distribution<double> e(0.0, noise);
  X->resize(n, 2);
  y->resize(n);
  for (int i = 0; i < n; ++i) {
    (*X)(i, 0) = u(rng);
    (*X)(i, 1) = 3.0 * u(rng);  // a different scale per input
    (*y)[i] = 5.0 + Truth((*X)(i, 0), (*X)(i, 1)) + e(rng);
  }
}

GaussianProcess Trained(bool ard, GpTrainingSummary* summary = nullptr) {
  Eigen::MatrixXd X;
  Eigen::VectorXd y;
  MakeData(200, 0.01, 1, &X, &y);
  GpOptions o;
  o.ard = ard;
  return GaussianProcess::Fit(X, y, o, summary);
}

TEST(GaussianProcess, RecoversASmoothFunctionWithinItsUncertainty) {
  for (bool ard : {false, true}) {
    const GaussianProcess gp = Trained(ard);
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-1.8, 1.8);
    int inside = 0;
    double sq = 0.0;
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector2d x(u(rng), 3.0 * u(rng));
      const double err = gp.Mean(x) - 5.0 - Truth(x[0], x[1]);
      const double sd = std::sqrt(gp.Variance(x) + std::pow(gp.hyperparameters().noise_std *
                                                                gp.output_std(), 2));
      inside += std::abs(err) <= 3.0 * sd;
      sq += err * err;
    }
    EXPECT_GE(inside, 190) << "ard " << ard;
    EXPECT_LT(std::sqrt(sq / 200), 0.05) << "ard " << ard;
  }
}

TEST(GaussianProcess, TrainingIncreasesTheLogMarginalLikelihood) {
  GpTrainingSummary s;
  Trained(true, &s);
  EXPECT_GT(s.final_log_likelihood, s.initial_log_likelihood + 1.0) << s.report;
  EXPECT_GT(s.iterations, 0);
}

TEST(GaussianProcess, LogMarginalLikelihoodGradientMatchesFiniteDifferences) {
  Eigen::MatrixXd X;
  Eigen::VectorXd y;
  MakeData(60, 0.05, 3, &X, &y);
  const Eigen::VectorXd ys = (y.array() - y.mean()) / 1.3;
  for (int L : {1, 2}) {
    Eigen::VectorXd theta(L + 2);
    theta[0] = 0.2;
    theta.segment(1, L).setConstant(-0.1);
    if (L == 2) theta[2] = 0.7;
    theta[L + 1] = -1.5;
    double lml = 0.0;
    Eigen::VectorXd g;
    ASSERT_TRUE(GaussianProcess::LogMarginalLikelihood(X, ys, theta, &lml, &g));
    for (int i = 0; i < theta.size(); ++i) {
      const double h = 1e-6;
      Eigen::VectorXd tp = theta, tm = theta;
      tp[i] += h;
      tm[i] -= h;
      double fp = 0, fm = 0;
      ASSERT_TRUE(GaussianProcess::LogMarginalLikelihood(X, ys, tp, &fp, nullptr));
      ASSERT_TRUE(GaussianProcess::LogMarginalLikelihood(X, ys, tm, &fm, nullptr));
      EXPECT_NEAR(g[i], (fp - fm) / (2 * h), 1e-5 * std::max(1.0, std::abs(g[i])))
          << "L " << L << " parameter " << i;
    }
  }
}

TEST(GaussianProcess, JetMeanEqualsDoubleMeanAndAnalyticGradientEqualsJetGradient) {
  const GaussianProcess gp = Trained(true);
  using Jet = ceres::Jet<double, 2>;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector2d x(u(rng), 3 * u(rng));
    const Jet xj[2] = {Jet(x[0], 0), Jet(x[1], 1)};
    const Jet mj = gp.Mean(xj);
    double m = 0.0;
    Eigen::Vector2d g;
    gp.MeanAndGradient(x.data(), &m, g.data());
    // The templated mean gives the same value for T = double and T = Jet.
    EXPECT_EQ(mj.a, gp.Mean(x.data()));
    // The vectorised path expands |a - b|^2 = |a|^2 + |b|^2 - 2 a.b, so it
    // agrees to rounding, not to the bit.
    EXPECT_NEAR(mj.a, m, 1e-10 * std::max(1.0, std::abs(m)));
    EXPECT_EQ(gp.Mean(x), m);
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(mj.v[i], g[i], 1e-10 * std::max(1.0, std::abs(g[i])));
  }
}

TEST(GaussianProcess, RejectsDataItCannotFit) {
  Eigen::MatrixXd X(2, 1);
  X << 0.0, 1.0;
  Eigen::VectorXd y(2);
  y << 1.0, 2.0;
  auto message = [](const Eigen::MatrixXd& X, const Eigen::VectorXd& y) {
    try {
      GaussianProcess::Fit(X, y, GpOptions{});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(X, y).find("at least 3"), std::string::npos);
  Eigen::MatrixXd X3(4, 2);
  X3 << 0, 0, 1, 1, 2, 2, 3, 3;
  Eigen::VectorXd y3(4);
  y3 << 1, 2, 3, 4;
  Eigen::MatrixXd bad = X3;
  bad(2, 1) = NAN;
  EXPECT_NE(message(bad, y3).find("row 2, column 1"), std::string::npos);
  bad = X3;
  bad.row(3) = bad.row(1);
  EXPECT_NE(message(bad, y3).find("rows 1 and 3"), std::string::npos);
  Eigen::VectorXd ybad = y3;
  ybad[0] = INFINITY;
  EXPECT_NE(message(X3, ybad).find("target at row 0"), std::string::npos);
  EXPECT_NE(message(X3, Eigen::VectorXd(3)).find("4 inputs but 3 targets"), std::string::npos);
}

// Finite targets whose spread is too large for a double variance: output_std
// 1e153 with signal_std 100 (not optimised) makes output_std^2 sf^2 = 1e310,
// and targets near 1e160 overflow output_std itself. Either would give a
// model that predicts an infinite variance.
TEST(GaussianProcess, RejectsTargetsWhoseVarianceOverflows) {
  Eigen::MatrixXd X(4, 1);
  X << 0.0, 1.0, 2.0, 3.0;
  GpOptions fixed;
  fixed.optimize = false;
  fixed.initial.signal_std = 100.0;
  auto message = [&](const Eigen::VectorXd& y) {
    try {
      GaussianProcess::Fit(X, y, fixed);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  Eigen::VectorXd y(4);
  y << 1.0, -1.0, 2.0, -2.0;
  y *= 1e153;
  EXPECT_NE(message(y).find("predictive variance overflows"), std::string::npos) << message(y);
  EXPECT_LT(message(y).size(), 200u) << message(y);  // the numbers in short form
  y *= 1e7;
  EXPECT_NE(message(y).find("predictive variance overflows"), std::string::npos) << message(y);
  // A spread of 1e150 still fits, and its variance is finite and positive.
  y /= 1e10;
  const GaussianProcess gp = GaussianProcess::Fit(X, y, fixed);
  const double v = gp.Variance(Eigen::VectorXd::Constant(1, 1.5));
  EXPECT_TRUE(std::isfinite(v) && v > 0.0) << v;
}

TEST(GaussianProcess, SubsetKeepsHyperparametersAndApproximates) {
  const GaussianProcess gp = Trained(false);
  const std::vector<int> rows = gp.FarthestPointRows(80);
  ASSERT_EQ(rows.size(), 80u);
  EXPECT_EQ(rows[0], 0);
  const GaussianProcess sub = gp.Subset(rows);
  EXPECT_EQ(sub.size(), 80);
  EXPECT_EQ(sub.hyperparameters().signal_std, gp.hyperparameters().signal_std);
  double worst = 0.0;
  for (double a = -1.5; a <= 1.5; a += 0.5) {
    const Eigen::Vector2d x(a, -a);
    worst = std::max(worst, std::abs(sub.Mean(x) - gp.Mean(x)));
  }
  // Measured 0.0049 over this grid: within twice that.
  EXPECT_LT(worst, 0.01);
}

class GpFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "nmpc_gp_test.gp";
    gp_ = Trained(true);
    gp_.Save(path_);
    std::ifstream in(path_);
    for (std::string l; std::getline(in, l);) lines_.push_back(l);
  }
  // Writes `lines` to a file and returns Load's error message.
  std::string LoadError(const std::vector<std::string>& lines) {
    const std::string p = ::testing::TempDir() + "nmpc_gp_bad.gp";
    std::ofstream out(p);
    for (const auto& l : lines) out << l << "\n";
    out.close();
    try {
      GaussianProcess::Load(p);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "accepted";
  }
  std::string path_;
  GaussianProcess gp_;
  std::vector<std::string> lines_;
};

TEST_F(GpFileTest, SaveThenLoadGivesIdenticalPredictions) {
  const GaussianProcess back = GaussianProcess::Load(path_);
  for (double a = -2; a <= 2; a += 0.25) {
    const Eigen::Vector2d x(a, 1.5 * a + 0.3);
    EXPECT_EQ(back.Mean(x), gp_.Mean(x));
    EXPECT_EQ(back.Variance(x), gp_.Variance(x));
  }
}

TEST_F(GpFileTest, MalformedFilesAreRejectedWithLineAndReason) {
  auto edited = [this](int line, const std::string& text) {
    std::vector<std::string> l = lines_;
    l[line] = text;
    return l;
  };
  struct Case {
    std::vector<std::string> lines;
    const char* expect;
  };
  std::vector<std::string> truncated(lines_.begin(), lines_.begin() + 40);
  std::vector<std::string> no_end(lines_.begin(), lines_.end() - 1);
  const Case cases[] = {
      {edited(0, "gp 1"), ":1: not an nmpc GP file"},
      {edited(0, "nmpc_gp 2"), ":1: format version '2' is not supported"},
      {edited(1, "input_dim x"), ":2: input_dim: 'x' is not a number"},
      {edited(2, "points 2"), ":3: points must be a whole number"},
      {edited(3, "signal_std -1"), ":4: signal_std must be > 0"},
      {edited(4, "noise_std nan"), ":5: noise_std"},
      {edited(6, "length_scales 1"), ":7: length_scales: expected 2 values, found 1"},
      {edited(8, "input_std 1 0"), ":9: input_std must be > 0"},
      // (found by the fuzzer: the variance overflowed at the first Variance)
      {edited(10, "output_std 6.5986748694e259"), ":11: output_std: with signal_std"},
      {edited(12, "rows"), ":13: expected 'data'"},
      {edited(13, "1 2"), ":14: data row 0: expected 3 values, found 2"},
      {edited(14, "1 2 nan"), ":15: data: value is not finite"},
      {edited(14, "1 2 1e999"), ":15: data: '1e999' is not a number"},
      {edited(15, lines_[14]), "identical inputs"},
      {truncated, ":41: file ends early"},
      {no_end, "file ends early, expected 'end'"},
      {{}, ":1: file ends early"},
  };
  for (const Case& c : cases) {
    const std::string err = LoadError(c.lines);
    EXPECT_NE(err.find(c.expect), std::string::npos) << "expected '" << c.expect << "', got: " << err;
    EXPECT_NE(err.find("nmpc_gp_bad.gp"), std::string::npos) << err;
  }
  EXPECT_THROW(GaussianProcess::Load("/nonexistent/dir/x.gp"), std::runtime_error);
}

}  // namespace
}  // namespace nmpc
