#include "nmpc/sim/scenario_file.h"

#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace nmpc {
namespace {

const std::string kDir = NMPC_SCENARIO_DIR;

void ExpectSameParameters(const TwoLinkArmParameters& a, const TwoLinkArmParameters& b) {
  for (int i = 0; i < kArmParameters; ++i) {
    EXPECT_EQ(ArmParameter(a, i), ArmParameter(b, i)) << ArmParameterNames()[i];
  }
  EXPECT_EQ(a.g, b.g);
}

void ExpectSamePrediction(const PredictionOptions& a, const PredictionOptions& b) {
  EXPECT_EQ(a.horizon, b.horizon);
  EXPECT_EQ(a.discretization.dt, b.discretization.dt);
  EXPECT_EQ(a.discretization.substeps, b.discretization.substeps);
  EXPECT_EQ(a.weights.state, b.weights.state);
  EXPECT_EQ(a.weights.input, b.weights.input);
  EXPECT_EQ(a.torque_limit, b.torque_limit);
}

// The shipped files hold exactly the scenarios the library builds in code:
// every value that a run depends on, compared for equality.
class ShippedScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedScenario, EqualsTheBuiltInScenario) {
  const ArmScenario f = LoadArmScenario(kDir + "/" + GetParam() + ".yaml");
  const ArmScenario b = BuiltInArmScenario(GetParam());
  EXPECT_EQ(f.name, GetParam());
  ExpectSameParameters(f.plant, b.plant);
  ASSERT_EQ(f.trials.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(f.trials[i].label, b.trials[i].label);
    EXPECT_EQ(f.trials[i].delta, b.trials[i].delta);
    ExpectSameParameters(f.trials[i].nominal, b.trials[i].nominal);
  }
  EXPECT_EQ(f.trials[1].label, "0.2");
  EXPECT_EQ(f.sweep.low, b.sweep.low);
  EXPECT_EQ(f.sweep.high, b.sweep.high);
  // SCENARIO.md's numbers, written here independently of the library.
  EXPECT_EQ(f.reference.sines.at(0).amplitude[0], M_PI / 3);
  EXPECT_EQ(f.reference.sines.at(0).amplitude[1], M_PI / 6);
  EXPECT_EQ(f.loop.x0[0], M_PI / 4);
  EXPECT_EQ(f.loop.steps, 1000);
  for (double t : {0.0, 0.37, 1.0, 5.55, 9.99}) {
    const ReferenceSample<TwoLinkArm> x = f.reference.Sample(t), y = b.reference.Sample(t);
    EXPECT_EQ(x.q, y.q);
    EXPECT_EQ(x.dq, y.dq);
    EXPECT_EQ(x.ddq, y.ddq);
  }
  EXPECT_EQ(f.loop.dt, b.loop.dt);
  EXPECT_EQ(f.loop.steps, b.loop.steps);
  EXPECT_EQ(f.loop.plant_substeps, b.loop.plant_substeps);
  EXPECT_EQ(f.loop.x0, b.loop.x0);
  EXPECT_EQ(f.loop.torque_limit, b.loop.torque_limit);
  EXPECT_EQ(f.torque_limit, b.torque_limit);
  const ArmControllerOptions &fc = f.controllers, &bc = b.controllers;
  EXPECT_EQ(fc.pd_id.natural_frequency, bc.pd_id.natural_frequency);
  EXPECT_EQ(fc.pd_id.damping_ratio, bc.pd_id.damping_ratio);
  EXPECT_EQ(fc.pd_id.torque_limit, bc.pd_id.torque_limit);
  ExpectSamePrediction(fc.mpc, bc.mpc);
  EXPECT_EQ(fc.mpc.inverse_in_prediction, bc.mpc.inverse_in_prediction);
  EXPECT_EQ(fc.mpc.max_qp_iterations, bc.mpc.max_qp_iterations);
  ExpectSamePrediction(fc.nmpc, bc.nmpc);
  EXPECT_EQ(fc.nmpc.max_iterations, bc.nmpc.max_iterations);
  EXPECT_EQ(fc.nmpc.step_tolerance, bc.nmpc.step_tolerance);
  EXPECT_EQ(fc.nmpc.max_line_search_steps, bc.nmpc.max_line_search_steps);
  EXPECT_EQ(fc.nmpc.armijo, bc.nmpc.armijo);
  EXPECT_EQ(fc.nmpc.cost_resolution, bc.nmpc.cost_resolution);
  EXPECT_EQ(fc.nmpc.transcription, bc.nmpc.transcription);
  ExpectSamePrediction(f.ipopt_nmpc, b.ipopt_nmpc);
  const IpoptOptions &fi = f.ipopt_nmpc.ipopt, &bi = b.ipopt_nmpc.ipopt;
  EXPECT_EQ(fi.tolerance, bi.tolerance);
  EXPECT_EQ(fi.max_iterations, bi.max_iterations);
  EXPECT_EQ(fi.max_cpu_time, bi.max_cpu_time);
  EXPECT_EQ(fi.print_level, bi.print_level);
  EXPECT_EQ(fi.linear_solver, bi.linear_solver);
  EXPECT_EQ(fi.hessian, bi.hessian);
  EXPECT_EQ(f.ipopt_nmpc.transcription, b.ipopt_nmpc.transcription);
  EXPECT_EQ(f.ipopt_nmpc.exact_hessian, b.ipopt_nmpc.exact_hessian);
  EXPECT_EQ(fi.warm_start, bi.warm_start);
  EXPECT_EQ(fi.warm_start_push, bi.warm_start_push);
  EXPECT_EQ(fi.warm_start_mu, bi.warm_start_mu);
  EXPECT_EQ(fi.cost_resolution, bi.cost_resolution);
  EXPECT_TRUE(fi.integer_options.empty() && fi.numeric_options.empty() &&
              fi.string_options.empty());
  EXPECT_EQ(f.excitation.seed, b.excitation.seed);
  EXPECT_EQ(f.excitation.steps, b.excitation.steps);
  EXPECT_EQ(f.excitation.dt, b.excitation.dt);
  EXPECT_EQ(f.excitation.torque_noise_std, b.excitation.torque_noise_std);
  EXPECT_EQ(f.excitation.plant_substeps, b.excitation.plant_substeps);
  EXPECT_EQ(f.excitation.prediction_substeps, b.excitation.prediction_substeps);
  EXPECT_EQ(f.excitation.prediction_method, b.excitation.prediction_method);
  EXPECT_EQ(f.excitation.start, b.excitation.start);
  EXPECT_EQ(f.gp.ard, b.gp.ard);
  EXPECT_EQ(f.gp.hyperparameter_points, b.gp.hyperparameter_points);
  EXPECT_EQ(f.gp.max_iterations, b.gp.max_iterations);
  EXPECT_EQ(f.sparse_points, b.sparse_points);
}

// And they reproduce the default run's numbers: the same closed loops, bit
// for bit, as the scenario built in code (which the README's tables and the
// other tests use). The GP controllers take their options from the same
// families and their GPs from the same excitation settings, compared above.
TEST_P(ShippedScenario, ReproducesTheBuiltInRuns) {
  const ArmScenario f = LoadArmScenario(kDir + "/" + GetParam() + ".yaml");
  const ArmScenario b = BuiltInArmScenario(GetParam());
  ClosedLoop<TwoLinkArm> from_file(TwoLinkArm(f.plant), f.reference, f.loop);
  ClosedLoop<TwoLinkArm> built_in(TwoLinkArm(), PaperReference(), ScenarioLoopOptions(GetParam()));
  for (const char* name : {"pd_id", "mpc", "nmpc"}) {
    auto c = MakeArmController(name, TwoLinkArm(f.trials[2].nominal), nullptr, f.controllers);
    auto d = MakeArmController(name, TwoLinkArm(TwoLinkArmParameters().Scaled(0.3)), nullptr,
                               ScenarioTorqueLimit(GetParam()));
    const Eigen::Vector2d rmse = from_file.Run(c.get()).rmse;
    const Eigen::Vector2d expected = built_in.Run(d.get()).rmse;
    EXPECT_EQ(rmse, expected) << name;
    EXPECT_GT(rmse[0], 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Files, ShippedScenario, ::testing::Values("paper", "torque_limited"));

TEST(ScenarioFile, EmptyTextIsThePaperScenario) {
  const ArmScenario s = ParseArmScenario("", "empty.yaml");
  EXPECT_EQ(s.name, "paper");
  EXPECT_EQ(s.trials.size(), 3u);
  EXPECT_EQ(s.torque_limit.size(), 0);
}

TEST(ScenarioFile, ReadsEveryKindOfTrialAndReference) {
  const ArmScenario s = ParseArmScenario(R"(
name: custom-1
plant: {m2: 3.0}
mismatch:
  - 0.25
  - {label: heavy_tip, factors: {m2: 1.5, b1: 0.5}}
  - {random: {seed: 7, low: -0.2, high: 0.2}}
reference:
  offset: [0.1, -0.2]
  sines:
    - {amplitude: [2*pi/3, -pi], frequency: [1, 2], phase: [pi, 0]}
    - {amplitude: [0.5, 0.25], frequency: [3, 0.5], phase: [0, 1]}
torque_limit: [25, .inf]
dt: 0.02
duration: 3
controllers:
  nmpc: {horizon: 7, R: [0.2, 0.3]}
  ipopt_nmpc: {options: {acceptable_iter: 2, acceptable_tol: 1e-5, mu_strategy: adaptive}}
gp: {excitation: {points: 300}, sparse_points: 40}
)",
                                         "custom.yaml");
  EXPECT_EQ(s.name, "custom-1");
  EXPECT_EQ(s.plant.m2, 3.0);
  ASSERT_EQ(s.trials.size(), 3u);
  EXPECT_EQ(s.trials[0].label, "0.25");
  EXPECT_EQ(s.trials[0].nominal.m2, 3.0 * 1.25);
  EXPECT_EQ(s.trials[1].label, "heavy_tip");
  EXPECT_EQ(s.trials[1].nominal.m2, 3.0 * 1.5);
  EXPECT_EQ(s.trials[1].nominal.b1, 0.5);
  EXPECT_EQ(s.trials[1].nominal.m1, 2.75);
  EXPECT_TRUE(std::isnan(s.trials[1].delta));
  EXPECT_EQ(s.trials[2].label, "random7");
  const TwoLinkArmParameters drawn = DrawMismatch(s.plant, {-0.2, 0.2}, 7, 0);
  EXPECT_EQ(s.trials[2].nominal.I2, drawn.I2);
  EXPECT_EQ(s.reference.sines.size(), 2u);
  const double t = 0.7;
  const ReferenceSample<TwoLinkArm> r = s.reference.Sample(t);
  EXPECT_NEAR(r.q[0], 0.1 + 2 * M_PI / 3 * std::sin(t + M_PI) + 0.5 * std::sin(3 * t), 1e-15);
  EXPECT_NEAR(r.dq[1], -M_PI * 2 * std::cos(2 * t) + 0.25 * 0.5 * std::cos(0.5 * t + 1), 1e-15);
  EXPECT_NEAR(r.ddq[1], M_PI * 4 * std::sin(2 * t) - 0.25 * 0.25 * std::sin(0.5 * t + 1),
              1e-14);
  EXPECT_EQ(s.torque_limit[0], 25.0);
  EXPECT_EQ(s.torque_limit[1], INFINITY);
  EXPECT_EQ(s.controllers.nmpc.torque_limit, s.torque_limit);
  EXPECT_EQ(s.loop.torque_limit[0], 25.0);
  EXPECT_EQ(s.loop.steps, 150);
  EXPECT_EQ(s.controllers.nmpc.discretization.dt, 0.02);
  EXPECT_EQ(s.excitation.dt, 0.02);
  EXPECT_EQ(s.controllers.nmpc.horizon, 7);
  EXPECT_EQ(s.controllers.nmpc.weights.input[1], 0.3);
  EXPECT_EQ(s.controllers.mpc.horizon, 10);
  EXPECT_EQ(s.ipopt_nmpc.ipopt.integer_options.at("acceptable_iter"), 2);
  EXPECT_EQ(s.ipopt_nmpc.ipopt.numeric_options.at("acceptable_tol"), 1e-5);
  EXPECT_EQ(s.ipopt_nmpc.ipopt.string_options.at("mu_strategy"), "adaptive");
  EXPECT_EQ(s.excitation.steps, 300);
  EXPECT_EQ(s.sparse_points, 40);
}

TEST(DrawMismatch, DependsOnSeedAndDrawOnlyAndStaysInRange) {
  const TwoLinkArmParameters plant;
  std::array<double, kArmParameters> f1{}, f2{}, f3{};
  const TwoLinkArmParameters a = DrawMismatch(plant, {0.0, 0.3}, 5, 17, &f1);
  const TwoLinkArmParameters b = DrawMismatch(plant, {0.0, 0.3}, 5, 17, &f2);
  DrawMismatch(plant, {0.0, 0.3}, 5, 18, &f3);
  EXPECT_EQ(f1, f2);
  ExpectSameParameters(a, b);
  EXPECT_NE(f1, f3);
  for (int i = 0; i < kArmParameters; ++i) {
    EXPECT_GE(f1[i], 1.0);
    EXPECT_LT(f1[i], 1.3);
    EXPECT_EQ(ArmParameter(a, i), ArmParameter(plant, i) * f1[i]);
  }
  EXPECT_EQ(a.g, plant.g);
  // The factors spread over the range: 1000 draws fill it.
  double lo = 2.0, hi = 0.0, sum = 0.0;
  for (int d = 0; d < 1000; ++d) {
    DrawMismatch(plant, {-0.1, 0.1}, 9, d, &f1);
    lo = std::min(lo, f1[0]);
    hi = std::max(hi, f1[0]);
    sum += f1[0];
  }
  EXPECT_LT(lo, 0.905);
  EXPECT_GT(hi, 1.095);
  EXPECT_NEAR(sum / 1000, 1.0, 0.01);
}

struct Malformed {
  const char* yaml;
  const char* expected;  // in the message, with the line and the key
};

class MalformedScenario : public ::testing::TestWithParam<Malformed> {};

// `parse` refuses the file with the expected message, which starts with the
// file's name.
template <class Parse>
void ExpectRejected(Parse parse, const Malformed& m) {
  try {
    parse(m.yaml, "bad.yaml");
    FAIL() << "accepted:\n" << m.yaml;
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find(m.expected), std::string::npos)
        << "message: " << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("bad.yaml", 0), 0u) << e.what();
  }
}

TEST_P(MalformedScenario, IsRejectedWithLineAndKey) {
  ExpectRejected(ParseArmScenario, GetParam());
}

INSTANTIATE_TEST_SUITE_P(
    Files, MalformedScenario,
    ::testing::Values(
        Malformed{"plant: {m1: -1}", ":1:13: plant.m1: -1 is out of range: must be > 0"},
        Malformed{"bogus: 1", ":1:1: bogus: unknown key"},
        Malformed{"dt: fast", ":1:5: dt: expected a number"},
        Malformed{"controllers:\n  nmpc:\n    horizon: 0",
                  ":3:14: controllers.nmpc.horizon: 0 is out of range [1, 1000]"},
        Malformed{"controllers:\n  nmpc:\n    horizon: 2.5",
                  ":3:14: controllers.nmpc.horizon: expected a whole number"},
        Malformed{"controllers: {nmpc: {Q: [1, 2]}}",
                  "controllers.nmpc.Q: expected a list of 6 numbers"},
        Malformed{"controllers: {nmpc: {R: [0.1, 0]}}", "controllers.nmpc.R[1]: 0 is out of"},
        Malformed{"controllers: {nmpc: {tolerance: 1}}", "controllers.nmpc.tolerance: unknown key"},
        Malformed{"controllers: {lqr: {}}", "controllers.lqr: unknown key"},
        Malformed{"controllers: {mpc: {inverse_in_prediction: maybe}}",
                  "controllers.mpc.inverse_in_prediction: expected true or false"},
        Malformed{"controllers: {ipopt_nmpc: {hessian: newton}}",
                  "controllers.ipopt_nmpc.hessian: 'newton' is not one of"},
        Malformed{"controllers: {ipopt_nmpc: {hessian: exact}}",
                  "controllers.ipopt_nmpc.hessian: the exact Hessian needs transcription: "
                  "multiple_shooting"},
        Malformed{"controllers: {ipopt_nmpc: {transcription: direct}}",
                  "controllers.ipopt_nmpc.transcription: 'direct' is not one of"},
        Malformed{"mismatch: [{delta: 0.1, factors: {m1: 2}}]",
                  "mismatch[0]: give exactly one of delta, factors, random"},
        Malformed{"mismatch: [{factors: {g: 2}}]", "mismatch[0].factors.g: unknown key"},
        Malformed{"mismatch: [0.1, 0.1]", "mismatch[1]: label '0.1' repeated"},
        Malformed{"mismatch: [-1]", "mismatch[0]: -1 is out of range"},
        Malformed{"mismatch: []", "mismatch: expected a list of trials"},
        Malformed{"mismatch: [{label: a/b, delta: 0.1}]", "mismatch[0].label: 'a/b' must be"},
        Malformed{"name: a b", "name: 'a b' must be"},
        Malformed{"dt: 0.01\ndt: 0.02", ":2:1: dt: key given twice"},
        Malformed{"reference: {sines: [{amplitude: [1, 2, 3]}]}",
                  "reference.sines[0].amplitude: expected a list of 2 numbers, got a list of 3"},
        Malformed{"reference: {sines: [{amplitude: [pi/0, 1]}]}",
                  "reference.sines[0].amplitude[0]: expected a number"},
        Malformed{"start: {q: [.nan, 0]}", "start.q[0]: expected a number"},
        Malformed{"start: {q: [.inf, 0]}", "start.q[0]: .inf is out of range"},
        Malformed{"torque_limit: [25, -7]", "torque_limit[1]: -7 is out of range: must be > 0"},
        Malformed{"torque_limit: 25", "torque_limit: expected a list of 2 numbers"},
        Malformed{"gp: {sparse_points: 2000}", "gp.sparse_points: 2000 is more than"},
        Malformed{"gp: {excitation: {points: 5}}", "gp.excitation.points: 5 is out of range"},
        Malformed{"sweep: {low: 0.3, high: 0.1}", "sweep.high: must be >= low"},
        Malformed{"duration: 0.001", "duration: must hold 1 to 1e8 periods of dt"},
        Malformed{"plant: 3", ":1:8: plant: expected a map of keys"},
        Malformed{"[1, 2", "YAML: "},
        Malformed{"- 1\n- 2", "(top level): expected a map of keys"},
        Malformed{"controllers: {nmpc: {armijo: 0.7}}", "controllers.nmpc.armijo: 0.7 is out"},
        Malformed{"controllers: {ipopt_nmpc: {transcription: ocp_condensed, hessian: exact}}",
                  "the exact Hessian needs transcription: multiple_shooting"}));

// ipopt_nmpc's transcription and Hessian: multiple shooting takes the exact
// Hessian (Ipopt's own setting then stays Gauss-Newton's "exact" mode), the
// condensed one the other two.
TEST(ScenarioFile, IpoptTranscriptionAndHessian) {
  using T = IpoptNmpcOptions::Transcription;
  const ArmScenario d = ParseArmScenario("name: d\n", "d.yaml");
  EXPECT_EQ(d.ipopt_nmpc.transcription, T::kAuto);
  EXPECT_FALSE(d.ipopt_nmpc.exact_hessian);
  const ArmScenario p =
      ParseArmScenario("controllers: {ipopt_nmpc: {transcription: condensed}}\n", "p.yaml");
  EXPECT_EQ(p.ipopt_nmpc.transcription, T::kCondensed);
  const ArmScenario e = ParseArmScenario(
      "controllers: {ipopt_nmpc: {transcription: multiple_shooting, hessian: exact}}\n", "e.yaml");
  EXPECT_EQ(e.ipopt_nmpc.transcription, T::kMultipleShooting);
  EXPECT_TRUE(e.ipopt_nmpc.exact_hessian);
  EXPECT_EQ(e.ipopt_nmpc.ipopt.hessian, "gauss-newton");
  const ArmScenario l = ParseArmScenario(
      "controllers: {ipopt_nmpc: {transcription: multiple_shooting, hessian: limited-memory}}\n",
      "l.yaml");
  EXPECT_FALSE(l.ipopt_nmpc.exact_hessian);
  EXPECT_EQ(l.ipopt_nmpc.ipopt.hessian, "limited-memory");
  const ArmScenario c =
      ParseArmScenario("controllers: {ipopt_nmpc: {transcription: ocp_condensed}}\n", "c.yaml");
  EXPECT_EQ(c.ipopt_nmpc.transcription, T::kOcpCondensed);
  EXPECT_FALSE(c.ipopt_nmpc.exact_hessian);
#ifdef NMPC_HAVE_IPOPT  // IsValid is in nmpc::ipopt
  std::string why;
  EXPECT_TRUE(e.ipopt_nmpc.IsValid(2, &why)) << why;
  IpoptNmpcOptions bad = e.ipopt_nmpc;
  bad.ipopt.hessian = "limited-memory";
  EXPECT_FALSE(bad.IsValid(2, &why));
  EXPECT_NE(why.find("exclude each other"), std::string::npos) << why;
#endif
}

// The GPs learn on the scenario's plant (its substeps, from its start)
// against the GP controllers' prediction map (controllers.nmpc.substeps).
TEST(ScenarioFile, ExcitationRunFollowsTheScenario) {
  const ArmScenario s = ParseArmScenario(
      "plant_substeps: 25\n"
      "dt: 0.02\n"
      "start: {q: [0.3, -0.2], dq: [0.1, 0]}\n"
      "controllers: {nmpc: {substeps: 3}}\n",
      "e.yaml");
  EXPECT_EQ(s.excitation.plant_substeps, 25);
  EXPECT_EQ(s.excitation.prediction_substeps, 3);
  EXPECT_EQ(s.excitation.dt, 0.02);
  EXPECT_EQ(s.excitation.start, Eigen::Vector4d(0.3, -0.2, 0.1, 0.0));
  // The paper's file keeps the values the library builds in.
  const ArmScenario p = ParseArmScenario("", "p.yaml");
  EXPECT_EQ(p.excitation.plant_substeps, 10);
  EXPECT_EQ(p.excitation.prediction_substeps, 1);
  EXPECT_EQ(p.excitation.start, Eigen::Vector4d(M_PI / 4, 0.0, 0.0, 0.0));
}

#ifdef NMPC_HAVE_IPOPT
// Ipopt options a file names are checked by Ipopt at load, not at the first
// ipopt_nmpc run.
TEST(ScenarioFile, IpoptOptionsAreCheckedAtLoad) {
  const struct {
    const char* yaml;
    const char* expected;
  } bad[] = {
      {"controllers: {ipopt_nmpc: {options: {no_such_option: 3}}}",
       "controllers.ipopt_nmpc: Ipopt rejects integer option no_such_option = 3"},
      {"controllers: {ipopt_nmpc: {options: {mu_strategy: sometimes}}}",
       "controllers.ipopt_nmpc: Ipopt rejects string option mu_strategy = 'sometimes'"},
      {"controllers: {ipopt_nmpc: {options: {tol: -1.5}}}",
       "controllers.ipopt_nmpc: Ipopt rejects numeric option tol"},
      {"controllers: {ipopt_nmpc: {linear_solver: fastest}}",
       "controllers.ipopt_nmpc: Ipopt rejects linear_solver = 'fastest'"},
      {"controllers: {ipopt_nmpc: {warm_start_push: 0.7}}",
       "controllers.ipopt_nmpc: warm_start_push must be in (0, 0.5)"},
  };
  for (const auto& b : bad) {
    try {
      ParseArmScenario(b.yaml, "bad.yaml");
      ADD_FAILURE() << "accepted: " << b.yaml;
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find(b.expected), std::string::npos) << e.what();
    }
  }
  // Good ones pass and reach the options.
  const ArmScenario s = ParseArmScenario(
      "controllers: {ipopt_nmpc: {options: {mu_strategy: adaptive, acceptable_iter: 4}}}",
      "good.yaml");
  EXPECT_EQ(s.ipopt_nmpc.ipopt.string_options.at("mu_strategy"), "adaptive");
  EXPECT_EQ(s.ipopt_nmpc.ipopt.integer_options.at("acceptable_iter"), 4);
}
#endif

TEST(ScenarioFile, MissingFileIsNamed) {
  try {
    LoadArmScenario("/no/such/dir/scenario.yaml");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/dir/scenario.yaml: cannot open"),
              std::string::npos);
  }
}


// A URDF robot's scenario: the shipped Panda file's values, read back as the
// file writes them (the URDF itself is read by nmpc_compare).
TEST(ChainScenarioFile, ShippedPandaFile) {
  const std::string path = kDir + "/panda.yaml";
  ASSERT_TRUE(IsChainScenario(ReadScenarioText(path)));
  EXPECT_FALSE(IsChainScenario(ReadScenarioText(kDir + "/paper.yaml")));
  const ChainScenario s = LoadChainScenario(path);
  EXPECT_EQ(s.name, "panda");
  EXPECT_EQ(s.joints, 7);
  EXPECT_EQ(s.tip, "panda_link8");
  // Relative to the scenario's folder, which sits beside urdf/.
  EXPECT_EQ(s.urdf, (std::filesystem::path(kDir).lexically_normal().parent_path() / "urdf" /
                     "panda.urdf").string());
  ASSERT_EQ(s.trials.size(), 1u);
  EXPECT_EQ(s.trials[0].label, "0.1");
  EXPECT_EQ(s.trials[0].delta, 0.1);
  EXPECT_TRUE(s.torque_limit_from_urdf);
  EXPECT_EQ(s.steps, 1000);
  EXPECT_EQ(s.offset[3], -3 * M_PI / 4);
  EXPECT_EQ(s.start_q, s.offset);
  ASSERT_EQ(s.sines.size(), 1u);
  EXPECT_EQ(s.sines[0].amplitude[4], 0.5);
  EXPECT_EQ(s.armature[6], 0.2055);
  EXPECT_EQ(s.excitation_scale[1], 0.4);
  EXPECT_EQ(s.excitation_centre, s.offset);
}

// Weights left out are the paper's per-joint values on every joint, in the
// blocks (e, de, zeta); given ones are read with the joints' sizes.
TEST(ChainScenarioFile, WeightsPerJoint) {
  const ChainScenario s = ParseChainScenario(
      "robot: {urdf: r.urdf, tip: t, joints: 3}\n"
      "controllers: {mpc: {R: [1, 2, 3]}}\n",
      "c.yaml");
  Eigen::VectorXd q(9), r(3);
  q << 5000, 5000, 5000, 20, 20, 20, 0.5, 0.5, 0.5;
  r << 0.1, 0.1, 0.1;
  EXPECT_EQ(s.controllers.nmpc.weights.state, q);
  EXPECT_EQ(s.controllers.nmpc.weights.input, r);
  EXPECT_EQ(s.ipopt_nmpc.weights.state, q);
  EXPECT_EQ(s.controllers.mpc.weights.input, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.controllers.mpc.weights.state.size(), 9);
  EXPECT_EQ(s.controllers.mpc.weights.state[3], 4.0);  // the paper's mpc weight on de
  // The start is the reference at t = 0 unless the file gives one.
  const ChainScenario t = ParseChainScenario(
      "robot: {urdf: r.urdf, tip: t, joints: 2}\n"
      "reference: {offset: [0.1, 0.2], sines: [{amplitude: [1, 2], phase: [pi/2, 0]}]}\n",
      "c.yaml");
  EXPECT_DOUBLE_EQ(t.start_q[0], 1.1);
  EXPECT_DOUBLE_EQ(t.start_q[1], 0.2);
  EXPECT_EQ(t.trials.size(), 1u);  // 10 % by default
}

class MalformedChainScenario : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedChainScenario, IsRejectedWithLineAndKey) {
  ExpectRejected(ParseChainScenario, GetParam());
}

#define NMPC_ROBOT "robot: {urdf: r.urdf, tip: t, joints: 3}\n"
INSTANTIATE_TEST_SUITE_P(
    Files, MalformedChainScenario,
    ::testing::Values(
        Malformed{"name: x", "robot: missing"},
        Malformed{"robot: {urdf: r.urdf, joints: 3}", "robot.tip: missing"},
        Malformed{"robot: {urdf: r.urdf, tip: t}", "robot.joints: missing"},
        Malformed{"robot: {tip: t, joints: 3}", "robot.urdf: missing"},
        Malformed{"robot: {urdf: r.urdf, tip: t, joints: 0}", "robot.joints: 0 is out of range"},
        Malformed{"robot: {urdf: r.urdf, tip: t, joints: 3, armature: [1, 2]}",
                  "robot.armature: expected a list of 3 numbers"},
        Malformed{NMPC_ROBOT "plant: {m1: 1}", ":2:1: plant: unknown key"},
        Malformed{NMPC_ROBOT "reference: {offset: [0, 0]}",
                  ":2:21: reference.offset: expected a list of 3 numbers"},
        Malformed{NMPC_ROBOT "torque_limit: [1, 2, 0]", "torque_limit[2]: 0 is out of range"},
        Malformed{NMPC_ROBOT "torque_limit: effort", "torque_limit: expected a list of 3"},
        Malformed{NMPC_ROBOT "controllers: {nmpc: {Q: [1, 2, 3, 4, 5, 6]}}",
                  "controllers.nmpc.Q: expected a list of 9 numbers"},
        Malformed{NMPC_ROBOT "mismatch: [0.1, 0.1]", "mismatch[1]: label '0.1' repeated"},
        Malformed{NMPC_ROBOT "mismatch: [{factors: {m1: 2}}]", "mismatch[0]: give delta"},
        Malformed{NMPC_ROBOT "gp: {excitation: {scale: [1, -1, 1]}}",
                  "gp.excitation.scale[1]: -1 is out of range"},
        Malformed{NMPC_ROBOT "start: {q: [0, 0]}", "start.q: expected a list of 3 numbers"},
        Malformed{NMPC_ROBOT "controllers: {ipopt_nmpc: {transcription: multiple_shooting}}",
                  "controllers.ipopt_nmpc.transcription: 'multiple_shooting' is not one of "
                  "auto, condensed"},
        Malformed{NMPC_ROBOT "controllers: {ipopt_nmpc: {hessian: exact}}",
                  "controllers.ipopt_nmpc.hessian: 'exact' is not one of gauss-newton"},
        Malformed{NMPC_ROBOT "duration: 0.001", "duration: must hold 1 to 1e8 periods of dt"},
        Malformed{NMPC_ROBOT "gp: {excitation: {scale: [1, .inf, 1]}}",
                  "gp.excitation.scale[1]: .inf is out of range"},
        Malformed{"robot: {urdf: r.urdf, tip: t, joints: 1, armature: [.inf]}",
                  "robot.armature[0]: .inf is out of range"},
        Malformed{"robot: {urdf: r.urdf, tip: t, joints: 1}\n"
                  "reference: {offset: [1e308], sines: [{amplitude: [1e308], phase: [pi/2]}]}",
                  "start: q_ref(0), the default start, is not finite"},
        Malformed{"[1, 2", "YAML: "},
        Malformed{"- 1", "(top level): expected a map of keys"}));
#undef NMPC_ROBOT

}  // namespace
}  // namespace nmpc
