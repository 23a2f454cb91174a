#include <iostream>

#include "nmpc/model/autodiff_dynamics.h"
#include "nmpc/model/two_link_arm.h"

int main() {
  nmpc::AutoDiffDynamics<nmpc::TwoLinkArm> dyn(nmpc::TwoLinkArm{});
  Eigen::Vector4d x(0.7, 0.0, 0.0, 0.0), next;
  Eigen::Matrix4d A;
  Eigen::Matrix<double, 4, 2> B;
  if (!dyn.Discrete(x, Eigen::Vector2d::Zero(), &next, &A, &B)) return 1;
  std::cout << "consumer: dPhi/du(3,1) = " << B(3, 1) << "\n";
  return B.allFinite() ? 0 : 1;
}
