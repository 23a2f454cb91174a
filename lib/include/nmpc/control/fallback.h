// The safe torque a controller returns when its step fails.
//
// In order of preference:
//   1. the previous command, if it exists and is finite,
//   2. gravity compensation G(q) of the nominal model at the measured q, if
//      q is finite and G(q) is finite,
//   3. zero torque.
// With torque limits (later), the result is clipped to them. Never non-finite.
#ifndef NMPC_CONTROL_FALLBACK_H_
#define NMPC_CONTROL_FALLBACK_H_

#include <Eigen/Core>

#include "nmpc/model/manipulator.h"

namespace nmpc {

template <class Model>
JointVector<Model, double> FallbackTorque(const Model& nominal,
                                          const JointVector<Model, double>& q,
                                          const JointVector<Model, double>* previous) {
  using Joints = JointVector<Model, double>;
  if (previous != nullptr && previous->allFinite()) return *previous;
  if (q.allFinite()) {
    const Joints g = nominal.Gravity(q);
    if (g.allFinite()) return g;
  }
  return Joints::Zero();
}

// The same, clipped to |tau_i| <= limit_i (+inf: no limit).
template <class Model>
JointVector<Model, double> FallbackTorque(const Model& nominal,
                                          const JointVector<Model, double>& q,
                                          const JointVector<Model, double>* previous,
                                          const JointVector<Model, double>& limit) {
  return FallbackTorque(nominal, q, previous).cwiseMax(-limit).cwiseMin(limit);
}

// The plan a predictive controller starts from when it has no warm start:
// gravity compensation at the measured q in each of the plan's kNq-sized
// intervals, clipped to the limits (+inf where there are none).
template <class Model>
void GravityPlan(const Model& nominal, const JointVector<Model, double>& q,
                 const JointVector<Model, double>& limit, Eigen::VectorXd* plan) {
  constexpr int kNq = Model::kNq;
  const JointVector<Model, double> g = nominal.Gravity(q).cwiseMax(-limit).cwiseMin(limit);
  for (int j = 0; j + kNq <= plan->size(); j += kNq) plan->template segment<kNq>(j) = g;
}

}  // namespace nmpc

#endif  // NMPC_CONTROL_FALLBACK_H_
