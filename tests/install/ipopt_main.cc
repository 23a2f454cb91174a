#include <iostream>

#include "nmpc/ipopt/ipopt_nmpc.h"
#include "nmpc/sim/paper_scenario.h"

int main() {
  nmpc::IpoptNmpc<nmpc::TwoLinkArm> c(nmpc::TwoLinkArm{}, nmpc::IpoptNmpcOptions{});
  nmpc::ReferencePreview<nmpc::TwoLinkArm> preview(c.horizon() + 1);
  for (size_t j = 0; j < preview.size(); ++j) preview[j] = nmpc::PaperReference().Sample(0.01 * j);
  Eigen::Vector2d tau;
  const nmpc::StepSummary s = c.Step(nmpc::PaperLoopOptions().x0, preview, &tau);
  std::cout << "consumer_ipopt: " << nmpc::StatusName(s.status) << ", tau = " << tau.transpose()
            << "\n";
  return s.status == nmpc::Status::kConverged ? 0 : 1;
}
