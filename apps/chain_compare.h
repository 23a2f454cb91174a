// nmpc_compare's run of URDF robots' scenario files (apps/chain_compare.cc).
#ifndef NMPC_APPS_CHAIN_COMPARE_H_
#define NMPC_APPS_CHAIN_COMPARE_H_

#include <string>
#include <vector>

#include "common/compare_flags.h"
#include "common/comparison.h"

namespace nmpc::apps {

// Loads each file (nmpc::ChainScenario), applies the flags that override
// it and runs the comparison; throws ScenarioError / std::invalid_argument /
// std::runtime_error naming the file for bad input.
int RunChainComparison(const std::vector<std::string>& files, const CLI::App& app,
                       const CompareFlags& flags, const ComparisonOptions& options);

}  // namespace nmpc::apps

#endif  // NMPC_APPS_CHAIN_COMPARE_H_
