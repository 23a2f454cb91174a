// Fuzz target: the command-line value parsers (CLI11 with nmpc_compare's
// flags and checks, apps/common/compare_flags.h). The input is split into
// arguments at newlines; parsing must succeed or throw CLI11's ParseError,
// and what it accepts must satisfy the documented ranges.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/compare_flags.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<std::string> args;
  std::string current;
  for (size_t i = 0; i < size && args.size() < 64; ++i) {
    const char c = static_cast<char>(data[i]);
    if (c == '\n') {
      args.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) args.push_back(current);
  CLI::App app{"fuzz", "nmpc_compare"};
  nmpc::apps::CompareFlags flags;
  flags.controllers = {"pd_id", "mpc", "nmpc"};
  nmpc::apps::AddCompareFlags(app, {"pd_id", "mpc", "nmpc", "nmpc_rti"}, &flags);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them reversed
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError&) {
    return 0;  // rejected: exit status 2 in the program
  }
  if (!(flags.duration >= 0.01 && flags.duration <= 3600.0)) std::abort();
  if (flags.sparse_points < 3 || flags.sparse_points > 1000) std::abort();
  for (double m : flags.mismatches) {
    if (!(m >= -0.9 && m <= 10.0)) std::abort();
  }
  int index = -1, count = 0;
  if (!nmpc::apps::ParseShard(flags.shard, &index, &count) || index < 0 || index >= count) {
    std::abort();
  }
  if (flags.sweep < 0 || flags.threads < 0 || flags.threads > 1024) std::abort();
  return 0;
}
