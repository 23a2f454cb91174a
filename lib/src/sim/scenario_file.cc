#include "nmpc/sim/scenario_file.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace nmpc {

const std::array<const char*, kArmParameters>& ArmParameterNames() {
  static const std::array<const char*, kArmParameters> names = {
      "m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "b1", "b2"};
  return names;
}

double& ArmParameter(TwoLinkArmParameters& p, int i) {
  double* const fields[kArmParameters] = {&p.m1,  &p.m2,  &p.l1, &p.l2, &p.lc1,
                                          &p.lc2, &p.I1,  &p.I2, &p.b1, &p.b2};
  return *fields[i];
}

double ArmParameter(const TwoLinkArmParameters& p, int i) {
  return ArmParameter(const_cast<TwoLinkArmParameters&>(p), i);
}

TwoLinkArmParameters DrawMismatch(const TwoLinkArmParameters& plant,
                                  const MismatchDistribution& distribution, std::uint64_t seed,
                                  std::uint64_t draw,
                                  std::array<double, kArmParameters>* factors) {
  // seed_seq takes 32-bit words: both 64-bit numbers enter whole.
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(draw), static_cast<std::uint32_t>(draw >> 32)};
  std::mt19937_64 rng(seq);
  // uniform_real_distribution is implementation-defined across standard
  // libraries: map the raw 64-bit words ourselves so that a draw is the
  // same with every compiler.
  TwoLinkArmParameters p = plant;
  for (int i = 0; i < kArmParameters; ++i) {
    const double unit = static_cast<double>(rng() >> 11) * 0x1.0p-53;  // [0, 1)
    const double f = 1.0 + distribution.low + (distribution.high - distribution.low) * unit;
    ArmParameter(p, i) *= f;
    if (factors != nullptr) (*factors)[i] = f;
  }
  return p;
}

namespace {

std::string FormatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void SyncExcitation(ArmScenario* s);  // below

}  // namespace

MismatchTrial UniformTrial(const TwoLinkArmParameters& plant, double delta) {
  return MismatchTrial{FormatNumber(delta), plant.Scaled(delta), delta};
}

bool DurationSteps(double duration, double dt, int* steps, std::string* why) {
  const double n = std::round(duration / dt);
  if (!(n >= 1 && n <= 1e8)) {
    if (why != nullptr) *why = "must hold 1 to 1e8 periods of dt";
    return false;
  }
  *steps = static_cast<int>(n);
  return true;
}

bool SetDuration(double duration, ArmScenario* s, std::string* why) {
  return DurationSteps(duration, s->loop.dt, &s->loop.steps, why);
}

ArmScenario BuiltInArmScenario(const std::string& name) {
  ArmScenario s;
  s.name = name;
  s.loop = ScenarioLoopOptions(name);  // validates the name
  s.torque_limit = ScenarioTorqueLimit(name);
  for (double delta : {0.1, 0.2, 0.3}) s.trials.push_back(UniformTrial(s.plant, delta));
  s.reference = PaperReference();
  s.controllers.SetTorqueLimit(s.torque_limit);
  s.ipopt_nmpc.torque_limit = s.torque_limit;
  SyncExcitation(&s);
  return s;
}

namespace {

// Where a value came from, for messages: "<source>:<line>:<column>: <key>: ".
struct Where {
  const std::string& source;
};

[[noreturn]] void Fail(const Where& w, const YAML::Mark& m, const std::string& key,
                       const std::string& what) {
  std::ostringstream s;
  s << w.source;
  if (m.line >= 0) s << ":" << m.line + 1 << ":" << m.column + 1;
  s << ": " << (key.empty() ? "(top level)" : key) << ": " << what;
  throw ScenarioError(s.str());
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& i : items) out += (out.empty() ? "" : ", ") + i;
  return out;
}

// A plain decimal number, all of `text` (strtod's hex, nan and inf are
// handled or refused by the caller).
bool StrictDouble(const std::string& text, double* out) {
  if (text.empty() || text.find_first_of("xXnN") != std::string::npos) return false;
  if (text.find_first_of(" \t") != std::string::npos) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE) return false;
  *out = v;
  return true;
}

// A number as the files write them: 0.25, -1e-3, .inf, -.inf (YAML's
// infinities) and multiples of pi: pi, -pi, pi/3, 2*pi, 0.5*pi/4.
bool ParseNumber(const std::string& text, double* out) {
  if (text == ".inf" || text == "+.inf" || text == ".Inf" || text == ".INF") {
    *out = std::numeric_limits<double>::infinity();
    return true;
  }
  if (text == "-.inf" || text == "-.Inf" || text == "-.INF") {
    *out = -std::numeric_limits<double>::infinity();
    return true;
  }
  const size_t pi = text.find("pi");
  if (pi == std::string::npos) return StrictDouble(text, out);
  std::string head = text.substr(0, pi);
  const std::string tail = text.substr(pi + 2);
  double coefficient = 1.0, denominator = 1.0;
  if (head == "-") {
    coefficient = -1.0;
  } else if (!head.empty() && head != "+") {
    if (head.back() != '*') return false;
    head.pop_back();
    if (!StrictDouble(head, &coefficient)) return false;
  }
  if (!tail.empty()) {
    if (tail[0] != '/' || !StrictDouble(tail.substr(1), &denominator) || denominator == 0.0) {
      return false;
    }
  }
  *out = coefficient * M_PI / denominator;
  return true;
}

// The accepted range of a number: [lo, hi], or (lo, hi] with open_low.
struct Range {
  double lo, hi;
  bool open_low;
  std::string Describe() const {
    if (open_low && hi == INFINITY) return "> " + FormatNumber(lo);
    if (hi == INFINITY) return ">= " + FormatNumber(lo);
    return std::string("in ") + (open_low ? "(" : "[") + FormatNumber(lo) + ", " +
           FormatNumber(hi) + "]";
  }
  bool Contains(double v) const {
    return (open_low ? v > lo : v >= lo) && v <= hi && !std::isnan(v);
  }
};
const Range kPositive{0.0, INFINITY, true};
const Range kNonNegative{0.0, INFINITY, false};
const Range kFiniteNonNegative{0.0, std::numeric_limits<double>::max(), false};
const Range kFinite{-std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                    false};

std::string Show(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar().substr(0, 40) + "'";
  if (n.IsSequence()) return "a list of " + std::to_string(n.size());
  if (n.IsMap()) return "a map";
  return "nothing";
}

double AsReal(const Where& w, const YAML::Node& n, const std::string& key, const Range& range) {
  double v = 0.0;
  if (!n.IsScalar() || !ParseNumber(n.Scalar(), &v)) {
    Fail(w, n.Mark(), key, "expected a number (or k*pi/n), got " + Show(n));
  }
  if (!range.Contains(v)) {
    Fail(w, n.Mark(), key, n.Scalar() + " is out of range: must be " + range.Describe());
  }
  return v;
}

// A list of exactly `size` numbers.
template <class Vector>
Vector AsNumbers(const Where& w, const YAML::Node& n, const std::string& key, int size,
                 const Range& range) {
  if (!n.IsSequence() || static_cast<int>(n.size()) != size) {
    Fail(w, n.Mark(), key,
         "expected a list of " + std::to_string(size) + " numbers, got " + Show(n));
  }
  Vector v(size);
  for (int i = 0; i < size; ++i) v[i] = AsReal(w, n[i], key + "[" + std::to_string(i) + "]", range);
  return v;
}

// A YAML map whose keys are read through Get, which records them; Finish
// rejects the keys nobody asked for.
class Map {
 public:
  Map(const Where& where, const YAML::Node& node, std::string path)
      : where_(where), node_(node), path_(std::move(path)) {
    if (!node.IsMap()) Fail(where_, node.Mark(), path_, "expected a map of keys");
    std::set<std::string> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (!it->first.IsScalar()) Fail(where_, it->first.Mark(), path_, "a key must be a word");
      const std::string key = it->first.Scalar();
      if (!seen.insert(key).second) {
        Fail(where_, it->first.Mark(), Key(key), "key given twice");
      }
    }
  }

  std::string Key(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const Where& where() const { return where_; }
  YAML::Mark mark() const { return node_.Mark(); }

  // The value of `key`, or an undefined node when the key is absent.
  YAML::Node Get(const std::string& key) {
    known_.push_back(key);
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      if (it->first.Scalar() == key) return it->second;
    }
    return YAML::Node(YAML::NodeType::Undefined);
  }

  void Finish() const {
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      const std::string key = it->first.Scalar();
      if (std::find(known_.begin(), known_.end(), key) == known_.end()) {
        Fail(where_, it->first.Mark(), Key(key), "unknown key (known here: " + Join(known_) + ")");
      }
    }
  }

  // Typed readers: leave *out alone when the key is absent.
  bool Real(const std::string& key, double* out, const Range& range) {
    const YAML::Node n = Get(key);
    if (!n.IsDefined()) return false;
    *out = AsReal(where_, n, Key(key), range);
    return true;
  }
  bool Integer(const std::string& key, int* out, int lo, int hi) {
    const YAML::Node n = Get(key);
    if (!n.IsDefined()) return false;
    long long v = 0;
    if (!n.IsScalar() || !ParseInteger(n.Scalar(), &v)) {
      Fail(where_, n.Mark(), Key(key), "expected a whole number, got " + Show(n));
    }
    if (v < lo || v > hi) {
      Fail(where_, n.Mark(), Key(key),
           n.Scalar() + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) +
               "]");
    }
    *out = static_cast<int>(v);
    return true;
  }
  bool Unsigned(const std::string& key, unsigned* out) {
    const YAML::Node n = Get(key);
    if (!n.IsDefined()) return false;
    long long v = 0;
    if (!n.IsScalar() || !ParseInteger(n.Scalar(), &v) || v < 0 ||
        v > static_cast<long long>(std::numeric_limits<unsigned>::max())) {
      Fail(where_, n.Mark(), Key(key), "expected a whole number >= 0, got " + Show(n));
    }
    *out = static_cast<unsigned>(v);
    return true;
  }
  bool Bool(const std::string& key, bool* out) {
    const YAML::Node n = Get(key);
    if (!n.IsDefined()) return false;
    const std::string v = n.IsScalar() ? n.Scalar() : "";
    if (v == "true" || v == "false") {
      *out = v == "true";
      return true;
    }
    Fail(where_, n.Mark(), Key(key), "expected true or false, got " + Show(n));
  }
  bool Word(const std::string& key, std::string* out, const std::vector<std::string>& allowed) {
    const YAML::Node n = Get(key);
    if (!n.IsDefined()) return false;
    if (!n.IsScalar() || n.Scalar().empty()) {
      Fail(where_, n.Mark(), Key(key), "expected a word, got " + Show(n));
    }
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), n.Scalar()) == allowed.end()) {
      Fail(where_, n.Mark(), Key(key), "'" + n.Scalar() + "' is not one of " + Join(allowed));
    }
    *out = n.Scalar();
    return true;
  }
  template <class Vector>
  bool Numbers(const std::string& key, Vector* out, int size, const Range& range) {
    const YAML::Node n = Get(key);
    if (!n.IsDefined()) return false;
    *out = AsNumbers<Vector>(where_, n, Key(key), size, range);
    return true;
  }


 private:
  static bool ParseInteger(const std::string& text, long long* out) {
    if (text.empty() || text.size() > 18) return false;
    size_t i = (text[0] == '-' || text[0] == '+') ? 1 : 0;
    if (i == text.size()) return false;
    for (size_t j = i; j < text.size(); ++j) {
      if (text[j] < '0' || text[j] > '9') return false;
    }
    *out = std::stoll(text);
    return true;
  }

  const Where& where_;
  YAML::Node node_;
  std::string path_;
  std::vector<std::string> known_;
};

// A sub-map of `parent`, or nothing when the key is absent.
bool SubMap(Map& parent, const std::string& key, YAML::Node* node) {
  *node = parent.Get(key);
  return node->IsDefined();
}

bool IsLabel(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-' ||
          c == '+')) {
      return false;
    }
  }
  return true;
}

void ReadPlant(Map& m, TwoLinkArmParameters* p) {
  for (int i = 0; i < kArmParameters; ++i) {
    const bool friction = i >= 8;
    m.Real(ArmParameterNames()[i], &ArmParameter(*p, i), friction ? kNonNegative : kPositive);
  }
  m.Real("g", &p->g, kFinite);
  m.Finish();
}

void ReadDistribution(Map& m, MismatchDistribution* d) {
  const Range above_minus_one{-1.0, std::numeric_limits<double>::max(), true};
  m.Real("low", &d->low, above_minus_one);
  m.Real("high", &d->high, above_minus_one);
  if (d->high < d->low) Fail(m.where(), m.mark(), m.Key("high"), "must be >= low");
  m.Finish();
}

std::vector<MismatchTrial> ReadTrials(const Where& w, const YAML::Node& list,
                                      const TwoLinkArmParameters& plant) {
  if (!list.IsSequence() || list.size() == 0) {
    Fail(w, list.Mark(), "mismatch", "expected a list of trials (delta, factors or random)");
  }
  const Range above_minus_one{-1.0, std::numeric_limits<double>::max(), true};
  std::vector<MismatchTrial> trials;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node item = list[i];
    const std::string key = "mismatch[" + std::to_string(i) + "]";
    MismatchTrial t;
    if (item.IsScalar()) {  // shorthand: a uniform delta
      t = UniformTrial(plant, AsReal(w, item, key, above_minus_one));
    } else {
      Map m(w, item, key);
      YAML::Node factors, random;
      double delta = NAN;
      const bool has_delta = m.Real("delta", &delta, above_minus_one);
      const bool has_factors = SubMap(m, "factors", &factors);
      const bool has_random = SubMap(m, "random", &random);
      if (has_delta + has_factors + has_random != 1) {
        Fail(w, item.Mark(), key, "give exactly one of delta, factors, random");
      }
      if (has_delta) t = UniformTrial(plant, delta);
      if (has_factors) {
        Map f(w, factors, m.Key("factors"));
        t.nominal = plant;
        for (int j = 0; j < kArmParameters; ++j) {
          double factor = 1.0;
          f.Real(ArmParameterNames()[j], &factor, kPositive);
          ArmParameter(t.nominal, j) *= factor;
        }
        f.Finish();
        t.label = "factors" + std::to_string(i + 1);
      }
      if (has_random) {
        Map r(w, random, m.Key("random"));
        unsigned seed = 1;
        r.Unsigned("seed", &seed);
        MismatchDistribution d;
        ReadDistribution(r, &d);  // also finishes r
        t.nominal = DrawMismatch(plant, d, seed, 0);
        t.label = "random" + std::to_string(seed);
      }
      std::string label;
      if (m.Word("label", &label, {})) {
        if (!IsLabel(label)) {
          Fail(w, item.Mark(), m.Key("label"),
               "'" + label + "' must be 1 to 64 letters, digits or . _ - +");
        }
        t.label = label;
      }
      m.Finish();
    }
    for (const MismatchTrial& other : trials) {
      if (other.label == t.label) Fail(w, item.Mark(), key, "label '" + t.label + "' repeated");
    }
    trials.push_back(std::move(t));
  }
  return trials;
}

// A reference's `sines`, each term of `joints` numbers per key; a key left
// out of a term keeps `blank`'s (amplitude 0, frequency 1, phase 0).
template <class Term>
void ReadSines(Map& m, int joints, const Term& blank, std::vector<Term>* sines) {
  const YAML::Node list = m.Get("sines");
  if (!list.IsDefined()) return;
  if (!list.IsSequence()) Fail(m.where(), list.Mark(), m.Key("sines"), "expected a list");
  sines->clear();
  for (size_t i = 0; i < list.size(); ++i) {
    Map t(m.where(), list[i], m.Key("sines") + "[" + std::to_string(i) + "]");
    Term term = blank;
    t.Numbers("amplitude", &term.amplitude, joints, kFinite);
    t.Numbers("frequency", &term.frequency, joints, kFinite);
    t.Numbers("phase", &term.phase, joints, kFinite);
    t.Finish();
    sines->push_back(term);
  }
}

void ReadReference(Map& m, SumOfSinesReference<TwoLinkArm>* r) {
  m.Numbers("offset", &r->offset, 2, kFinite);
  ReadSines(m, 2, SinusoidReference<TwoLinkArm>(), &r->sines);
  m.Finish();
}

// `torque_limit`: `none` (or empty) for none, else a list of `joints` > 0.
Eigen::VectorXd ReadTorqueLimit(const Where& w, const YAML::Node& limit, int joints) {
  if (limit.IsNull() || (limit.IsScalar() && limit.Scalar() == "none")) return Eigen::VectorXd();
  return AsNumbers<Eigen::VectorXd>(w, limit, "torque_limit", joints, Range{0.0, INFINITY, true});
}

// The keys every predictive controller has.
void ReadPrediction(Map& m, PredictionOptions* o, int joints) {
  m.Integer("horizon", &o->horizon, 1, 1000);
  m.Integer("substeps", &o->discretization.substeps, 1, 1000);
  m.Numbers("Q", &o->weights.state, 3 * joints, kNonNegative);
  m.Numbers("R", &o->weights.input, joints, kPositive);
}

// `arm`: the two-link arm's scenario, whose ipopt_nmpc may also be
// transcribed by multiple shooting (IpoptNmpcOptions::transcription).
void ReadIpopt(Map& m, IpoptNmpcOptions* o, int joints, bool arm) {
  ReadPrediction(m, o, joints);
  IpoptOptions& i = o->ipopt;
  m.Real("tolerance", &i.tolerance, kPositive);
  m.Integer("max_iterations", &i.max_iterations, 0, 100000);
  m.Real("max_cpu_time", &i.max_cpu_time, kPositive);
  m.Integer("print_level", &i.print_level, 0, 12);
  m.Word("linear_solver", &i.linear_solver, {});
  using T = IpoptNmpcOptions::Transcription;
  std::string transcription = o->transcription == T::kAuto               ? "auto"
                              : o->transcription == T::kCondensed        ? "condensed"
                              : o->transcription == T::kMultipleShooting ? "multiple_shooting"
                                                                         : "ocp_condensed";
  if (arm) {
    m.Word("transcription", &transcription,
           {"auto", "condensed", "multiple_shooting", "ocp_condensed"});
  } else {
    m.Word("transcription", &transcription, {"auto", "condensed"});  // the chains': IpoptNmpc
  }
  o->transcription = transcription == "auto"                ? T::kAuto
                     : transcription == "condensed"         ? T::kCondensed
                     : transcription == "multiple_shooting" ? T::kMultipleShooting
                                                            : T::kOcpCondensed;
  // hessian: Ipopt's own two, or (multiple shooting) OcpIpoptNmpc's exact one.
  std::string hessian = i.hessian;
  if (m.Word("hessian", &hessian,
             arm ? std::vector<std::string>{"gauss-newton", "limited-memory", "exact"}
                 : std::vector<std::string>{"gauss-newton", "limited-memory"})) {
    o->exact_hessian = hessian == "exact";
    if (!o->exact_hessian) i.hessian = hessian;
    if (o->exact_hessian && o->transcription != T::kMultipleShooting) {
      Fail(m.where(), m.Get("hessian").Mark(), m.Key("hessian"),
           "the exact Hessian needs transcription: multiple_shooting");
    }
  }
  m.Bool("warm_start", &i.warm_start);
  m.Real("warm_start_push", &i.warm_start_push, kPositive);
  m.Real("warm_start_mu", &i.warm_start_mu, kPositive);
  m.Integer("min_refinement_steps", &i.min_refinement_steps, 0, 100);
  m.Real("cost_resolution", &i.cost_resolution, kNonNegative);
  YAML::Node more;
  if (SubMap(m, "options", &more)) {  // any Ipopt option by its name
    Map extra(m.where(), more, m.Key("options"));
    for (auto it = more.begin(); it != more.end(); ++it) {
      const std::string name = it->first.Scalar();
      const YAML::Node v = extra.Get(name);
      if (!v.IsScalar()) Fail(m.where(), v.Mark(), extra.Key(name), "expected one value");
      // Ipopt's option types: a whole number is an integer option, another
      // number a numeric one, anything else a string one.
      int integer = 0;
      double number = 0.0;
      if (v.Scalar().find_first_not_of("+-0123456789") == std::string::npos) {
        extra.Integer(name, &integer, std::numeric_limits<int>::min(),
                      std::numeric_limits<int>::max());
        i.integer_options[name] = integer;
      } else if (ParseNumber(v.Scalar(), &number)) {
        i.numeric_options[name] = AsReal(m.where(), v, extra.Key(name), kFinite);
      } else {
        i.string_options[name] = v.Scalar();
      }
    }
    extra.Finish();
  }
  m.Finish();
}

void ReadControllers(Map& m, ArmControllerOptions* controllers, IpoptNmpcOptions* ipopt,
                     int joints, bool arm) {
  YAML::Node n;
  if (SubMap(m, "pd_id", &n)) {
    Map c(m.where(), n, m.Key("pd_id"));
    c.Real("natural_frequency", &controllers->pd_id.natural_frequency, kPositive);
    c.Real("damping_ratio", &controllers->pd_id.damping_ratio, kPositive);
    c.Finish();
  }
  if (SubMap(m, "mpc", &n)) {
    Map c(m.where(), n, m.Key("mpc"));
    HybridMpcOptions& o = controllers->mpc;
    ReadPrediction(c, &o, joints);
    c.Bool("inverse_in_prediction", &o.inverse_in_prediction);
    c.Integer("max_qp_iterations", &o.max_qp_iterations, 1, 100000);
    c.Finish();
  }
  if (SubMap(m, "nmpc", &n)) {
    Map c(m.where(), n, m.Key("nmpc"));
    GaussNewtonNmpcOptions& o = controllers->nmpc;
    ReadPrediction(c, &o, joints);
    c.Integer("max_iterations", &o.max_iterations, 1, 100000);
    c.Real("step_tolerance", &o.step_tolerance, kPositive);
    c.Integer("max_line_search_steps", &o.max_line_search_steps, 0, 1000);
    c.Real("armijo", &o.armijo, Range{0.0, 0.5, true});
    c.Real("cost_resolution", &o.cost_resolution, kNonNegative);
    std::string t;
    if (c.Word("transcription", &t, {"auto", "condensed", "multiple_shooting"})) {
      using T = GaussNewtonNmpcOptions::Transcription;
      o.transcription = t == "auto" ? T::kAuto : t == "condensed" ? T::kCondensed : T::kMultipleShooting;
    }
    c.Finish();
  }
  if (SubMap(m, "ipopt_nmpc", &n)) {
    Map c(m.where(), n, m.Key("ipopt_nmpc"));
    ReadIpopt(c, ipopt, joints, arm);
  }
  m.Finish();
}

// `centre` and `scale` (the multi-sine's, per joint) only for chain
// scenarios: the two-link arm's are fixed (gp_training.h).
void ReadGp(Map& m, ExcitationOptions* excitation, GpOptions* gp, int* sparse_points,
            Eigen::VectorXd* centre = nullptr, Eigen::VectorXd* scale = nullptr) {
  YAML::Node n;
  if (SubMap(m, "excitation", &n)) {
    Map e(m.where(), n, m.Key("excitation"));
    e.Unsigned("seed", &excitation->seed);
    e.Integer("points", &excitation->steps, 10, 5000);
    e.Real("torque_noise_std", &excitation->torque_noise_std, kNonNegative);
    if (centre != nullptr) e.Numbers("centre", centre, static_cast<int>(centre->size()), kFinite);
    if (scale != nullptr) {
      e.Numbers("scale", scale, static_cast<int>(scale->size()), kFiniteNonNegative);
    }
    e.Finish();
  }
  m.Bool("ard", &gp->ard);
  m.Integer("hyperparameter_points", &gp->hyperparameter_points, 0, 5000);
  m.Integer("max_iterations", &gp->max_iterations, 0, 100000);
  m.Integer("sparse_points", sparse_points, 3, 5000);
  if (*sparse_points > excitation->steps) {
    Fail(m.where(), m.mark(), m.Key("sparse_points"),
         std::to_string(*sparse_points) + " is more than the " +
             std::to_string(excitation->steps) + " excitation points");
  }
  m.Finish();
}

// The options the controllers would refuse at construction, refused here
// with the position of the controllers block (of the file, for the loop).
void ValidateControllers(const Where& w, const YAML::Mark& controllers,
                         const ArmControllerOptions& c, const IpoptNmpcOptions& ipopt,
                         int joints) {
  std::string why;
  const auto check = [&](bool ok, const char* key) {
    if (!ok) Fail(w, controllers, key, why);
  };
  check(c.pd_id.IsValid(&why), "controllers.pd_id");
  check(c.mpc.IsValid(joints, &why), "controllers.mpc");
  check(c.nmpc.IsValid(joints, &why), "controllers.nmpc");
#if NMPC_SCENARIO_CHECKS_IPOPT
  check(ipopt.IsValid(joints, &why) && IpoptAccepts(ipopt.ipopt, &why), "controllers.ipopt_nmpc");
#else
  (void)ipopt;
#endif
}

void Validate(const Where& w, const YAML::Mark& controllers, const YAML::Mark& file,
              ArmScenario* s) {
  ValidateControllers(w, controllers, s->controllers, s->ipopt_nmpc, 2);
  std::string why;
  if (!s->loop.IsValid(&why)) Fail(w, file, "scenario", why);
  if (!s->excitation.IsValid(&why)) {  // after the loop, whose dt and substeps it takes
    Fail(w, file, "gp.excitation", why);
  }
}

// The GPs learn the residual of the GP controllers' prediction map on the
// scenario's plant, from its start: the excitation run takes those from the
// loop and from controllers.nmpc.
void SyncExcitation(ArmScenario* s) {
  ExcitationOptions& e = s->excitation;
  e.dt = s->loop.dt;
  e.plant_substeps = s->loop.plant_substeps;
  e.start = s->loop.x0;
  e.prediction_substeps = s->controllers.nmpc.discretization.substeps;
  e.prediction_method = s->controllers.nmpc.discretization.method;
}

// The YAML document of `yaml`; a syntax error is a ScenarioError.
YAML::Node LoadYaml(const Where& w, const std::string& yaml) {
  try {
    return YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    Fail(w, e.mark, "YAML", e.msg);
  }
}

}  // namespace

ArmScenario ParseArmScenario(const std::string& yaml, const std::string& source) {
  const Where w{source};
  const YAML::Node root = LoadYaml(w, yaml);
  ArmScenario s = BuiltInArmScenario("paper");
  if (!root.IsDefined() || root.IsNull()) return s;  // an empty file: the paper scenario
  Map top(w, root, "");
  if (top.Word("name", &s.name, {}) && !IsLabel(s.name)) {
    Fail(w, top.Get("name").Mark(), "name",
         "'" + s.name + "' must be 1 to 64 letters, digits or . _ - +");
  }
  YAML::Node n;
  if (SubMap(top, "plant", &n)) {
    Map m(w, n, "plant");
    ReadPlant(m, &s.plant);
  }
  // After the plant: the trials scale it.
  s.trials.clear();
  for (double delta : {0.1, 0.2, 0.3}) s.trials.push_back(UniformTrial(s.plant, delta));
  if (SubMap(top, "mismatch", &n)) s.trials = ReadTrials(w, n, s.plant);
  if (SubMap(top, "sweep", &n)) {
    Map m(w, n, "sweep");
    ReadDistribution(m, &s.sweep);
  }
  if (SubMap(top, "reference", &n)) {
    Map m(w, n, "reference");
    ReadReference(m, &s.reference);
  }
  if (SubMap(top, "start", &n)) {
    Map m(w, n, "start");
    Eigen::Vector2d q = s.loop.x0.head<2>(), dq = s.loop.x0.tail<2>();
    m.Numbers("q", &q, 2, kFinite);
    m.Numbers("dq", &dq, 2, kFinite);
    m.Finish();
    s.loop.x0 << q, dq;
  }
  double dt = s.loop.dt, duration = s.loop.steps * s.loop.dt;
  top.Real("dt", &dt, Range{0.0, 10.0, true});
  top.Real("duration", &duration, Range{0.0, 1e6, true});
  s.loop.dt = dt;
  std::string why;
  if (!SetDuration(duration, &s, &why)) Fail(w, root.Mark(), "duration", why);
  top.Integer("plant_substeps", &s.loop.plant_substeps, 1, 10000);
  const YAML::Node limit = top.Get("torque_limit");
  if (limit.IsDefined()) s.torque_limit = ReadTorqueLimit(w, limit, 2);
  s.loop.torque_limit = TorqueLimitOrInfinity<2>(s.torque_limit);
  s.controllers.SetTorqueLimit(s.torque_limit);
  s.ipopt_nmpc.torque_limit = s.torque_limit;
  for (PredictionOptions* o : {static_cast<PredictionOptions*>(&s.controllers.mpc),
                               static_cast<PredictionOptions*>(&s.controllers.nmpc),
                               static_cast<PredictionOptions*>(&s.ipopt_nmpc)}) {
    o->discretization.dt = dt;
  }
  s.excitation.dt = dt;
  YAML::Mark controllers_mark = root.Mark();
  if (SubMap(top, "controllers", &n)) {
    controllers_mark = n.Mark();
    Map m(w, n, "controllers");
    ReadControllers(m, &s.controllers, &s.ipopt_nmpc, 2, true);
  }
  if (SubMap(top, "gp", &n)) {
    Map m(w, n, "gp");
    ReadGp(m, &s.excitation, &s.gp, &s.sparse_points);
  }
  top.Finish();
  SyncExcitation(&s);
  Validate(w, controllers_mark, root.Mark(), &s);
  return s;
}

std::string ReadScenarioText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open the scenario file");
  std::ostringstream text;
  text << in.rdbuf();
  if (text.str().size() > (1u << 20)) {
    throw ScenarioError(path + ": larger than 1 MiB, not a scenario file");
  }
  return text.str();
}

ArmScenario LoadArmScenario(const std::string& path) {
  return ParseArmScenario(ReadScenarioText(path), path);
}

bool IsChainScenario(const std::string& yaml) {
  try {
    const YAML::Node root = YAML::Load(yaml);
    return root.IsMap() && root["robot"].IsDefined();
  } catch (const YAML::Exception&) {
    return false;
  }
}

namespace {

// Each block of `paper` (a two-joint value per block, the same for both
// joints) for `joints` joints.
Eigen::VectorXd Tiled(const Eigen::VectorXd& paper, int joints) {
  const int blocks = static_cast<int>(paper.size()) / 2;
  Eigen::VectorXd v(blocks * joints);
  for (int b = 0; b < blocks; ++b) v.segment(b * joints, joints).setConstant(paper[2 * b]);
  return v;
}

}  // namespace

ChainScenario ParseChainScenario(const std::string& yaml, const std::string& source) {
  const Where w{source};
  const YAML::Node root = LoadYaml(w, yaml);
  if (!root.IsMap()) Fail(w, root.Mark(), "", "expected a map of keys");
  Map top(w, root, "");
  ChainScenario s;
  s.name = "chain";
  if (top.Word("name", &s.name, {}) && !IsLabel(s.name)) {
    Fail(w, top.Get("name").Mark(), "name",
         "'" + s.name + "' must be 1 to 64 letters, digits or . _ - +");
  }
  YAML::Node n;
  if (!SubMap(top, "robot", &n)) Fail(w, root.Mark(), "robot", "missing");
  {
    Map r(w, n, "robot");
    if (!r.Word("urdf", &s.urdf, {})) Fail(w, n.Mark(), "robot.urdf", "missing");
    r.Word("base", &s.base, {});
    if (!r.Word("tip", &s.tip, {})) Fail(w, n.Mark(), "robot.tip", "missing");
    if (!r.Integer("joints", &s.joints, 1, 64)) Fail(w, n.Mark(), "robot.joints", "missing");
    r.Numbers("gravity", &s.gravity, 3, kFinite);
    r.Numbers("armature", &s.armature, s.joints, kFiniteNonNegative);
    r.Finish();
  }
  const int nq = s.joints;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(nq);
  s.offset = zero;
  s.trials = {{"0.1", 0.1}};
  if (SubMap(top, "mismatch", &n)) {
    if (!n.IsSequence() || n.size() == 0) Fail(w, n.Mark(), "mismatch", "expected a list of deltas");
    const Range above_minus_one{-1.0, std::numeric_limits<double>::max(), true};
    s.trials.clear();
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string key = "mismatch[" + std::to_string(i) + "]";
      ChainScenario::Trial t;
      if (n[i].IsScalar()) {
        t.delta = AsReal(w, n[i], key, above_minus_one);
        t.label = FormatNumber(t.delta);
      } else {
        Map m(w, n[i], key);
        if (!m.Real("delta", &t.delta, above_minus_one)) Fail(w, n[i].Mark(), key, "give delta");
        t.label = FormatNumber(t.delta);
        if (m.Word("label", &t.label, {}) && !IsLabel(t.label)) {
          Fail(w, n[i].Mark(), m.Key("label"),
               "'" + t.label + "' must be 1 to 64 letters, digits or . _ - +");
        }
        m.Finish();
      }
      for (const ChainScenario::Trial& other : s.trials) {
        if (other.label == t.label) Fail(w, n[i].Mark(), key, "label '" + t.label + "' repeated");
      }
      s.trials.push_back(t);
    }
  }
  if (SubMap(top, "reference", &n)) {
    Map m(w, n, "reference");
    m.Numbers("offset", &s.offset, nq, kFinite);
    ReadSines(m, nq, ChainScenario::Sine{zero, Eigen::VectorXd::Ones(nq), zero}, &s.sines);
    m.Finish();
  }
  s.start_q = s.offset;
  for (const ChainScenario::Sine& term : s.sines) {
    s.start_q += term.amplitude.cwiseProduct(term.phase.array().sin().matrix());
  }
  s.start_dq = zero;
  if (SubMap(top, "start", &n)) {
    Map m(w, n, "start");
    m.Numbers("q", &s.start_q, nq, kFinite);
    m.Numbers("dq", &s.start_dq, nq, kFinite);
    m.Finish();
  }
  if (!s.start_q.allFinite()) {
    Fail(w, root.Mark(), "start", "q_ref(0), the default start, is not finite: give start.q");
  }
  double duration = s.steps * s.dt;
  top.Real("dt", &s.dt, Range{0.0, 10.0, true});
  top.Real("duration", &duration, Range{0.0, 1e6, true});
  std::string why;
  if (!DurationSteps(duration, s.dt, &s.steps, &why)) Fail(w, root.Mark(), "duration", why);
  top.Integer("plant_substeps", &s.plant_substeps, 1, 10000);
  const YAML::Node limit = top.Get("torque_limit");
  if (limit.IsDefined()) {
    s.torque_limit_from_urdf = limit.IsScalar() && limit.Scalar() == "urdf";
    if (!s.torque_limit_from_urdf) s.torque_limit = ReadTorqueLimit(w, limit, nq);
  }
  // The paper's per-joint tuning for every joint, then the file's.
  for (PredictionOptions* o : {static_cast<PredictionOptions*>(&s.controllers.mpc),
                               static_cast<PredictionOptions*>(&s.controllers.nmpc),
                               static_cast<PredictionOptions*>(&s.ipopt_nmpc)}) {
    o->weights.state = Tiled(o->weights.state, nq);
    o->weights.input = Tiled(o->weights.input, nq);
    o->discretization.dt = s.dt;
  }
  YAML::Mark controllers_mark = root.Mark();
  if (SubMap(top, "controllers", &n)) {
    controllers_mark = n.Mark();
    Map m(w, n, "controllers");
    ReadControllers(m, &s.controllers, &s.ipopt_nmpc, nq, false);
  }
  s.excitation_centre = s.offset;
  s.excitation_scale = Eigen::VectorXd::Constant(nq, 0.5);
  if (SubMap(top, "gp", &n)) {
    Map m(w, n, "gp");
    ReadGp(m, &s.excitation, &s.gp, &s.sparse_points, &s.excitation_centre, &s.excitation_scale);
  }
  top.Finish();
  ExcitationOptions& e = s.excitation;
  e.dt = s.dt;
  e.plant_substeps = s.plant_substeps;
  e.prediction_substeps = s.controllers.nmpc.discretization.substeps;
  e.prediction_method = s.controllers.nmpc.discretization.method;
  ValidateControllers(w, controllers_mark, s.controllers, s.ipopt_nmpc, nq);
  if (!Discretization{s.dt, s.plant_substeps, IntegrationMethod::kRk4}.IsValid(&why)) {
    Fail(w, root.Mark(), "plant_substeps", why);
  }
  if (!e.IsValid(&why)) Fail(w, root.Mark(), "gp.excitation", why);
  return s;
}

ChainScenario LoadChainScenario(const std::string& path) {
  ChainScenario s = ParseChainScenario(ReadScenarioText(path), path);
  const std::filesystem::path urdf(s.urdf);
  if (urdf.is_relative()) {
    s.urdf = (std::filesystem::path(path).parent_path() / urdf).lexically_normal().string();
  }
  return s;
}

}  // namespace nmpc
