// The checks of nmpc_check_jacobians that more than one of its translation
// units builds: one checked function, and the model's own Jacobians.
#ifndef NMPC_APPS_COMMON_MODEL_CHECKS_H_
#define NMPC_APPS_COMMON_MODEL_CHECKS_H_

#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "nmpc/model/autodiff_dynamics.h"
#include "nmpc/model/integrator.h"

namespace nmpc::apps {

// One checked function g(p) with its exact Jacobian, on points drawn by
// `sample`. Its columns are reported in named blocks (e.g. _x and _u).
struct Check {
  std::string name;
  int input_size = 0, output_size = 0;
  std::function<void(std::mt19937*, Eigen::VectorXd*)> sample;
  std::function<bool(const Eigen::VectorXd&, Eigen::VectorXd*, Eigen::MatrixXd*)> eval;
  std::vector<std::pair<std::string, int>> blocks;  // suffix, column count
  double fd_step = 1e-6;  // relative central-difference step
  bool extrapolate = false;  // Richardson-extrapolated differences
  // When set, the exact Jacobian is compared with this one instead of with
  // finite differences (e.g. the GP's analytic gradient against its Jet path).
  std::function<bool(const Eigen::VectorXd&, Eigen::MatrixXd*)> reference;
};

// Where the model's checks draw their points: per joint, a position in
// [lower, upper], a velocity in +-rate and a torque in +-torque.
struct SampleBox {
  Eigen::VectorXd lower, upper, rate, torque;
};

inline SampleBox DefaultBox(int nq) {
  return {Eigen::VectorXd::Constant(nq, -M_PI), Eigen::VectorXd::Constant(nq, M_PI),
          Eigen::VectorXd::Constant(nq, 3.0), Eigen::VectorXd::Constant(nq, 20.0)};
}

// f, Phi by RK4 and Phi by Euler of a manipulator model, d/dx and d/du.
template <class Model>
void AddModelChecks(const std::string& prefix, const Model& model, std::vector<Check>* checks,
                    const SampleBox& box = DefaultBox(Model::kNq)) {
  constexpr int nx = Model::kNx, nu = Model::kNu, nq = Model::kNq;
  using Dyn = nmpc::AutoDiffDynamics<Model>;
  auto sample = [box](std::mt19937* rng, Eigen::VectorXd* p) {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const auto draw = [&](double lo, double hi) { return lo + (hi - lo) * unit(*rng); };
    p->resize(nx + nu);
    for (int i = 0; i < nq; ++i) {
      (*p)[i] = draw(box.lower[i], box.upper[i]);
      (*p)[nq + i] = draw(-box.rate[i], box.rate[i]);
    }
    for (int j = 0; j < nu; ++j) (*p)[nx + j] = draw(-box.torque[j], box.torque[j]);
  };
  struct Variant {
    const char* name;
    bool discrete;
    nmpc::IntegrationMethod method;
  };
  for (const Variant& v : {Variant{"f", false, nmpc::IntegrationMethod::kRk4},
                           Variant{"phi_rk4", true, nmpc::IntegrationMethod::kRk4},
                           Variant{"phi_euler", true, nmpc::IntegrationMethod::kEuler}}) {
    nmpc::Discretization d;
    d.method = v.method;
    auto dyn = std::make_shared<Dyn>(model, d);
    const bool discrete = v.discrete;
    Check c;
    c.name = prefix + "." + v.name;
    c.input_size = nx + nu;
    c.output_size = nx;
    c.sample = sample;
    c.eval = [dyn, discrete](const Eigen::VectorXd& p, Eigen::VectorXd* y,
                             Eigen::MatrixXd* J) {
      const typename Dyn::State x = p.head<nx>();
      const typename Dyn::Input u = p.tail<nu>();
      typename Dyn::State out;
      typename Dyn::StateMatrix A;
      typename Dyn::InputMatrix B;
      const bool ok = J == nullptr
                          ? (discrete ? dyn->Discrete(x, u, &out) : dyn->Continuous(x, u, &out))
                          : (discrete ? dyn->Discrete(x, u, &out, &A, &B)
                                      : dyn->Continuous(x, u, &out, &A, &B));
      *y = out;
      if (J != nullptr) {
        J->resize(nx, nx + nu);
        *J << A, B;
      }
      return ok;
    };
    c.blocks = {{"_x", nx}, {"_u", nu}};
    checks->push_back(c);
  }
}

// The checks of a serial chain read from a URDF file (check_jacobians_urdf.cc):
// f, Phi (RK4, Euler) at points inside the file's position, velocity and
// torque limits (+-pi, +-3, +-20 where it gives none). Chains of 1 to
// kMaxUrdfJoints moving joints; throws std::runtime_error naming the file.
constexpr int kMaxUrdfJoints = 7;
void AddUrdfChecks(const std::string& file, const std::string& base, const std::string& tip,
                   std::vector<Check>* checks);

}  // namespace nmpc::apps

#endif  // NMPC_APPS_COMMON_MODEL_CHECKS_H_
