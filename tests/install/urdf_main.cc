#include <iostream>

#include "nmpc/urdf/urdf_chain.h"

// Reads the installed Panda file (argv[1]) and evaluates its dynamics.
int main(int argc, char** argv) {
  if (argc != 2) return 2;
  nmpc::UrdfChainOptions options;
  options.tip = "panda_link8";
  const nmpc::SerialChain<7> panda = nmpc::LoadUrdfChain<7>(argv[1], options);
  const Eigen::Matrix<double, 7, 1> q = Eigen::Matrix<double, 7, 1>::Zero();
  const Eigen::Matrix<double, 7, 1> g = panda.Gravity<double>(q);
  std::cout << "consumer_urdf: 7 joints, M(0)_11 = " << panda.MassMatrix<double>(q)(0, 0)
            << ", G(0)_2 = " << g(1) << "\n";
  return panda.effort_limit()(0) == 87.0 ? 0 : 1;
}
