// Command-line handling shared by the programs in apps/: a parse error prints
// the program name and CLI11's message (which names the flag) on stderr and
// gives exit status 2; --help prints and gives 0.
#ifndef NMPC_APPS_COMMON_CLI_H_
#define NMPC_APPS_COMMON_CLI_H_

#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <optional>

#include <CLI/CLI.hpp>

namespace nmpc::apps {

// A check for floating-point flags: CLI11's Range lets NaN through (every
// comparison with NaN is false), so real-valued flags also carry this one.
// Found by the command-line fuzz target (--mismatch=nan).
inline const CLI::Validator& Finite() {
  static const CLI::Validator v(
      [](std::string& text) -> std::string {
        try {
          size_t used = 0;
          const double value = std::stod(text, &used);
          if (used == text.size() && std::isfinite(value)) return "";
        } catch (const std::exception&) {
        }
        return "'" + text + "' is not a finite number";
      },
      "FINITE", "Finite");
  return v;
}

// Empty when parsing succeeded; otherwise the exit status to return.
inline std::optional<int> Parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s\n", app.get_name().c_str(), e.what());
    return 2;
  }
  return std::nullopt;
}

}  // namespace nmpc::apps

#endif  // NMPC_APPS_COMMON_CLI_H_
