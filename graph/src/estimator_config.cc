#include "raillomer/graph/estimator_config.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace raillomer {
namespace {

// ---------------------------------------------------------------------------------------------
// Locations and errors

// A YAML node with the full key path that leads to it and the 1-based lines errors use: `line`
// for the value itself, `key_line` for the key that introduced it (a block mapping's own mark is
// its first child's line, so a key missing from it is reported at key_line).
struct Located {
  YAML::Node node;
  std::string path;
  int line = 0;
  int key_line = 0;
};

std::string childPath(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

// Line of a value node; an empty (null) value has the mark of the next token, so it uses the
// line of its key instead.
int lineOf(const YAML::Node& node, int fallback_line) {
  if (!node.IsDefined() || node.IsNull()) return fallback_line;
  const YAML::Mark m = node.Mark();
  if (m.is_null() || m.line < 0) return fallback_line;
  return m.line + 1;
}

bool isQuoted(const YAML::Node& node) { return node.Tag() == "!"; }

// What was found, for "got ...".
std::string describe(const YAML::Node& node) {
  if (!node.IsDefined()) return "nothing";
  switch (node.Type()) {
    case YAML::NodeType::Null: return "an empty value";
    case YAML::NodeType::Scalar:
      if (isQuoted(node)) return "\"" + node.Scalar() + "\" (a quoted string)";
      return node.Scalar().empty() ? std::string("an empty value") : node.Scalar();
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(node.size()) + (node.size() == 1 ? " element" : " elements");
    case YAML::NodeType::Map: return "a mapping";
    default: return "an undefined value";
  }
}

std::string formatNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string joined(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (const auto& s : items) {
    if (!out.empty()) out += sep;
    out += s;
  }
  return out;
}

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}
  const std::string& source() const { return source_; }

  [[noreturn]] void fail(int line, const std::string& key, const std::string& expected,
                         const std::string& found) const {
    throw ConfigError(source_, line, key, expected, found);
  }
  [[noreturn]] void fail(const Located& at, const std::string& expected) const {
    fail(at.line, at.path, expected, describe(at.node));
  }

 private:
  std::string source_;
};

const char* const kMissing = "nothing (the key is missing)";

// A mapping whose keys were checked to be unique scalars.
class Mapping {
 public:
  Mapping(const Reader& reader, const Located& at, const std::string& expected) : reader_(reader), at_(at) {
    if (!at.node.IsMap()) reader.fail(at, expected);
    for (auto it = at.node.begin(); it != at.node.end(); ++it) {
      const YAML::Node key = it->first;
      const YAML::Node value = it->second;
      const int key_line = lineOf(key, at.line);
      if (!key.IsScalar()) reader.fail(key_line, at.path, "plain keys in this mapping", describe(key) + " as a key");
      const std::string name = key.Scalar();
      const std::string path = childPath(at.path, name);
      for (const auto& e : entries_) {
        if (e.first == name)
          reader.fail(key_line, path, "each key once in a mapping",
                      "it a second time (first on line " + std::to_string(e.second.key_line) + ")");
      }
      entries_.push_back({name, Entry{Located{value, path, lineOf(value, key_line), key_line}, key_line}});
    }
  }

  // Every key must be one of `allowed`.
  void allowOnly(const std::vector<std::string>& allowed, const std::string& context = "") const {
    for (const auto& e : entries_) {
      bool ok = false;
      for (const auto& a : allowed) ok = ok || (a == e.first);
      if (!ok) {
        const std::string expected = allowed.empty() ? "no keys" : "one of the keys " + joined(allowed, ", ");
        reader_.fail(e.second.key_line, e.second.value.path, expected + context, "'" + e.first + "'");
      }
    }
  }

  // The value of `key`; a missing key is reported at the line of this mapping's own key.
  const Located& required(const std::string& key, const std::string& expected) const {
    const Entry* e = lookup(key);
    if (e == nullptr) reader_.fail(at_.key_line, childPath(at_.path, key), expected, kMissing);
    return e->value;
  }
  std::optional<Located> optional(const std::string& key) const {
    const Entry* e = lookup(key);
    if (e == nullptr) return std::nullopt;
    return e->value;
  }

  struct Entry {
    Located value;
    int key_line;
  };
  const std::vector<std::pair<std::string, Entry>>& entries() const { return entries_; }

 private:
  const Entry* lookup(const std::string& key) const {
    for (const auto& e : entries_)
      if (e.first == key) return &e.second;
    return nullptr;
  }

  const Reader& reader_;
  Located at_;
  std::vector<std::pair<std::string, Entry>> entries_;
};

// ---------------------------------------------------------------------------------------------
// Scalars (strict: unquoted numbers, integers without fraction, true/false only)

bool isUntypedOrTagged(const YAML::Node& node, const char* core_tag) {
  const std::string& tag = node.Tag();
  return tag == "?" || tag == std::string("tag:yaml.org,2002:") + core_tag;
}

bool parseDouble(const std::string& text, double* out) {
  static const char* const kNan[] = {".nan", ".NaN", ".NAN"};
  for (const char* s : kNan) {
    if (text == s) {
      *out = std::numeric_limits<double>::quiet_NaN();
      return true;
    }
  }
  std::string body = text;
  double sign = 1.0;
  if (!body.empty() && (body[0] == '+' || body[0] == '-')) {
    sign = body[0] == '-' ? -1.0 : 1.0;
    body.erase(0, 1);
    if (!body.empty() && (body[0] == '+' || body[0] == '-')) return false;
  }
  if (body == ".inf" || body == ".Inf" || body == ".INF") {
    *out = sign * std::numeric_limits<double>::infinity();
    return true;
  }
  if (body.empty()) return false;
  double v = 0.0;
  const char* end = body.data() + body.size();
  const auto res = std::from_chars(body.data(), end, v);
  if (res.ec != std::errc() || res.ptr != end) return false;
  *out = sign * v;
  return true;
}

bool parseInteger(const std::string& text, long long* out) {
  std::string body = text;
  if (!body.empty() && body[0] == '+') body.erase(0, 1);
  if (body.empty()) return false;
  const char* end = body.data() + body.size();
  const auto res = std::from_chars(body.data(), end, *out);
  return res.ec == std::errc() && res.ptr == end;
}

double readNumber(const Reader& r, const Located& at, const std::string& expected) {
  double v = 0.0;
  if (!at.node.IsScalar() || isQuoted(at.node) || !isUntypedOrTagged(at.node, "float") ||
      !parseDouble(at.node.Scalar(), &v))
    r.fail(at, expected);
  return v;
}

double readPositive(const Reader& r, const Located& at, const std::string& expected) {
  const double v = readNumber(r, at, expected);
  if (!(v > 0.0) || !std::isfinite(v)) r.fail(at, expected);
  return v;
}

int readInteger(const Reader& r, const Located& at, int min_value, const std::string& what) {
  const std::string expected = "an integer >= " + std::to_string(min_value) + what;
  long long v = 0;
  if (!at.node.IsScalar() || isQuoted(at.node) || !isUntypedOrTagged(at.node, "int") ||
      !parseInteger(at.node.Scalar(), &v) || v < min_value || v > std::numeric_limits<int>::max())
    r.fail(at, expected);
  return static_cast<int>(v);
}

bool readBool(const Reader& r, const Located& at) {
  if (at.node.IsScalar() && !isQuoted(at.node) && isUntypedOrTagged(at.node, "bool")) {
    const std::string& s = at.node.Scalar();
    if (s == "true" || s == "True" || s == "TRUE") return true;
    if (s == "false" || s == "False" || s == "FALSE") return false;
  }
  r.fail(at, "true or false (yes/no/on/off and quoted values are not booleans here)");
}

std::string readWord(const Reader& r, const Located& at, const std::string& expected) {
  if (!at.node.IsScalar() || at.node.Scalar().empty()) r.fail(at, expected);
  return at.node.Scalar();
}

// A list of `n` numbers, each passing `ok`; `expected` describes the whole list and
// `element_expected` one element.
template <typename Pred>
Eigen::VectorXd readNumberList(const Reader& r, const Located& at, int n, const std::string& expected,
                               const std::string& element_expected, Pred ok) {
  if (!at.node.IsSequence() || static_cast<int>(at.node.size()) != n) r.fail(at, expected);
  Eigen::VectorXd out(n);
  int i = 0;
  for (auto it = at.node.begin(); it != at.node.end(); ++it, ++i) {
    const int el_line = lineOf(*it, at.line);
    const Located el{*it, at.path + "[" + std::to_string(i) + "]", el_line, el_line};
    const double v = readNumber(r, el, element_expected);
    if (!ok(v)) r.fail(el, element_expected);
    out[i] = v;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Sections

constexpr LinearSolver kAllSolvers[] = {LinearSolver::DenseQR,      LinearSolver::DenseNormalCholesky,
                                        LinearSolver::DenseSchur,   LinearSolver::SparseNormalCholesky,
                                        LinearSolver::SparseSchur,  LinearSolver::IterativeSchur};

std::string solverChoices() {
  std::vector<std::string> names;
  for (LinearSolver s : kAllSolvers) names.push_back(linearSolverName(s));
  return "one of " + joined(names, "|");
}

void readWindow(const Reader& r, const Located& at, EstimatorConfig* cfg) {
  Mapping m(r, at, "a mapping with keys size, first_estimate_jacobians");
  m.allowOnly({"size", "first_estimate_jacobians"});
  const std::string size_what = " (keyframes in the sliding window)";
  cfg->window_size = readInteger(r, m.required("size", "an integer >= 2" + size_what), 2, size_what);
  cfg->first_estimate_jacobians = readBool(r, m.required("first_estimate_jacobians", "true or false"));
}

void readSolver(const Reader& r, const Located& at, SolverOptions* out) {
  Mapping m(r, at, "a mapping with keys linear_solver, max_iterations, max_time_s, threads");
  m.allowOnly({"linear_solver", "max_iterations", "max_time_s", "threads"});
  const Located& ls = m.required("linear_solver", solverChoices());
  if (!parseLinearSolver(readWord(r, ls, solverChoices()), &out->linear_solver)) r.fail(ls, solverChoices());
  const std::string it_what = " (Levenberg-Marquardt iterations per solve)";
  out->max_iterations = readInteger(r, m.required("max_iterations", "an integer >= 1" + it_what), 1, it_what);
  const std::string time_expected = "a finite number > 0 (wall-clock cap per solve, s)";
  out->max_time_s = readPositive(r, m.required("max_time_s", time_expected), time_expected);
  const std::string th_what = " (solver threads)";
  out->threads = readInteger(r, m.required("threads", "an integer >= 1" + th_what), 1, th_what);
}

const char* const kNoiseTypes = "one of isotropic|diagonal|covariance";

NoiseModelPtr readNoise(const Reader& r, const Located& at, const FactorFamily& family) {
  const int n = family.residual_dim;
  const std::string dim_note = " (residual dimension of " + family.name + " is " + std::to_string(n) + ")";
  Mapping m(r, at,
            "a noise mapping {type: isotropic, sigma: s} | {type: diagonal, sigmas: [...]} | "
            "{type: covariance, matrix: [...]}");
  const Located& type_at = m.required("type", kNoiseTypes);
  const std::string type = readWord(r, type_at, kNoiseTypes);
  if (type == "isotropic") {
    m.allowOnly({"type", "sigma"}, " (for type isotropic)");
    const std::string expected = "a finite number > 0 (standard deviation in residual units)";
    return NoiseModel::isotropic(n, readPositive(r, m.required("sigma", expected), expected));
  }
  if (type == "diagonal") {
    m.allowOnly({"type", "sigmas"}, " (for type diagonal)");
    const std::string expected = "a list of " + std::to_string(n) + " finite numbers > 0" + dim_note;
    const Eigen::VectorXd sigmas = readNumberList(r, m.required("sigmas", expected), n, expected,
                                                  "a finite number > 0 (standard deviation)",
                                                  [](double v) { return v > 0.0 && std::isfinite(v); });
    return NoiseModel::diagonal(sigmas);
  }
  if (type == "covariance") {
    m.allowOnly({"type", "matrix"}, " (for type covariance)");
    const std::string expected = "a list of " + std::to_string(n * n) + " finite numbers, the row-major " +
                                 std::to_string(n) + "x" + std::to_string(n) +
                                 " symmetric positive definite covariance" + dim_note;
    const Located& mat_at = m.required("matrix", expected);
    const Eigen::VectorXd v = readNumberList(r, mat_at, n * n, expected, "a finite number",
                                             [](double x) { return std::isfinite(x); });
    Eigen::MatrixXd sigma(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) sigma(i, j) = v[i * n + j];
    // Exact symmetry: a symmetric matrix written out in YAML parses to bit-identical mirror
    // entries, so any difference is a typing mistake, not rounding.
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        if (sigma(i, j) != sigma(j, i))
          r.fail(mat_at.line, mat_at.path, expected,
                 "a non-symmetric matrix (entry (" + std::to_string(i) + "," + std::to_string(j) +
                     ") = " + formatNumber(sigma(i, j)) + " but (" + std::to_string(j) + "," + std::to_string(i) +
                     ") = " + formatNumber(sigma(j, i)) + ")");
      }
    }
    try {
      return NoiseModel::covariance(sigma);
    } catch (const std::invalid_argument&) {
      r.fail(mat_at.line, mat_at.path, expected, "a matrix that is not positive definite");
    }
  }
  r.fail(type_at, kNoiseTypes);
}

const char* const kRobustTypes = "one of none|huber|cauchy|tukey";

RobustKernelPtr readRobust(const Reader& r, const Located& at) {
  Mapping m(r, at, "a robust-kernel mapping {type: none} | {type: huber|cauchy|tukey, scale: s}");
  const Located& type_at = m.required("type", kRobustTypes);
  const std::string type = readWord(r, type_at, kRobustTypes);
  if (type == "none") {
    m.allowOnly({"type"}, " (type none takes no scale)");
    return nullptr;
  }
  if (type != "huber" && type != "cauchy" && type != "tukey") r.fail(type_at, kRobustTypes);
  m.allowOnly({"type", "scale"}, " (for type " + type + ")");
  const std::string expected = "a finite number > 0 (kernel width in whitened units, i.e. sigmas)";
  const double scale = readPositive(r, m.required("scale", expected), expected);
  if (type == "huber") return RobustKernel::huber(scale);
  if (type == "cauchy") return RobustKernel::cauchy(scale);
  return RobustKernel::tukey(scale);
}

std::string rangeText(const ParamSpec& p) {
  const bool has_min = std::isfinite(p.min);
  const bool has_max = std::isfinite(p.max);
  std::string s = "finite number";
  if (has_min && has_max)
    s += " in [" + formatNumber(p.min) + ", " + formatNumber(p.max) + "]";
  else if (has_min)
    s += " >= " + formatNumber(p.min);
  else if (has_max)
    s += " <= " + formatNumber(p.max);
  if (!p.unit.empty()) s += " " + p.unit;
  return s;
}

std::string paramExpected(const ParamSpec& p) {
  std::string s = p.size == 1 ? "a " + rangeText(p)
                              : "a list of " + std::to_string(p.size) + " numbers, each a " + rangeText(p);
  if (!p.description.empty()) s += " (" + p.description + ")";
  return s;
}

std::string paramsOverview(const FactorFamily& family) {
  std::vector<std::string> items;
  for (const ParamSpec& p : family.params)
    items.push_back(p.name + (p.required ? " (required)" : " (optional)"));
  return items.empty() ? std::string("none") : joined(items, ", ");
}

std::map<std::string, Eigen::VectorXd> readParams(const Reader& r, const std::optional<Located>& at,
                                                  const FactorFamily& family, const Located& family_at) {
  std::map<std::string, Eigen::VectorXd> out;
  const std::string overview = "a mapping with the parameters of " + family.name + ": " + paramsOverview(family);
  if (!at) {
    for (const ParamSpec& p : family.params)
      if (p.required) r.fail(family_at.key_line, childPath(family_at.path, "params"), overview, kMissing);
    return out;
  }
  Mapping m(r, *at, overview);
  std::vector<std::string> allowed;
  for (const ParamSpec& p : family.params) allowed.push_back(p.name);
  m.allowOnly(allowed, " (parameters of " + family.name + ")");
  for (const ParamSpec& p : family.params) {
    const std::string expected = paramExpected(p);
    std::optional<Located> v = m.optional(p.name);
    if (!v) {
      if (p.required) m.required(p.name, expected);  // throws: missing key
      continue;
    }
    const auto in_range = [&p](double x) { return std::isfinite(x) && x >= p.min && x <= p.max; };
    if (p.size == 1) {
      const double x = readNumber(r, *v, expected);
      if (!in_range(x)) r.fail(*v, expected);
      out[p.name] = Eigen::VectorXd::Constant(1, x);
    } else {
      out[p.name] = readNumberList(r, *v, p.size, expected, "a " + rangeText(p), in_range);
    }
  }
  return out;
}

FamilyConfig readFamily(const Reader& r, const Located& at, const FactorFamily& family) {
  const bool takes_params = !family.params.empty();
  const bool own_noise = family.noise_from_measurement;
  Mapping m(r, at,
            std::string("a mapping with keys enabled") + (own_noise ? "" : ", noise") + ", robust" +
                (takes_params ? ", params" : "") + " (settings of factor family " + family.name +
                (own_noise ? ", whose noise model comes from its measurement" : "") + ")");
  if (own_noise) {
    m.allowOnly({"enabled", "robust", "params"}, " (" + family.name + " takes its noise model from its measurement)");
  } else {
    m.allowOnly({"enabled", "noise", "robust", "params"});
  }
  FamilyConfig fc;
  fc.name = family.name;
  fc.source = r.source();
  fc.line = at.key_line;
  fc.enabled = readBool(r, m.required("enabled", "true or false"));
  if (!own_noise)
    fc.noise = readNoise(r, m.required("noise", std::string("a noise mapping with type ") + kNoiseTypes), family);
  fc.robust = readRobust(r, m.required("robust", std::string("a robust-kernel mapping with type ") + kRobustTypes));
  fc.params = readParams(r, m.optional("params"), family, at);
  return fc;
}

EstimatorConfig parseDocument(const Reader& r, const YAML::Node& doc, const FactorRegistry& registry) {
  const std::string root_expected = "a mapping with keys window, solver, factors";
  EstimatorConfig cfg;
  cfg.source = r.source();
  cfg.registered_families = registry.names();
  const int root_line = lineOf(doc, 1);
  Mapping root(r, Located{doc, "", root_line, root_line}, root_expected);
  root.allowOnly({"window", "solver", "factors"});
  readWindow(r, root.required("window", "a mapping with keys size, first_estimate_jacobians"), &cfg);
  readSolver(r, root.required("solver", "a mapping with keys linear_solver, max_iterations, max_time_s, threads"),
             &cfg.solver);
  const std::string registered = registry.size() == 0 ? std::string("none") : registry.namesJoined(", ");
  const std::string factors_expected = "a mapping from factor family name (registered: " + registered + ") to its settings";
  Mapping factors(r, root.required("factors", factors_expected), factors_expected);
  for (const auto& entry : factors.entries()) {
    const FactorFamily* family = registry.find(entry.first);
    if (family == nullptr)
      r.fail(entry.second.key_line, entry.second.value.path, "a registered factor family (" + registered + ")",
             "'" + entry.first + "'");
    cfg.families.emplace(entry.first, readFamily(r, entry.second.value, *family));
  }
  return cfg;
}

std::vector<YAML::Node> parseYaml(const Reader& r, const std::string& text) {
  try {
    return YAML::LoadAll(text);
  } catch (const YAML::Exception& e) {
    const int line = e.mark.is_null() ? 0 : e.mark.line + 1;
    const std::string col = e.mark.is_null() ? "" : " at column " + std::to_string(e.mark.column + 1);
    r.fail(line, "", "valid YAML", "a syntax error" + col + ": " + e.msg);
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------

double FamilyConfig::param(const std::string& param_name) const {
  const Eigen::VectorXd v = paramVector(param_name);
  if (v.size() != 1)
    throw ConfigError(source, line, "factors." + name + ".params." + param_name,
                      "a scalar parameter (read it with paramVector())", "a list of " + std::to_string(v.size()));
  return v[0];
}

Eigen::VectorXd FamilyConfig::paramVector(const std::string& param_name) const {
  const auto it = params.find(param_name);
  if (it == params.end())
    throw ConfigError(source, line, "factors." + name + ".params." + param_name,
                      "parameter '" + param_name + "' of factor family " + name + " to be configured",
                      "no such parameter in the config");
  return it->second;
}

bool EstimatorConfig::enabled(const std::string& family_name) const {
  bool registered = false;
  for (const auto& n : registered_families) registered = registered || n == family_name;
  if (!registered)
    throw std::invalid_argument("EstimatorConfig::enabled: '" + family_name +
                                "' is not a registered factor family (registered: " +
                                joined(registered_families, ", ") + ")");
  const auto it = families.find(family_name);
  return it != families.end() && it->second.enabled;
}

const FamilyConfig& EstimatorConfig::family(const std::string& family_name) const {
  const auto it = families.find(family_name);
  if (it == families.end()) {
    std::vector<std::string> listed;
    for (const auto& kv : families) listed.push_back(kv.first);
    throw ConfigError(source, 0, "factors." + family_name,
                      "settings for factor family '" + family_name + "' under 'factors:'",
                      "no entry (listed: " + (listed.empty() ? std::string("none") : joined(listed, ", ")) + ")");
  }
  return it->second;
}

std::vector<std::string> EstimatorConfig::enabledFamilies() const {
  std::vector<std::string> out;
  for (const auto& kv : families)
    if (kv.second.enabled) out.push_back(kv.first);
  return out;
}

std::string EstimatorConfig::summary() const {
  std::ostringstream os;
  os << "estimator config " << source << "\n";
  os << "  window: " << window_size << " keyframes, first-estimate Jacobians "
     << (first_estimate_jacobians ? "on" : "off") << "\n";
  os << "  solver: " << linearSolverName(solver.linear_solver) << ", max " << solver.max_iterations
     << " iterations, max " << solver.max_time_s << " s, " << solver.threads << " thread(s)\n";
  for (const auto& kv : families) {
    const FamilyConfig& f = kv.second;
    os << "  " << f.name << ": " << (f.enabled ? "enabled" : "disabled") << ", noise " << (f.noise ? f.noise->describe() : std::string("from the measurement"))
       << ", robust " << (f.robust ? f.robust->describe() : std::string("none"));
    for (const auto& p : f.params) {
      os << ", " << p.first << " [";
      for (int i = 0; i < p.second.size(); ++i) os << (i ? " " : "") << p.second[i];
      os << "]";
    }
    os << "\n";
  }
  return os.str();
}

EstimatorConfig EstimatorConfig::fromString(const std::string& yaml_text, const std::string& source_name,
                                            const FactorRegistry& registry) {
  const Reader r(source_name);
  const std::vector<YAML::Node> docs = parseYaml(r, yaml_text);
  if (docs.empty()) r.fail(1, "", "a mapping with keys window, solver, factors", "an empty document");
  if (docs.size() > 1)
    r.fail(lineOf(docs[1], 0), "", "a single YAML document", std::to_string(docs.size()) + " documents");
  return parseDocument(r, docs[0], registry);
}

EstimatorConfig loadEstimatorConfig(const std::string& path, const FactorRegistry& registry) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path, 0, "", "a readable YAML estimator config file", "a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const std::string reason = std::strerror(errno);
    throw ConfigError(path, 0, "", "a readable YAML estimator config file", "a file that cannot be opened (" + reason + ")");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path, 0, "", "a readable YAML estimator config file", "a read error");
  return EstimatorConfig::fromString(text.str(), path, registry);
}

}  // namespace raillomer
