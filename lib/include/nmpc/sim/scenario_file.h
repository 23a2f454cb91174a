// Scenario files: a whole closed-loop experiment of the two-link arm in YAML
// (plant, mismatch trials, sweep distribution, reference, start, timing,
// torque limits, each controller family's options, the GPs' data and
// training), read with yaml-cpp. docs/scenario_files.md documents every key;
// scenarios/paper.yaml and scenarios/torque_limited.yaml are the two
// scenarios of SCENARIO.md. A key left out keeps the paper's value.
//
//   const nmpc::ArmScenario s = nmpc::LoadArmScenario("scenarios/paper.yaml");
//   nmpc::ClosedLoop<nmpc::TwoLinkArm> loop(nmpc::TwoLinkArm(s.plant), s.reference, s.loop);
//   auto c = nmpc::MakeArmController("nmpc", nmpc::TwoLinkArm(s.trials[0].nominal),
//                                    nullptr, s.controllers);
//
// Mismatch draws of a sweep: draw d of seed S scales each of the ten
// parameters of the plant (not g) by its own factor 1 + u, u uniform in
// [low, high] (the scenario's `sweep`, default [0, 0.3]: the paper's range
// of delta, per parameter), from a std::mt19937_64 seeded with
// std::seed_seq{S, d} (the ten draws in the order m1 m2 l1 l2 lc1 lc2 I1 I2
// b1 b2). A draw depends on (S, d) alone, never on which thread or shard
// computes it.
#ifndef NMPC_SIM_SCENARIO_FILE_H_
#define NMPC_SIM_SCENARIO_FILE_H_

#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "nmpc/ipopt/ipopt_nmpc.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {

// The ten mismatched parameters, in file and draw order.
constexpr int kArmParameters = 10;
const std::array<const char*, kArmParameters>& ArmParameterNames();
// p's value of the i-th of them.
double& ArmParameter(TwoLinkArmParameters& p, int i);
double ArmParameter(const TwoLinkArmParameters& p, int i);

struct MismatchTrial {
  std::string label;             // names the trial's rows and files
  TwoLinkArmParameters nominal;  // the controllers' model
  double delta = NAN;            // the uniform delta; NaN for the other kinds
};

// The paper's kind of trial: every parameter of `plant` but g times
// (1 + delta), labelled "%g" of delta ("0.2"). Throws std::invalid_argument
// when delta <= -1 or is not finite.
MismatchTrial UniformTrial(const TwoLinkArmParameters& plant, double delta);

struct MismatchDistribution {
  double low = 0.0, high = 0.3;  // factor 1 + u, u ~ U[low, high], per parameter
};

// Draw d of a sweep with seed S (see above). `factors`, if given, receives
// the ten factors.
TwoLinkArmParameters DrawMismatch(const TwoLinkArmParameters& plant,
                                  const MismatchDistribution& distribution, std::uint64_t seed,
                                  std::uint64_t draw,
                                  std::array<double, kArmParameters>* factors = nullptr);

struct ArmScenario {
  std::string name = "paper";
  TwoLinkArmParameters plant;            // the true plant (Table I)
  std::vector<MismatchTrial> trials;     // one run of each controller per trial
  MismatchDistribution sweep;            // nmpc_compare --sweep
  SumOfSinesReference<TwoLinkArm> reference;
  // dt, steps = duration / dt, plant substeps, start, and the plant's
  // saturation (the scenario's torque limits, +inf without).
  ClosedLoopOptions<TwoLinkArm> loop;
  Eigen::VectorXd torque_limit;          // known to the controllers; empty: none
  ArmControllerOptions controllers;      // pd_id, mpc, nmpc families
  IpoptNmpcOptions ipopt_nmpc;           // ipopt_nmpc and gp_ipopt_nmpc
  ExcitationOptions excitation;          // the GPs' training run
  GpOptions gp = PaperGpOptions();
  int sparse_points = 150;               // the *_sparse controllers' GPs
};

// Sets *steps = round(duration / dt); false (nothing set) unless that is 1
// to 1e8 steps. The rule of every scenario's duration.
bool DurationSteps(double duration, double dt, int* steps, std::string* why);
// DurationSteps on s->loop.
bool SetDuration(double duration, ArmScenario* s, std::string* why);

// The paper scenario (name "paper") or the torque-limited one
// ("torque_limited") as the library builds them without a file: the values
// every key of a file defaults to. Throws std::invalid_argument for another
// name.
ArmScenario BuiltInArmScenario(const std::string& name);

// A file error: what() is "<source>:<line>:<column>: <key>: <problem>".
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses a scenario from YAML text; `source` names it in errors. Unknown
// keys, repeated keys, wrong types, out-of-range values and options a
// controller would reject throw ScenarioError naming the key and its line.
ArmScenario ParseArmScenario(const std::string& yaml, const std::string& source);
// Reads and parses a file (ScenarioError also when it cannot be read).
ArmScenario LoadArmScenario(const std::string& path);

// A scenario of a serial robot read from its URDF (scenarios/panda.yaml,
// documented in docs/scenario_files.md): a file with the top-level key
// `robot`. The reference, start, torque limits and the controllers' weights
// have one entry per joint (Q: 3n, on z = (e, de, zeta); R: n); a weight
// left out is the paper's value of its kind for every joint. A trial scales
// every body's mass, centre-of-mass offset and inertia and every joint's
// damping, friction and armature by 1 + delta
// (SerialChainDescription::Scaled). The URDF itself is read by the app
// (nmpc::urdf), which checks `joints` against it.
struct ChainScenario {
  struct Sine {
    Eigen::VectorXd amplitude, frequency, phase;  // rad, rad/s, rad per joint
  };
  struct Trial {
    std::string label;  // "%g" of delta unless the file names it
    double delta = 0.0;
  };
  std::string name;
  std::string urdf;       // the robot's file; LoadChainScenario makes it relative to the
                          // scenario file's folder
  std::string base, tip;  // the chain (UrdfChainOptions)
  int joints = 0;         // its moving joints
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);  // in the base frame
  Eigen::VectorXd armature;  // kg m^2 per joint; empty: none
  std::vector<Trial> trials;
  Eigen::VectorXd offset;    // q_ref = offset + sum of the sines
  std::vector<Sine> sines;
  Eigen::VectorXd start_q, start_dq;  // default: q_ref(0) and 0
  double dt = 0.01;
  int steps = 1000;
  int plant_substeps = 10;
  // `torque_limit: urdf` (the default): the URDF's efforts, applied by the
  // plant and known to the controllers; else the list given, or none.
  bool torque_limit_from_urdf = true;
  Eigen::VectorXd torque_limit;
  ArmControllerOptions controllers;
  IpoptNmpcOptions ipopt_nmpc;
  // The GPs' run (gp_training.h): dt, substeps and the prediction as for the
  // arm; the multi-sine's centre (default: the offset) and scale (default
  // 0.5 per joint).
  ExcitationOptions excitation;
  Eigen::VectorXd excitation_centre, excitation_scale;
  GpOptions gp = PaperGpOptions();
  int sparse_points = 150;
};

// True when `yaml` is a map with the key `robot` (false for text that does
// not parse: ParseArmScenario reports it).
bool IsChainScenario(const std::string& yaml);
// As ParseArmScenario: ScenarioError naming the key and its line.
ChainScenario ParseChainScenario(const std::string& yaml, const std::string& source);
ChainScenario LoadChainScenario(const std::string& path);
// The file's text (ScenarioError when it cannot be read or exceeds 1 MiB).
std::string ReadScenarioText(const std::string& path);

}  // namespace nmpc

#endif  // NMPC_SIM_SCENARIO_FILE_H_
