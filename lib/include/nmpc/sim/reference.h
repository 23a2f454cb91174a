// Joint reference trajectories with analytic derivatives.
//
// The paper scenario (SCENARIO.md, paper eqs. 40-41):
//   q_ref(t) = a sin(w t + phi),  dq_ref = a w cos(w t + phi),
//   ddq_ref = -a w^2 sin(w t + phi)
// per joint, with a = (pi/3, pi/6), w = 1 rad/s, phi = 0.
#ifndef NMPC_SIM_REFERENCE_H_
#define NMPC_SIM_REFERENCE_H_

#include <cmath>

#include "nmpc/control/controller.h"

namespace nmpc {

template <class Model>
struct SinusoidReference {
  using Joints = JointVector<Model, double>;
  Joints amplitude = Joints::Zero();  // rad
  Joints frequency = Joints::Ones();  // rad/s
  Joints phase = Joints::Zero();      // rad

  ReferenceSample<Model> Sample(double t) const {
    ReferenceSample<Model> r;
    for (int i = 0; i < Model::kNq; ++i) {
      const double w = frequency[i], arg = w * t + phase[i];
      const double s = std::sin(arg), c = std::cos(arg);
      r.q[i] = amplitude[i] * s;
      r.dq[i] = amplitude[i] * w * c;
      r.ddq[i] = -amplitude[i] * w * w * s;
    }
    return r;
  }
};

}  // namespace nmpc

#endif  // NMPC_SIM_REFERENCE_H_
