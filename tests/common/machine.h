// The CPU's model name, for the benchmarks' headers.
#ifndef NMPC_TESTS_COMMON_MACHINE_H_
#define NMPC_TESTS_COMMON_MACHINE_H_

#include <fstream>
#include <string>

namespace nmpc::testing {

inline std::string CpuName() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown CPU";
}

}  // namespace nmpc::testing

#endif  // NMPC_TESTS_COMMON_MACHINE_H_
