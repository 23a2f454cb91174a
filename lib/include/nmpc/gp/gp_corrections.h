// The learned corrections of control/learned_correction.h by Gaussian
// processes, one GP per joint:
//   GpVelocityCorrection:     input (q, dq, u), GP j predicts eta_FD for dq_j
//   GpAccelerationCorrection: input (q, dq, v), GP j predicts eta_ID for ddq_j
// Jacobians from the GPs' analytic mean gradient (checked against the Jet
// path in the tests and by nmpc_check_jacobians).
#ifndef NMPC_GP_GP_CORRECTIONS_H_
#define NMPC_GP_GP_CORRECTIONS_H_

#include <stdexcept>
#include <string>
#include <vector>

#include "nmpc/control/learned_correction.h"
#include "nmpc/gp/gaussian_process.h"

namespace nmpc {

namespace internal {
inline void CheckJointGps(const std::vector<GaussianProcess>& gps, int joints, int inputs,
                          const char* what) {
  if (static_cast<int>(gps.size()) != joints) {
    throw std::invalid_argument(std::string(what) + ": " + std::to_string(gps.size()) +
                                " GPs given, one per joint (" + std::to_string(joints) +
                                ") needed");
  }
  for (size_t j = 0; j < gps.size(); ++j) {
    if (gps[j].empty() || gps[j].input_dim() != inputs) {
      throw std::invalid_argument(std::string(what) + ": GP " + std::to_string(j) +
                                  " must be fitted on " + std::to_string(inputs) + " inputs");
    }
  }
}
}  // namespace internal

template <class Model>
class GpVelocityCorrection : public VelocityCorrection<Model> {
 public:
  using Base = VelocityCorrection<Model>;
  using typename Base::Jacobian;
  using typename Base::Joints;
  using typename Base::State;
  static constexpr int kIn = Model::kNx + Model::kNu;

  explicit GpVelocityCorrection(std::vector<GaussianProcess> gps) : gps_(std::move(gps)) {
    internal::CheckJointGps(gps_, Model::kNq, kIn, "GpVelocityCorrection");
  }

  bool Evaluate(const State& x, const Joints& u, Joints* eta, Jacobian* jac) const override {
    Eigen::Matrix<double, kIn, 1> in;
    in << x, u;
    Eigen::Matrix<double, kIn, 1> g;
    for (int j = 0; j < Model::kNq; ++j) {
      if (jac == nullptr) {
        gps_[j].MeanAndGradient(in.data(), &(*eta)[j], nullptr);
      } else {
        gps_[j].MeanAndGradient(in.data(), &(*eta)[j], g.data());
        jac->row(j) = g.transpose();
      }
    }
    return eta->allFinite() && (jac == nullptr || jac->allFinite());
  }

  const std::vector<GaussianProcess>& gps() const { return gps_; }

 private:
  std::vector<GaussianProcess> gps_;
};

template <class Model>
class GpAccelerationCorrection : public AccelerationCorrection<Model> {
 public:
  using typename AccelerationCorrection<Model>::Joints;
  using typename AccelerationCorrection<Model>::State;
  static constexpr int kIn = Model::kNx + Model::kNq;

  explicit GpAccelerationCorrection(std::vector<GaussianProcess> gps) : gps_(std::move(gps)) {
    internal::CheckJointGps(gps_, Model::kNq, kIn, "GpAccelerationCorrection");
  }

  bool Evaluate(const State& x, const Joints& v, Joints* eta) const override {
    Eigen::Matrix<double, kIn, 1> in;
    in << x, v;
    for (int j = 0; j < Model::kNq; ++j) gps_[j].MeanAndGradient(in.data(), &(*eta)[j], nullptr);
    return eta->allFinite();
  }

 private:
  std::vector<GaussianProcess> gps_;
};

}  // namespace nmpc

#endif  // NMPC_GP_GP_CORRECTIONS_H_
