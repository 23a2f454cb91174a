// The torque-constrained QPs of the hybrid MPC, recorded from the
// torque-limited scenario, for the tests and the benchmark that compare
// the box QP (box_qp.h) with Ipopt on exactly the same problems.
#ifndef NMPC_TESTS_COMMON_RECORDED_QPS_H_
#define NMPC_TESTS_COMMON_RECORDED_QPS_H_

#include <vector>

#include <Eigen/Core>

#include "nmpc/control/hybrid_mpc.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace testing {

struct RecordedQp {
  Eigen::MatrixXd H;
  Eigen::VectorXd g, lo, hi;
  Eigen::VectorXd solution;  // the controller's (box QP)
};

// Every active QP of a 10 s torque-limited run of `mpc` at mismatch delta.
inline std::vector<RecordedQp> RecordHybridMpcQps(double delta) {
  HybridMpcOptions o;
  o.torque_limit = ScenarioTorqueLimit("torque_limited");
  HybridMpc<TwoLinkArm> mpc(TwoLinkArm(TwoLinkArmParameters().Scaled(delta)), o);
  const ClosedLoopOptions<TwoLinkArm> lo = ScenarioLoopOptions("torque_limited");
  const TwoLinkArm plant;
  const Discretization plant_d{lo.dt, lo.plant_substeps, IntegrationMethod::kRk4};
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  ReferencePreview<TwoLinkArm> preview(mpc.horizon() + 1);
  Eigen::Vector4d x = lo.x0, next;
  std::vector<RecordedQp> qps;
  for (int k = 0; k < lo.steps; ++k) {
    for (size_t j = 0; j < preview.size(); ++j) preview[j] = ref.Sample(lo.dt * (k + j));
    Eigen::Vector2d tau;
    mpc.Step(x, preview, &tau);
    if (mpc.qp_active()) {
      qps.push_back({mpc.qp_hessian(), mpc.qp_gradient(), mpc.qp_lower(), mpc.qp_upper(),
                     mpc.qp_solution()});
    }
    Discretize(plant, plant_d, x.data(), tau.data(), next.data());
    x = next;
  }
  return qps;
}

}  // namespace testing
}  // namespace nmpc

#endif  // NMPC_TESTS_COMMON_RECORDED_QPS_H_
