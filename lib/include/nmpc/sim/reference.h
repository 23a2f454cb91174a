// Joint reference trajectories with analytic derivatives.
//
// The paper scenario (SCENARIO.md, paper eqs. 40-41):
//   q_ref(t) = a sin(w t + phi),  dq_ref = a w cos(w t + phi),
//   ddq_ref = -a w^2 sin(w t + phi)
// per joint, with a = (pi/3, pi/6), w = 1 rad/s, phi = 0.
//
// Scenario files (scenario_file.h) may ask for a sum of such sines about an
// offset c:  q_ref(t) = c + sum_m a_m sin(w_m t + phi_m), and its derivatives
// term by term. One term and c = 0 give the single sinusoid bit for bit.
#ifndef NMPC_SIM_REFERENCE_H_
#define NMPC_SIM_REFERENCE_H_

#include <cmath>
#include <vector>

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

template <class Model>
struct SumOfSinesReference {
  using Joints = JointVector<Model, double>;
  Joints offset = Joints::Zero();                  // c, rad
  std::vector<SinusoidReference<Model>> sines;     // the terms (none: q_ref = c)

  SumOfSinesReference() = default;
  // The single sinusoid as a sum of one term (the paper's reference).
  SumOfSinesReference(const SinusoidReference<Model>& one)  // NOLINT: implicit on purpose
      : sines{one} {}

  ReferenceSample<Model> Sample(double t) const {
    ReferenceSample<Model> r;
    r.q = offset;
    r.dq.setZero();
    r.ddq.setZero();
    for (const SinusoidReference<Model>& term : sines) {
      const ReferenceSample<Model> s = term.Sample(t);
      r.q += s.q;
      r.dq += s.dq;
      r.ddq += s.ddq;
    }
    return r;
  }
};

}  // namespace nmpc

#endif  // NMPC_SIM_REFERENCE_H_
