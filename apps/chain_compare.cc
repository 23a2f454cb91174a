// nmpc_compare on the scenario of a URDF robot (nmpc::ChainScenario,
// scenarios/panda.yaml): the robot read with nmpc::urdf as a SerialChain,
// the trials' nominal models scaled from it, the torque limits from the
// URDF's efforts unless the file says otherwise, then the same run, table,
// files and plots as the two-link arm's (common/comparison.h).
#include "chain_compare.h"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/comparison.h"

#ifdef NMPC_HAVE_URDF
#include "nmpc/urdf/urdf_chain.h"
#endif

namespace nmpc::apps {

#ifdef NMPC_HAVE_URDF
namespace {

// The joint counts nmpc_compare is built for (each one instantiates every
// controller).
constexpr int kChainJoints = 7;

std::string Text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void AddAll(std::vector<std::string>* parts, const Eigen::Ref<const Eigen::VectorXd>& v) {
  parts->push_back(std::to_string(v.size()));
  for (int i = 0; i < v.size(); ++i) parts->push_back(Text(v[i]));
}

std::string FileText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

template <int N>
Experiment<SerialChain<N>> ChainExperiment(const ChainScenario& s) {
  using Model = SerialChain<N>;
  UrdfChainOptions u;
  u.base = s.base;
  u.tip = s.tip;
  u.gravity = s.gravity;
  u.armature.assign(s.armature.data(), s.armature.data() + s.armature.size());
  const Model plant = LoadUrdfChain<N>(s.urdf, u);
  ClosedLoopOptions<Model> loop;
  loop.dt = s.dt;
  loop.steps = s.steps;
  loop.plant_substeps = s.plant_substeps;
  loop.x0 << s.start_q, s.start_dq;
  Eigen::VectorXd limit = s.torque_limit;
  if (s.torque_limit_from_urdf) {
    limit = plant.effort_limit();
    if (!(limit.array() > 0.0).all() || !limit.allFinite()) {
      throw std::invalid_argument(s.urdf + ": torque_limit: urdf needs a finite effort > 0 on "
                                  "every joint's <limit>");
    }
  }
  loop.torque_limit = TorqueLimitOrInfinity<N>(limit);
  SumOfSinesReference<Model> reference;
  reference.offset = s.offset;
  for (const ChainScenario::Sine& term : s.sines) {
    SinusoidReference<Model> r;
    r.amplitude = term.amplitude;
    r.frequency = term.frequency;
    r.phase = term.phase;
    reference.sines.push_back(r);
  }
  Experiment<Model> e{s.name, plant, reference, loop};
  e.torque_limited = limit.size() > 0;
  e.gp_points = s.excitation.steps;
  e.sparse_points = s.sparse_points;
  // Everything the GPs depend on: the robot, the trial, the excitation run
  // and the GP options.
  std::vector<std::string> common = {"nmpc chain GP key v1", FileText(s.urdf), s.base, s.tip};
  AddAll(&common, s.gravity);
  AddAll(&common, s.armature);
  const ExcitationOptions& x = s.excitation;
  for (double v : {static_cast<double>(x.seed), static_cast<double>(x.steps), x.dt,
                   x.torque_noise_std, static_cast<double>(x.plant_substeps),
                   static_cast<double>(x.prediction_substeps),
                   static_cast<double>(x.prediction_method), static_cast<double>(s.gp.ard),
                   static_cast<double>(s.gp.optimize), static_cast<double>(s.gp.max_iterations),
                   static_cast<double>(s.gp.hyperparameter_points), s.gp.min_noise_std,
                   s.gp.max_signal_std, s.gp.max_length_scale, s.gp.max_jitter}) {
    common.push_back(Text(v));
  }
  AddAll(&common, loop.x0);
  AddAll(&common, s.excitation_centre);
  AddAll(&common, s.excitation_scale);
  for (const ChainScenario::Trial& t : s.trials) {
    std::vector<std::string> parts = common;
    parts.push_back(Text(t.delta));
    const std::string title =
        std::to_string(static_cast<int>(std::lround(t.delta * 100))) + "% nominal model mismatch";
    e.trials.push_back({t.label, title, Model(plant.description().Scaled(t.delta)),
                        HashedKey("delta" + t.label, parts)});
  }
  ArmControllerOptions controllers = s.controllers;
  controllers.SetTorqueLimit(limit);
  IpoptNmpcOptions ipopt = s.ipopt_nmpc;
  ipopt.torque_limit = limit;
  e.make = [controllers, ipopt](const std::string& name, const Model& nominal,
                                const ArmGpModels* gps) {
    return MakeComparedController(name, nominal, gps, controllers, ipopt);
  };
  const typename ClosedLoopOptions<Model>::State start = loop.x0;
  e.train = [plant, s, start](const typename Experiment<Model>::Trial& t) {
    return TrainArmGps(CollectTrainingData(plant, t.nominal, s.excitation, start,
                                           s.excitation_centre, s.excitation_scale),
                       s.gp);
  };
  return e;
}

}  // namespace

int RunChainComparison(const std::vector<std::string>& files, const CLI::App& app,
                       const CompareFlags& flags, const ComparisonOptions& options) {
  std::vector<Experiment<SerialChain<kChainJoints>>> experiments;
  for (const std::string& file : files) {
    ChainScenario s = LoadChainScenario(file);
    if (s.joints != kChainJoints) {
      throw ScenarioError(file + ": robot.joints: nmpc_compare runs robots of " +
                          std::to_string(kChainJoints) + " joints (this one has " +
                          std::to_string(s.joints) + "); use the library for others");
    }
    for (const auto& other : experiments) {
      if (other.name == s.name) {
        throw ScenarioError(file + ": a second scenario named '" + s.name + "'");
      }
    }
    if (Given(app, "--mismatch")) {
      const std::vector<std::string> labels = MismatchLabels(flags);
      s.trials.clear();
      for (size_t i = 0; i < labels.size(); ++i) s.trials.push_back({labels[i], flags.mismatches[i]});
    }
    ApplyRunFlags(app, flags, s.name, s.dt, &s.steps, &s.excitation, &s.gp, &s.sparse_points);
    experiments.push_back(ChainExperiment<kChainJoints>(s));
  }
  return RunComparison(experiments, options);
}

#else

int RunChainComparison(const std::vector<std::string>& files, const CLI::App&,
                       const CompareFlags&, const ComparisonOptions&) {
  throw std::invalid_argument(files.front() +
                              ": a URDF robot's scenario, and this nmpc_compare was built "
                              "without nmpc::urdf (configure with NMPC_WITH_URDF=ON)");
}

#endif

}  // namespace nmpc::apps
