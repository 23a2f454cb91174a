#include "nmpc/sim/gp_training.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <stdexcept>

#include "nmpc/control/pd_id.h"
#include "nmpc/model/integrator.h"

namespace nmpc {
namespace {

const char* const kFiles[4] = {"fd_q1", "fd_q2", "id_q1", "id_q2"};

std::string GpPath(const std::string& dir, const std::string& key, int i) {
  return dir + "/" + key + "_" + kFiles[i] + ".gp";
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
  constexpr int kSines = 5;
  const double w[kSines] = {0.35, 0.8, 1.55, 2.7, 4.1};
  const double a[kSines] = {0.45, 0.3, 0.2, 0.12, 0.06};
  const double scale[2] = {1.0, 0.6}, centre[2] = {0.1, 0.0};
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument(why);
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  std::normal_distribution<double> noise(0.0, o.torque_noise_std);
  double phi[2][kSines];
  for (auto& joint : phi) {
    for (double& p : joint) p = phase(rng);
  }
  PdId<TwoLinkArm> pd(nominal, PdIdOptions{});
  ReferencePreview<TwoLinkArm> preview(1);
  const Discretization plant_d{o.dt, o.plant_substeps, IntegrationMethod::kRk4};
  const Discretization model_d{o.dt, o.prediction_substeps, o.prediction_method};
  ArmTrainingData d;
  d.forward_inputs.resize(o.steps, 6);
  d.inverse_inputs.resize(o.steps, 6);
  d.forward_targets.resize(o.steps, 2);
  d.inverse_targets.resize(o.steps, 2);
  Eigen::Vector4d x = o.start, next, predicted;
  for (int k = 0; k < o.steps; ++k) {
    const double t = k * o.dt;
    ReferenceSample<TwoLinkArm>& r = preview[0];
    for (int i = 0; i < 2; ++i) {
      r.q[i] = centre[i];
      r.dq[i] = r.ddq[i] = 0.0;
      for (int m = 0; m < kSines; ++m) {
        const double s = std::sin(w[m] * t + phi[i][m]), c = std::cos(w[m] * t + phi[i][m]);
        r.q[i] += scale[i] * a[m] * s;
        r.dq[i] += scale[i] * a[m] * w[m] * c;
        r.ddq[i] -= scale[i] * a[m] * w[m] * w[m] * s;
      }
    }
    Eigen::Vector2d tau;
    pd.Step(x, preview, &tau);
    tau[0] += noise(rng);
    tau[1] += noise(rng);
    const Eigen::Vector2d q = x.head<2>(), dq = x.tail<2>();
    Eigen::Vector2d v;
    if (!AccelerationFromTorque(nominal, q, dq, Eigen::Vector2d(tau), &v) ||
        !Discretize(plant, plant_d, x.data(), tau.data(), next.data()) ||
        !Discretize(nominal, model_d, x.data(), tau.data(), predicted.data()) ||
        !next.allFinite()) {
      throw std::runtime_error("excitation run diverged at step " + std::to_string(k));
    }
    d.forward_inputs.row(k) << x.transpose(), tau.transpose();
    const Eigen::Vector2d reached = (next.tail<2>() - dq) / o.dt;
    d.inverse_inputs.row(k) << x.transpose(), reached.transpose();
    d.forward_targets.row(k) = (next.tail<2>() - predicted.tail<2>()).transpose();
    d.inverse_targets.row(k) = (reached - v).transpose();
    x = next;
  }
  return d;
}

GpOptions PaperGpOptions() {
  GpOptions o;
  o.ard = true;
  return o;
}

ArmGpModels TrainArmGps(const ArmTrainingData& data, const GpOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ArmGpModels m;
  for (int j = 0; j < 2; ++j) {
    m.forward.push_back(GaussianProcess::Fit(data.forward_inputs, data.forward_targets.col(j), options));
    m.inverse.push_back(GaussianProcess::Fit(data.inverse_inputs, data.inverse_targets.col(j), options));
  }
  m.training_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

std::shared_ptr<const GpVelocityCorrection<TwoLinkArm>> ArmGpModels::ForwardCorrection() const {
  return std::make_shared<GpVelocityCorrection<TwoLinkArm>>(forward);
}

std::shared_ptr<const GpAccelerationCorrection<TwoLinkArm>> ArmGpModels::InverseCorrection()
    const {
  return std::make_shared<GpAccelerationCorrection<TwoLinkArm>>(inverse);
}

ArmGpModels ArmGpModels::Sparse(int points) const {
  ArmGpModels s;
  for (const GaussianProcess& gp : forward) s.forward.push_back(gp.Subset(gp.FarthestPointRows(points)));
  for (const GaussianProcess& gp : inverse) s.inverse.push_back(gp.Subset(gp.FarthestPointRows(points)));
  return s;
}

void SaveArmGps(const ArmGpModels& m, const std::string& dir, const std::string& key) {
  for (int j = 0; j < 2; ++j) {
    m.forward[j].Save(GpPath(dir, key, j));
    m.inverse[j].Save(GpPath(dir, key, 2 + j));
  }
}

ArmGpModels LoadArmGps(const std::string& dir, const std::string& key) {
  ArmGpModels m;
  for (int j = 0; j < 2; ++j) {
    m.forward.push_back(GaussianProcess::Load(GpPath(dir, key, j)));
    m.inverse.push_back(GaussianProcess::Load(GpPath(dir, key, 2 + j)));
  }
  for (const auto* set : {&m.forward, &m.inverse}) {
    for (const GaussianProcess& gp : *set) {
      if (gp.input_dim() != 6) {
        throw std::runtime_error(dir + "/" + key + ": GP files must have input_dim 6");
      }
    }
  }
  return m;
}

bool ArmGpFilesExist(const std::string& dir, const std::string& key) {
  for (int i = 0; i < 4; ++i) {
    if (!std::ifstream(GpPath(dir, key, i)).good()) return false;
  }
  return true;
}

}  // namespace nmpc
