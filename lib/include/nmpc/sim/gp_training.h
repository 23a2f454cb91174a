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

struct ArmTrainingData {
  Eigen::MatrixXd forward_inputs, inverse_inputs;    // steps x 6
  Eigen::MatrixXd forward_targets, inverse_targets;  // steps x 2 (one column per joint)
};

// Throws std::invalid_argument when !options.IsValid(), std::runtime_error
// when the run diverges.
ArmTrainingData CollectArmTrainingData(const TwoLinkArm& plant, const TwoLinkArm& nominal,
                                       const ExcitationOptions& options);

struct ArmGpModels {
  std::vector<GaussianProcess> forward, inverse;  // one per joint
  double training_seconds = 0.0;

  std::shared_ptr<const GpVelocityCorrection<TwoLinkArm>> ForwardCorrection() const;
  std::shared_ptr<const GpAccelerationCorrection<TwoLinkArm>> InverseCorrection() const;
  // Each GP on `points` rows chosen by farthest-point sampling (subset of data).
  ArmGpModels Sparse(int points) const;
};

// The GP options of the paper scenario's four GPs: GpOptions defaults with
// ARD length scales (the paper's kernel is isotropic; per-input length
// scales fit these six-input residuals much better, see docs/gp.md).
GpOptions PaperGpOptions();

ArmGpModels TrainArmGps(const ArmTrainingData& data, const GpOptions& options);

// Files <dir>/<key>_{fd_q1,fd_q2,id_q1,id_q2}.gp.
void SaveArmGps(const ArmGpModels& models, const std::string& dir, const std::string& key);
// Throws std::runtime_error naming the file when one is missing or malformed.
ArmGpModels LoadArmGps(const std::string& dir, const std::string& key);
bool ArmGpFilesExist(const std::string& dir, const std::string& key);

}  // namespace nmpc

#endif  // NMPC_SIM_GP_TRAINING_H_
