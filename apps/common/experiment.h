// What nmpc_compare's two modes share (apps/compare.cc runs a scenario's
// trials, apps/sweep.cc its random draws): scenario files by name, the
// controllers by name with a scenario's options, and the GPs of a nominal
// model.
#ifndef NMPC_APPS_COMMON_EXPERIMENT_H_
#define NMPC_APPS_COMMON_EXPERIMENT_H_

#include <memory>
#include <string>
#include <vector>

#include "common/compare_flags.h"
#include "nmpc/sim/scenario_file.h"

namespace nmpc::apps {

// The library's controllers, and with Ipopt also ipopt_nmpc and gp_ipopt_nmpc.
std::vector<std::string> ControllerNames();

// `name_or_path`: a path (it has a '/' or ends in .yaml) or the name of a
// file <dir>/<name>.yaml. Throws ScenarioError naming the file (for a name
// with no file: the names there).
std::string ResolveScenarioPath(const std::string& name_or_path, const std::string& dir);

// The flags that override a scenario file, for either kind of scenario:
// --mismatch's labels ("%g" of each delta; std::invalid_argument for two
// alike), and --duration (the steps at the file's dt), --gp-seed,
// --sparse-points and --ard/--isotropic when given (std::invalid_argument
// naming the scenario for a duration out of range or more sparse points
// than GP points).
std::vector<std::string> MismatchLabels(const CompareFlags& flags);
void ApplyRunFlags(const CLI::App& app, const CompareFlags& flags, const std::string& scenario,
                   double dt, int* steps, ExcitationOptions* excitation, GpOptions* gp,
                   int* sparse_points);

std::unique_ptr<Controller<TwoLinkArm>> MakeController(const std::string& name,
                                                       const TwoLinkArm& nominal,
                                                       const ArmGpModels* gps,
                                                       const ArmScenario& scenario);

// The GPs learn the plant against the nominal model from the scenario's
// excitation run: a key of everything they depend on (plant, nominal,
// excitation, GP options), "<label>_<16 hex digits>", for the saved files.
std::string GpKey(const ArmScenario& s, const TwoLinkArmParameters& nominal,
                  const std::string& label);
// "<label>_<16 hex digits>" of the FNV-1a hash of the parts (the key of
// GpKey's kind for other experiments).
std::string HashedKey(const std::string& label, const std::vector<std::string>& parts);
// Collects the excitation data on the scenario's plant and trains the four GPs.
ArmGpModels TrainGps(const ArmScenario& s, const TwoLinkArmParameters& nominal);

// Creates `path` and its parents; false with a reason otherwise.
bool MakeDirectory(const std::string& path, std::string* why);
// Runs `gnuplot <script>` in `folder`; false (saying why on stderr) when
// gnuplot is missing or fails.
bool RunGnuplot(const std::string& folder, const std::string& script);
bool AnyNeedsGps(const std::vector<std::string>& controllers);
bool AnySparse(const std::vector<std::string>& controllers);

}  // namespace nmpc::apps

#endif  // NMPC_APPS_COMMON_EXPERIMENT_H_
