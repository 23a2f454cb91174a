// Training data and the four GPs of the paper scenario (SCENARIO.md
// "Gaussian processes", paper section VI).
//
// Excitation (documented in docs/gp.md): one run of `steps` periods on the
// TRUE plant, driven by PD-ID on the nominal model (the only model a user
// has) tracking a multi-sine reference that is not the test reference,
//   q_ref_i(t) = c_i + s_i sum_m a_m sin(w_m t + phi_im),
//   w = (0.35, 0.8, 1.55, 2.7, 4.1) rad/s, a = (0.45, 0.3, 0.2, 0.12, 0.06),
//   s = (1.0, 0.6), c = (0.1, 0.0), phases phi uniform in [0, 2 pi) (seeded),
// plus Gaussian torque noise of `torque_noise_std` N m on each joint and step
// (seeded), from `start`, the plant advancing by RK4 with `plant_substeps`
// substeps a period. Each period k gives
//   forward:  input (q_k, dq_k, tau_k),  target dq_{k+1} - Phi^(x_k, tau_k)_dq
//   inverse:  input (q_k, dq_k, ddq_k),  target ddq_k - v_k
// with Phi^ the controllers' prediction map (the nominal model discretised
// with `prediction_substeps` substeps of `prediction_method`),
// ddq_k = (dq_{k+1} - dq_k) / dt the acceleration reached over the period and
// v_k = M^(q_k)^{-1} (tau_k - C^ - G^ - F^) the acceleration the nominal
// model expects from the torque applied. The inverse GP takes the reached
// acceleration as input, so that the correction a = v - eta_ID(x, v) of paper
// eq. 34 reaches v (to the GP's accuracy) for a desired acceleration v: the
// command that reached ddq = v in the data was exactly v - eta_ID(x, v).
// (Regressing on the commanded v_k instead is only a first-order fix in the
// mismatch and over-corrects at 30 %; see docs/gp.md.)
#ifndef NMPC_SIM_GP_TRAINING_H_
#define NMPC_SIM_GP_TRAINING_H_

#include <memory>
#include <string>
#include <vector>

#include <cmath>
#include <random>
#include <stdexcept>

#include "nmpc/control/pd_id.h"
#include "nmpc/gp/gp_corrections.h"
#include "nmpc/model/integrator.h"
#include "nmpc/model/two_link_arm.h"

namespace nmpc {

// A scenario file sets dt, plant_substeps and start from the scenario's
// loop and the prediction from controllers.nmpc (ArmScenario's
// SyncExcitation), so that the GPs learn the residual of the map the
// GP controllers predict with, on the plant they control.
struct ExcitationOptions {
  unsigned seed = 1;              // phases and torque noise
  int steps = 1000;               // training points (10 s at dt)
  double dt = 0.01;               // s
  double torque_noise_std = 1.0;  // N m, per joint and period
  int plant_substeps = 10;        // RK4 substeps of the true plant a period
  int prediction_substeps = 1;    // the controllers' prediction map
  IntegrationMethod prediction_method = IntegrationMethod::kRk4;
  Eigen::Vector4d start = Eigen::Vector4d(M_PI / 4, 0.0, 0.0, 0.0);  // (q, dq)

  // False, with the reason, for a field the run cannot use.
  bool IsValid(std::string* why) const;
};

// For any manipulator with n = kNq joints (the two-link arm's are below).
struct ArmTrainingData {
  Eigen::MatrixXd forward_inputs, inverse_inputs;    // steps x 3n
  Eigen::MatrixXd forward_targets, inverse_targets;  // steps x n (one column per joint)
};

// The excitation run above on any manipulator: joint i's multi-sine has
// centre[i] and scale[i] (the two-link arm's: (0.1, 0) and (1, 0.6)), the
// run starts at `start` (options.start is the two-link arm's) and draws its
// phases and noise in the same order for every joint count. Throws
// std::invalid_argument when !options.IsValid() or a size is wrong,
// std::runtime_error when the run diverges.
template <class Model>
ArmTrainingData CollectTrainingData(const Model& plant, const Model& nominal,
                                    const ExcitationOptions& options,
                                    const Eigen::Matrix<double, Model::kNx, 1>& start,
                                    const Eigen::VectorXd& centre, const Eigen::VectorXd& scale);

// The two-link arm's run (centre (0.1, 0), scale (1, 0.6), options.start).
ArmTrainingData CollectArmTrainingData(const TwoLinkArm& plant, const TwoLinkArm& nominal,
                                       const ExcitationOptions& options);

struct ArmGpModels {
  std::vector<GaussianProcess> forward, inverse;  // one per joint
  double training_seconds = 0.0;

  template <class Model = TwoLinkArm>
  std::shared_ptr<const GpVelocityCorrection<Model>> ForwardCorrection() const {
    return std::make_shared<GpVelocityCorrection<Model>>(forward);
  }
  template <class Model = TwoLinkArm>
  std::shared_ptr<const GpAccelerationCorrection<Model>> InverseCorrection() const {
    return std::make_shared<GpAccelerationCorrection<Model>>(inverse);
  }
  // Each GP on `points` rows chosen by farthest-point sampling (subset of data).
  ArmGpModels Sparse(int points) const;
};

// The GP options of the paper scenario's four GPs: GpOptions defaults with
// ARD length scales (the paper's kernel is isotropic; per-input length
// scales fit these six-input residuals much better, see docs/gp.md).
GpOptions PaperGpOptions();

// One forward and one inverse GP per column of the targets.
ArmGpModels TrainArmGps(const ArmTrainingData& data, const GpOptions& options);

// Files <dir>/<key>_{fd_q1..fd_qn,id_q1..id_qn}.gp for n = `joints` (the
// two-link arm's four by default).
void SaveArmGps(const ArmGpModels& models, const std::string& dir, const std::string& key);
// Throws std::runtime_error naming the file when one is missing or malformed
// or a GP does not take 3n inputs.
ArmGpModels LoadArmGps(const std::string& dir, const std::string& key, int joints = 2);
bool ArmGpFilesExist(const std::string& dir, const std::string& key, int joints = 2);

template <class Model>
ArmTrainingData CollectTrainingData(const Model& plant, const Model& nominal,
                                    const ExcitationOptions& o,
                                    const Eigen::Matrix<double, Model::kNx, 1>& start,
                                    const Eigen::VectorXd& centre, const Eigen::VectorXd& scale) {
  constexpr int kNq = Model::kNq, kNx = Model::kNx;
  using Joints = JointVector<Model, double>;
  using State = Eigen::Matrix<double, kNx, 1>;
  constexpr int kSines = 5;
  const double w[kSines] = {0.35, 0.8, 1.55, 2.7, 4.1};
  const double a[kSines] = {0.45, 0.3, 0.2, 0.12, 0.06};
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument(why);
  if (centre.size() != kNq || scale.size() != kNq || !centre.allFinite() ||
      !scale.allFinite() || !start.allFinite()) {
    throw std::invalid_argument("excitation: centre and scale need " + std::to_string(kNq) +
                                " finite values, start " + std::to_string(kNx));
  }
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  std::normal_distribution<double> noise(0.0, o.torque_noise_std);
  Eigen::Matrix<double, kNq, kSines> phi;
  for (int i = 0; i < kNq; ++i) {
    for (int m = 0; m < kSines; ++m) phi(i, m) = phase(rng);
  }
  PdId<Model> pd(nominal, PdIdOptions{});
  ReferencePreview<Model> preview(1);
  const Discretization plant_d{o.dt, o.plant_substeps, IntegrationMethod::kRk4};
  const Discretization model_d{o.dt, o.prediction_substeps, o.prediction_method};
  ArmTrainingData d;
  d.forward_inputs.resize(o.steps, 3 * kNq);
  d.inverse_inputs.resize(o.steps, 3 * kNq);
  d.forward_targets.resize(o.steps, kNq);
  d.inverse_targets.resize(o.steps, kNq);
  State x = start, next, predicted;
  for (int k = 0; k < o.steps; ++k) {
    const double t = k * o.dt;
    ReferenceSample<Model>& r = preview[0];
    for (int i = 0; i < kNq; ++i) {
      r.q[i] = centre[i];
      r.dq[i] = r.ddq[i] = 0.0;
      for (int m = 0; m < kSines; ++m) {
        const double s = std::sin(w[m] * t + phi(i, m)), c = std::cos(w[m] * t + phi(i, m));
        r.q[i] += scale[i] * a[m] * s;
        r.dq[i] += scale[i] * a[m] * w[m] * c;
        r.ddq[i] -= scale[i] * a[m] * w[m] * w[m] * s;
      }
    }
    Joints tau;
    pd.Step(x, preview, &tau);
    for (int i = 0; i < kNq; ++i) tau[i] += noise(rng);
    const Joints q = x.template head<kNq>(), dq = x.template tail<kNq>();
    Joints v;
    if (!AccelerationFromTorque(nominal, q, dq, Joints(tau), &v) ||
        !Discretize(plant, plant_d, x.data(), tau.data(), next.data()) ||
        !Discretize(nominal, model_d, x.data(), tau.data(), predicted.data()) ||
        !next.allFinite()) {
      throw std::runtime_error("excitation run diverged at step " + std::to_string(k));
    }
    d.forward_inputs.row(k) << x.transpose(), tau.transpose();
    const Joints reached = (next.template tail<kNq>() - dq) / o.dt;
    d.inverse_inputs.row(k) << x.transpose(), reached.transpose();
    d.forward_targets.row(k) = (next.template tail<kNq>() - predicted.template tail<kNq>()).transpose();
    d.inverse_targets.row(k) = (reached - v).transpose();
    x = next;
  }
  return d;
}

}  // namespace nmpc

#endif  // NMPC_SIM_GP_TRAINING_H_
