// The error state of the predictive controllers (SCENARIO.md):
//
//   z = (e, de, zeta),  e = q_ref - q,  de = dq_ref - dq,
//   zeta_{k+1} = zeta_k + e_k      (zeta_0 = 0)
//
// and the diagonal stage weights of their cost
//   J = sum_{j=1..p} z_{k+j}' Q z_{k+j} + sum_{j=0..p-1} w_{k+j}' R w_{k+j}.
#ifndef NMPC_CONTROL_ERROR_STATE_H_
#define NMPC_CONTROL_ERROR_STATE_H_

#include <initializer_list>
#include <string>

#include <Eigen/Core>

#include "nmpc/control/controller.h"
#include "nmpc/model/integrator.h"

namespace nmpc {

// Writes z = (q_ref - q, dq_ref - dq, zeta) into the 3 kNq entries of `z`.
template <class Model, class Out>
void ErrorState(const Eigen::Matrix<double, Model::kNx, 1>& x,
                const ReferenceSample<Model>& r,
                const JointVector<Model, double>& zeta, Out&& z) {
  constexpr int n = Model::kNq;
  z.template segment<n>(0) = r.q - x.template head<n>();
  z.template segment<n>(n) = r.dq - x.template tail<n>();
  z.template segment<n>(2 * n) = zeta;
}

// An Eigen vector from a list: StageWeights defaults read like the paper.
inline Eigen::VectorXd Diagonal(std::initializer_list<double> entries) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(entries.size()));
  Eigen::Index i = 0;
  for (double e : entries) v[i++] = e;
  return v;
}

// Diagonal weights of the predictive cost; sizes are checked against the model
// by the controller (3 kNq state weights, kNq input weights).
struct StageWeights {
  Eigen::VectorXd state;  // Q diagonal over z = (e, de, zeta), >= 0
  Eigen::VectorXd input;  // R diagonal over the input, > 0

  // False, naming the entry, for a wrong size, a negative or non-finite state
  // weight, or a non-positive or non-finite input weight.
  bool IsValid(int joints, std::string* why) const;
};

// What the options of every predictive controller share. Each controller's
// options set `weights` to its paper tuning.
struct PredictionOptions {
  int horizon = 10;               // p, intervals (paper: 10)
  Discretization discretization;  // prediction model: dt = 0.01 s, one RK4 step
  StageWeights weights;           // diagonal Q and R of the cost
  // |tau_i| <= torque_limit[i] N m (what the controller does with it: see
  // its options); empty: no limits.
  Eigen::VectorXd torque_limit;

  // horizon >= 1, a valid discretization, weights and limits for `joints`.
  bool IsValid(int joints, std::string* why) const;
};

// Torque limits of the constrained controllers, |tau_i| <= limit[i] N m:
// empty (no limits) or one entry > 0 per joint (+inf: that joint unlimited).
bool IsValidTorqueLimit(const Eigen::VectorXd& limit, int joints, std::string* why);

// The limits as a joint vector, +inf where there are none.
template <int kNq>
Eigen::Matrix<double, kNq, 1> TorqueLimitOrInfinity(const Eigen::VectorXd& limit) {
  if (limit.size() == 0) return Eigen::Matrix<double, kNq, 1>::Constant(INFINITY);
  return limit;
}

}  // namespace nmpc

#endif  // NMPC_CONTROL_ERROR_STATE_H_
