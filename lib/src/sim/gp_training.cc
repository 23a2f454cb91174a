#include "nmpc/sim/gp_training.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "nmpc/model/integrator.h"

namespace nmpc {
namespace {

// GP i of 2n: the forward ones (fd_q1 .. fd_qn), then the inverse ones.
std::string GpPath(const std::string& dir, const std::string& key, int i, int joints) {
  const bool forward = i < joints;
  return dir + "/" + key + "_" + (forward ? "fd_q" : "id_q") +
         std::to_string((forward ? i : i - joints) + 1) + ".gp";
}

}  // namespace

bool ExcitationOptions::IsValid(std::string* why) const {
  const auto fail = [why](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (steps < 1) return fail("excitation steps = " + std::to_string(steps) + " must be >= 1");
  if (!(torque_noise_std >= 0.0) || !std::isfinite(torque_noise_std)) {
    return fail("excitation torque_noise_std must be finite and >= 0");
  }
  if (!start.allFinite()) return fail("excitation start must be finite");

  std::string sub;
  if (!Discretization{dt, plant_substeps, IntegrationMethod::kRk4}.IsValid(&sub)) {
    return fail("excitation plant: " + sub);
  }
  if (!Discretization{dt, prediction_substeps, prediction_method}.IsValid(&sub)) {
    return fail("excitation prediction: " + sub);
  }
  return true;
}

ArmTrainingData CollectArmTrainingData(const TwoLinkArm& plant, const TwoLinkArm& nominal,
                                       const ExcitationOptions& o) {
  return CollectTrainingData(plant, nominal, o, o.start, Eigen::Vector2d(0.1, 0.0),
                             Eigen::Vector2d(1.0, 0.6));
}

GpOptions PaperGpOptions() {
  GpOptions o;
  o.ard = true;
  return o;
}

ArmGpModels TrainArmGps(const ArmTrainingData& data, const GpOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ArmGpModels m;
  for (int j = 0; j < data.forward_targets.cols(); ++j) {
    m.forward.push_back(GaussianProcess::Fit(data.forward_inputs, data.forward_targets.col(j), options));
    m.inverse.push_back(GaussianProcess::Fit(data.inverse_inputs, data.inverse_targets.col(j), options));
  }
  m.training_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

ArmGpModels ArmGpModels::Sparse(int points) const {
  ArmGpModels s;
  for (const GaussianProcess& gp : forward) s.forward.push_back(gp.Subset(gp.FarthestPointRows(points)));
  for (const GaussianProcess& gp : inverse) s.inverse.push_back(gp.Subset(gp.FarthestPointRows(points)));
  return s;
}

void SaveArmGps(const ArmGpModels& m, const std::string& dir, const std::string& key) {
  const int n = static_cast<int>(m.forward.size());
  for (int j = 0; j < n; ++j) {
    m.forward[j].Save(GpPath(dir, key, j, n));
    m.inverse[j].Save(GpPath(dir, key, n + j, n));
  }
}

ArmGpModels LoadArmGps(const std::string& dir, const std::string& key, int joints) {
  ArmGpModels m;
  for (int j = 0; j < joints; ++j) {
    m.forward.push_back(GaussianProcess::Load(GpPath(dir, key, j, joints)));
    m.inverse.push_back(GaussianProcess::Load(GpPath(dir, key, joints + j, joints)));
  }
  for (const auto* set : {&m.forward, &m.inverse}) {
    for (const GaussianProcess& gp : *set) {
      if (gp.input_dim() != 3 * joints) {
        throw std::runtime_error(dir + "/" + key + ": GP files must have input_dim " +
                                 std::to_string(3 * joints));
      }
    }
  }
  return m;
}

bool ArmGpFilesExist(const std::string& dir, const std::string& key, int joints) {
  for (int i = 0; i < 2 * joints; ++i) {
    if (!std::ifstream(GpPath(dir, key, i, joints)).good()) return false;
  }
  return true;
}

}  // namespace nmpc
