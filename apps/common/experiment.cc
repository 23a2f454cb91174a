#include "common/experiment.h"

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <sys/stat.h>

#include "common/comparison.h"

namespace nmpc::apps {

std::vector<std::string> ControllerNames() {
  std::vector<std::string> names = ArmControllerNames();
#ifdef NMPC_HAVE_IPOPT
  names.push_back("ipopt_nmpc");
  names.push_back("gp_ipopt_nmpc");
#endif
  return names;
}

std::string ResolveScenarioPath(const std::string& name_or_path, const std::string& dir) {
  const bool path = name_or_path.find('/') != std::string::npos ||
                    (name_or_path.size() > 5 &&
                     name_or_path.compare(name_or_path.size() - 5, 5, ".yaml") == 0);
  const std::string file = path ? name_or_path : dir + "/" + name_or_path + ".yaml";
  if (!path && !std::filesystem::exists(file)) {
    std::vector<std::string> shipped;
    std::error_code error;
    for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
      if (entry.path().extension() == ".yaml") shipped.push_back(entry.path().stem().string());
    }
    std::sort(shipped.begin(), shipped.end());
    std::string known;
    for (const std::string& s : shipped) known += (known.empty() ? "" : ", ") + s;
    throw ScenarioError("unknown scenario '" + name_or_path + "': no file " + file +
                        " (scenarios there: " + (known.empty() ? "none" : known) +
                        "; or give a path to a .yaml file)");
  }
  return file;
}

std::vector<std::string> MismatchLabels(const CompareFlags& flags) {
  std::vector<std::string> labels;
  for (double delta : flags.mismatches) {
    char label[32];
    std::snprintf(label, sizeof label, "%g", delta);
    if (std::find(labels.begin(), labels.end(), label) != labels.end()) {
      throw std::invalid_argument(std::string("--mismatch ") + label + " given twice");
    }
    labels.push_back(label);
  }
  return labels;
}

void ApplyRunFlags(const CLI::App& app, const CompareFlags& flags, const std::string& scenario,
                   double dt, int* steps, ExcitationOptions* excitation, GpOptions* gp,
                   int* sparse_points) {
  std::string why;
  if (Given(app, "--duration") && !DurationSteps(flags.duration, dt, steps, &why)) {
    throw std::invalid_argument("--duration " + std::to_string(flags.duration) +
                                " with scenario " + scenario + "'s dt: " + why);
  }
  if (Given(app, "--gp-seed")) excitation->seed = flags.gp_seed;
  if (Given(app, "--sparse-points")) *sparse_points = flags.sparse_points;
  if (Given(app, "--ard") || Given(app, "--isotropic")) gp->ard = flags.ard;
  if (*sparse_points > excitation->steps) {
    throw std::invalid_argument("--sparse-points " + std::to_string(*sparse_points) +
                                " is more than scenario " + scenario + "'s " +
                                std::to_string(excitation->steps) + " GP points");
  }
}

std::unique_ptr<Controller<TwoLinkArm>> MakeController(const std::string& name,
                                                       const TwoLinkArm& nominal,
                                                       const ArmGpModels* gps,
                                                       const ArmScenario& scenario) {
  return MakeComparedController(name, nominal, gps, scenario.controllers, scenario.ipopt_nmpc);
}

namespace {

// FNV-1a, 64 bits, over the text form of the values.
struct Hash {
  std::uint64_t h = 1469598103934665603ull;
  void Add(const std::string& s) {
    for (unsigned char c : s) {
      h ^= c;
      h *= 1099511628211ull;
    }
    h ^= 0xff;  // separator
    h *= 1099511628211ull;
  }
  void Add(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    Add(std::string(buf));
  }
};

}  // namespace

std::string HashedKey(const std::string& label, const std::vector<std::string>& parts) {
  Hash h;
  for (const std::string& p : parts) h.Add(p);
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, h.h);
  return label + "_" + buf;
}

std::string GpKey(const ArmScenario& s, const TwoLinkArmParameters& nominal,
                  const std::string& label) {
  Hash h;
  h.Add("nmpc GP key v2");
  for (const TwoLinkArmParameters* p : {&s.plant, &nominal}) {
    for (int i = 0; i < kArmParameters; ++i) h.Add(ArmParameter(*p, i));
    h.Add(p->g);
  }
  h.Add(s.excitation.seed);
  h.Add(s.excitation.steps);
  h.Add(s.excitation.dt);
  h.Add(s.excitation.torque_noise_std);
  h.Add(s.excitation.plant_substeps);
  h.Add(s.excitation.prediction_substeps);
  h.Add(static_cast<int>(s.excitation.prediction_method));
  for (int i = 0; i < 4; ++i) h.Add(s.excitation.start[i]);
  h.Add(s.gp.ard);
  h.Add(s.gp.optimize);
  h.Add(s.gp.max_iterations);
  h.Add(s.gp.hyperparameter_points);
  h.Add(s.gp.min_noise_std);
  h.Add(s.gp.max_signal_std);
  h.Add(s.gp.max_length_scale);
  h.Add(s.gp.max_jitter);
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, h.h);
  return label + "_" + buf;
}

ArmGpModels TrainGps(const ArmScenario& s, const TwoLinkArmParameters& nominal) {
  return TrainArmGps(CollectArmTrainingData(TwoLinkArm(s.plant), TwoLinkArm(nominal), s.excitation),
                     s.gp);
}

bool MakeDirectory(const std::string& path, std::string* why) {
  std::string partial;
  std::stringstream parts(path);
  std::string piece;
  if (!path.empty() && path[0] == '/') partial = "/";
  while (std::getline(parts, piece, '/')) {
    if (piece.empty()) continue;
    partial += piece + "/";
    if (mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) {
      *why = "cannot create output folder '" + partial + "': " + std::strerror(errno);
      return false;
    }
  }
  struct stat st;
  if (stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    *why = "output path '" + path + "' is not a folder";
    return false;
  }
  return true;
}

bool RunGnuplot(const std::string& folder, const std::string& script) {
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    std::fprintf(stderr,
                 "nmpc_compare: gnuplot not found, plots skipped (install it with "
                 "'apt-get install gnuplot-nox', then run 'gnuplot %s' in %s)\n",
                 script.c_str(), folder.c_str());
    return false;
  }
  const std::string cmd = "cd '" + folder + "' && gnuplot " + script;
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "nmpc_compare: gnuplot failed on %s/%s\n", folder.c_str(),
                 script.c_str());
    return false;
  }
  return true;
}

bool AnyNeedsGps(const std::vector<std::string>& controllers) {
  for (const std::string& c : controllers) {
    if (NeedsGps(c)) return true;
  }
  return false;
}

bool AnySparse(const std::vector<std::string>& controllers) {
  for (const std::string& c : controllers) {
    if (IsSparse(c)) return true;
  }
  return false;
}

}  // namespace nmpc::apps
