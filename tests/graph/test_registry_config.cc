// Factor registry and YAML estimator configuration (graph core, item 6): a valid file loads with
// exactly the values written, and every kind of mistake stops with a ConfigError that names the
// file, the line, the full key path and what was expected.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <map>
#include <string>

#include <unistd.h>

#include "raillomer/factors/register_all.h"
#include "raillomer/graph/errors.h"
#include "raillomer/graph/estimator_config.h"
#include "raillomer/graph/registry.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::ConfigError;
using raillomer::EstimatorConfig;
using raillomer::FactorFamily;
using raillomer::FactorRegistry;
using raillomer::ParamSpec;

const std::string kSource = "unit_test_estimator.yaml";

// A family with scalar parameters, to exercise scalar params beside gnss_position's vector one.
FactorFamily scalarTestFamily() {
  FactorFamily f;
  f.name = "test_scalar";
  f.residual_dim = 2;
  f.description = "test-only family with scalar parameters";
  ParamSpec gain;
  gain.name = "gain";
  gain.size = 1;
  gain.min = 0.0;
  gain.max = 1.0;
  gain.required = true;
  ParamSpec offset;
  offset.name = "offset_m";
  offset.size = 1;
  offset.required = false;
  offset.unit = "m";
  f.params = {gain, offset};
  return f;
}

FactorRegistry testRegistry() {
  FactorRegistry reg;
  raillomer::factors::registerAll(reg);
  reg.add(scalarTestFamily());
  return reg;
}

// A complete, valid configuration; the error cases edit one line of it.
const std::string kValid =
    "# estimator config used by the tests\n"
    "window:\n"
    "  size: 12\n"
    "  first_estimate_jacobians: true\n"
    "solver:\n"
    "  linear_solver: SPARSE_NORMAL_CHOLESKY\n"
    "  max_iterations: 7\n"
    "  max_time_s: 0.04\n"
    "  threads: 3\n"
    "factors:\n"
    "  gnss_position:\n"
    "    enabled: true\n"
    "    noise: {type: diagonal, sigmas: [1.5, 1.25, 3.0]}\n"
    "    robust: {type: huber, scale: 2.0}\n"
    "    params:\n"
    "      lever_arm_m: [0.25, -0.5, 1.2]\n"
    "  between_pose:\n"
    "    enabled: false\n"
    "    noise:\n"
    "      type: covariance\n"
    "      matrix: [4, 1, 0, 0, 0, 0,\n"
    "               1, 3, 0, 0, 0, 0,\n"
    "               0, 0, 2, 0, 0, 0,\n"
    "               0, 0, 0, 0.5, 0, 0,\n"
    "               0, 0, 0, 0, 0.5, 0,\n"
    "               0, 0, 0, 0, 0, 0.25]\n"
    "    robust: {type: none}\n"
    "  test_scalar:\n"
    "    enabled: true\n"
    "    noise: {type: isotropic, sigma: 0.5}\n"
    "    robust:\n"
    "      type: cauchy\n"
    "      scale: 1.5\n"
    "    params: {gain: 0.75}\n";

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// 1-based line of the first line of `text` containing `needle` (REQUIREs it is there).
int lineContaining(const std::string& text, const std::string& needle) {
  const std::size_t pos = text.find(needle);
  REQUIRE(pos != std::string::npos);
  int line = 1;
  for (std::size_t i = 0; i < pos; ++i)
    if (text[i] == '\n') ++line;
  return line;
}

// `base` with its single occurrence of `from` replaced by `to`.
std::string edited(const std::string& base, const std::string& from, const std::string& to) {
  const std::size_t pos = base.find(from);
  REQUIRE(pos != std::string::npos);
  REQUIRE(base.find(from, pos + 1) == std::string::npos);
  std::string out = base;
  out.replace(pos, from.size(), to);
  return out;
}

// Loads `text` and requires a ConfigError at `line` for `key` whose expectation contains
// `expected_part`; the message must carry all of them in the "FILE:LINE: key 'K': expected" form.
void requireConfigError(const std::string& text, int line, const std::string& key, const std::string& expected_part,
                        const std::string& found_part = "") {
  const FactorRegistry reg = testRegistry();
  try {
    (void)EstimatorConfig::fromString(text, kSource, reg);
    FAIL("no ConfigError for this config:\n" << text);
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    INFO("message: " << msg);
    CHECK(e.file() == kSource);
    CHECK(e.line() == line);
    CHECK(e.key() == key);
    CHECK(contains(e.expected(), expected_part));
    CHECK(contains(msg, kSource + ":" + std::to_string(line) + ": "));
    if (!key.empty()) CHECK(contains(msg, "key '" + key + "'"));
    CHECK(contains(msg, "expected " + e.expected()));
    CHECK(contains(msg, expected_part));
    if (!found_part.empty()) CHECK(contains(e.found(), found_part));
  }
}

std::filesystem::path exampleConfigPath() {
  // This file is <repo>/tests/graph/test_registry_config.cc; the example is <repo>/config/.
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "config" / "graph_example.yaml";
}

}  // namespace

TEST_CASE("valid estimator config loads with exactly the values written", "[graph][config]") {
  const FactorRegistry reg = testRegistry();
  const EstimatorConfig cfg = EstimatorConfig::fromString(kValid, kSource, reg);
  CHECK(cfg.source == kSource);
  CHECK(cfg.window_size == 12);
  CHECK(cfg.first_estimate_jacobians);
  CHECK(cfg.solver.linear_solver == raillomer::LinearSolver::SparseNormalCholesky);
  CHECK(cfg.solver.max_iterations == 7);
  CHECK(cfg.solver.max_time_s == 0.04);  // the same decimal literal parses to the same double
  CHECK(cfg.solver.threads == 3);
  REQUIRE(cfg.families.size() == 3);

  CHECK(cfg.enabled("gnss_position"));
  CHECK_FALSE(cfg.enabled("between_pose"));
  CHECK(cfg.enabled("test_scalar"));
  CHECK(cfg.enabledFamilies() == std::vector<std::string>{"gnss_position", "test_scalar"});

  const auto& gnss = cfg.family("gnss_position");
  REQUIRE(gnss.noise);
  CHECK(gnss.noise->kind() == raillomer::NoiseModel::Kind::Diagonal);
  REQUIRE(gnss.noise->dim() == 3);
  // Diagonal model: R = diag(1/sigma); 1/x is correctly rounded, so equality is exact.
  const Eigen::Vector3d sigmas(1.5, 1.25, 3.0);
  for (int i = 0; i < 3; ++i) CHECK(gnss.noise->sqrtInformationMatrix()(i, i) == 1.0 / sigmas[i]);
  REQUIRE(gnss.robust);
  CHECK(gnss.robust->kind() == raillomer::RobustKernel::Kind::Huber);
  CHECK(gnss.robust->scale() == 2.0);
  CHECK(gnss.paramVector("lever_arm_m") == Eigen::Vector3d(0.25, -0.5, 1.2));
  CHECK(gnss.line == lineContaining(kValid, "  gnss_position:"));

  const auto& between = cfg.family("between_pose");
  CHECK_FALSE(between.enabled);
  CHECK(between.robust == nullptr);
  REQUIRE(between.noise->dim() == 6);
  Eigen::Matrix<double, 6, 6> sigma_expected = Eigen::Matrix<double, 6, 6>::Zero();
  sigma_expected.topLeftCorner<2, 2>() << 4, 1, 1, 3;
  sigma_expected(2, 2) = 2;
  sigma_expected(3, 3) = 0.5;
  sigma_expected(4, 4) = 0.5;
  sigma_expected(5, 5) = 0.25;
  // Covariance -> R = L^-1 -> (R^T R)^-1: two triangular solves and an inverse of a matrix with
  // condition number ~20, so round-off stays far below 1e-12.
  CHECK((between.noise->covarianceMatrix() - sigma_expected).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(between.params.empty());

  const auto& scalar = cfg.family("test_scalar");
  CHECK(scalar.noise->kind() == raillomer::NoiseModel::Kind::Isotropic);
  CHECK(scalar.noise->sqrtInformationMatrix()(1, 1) == 1.0 / 0.5);
  CHECK(scalar.robust->kind() == raillomer::RobustKernel::Kind::Cauchy);
  CHECK(scalar.robust->scale() == 1.5);
  CHECK(scalar.param("gain") == 0.75);
  CHECK_FALSE(scalar.hasParam("offset_m"));  // optional and not given: absent, not defaulted

  const std::string summary = cfg.summary();
  CHECK(contains(summary, "SPARSE_NORMAL_CHOLESKY"));
  CHECK(contains(summary, "gnss_position: enabled"));
  CHECK(contains(summary, "between_pose: disabled"));
}

TEST_CASE("config/graph_example.yaml loads with the registry from factors::registerAll", "[graph][config]") {
  FactorRegistry reg;
  raillomer::factors::registerAll(reg);
  const std::string path = exampleConfigPath().string();
  INFO("example config: " << path);
  const EstimatorConfig cfg = raillomer::loadEstimatorConfig(path, reg);
  CHECK(cfg.source == path);
  CHECK(cfg.window_size >= 2);
  // Every family the example lists is registered, and its noise model has the family's size.
  CHECK_FALSE(cfg.families.empty());
  for (const auto& kv : cfg.families) {
    const FactorFamily* family = reg.find(kv.first);
    REQUIRE(family != nullptr);
    CHECK(kv.second.noise->dim() == family->residual_dim);
  }
  // The examples rely on the GNSS family being enabled there with its lever arm.
  REQUIRE(cfg.enabled("gnss_position"));
  CHECK(cfg.family("gnss_position").paramVector("lever_arm_m").size() == 3);
}

TEST_CASE("loading from a file names the path in errors", "[graph][config]") {
  const FactorRegistry reg = testRegistry();
  // Unique per process: several build trees may run this test at the same time.
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("raillomer_test_registry_config_" + std::to_string(::getpid()) + ".yaml");
  const std::string text = edited(kValid, "  threads: 3\n", "  threads: 0\n");
  {
    std::ofstream out(path);
    out << text;
    REQUIRE(out.good());
  }
  try {
    (void)raillomer::loadEstimatorConfig(path.string(), reg);
    FAIL("threads: 0 was accepted");
  } catch (const ConfigError& e) {
    INFO(e.what());
    CHECK(e.file() == path.string());
    CHECK(contains(e.what(), path.string() + ":" + std::to_string(lineContaining(text, "threads:")) + ": "));
    CHECK(e.key() == "solver.threads");
  }
  std::filesystem::remove(path);
}

TEST_CASE("a missing config file is a ConfigError naming the path", "[graph][config]") {
  const FactorRegistry reg = testRegistry();
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "raillomer_no_such_dir" / "missing.yaml";
  REQUIRE_FALSE(std::filesystem::exists(path));
  try {
    (void)raillomer::loadEstimatorConfig(path.string(), reg);
    FAIL("a missing file was accepted");
  } catch (const ConfigError& e) {
    INFO(e.what());
    CHECK(e.file() == path.string());
    CHECK(e.line() == 0);
    CHECK(contains(e.what(), path.string() + ": expected a readable YAML"));
    CHECK(contains(e.found(), "cannot be opened"));
  }
  // A directory is not a config file either.
  CHECK_THROWS_AS(raillomer::loadEstimatorConfig(std::filesystem::temp_directory_path().string(), reg), ConfigError);
}

TEST_CASE("YAML syntax errors become ConfigError with file and line", "[graph][config]") {
  // An unclosed flow list: yaml-cpp reports it where the parser gives up, on the next line.
  const std::string text = edited(kValid, "[1.5, 1.25, 3.0]}", "[1.5, 1.25, 3.0}");
  const int bad_line = lineContaining(text, "[1.5, 1.25, 3.0}");
  const FactorRegistry reg = testRegistry();
  try {
    (void)EstimatorConfig::fromString(text, kSource, reg);
    FAIL("broken YAML was accepted");
  } catch (const ConfigError& e) {
    INFO(e.what());
    CHECK(e.file() == kSource);
    CHECK(e.line() >= bad_line);
    CHECK(e.line() <= bad_line + 1);
    CHECK(contains(e.what(), kSource + ":" + std::to_string(e.line()) + ": expected valid YAML"));
    CHECK(contains(e.found(), "syntax error"));
  }
  requireConfigError("", 1, "", "a mapping with keys window, solver, factors", "empty document");
  // A second document is reported where its content starts.
  const std::string two_docs = kValid + "---\nwindow: {}\n";
  requireConfigError(two_docs, lineContaining(two_docs, "window: {}"), "", "a single YAML document", "2 documents");
}

TEST_CASE("unknown factor family names the family and the registered ones", "[graph][config]") {
  const std::string text = edited(kValid, "  between_pose:\n", "  between_poses:\n");
  requireConfigError(text, lineContaining(text, "between_poses:"), "factors.between_poses",
                     "a registered factor family (between_pose, depth_prior, gnss_position", "'between_poses'");
}

TEST_CASE("unknown keys are errors at every level", "[graph][config]") {
  SECTION("root") {
    const std::string text = kValid + "windows: 3\n";
    requireConfigError(text, lineContaining(text, "windows:"), "windows", "one of the keys window, solver, factors");
  }
  SECTION("window") {
    const std::string text = edited(kValid, "  size: 12\n", "  sise: 12\n");
    requireConfigError(text, lineContaining(text, "sise"), "window.sise", "one of the keys size, first_estimate_jacobians");
  }
  SECTION("solver") {
    const std::string text = edited(kValid, "  threads: 3\n", "  thread: 3\n");
    requireConfigError(text, lineContaining(text, "thread:"), "solver.thread", "max_time_s, threads");
  }
  SECTION("family") {
    const std::string text = edited(kValid, "  between_pose:\n    enabled: false\n", "  between_pose:\n    enable: false\n");
    requireConfigError(text, lineContaining(text, "enable:"), "factors.between_pose.enable",
                       "one of the keys enabled, noise, robust, params");
  }
  SECTION("noise") {
    const std::string text = edited(kValid, "{type: diagonal, sigmas: [1.5", "{type: diagonal, sigma: [1.5");
    requireConfigError(text, lineContaining(text, "sigma: [1.5"), "factors.gnss_position.noise.sigma",
                       "one of the keys type, sigmas (for type diagonal)");
  }
  SECTION("robust") {
    const std::string text = edited(kValid, "{type: none}", "{type: none, scale: 1.0}");
    requireConfigError(text, lineContaining(text, "{type: none, scale"), "factors.between_pose.robust.scale",
                       "one of the keys type (type none takes no scale)");
  }
  SECTION("params") {
    const std::string text = edited(kValid, "{gain: 0.75}", "{gain: 0.75, offset: 2.0}");
    requireConfigError(text, lineContaining(text, "offset: 2.0"), "factors.test_scalar.params.offset",
                       "one of the keys gain, offset_m");
  }
  SECTION("params of a family that takes none") {
    const std::string text = edited(kValid, "    robust: {type: none}\n", "    robust: {type: none}\n    params: {x: 1}\n");
    requireConfigError(text, lineContaining(text, "params: {x: 1}"), "factors.between_pose.params.x", "no keys");
  }
  SECTION("a key given twice") {
    const std::string text = edited(kValid, "  max_iterations: 7\n", "  max_iterations: 7\n  max_iterations: 8\n");
    requireConfigError(text, lineContaining(text, "max_iterations: 8"), "solver.max_iterations",
                       "each key once", "first on line " + std::to_string(lineContaining(text, "max_iterations: 7")));
  }
}

TEST_CASE("missing keys are errors at every level, reported at the parent's line", "[graph][config]") {
  SECTION("root") {
    const std::string text = edited(kValid,
                                    "solver:\n  linear_solver: SPARSE_NORMAL_CHOLESKY\n  max_iterations: 7\n"
                                    "  max_time_s: 0.04\n  threads: 3\n",
                                    "");
    requireConfigError(text, lineContaining(text, "window:"), "solver", "linear_solver", "missing");
  }
  SECTION("window") {
    const std::string text = edited(kValid, "  size: 12\n", "");
    requireConfigError(text, lineContaining(text, "window:"), "window.size", "an integer >= 2", "missing");
  }
  SECTION("solver") {
    const std::string text = edited(kValid, "  max_time_s: 0.04\n", "");
    requireConfigError(text, lineContaining(text, "solver:"), "solver.max_time_s", "a finite number > 0", "missing");
  }
  SECTION("factors section") {
    const std::string text = kValid.substr(0, kValid.find("factors:\n"));
    requireConfigError(text, lineContaining(text, "window:"), "factors", "a mapping from factor family name");
  }
  SECTION("family") {
    const std::string text = edited(kValid, "    robust: {type: none}\n", "");
    requireConfigError(text, lineContaining(text, "between_pose:"), "factors.between_pose.robust",
                       "a robust-kernel mapping");
  }
  SECTION("noise type") {
    const std::string text = edited(kValid, "{type: isotropic, sigma: 0.5}", "{sigma: 0.5}");
    requireConfigError(text, lineContaining(text, "noise: {sigma: 0.5}"), "factors.test_scalar.noise.type",
                       "one of isotropic|diagonal|covariance");
  }
  SECTION("noise values") {
    const std::string text = edited(kValid, "{type: isotropic, sigma: 0.5}", "{type: isotropic}");
    requireConfigError(text, lineContaining(text, "{type: isotropic}"), "factors.test_scalar.noise.sigma",
                       "a finite number > 0");
  }
  SECTION("robust scale") {
    const std::string text = edited(kValid, "      type: cauchy\n      scale: 1.5\n", "      type: cauchy\n");
    requireConfigError(text, lineContaining(text, "    robust:\n      type: cauchy"), "factors.test_scalar.robust.scale",
                       "a finite number > 0");
  }
  SECTION("params mapping of a family with a required parameter") {
    const std::string text = edited(kValid, "    params:\n      lever_arm_m: [0.25, -0.5, 1.2]\n", "");
    requireConfigError(text, lineContaining(text, "gnss_position:"), "factors.gnss_position.params",
                       "lever_arm_m (required)");
  }
}

TEST_CASE("wrong value types are errors naming what was expected", "[graph][config]") {
  SECTION("string for an integer") {
    const std::string text = edited(kValid, "  size: 12\n", "  size: twelve\n");
    requireConfigError(text, lineContaining(text, "twelve"), "window.size", "an integer >= 2", "twelve");
  }
  SECTION("quoted number for an integer") {
    const std::string text = edited(kValid, "  size: 12\n", "  size: \"12\"\n");
    requireConfigError(text, lineContaining(text, "\"12\""), "window.size", "an integer >= 2", "quoted string");
  }
  SECTION("fraction for an integer") {
    const std::string text = edited(kValid, "  max_iterations: 7\n", "  max_iterations: 7.5\n");
    requireConfigError(text, lineContaining(text, "7.5"), "solver.max_iterations", "an integer >= 1", "7.5");
  }
  SECTION("string for a number") {
    const std::string text = edited(kValid, "  max_time_s: 0.04\n", "  max_time_s: fast\n");
    requireConfigError(text, lineContaining(text, "fast"), "solver.max_time_s", "a finite number > 0", "fast");
  }
  SECTION("list for a number") {
    const std::string text = edited(kValid, "  max_time_s: 0.04\n", "  max_time_s: [0.04]\n");
    requireConfigError(text, lineContaining(text, "[0.04]"), "solver.max_time_s", "a finite number > 0",
                       "a list of 1 element");
  }
  SECTION("scalar for a list") {
    const std::string text = edited(kValid, "sigmas: [1.5, 1.25, 3.0]", "sigmas: 1.5");
    requireConfigError(text, lineContaining(text, "sigmas: 1.5"), "factors.gnss_position.noise.sigmas",
                       "a list of 3 finite numbers > 0", "1.5");
  }
  SECTION("yes is not a boolean") {
    const std::string text = edited(kValid, "  first_estimate_jacobians: true\n", "  first_estimate_jacobians: yes\n");
    requireConfigError(text, lineContaining(text, ": yes"), "window.first_estimate_jacobians", "true or false", "yes");
  }
  SECTION("quoted boolean") {
    const std::string text = edited(kValid, "    enabled: false\n", "    enabled: \"false\"\n");
    requireConfigError(text, lineContaining(text, "\"false\""), "factors.between_pose.enabled", "true or false");
  }
  SECTION("empty value") {
    const std::string text = edited(kValid, "  threads: 3\n", "  threads:\n");
    requireConfigError(text, lineContaining(text, "threads:"), "solver.threads", "an integer >= 1", "an empty value");
  }
  SECTION("scalar for a section") {
    const std::string text = edited(kValid, "window:\n  size: 12\n  first_estimate_jacobians: true\n", "window: 12\n");
    requireConfigError(text, lineContaining(text, "window: 12"), "window", "a mapping with keys size", "12");
  }
  SECTION("scalar for a noise mapping") {
    const std::string text = edited(kValid, "{type: isotropic, sigma: 0.5}", "0.5");
    requireConfigError(text, lineContaining(text, "noise: 0.5"), "factors.test_scalar.noise", "a noise mapping");
  }
  SECTION("string inside a number list") {
    const std::string text = edited(kValid, "[0.25, -0.5, 1.2]", "[0.25, up, 1.2]");
    requireConfigError(text, lineContaining(text, "up, 1.2"), "factors.gnss_position.params.lever_arm_m[1]",
                       "a finite number in [-50, 50] m", "up");
  }
}

TEST_CASE("out-of-range values are errors naming the allowed range", "[graph][config]") {
  SECTION("window size 1") {
    const std::string text = edited(kValid, "  size: 12\n", "  size: 1\n");
    requireConfigError(text, lineContaining(text, "size: 1\n"), "window.size", "an integer >= 2", "1");
  }
  SECTION("threads 0") {
    const std::string text = edited(kValid, "  threads: 3\n", "  threads: 0\n");
    requireConfigError(text, lineContaining(text, "threads: 0"), "solver.threads", "an integer >= 1", "0");
  }
  SECTION("max_iterations negative") {
    const std::string text = edited(kValid, "  max_iterations: 7\n", "  max_iterations: -3\n");
    requireConfigError(text, lineContaining(text, "-3"), "solver.max_iterations", "an integer >= 1", "-3");
  }
  SECTION("max_time_s zero") {
    const std::string text = edited(kValid, "  max_time_s: 0.04\n", "  max_time_s: 0\n");
    requireConfigError(text, lineContaining(text, "max_time_s: 0\n"), "solver.max_time_s", "a finite number > 0", "0");
  }
  SECTION("negative isotropic sigma") {
    const std::string text = edited(kValid, "sigma: 0.5}", "sigma: -0.5}");
    requireConfigError(text, lineContaining(text, "-0.5}"), "factors.test_scalar.noise.sigma", "a finite number > 0",
                       "-0.5");
  }
  SECTION("negative diagonal sigma") {
    const std::string text = edited(kValid, "[1.5, 1.25, 3.0]", "[1.5, -1.25, 3.0]");
    requireConfigError(text, lineContaining(text, "-1.25"), "factors.gnss_position.noise.sigmas[1]",
                       "a finite number > 0", "-1.25");
  }
  SECTION("NaN sigma") {
    const std::string text = edited(kValid, "[1.5, 1.25, 3.0]", "[1.5, 1.25, .nan]");
    requireConfigError(text, lineContaining(text, ".nan"), "factors.gnss_position.noise.sigmas[2]",
                       "a finite number > 0", ".nan");
  }
  SECTION("infinite sigma") {
    const std::string text = edited(kValid, "sigma: 0.5}", "sigma: .inf}");
    requireConfigError(text, lineContaining(text, ".inf"), "factors.test_scalar.noise.sigma", "a finite number > 0");
  }
  SECTION("wrong sigma count") {
    const std::string text = edited(kValid, "[1.5, 1.25, 3.0]", "[1.5, 1.25]");
    requireConfigError(text, lineContaining(text, "[1.5, 1.25]"), "factors.gnss_position.noise.sigmas",
                       "a list of 3 finite numbers > 0 (residual dimension of gnss_position is 3)",
                       "a list of 2 elements");
  }
  SECTION("covariance of the wrong size") {
    const std::string text = edited(kValid, "               0, 0, 0, 0, 0, 0.25]\n", "               0, 0, 0]\n");
    requireConfigError(text, lineContaining(text, "matrix:"), "factors.between_pose.noise.matrix",
                       "a list of 36 finite numbers", "a list of 33 elements");
  }
  SECTION("non-symmetric covariance") {
    const std::string text = edited(kValid, "               1, 3, 0, 0, 0, 0,\n", "               2, 3, 0, 0, 0, 0,\n");
    requireConfigError(text, lineContaining(text, "matrix:"), "factors.between_pose.noise.matrix",
                       "symmetric positive definite", "non-symmetric");
  }
  SECTION("covariance that is not positive definite") {
    const std::string text = edited(kValid, "[4, 1, 0,", "[0.1, 1, 0,");
    requireConfigError(text, lineContaining(text, "matrix:"), "factors.between_pose.noise.matrix",
                       "symmetric positive definite", "not positive definite");
  }
  SECTION("negative robust scale") {
    const std::string text = edited(kValid, "{type: huber, scale: 2.0}", "{type: huber, scale: -2.0}");
    requireConfigError(text, lineContaining(text, "scale: -2.0"), "factors.gnss_position.robust.scale",
                       "a finite number > 0", "-2.0");
  }
}

TEST_CASE("unknown linear solver, noise type and robust kernel list the choices", "[graph][config]") {
  SECTION("linear solver") {
    const std::string text = edited(kValid, "SPARSE_NORMAL_CHOLESKY\n", "SPARSE_CHOLESKY\n");
    requireConfigError(text, lineContaining(text, "SPARSE_CHOLESKY"), "solver.linear_solver",
                       "one of DENSE_QR|DENSE_NORMAL_CHOLESKY|DENSE_SCHUR|SPARSE_NORMAL_CHOLESKY|SPARSE_SCHUR|"
                       "ITERATIVE_SCHUR",
                       "SPARSE_CHOLESKY");
  }
  SECTION("robust type") {
    const std::string text = edited(kValid, "{type: huber, scale: 2.0}", "{type: hubber, scale: 2.0}");
    requireConfigError(text, lineContaining(text, "hubber"), "factors.gnss_position.robust.type",
                       "one of none|huber|cauchy|tukey", "hubber");
  }
  SECTION("noise type") {
    const std::string text = edited(kValid, "{type: isotropic, sigma: 0.5}", "{type: gaussian, sigma: 0.5}");
    requireConfigError(text, lineContaining(text, "gaussian"), "factors.test_scalar.noise.type",
                       "one of isotropic|diagonal|covariance", "gaussian");
  }
}

TEST_CASE("factor parameters: required ones must be given, all must be in range", "[graph][config]") {
  SECTION("missing required vector parameter") {
    const std::string text = edited(kValid, "      lever_arm_m: [0.25, -0.5, 1.2]\n", "      {}\n");
    requireConfigError(text, lineContaining(text, "    params:"), "factors.gnss_position.params.lever_arm_m",
                       "a list of 3 numbers, each a finite number in [-50, 50] m", "missing");
  }
  SECTION("missing required scalar parameter") {
    const std::string text = edited(kValid, "{gain: 0.75}", "{offset_m: 0.1}");
    requireConfigError(text, lineContaining(text, "{offset_m: 0.1}"), "factors.test_scalar.params.gain",
                       "a finite number in [0, 1]", "missing");
  }
  SECTION("vector parameter element out of range (millimetres for metres)") {
    const std::string text = edited(kValid, "[0.25, -0.5, 1.2]", "[0.25, -0.5, 1200]");
    requireConfigError(text, lineContaining(text, "1200"), "factors.gnss_position.params.lever_arm_m[2]",
                       "a finite number in [-50, 50] m", "1200");
  }
  SECTION("vector parameter of the wrong length") {
    const std::string text = edited(kValid, "[0.25, -0.5, 1.2]", "[0.25, -0.5]");
    requireConfigError(text, lineContaining(text, "[0.25, -0.5]"), "factors.gnss_position.params.lever_arm_m",
                       "a list of 3 numbers", "a list of 2 elements");
  }
  SECTION("scalar parameter out of range") {
    const std::string text = edited(kValid, "{gain: 0.75}", "{gain: 1.5}");
    requireConfigError(text, lineContaining(text, "{gain: 1.5}"), "factors.test_scalar.params.gain",
                       "a finite number in [0, 1]", "1.5");
  }
  SECTION("list for a scalar parameter") {
    const std::string text = edited(kValid, "{gain: 0.75}", "{gain: [0.75]}");
    requireConfigError(text, lineContaining(text, "{gain: [0.75]}"), "factors.test_scalar.params.gain",
                       "a finite number in [0, 1]", "a list of 1 element");
  }
  SECTION("optional parameter given is read") {
    const FactorRegistry reg = testRegistry();
    const EstimatorConfig cfg =
        EstimatorConfig::fromString(edited(kValid, "{gain: 0.75}", "{gain: 0.75, offset_m: -2.5}"), kSource, reg);
    CHECK(cfg.family("test_scalar").param("offset_m") == -2.5);
  }
}

TEST_CASE("accessors refuse what was not configured instead of defaulting", "[graph][config]") {
  const FactorRegistry reg = testRegistry();
  // kValid without its between_pose entry.
  const std::size_t from = kValid.find("  between_pose:\n");
  const std::size_t to = kValid.find("  test_scalar:\n");
  REQUIRE(from < to);
  const std::string without_between = kValid.substr(0, from) + kValid.substr(to);
  const EstimatorConfig cfg = EstimatorConfig::fromString(without_between, kSource, reg);
  // Registered but not listed: disabled, and its settings are an error, not a default.
  CHECK_FALSE(cfg.enabled("between_pose"));
  try {
    (void)cfg.family("between_pose");
    FAIL("family() returned settings that are not in the file");
  } catch (const ConfigError& e) {
    INFO(e.what());
    CHECK(e.file() == kSource);
    CHECK(e.key() == "factors.between_pose");
    CHECK(contains(e.what(), "between_pose"));
  }
  // A name that is not registered at all is a programming error.
  CHECK_THROWS_AS(cfg.enabled("gnss_postion"), std::invalid_argument);
  // Vector parameter read as a scalar; parameter not given.
  const auto& gnss = cfg.family("gnss_position");
  CHECK_THROWS_AS(gnss.param("lever_arm_m"), ConfigError);
  CHECK_THROWS_AS(cfg.family("test_scalar").paramVector("offset_m"), ConfigError);
}

TEST_CASE("registry rejects duplicate and malformed families", "[graph][config]") {
  FactorRegistry reg;
  raillomer::factors::registerAll(reg);
  // Every residual of the paper (and OLIS's straight-track heading), by name, with its residual dimension.
  const std::map<std::string, int> expected = {
      {"between_pose", 6},    {"depth_prior", 1},        {"gnss_position", 3},
      {"gnss_preintegrated", 3}, {"heading", 1}, {"imu_odom_preintegration", 19}, {"imu_preintegration", 15},
      {"lidar_depth", 1},     {"lidar_edge", 2},         {"lidar_plane", 1},        {"rail_plane", 3},
      {"vanishing_point", 2}, {"visual_line", 2},        {"visual_point", 2}};
  std::vector<std::string> names;
  for (const auto& kv : expected) {
    names.push_back(kv.first);
    CHECK(reg.get(kv.first).residual_dim == kv.second);
  }
  CHECK(reg.names() == names);
  CHECK(reg.get("imu_odom_preintegration").noise_from_measurement);
  CHECK_FALSE(reg.get("gnss_position").noise_from_measurement);
  CHECK(reg.find("no_such_family") == nullptr);
  CHECK_THROWS_AS(reg.get("no_such_family"), std::out_of_range);

  try {
    raillomer::factors::registerAll(reg);
    FAIL("a second registration of the same families was accepted");
  } catch (const std::invalid_argument& e) {
    CHECK(contains(e.what(), "already registered"));
    CHECK(contains(e.what(), "'gnss_position'"));
  }
  CHECK(reg.size() == expected.size());  // the failed add changed nothing

  FactorFamily bad;
  bad.name = "no_rows";
  bad.residual_dim = 0;
  CHECK_THROWS_AS(reg.add(bad), std::invalid_argument);
  bad.name = "Bad Name";
  bad.residual_dim = 1;
  CHECK_THROWS_AS(reg.add(bad), std::invalid_argument);
  FactorFamily twice = scalarTestFamily();
  twice.params.push_back(twice.params.front());
  CHECK_THROWS_AS(reg.add(twice), std::invalid_argument);
  FactorFamily inverted = scalarTestFamily();
  inverted.params[0].min = 2.0;  // min > max
  CHECK_THROWS_AS(reg.add(inverted), std::invalid_argument);
  CHECK(reg.size() == expected.size());
}

TEST_CASE("families whose noise comes from the measurement refuse a noise entry", "[graph][config]") {
  FactorRegistry reg;
  raillomer::factors::registerAll(reg);
  const std::string head =
      "window: {size: 5, first_estimate_jacobians: false}\n"
      "solver: {linear_solver: DENSE_SCHUR, max_iterations: 5, max_time_s: 0.1, threads: 1}\n"
      "factors:\n"
      "  imu_preintegration:\n"
      "    enabled: true\n";
  const std::string params =
      "    robust: {type: none}\n"
      "    params: {gyro_noise_density: 1.2e-4, accel_noise_density: 5.9e-4,\n"
      "             gyro_bias_random_walk: 1.0e-6, accel_bias_random_walk: 1.0e-5}\n";
  const EstimatorConfig ok = EstimatorConfig::fromString(head + params, "imu.yaml", reg);
  REQUIRE(ok.enabled("imu_preintegration"));
  CHECK(ok.family("imu_preintegration").noise == nullptr);
  CHECK(ok.family("imu_preintegration").param("gyro_noise_density") == Approx(1.2e-4));
  try {
    EstimatorConfig::fromString(head + "    noise: {type: isotropic, sigma: 1.0}\n" + params, "imu.yaml", reg);
    FAIL("a noise entry for imu_preintegration was accepted");
  } catch (const ConfigError& e) {
    CHECK(contains(e.what(), "imu.yaml:"));
    CHECK(contains(e.what(), "factors.imu_preintegration"));
    CHECK(contains(e.what(), "noise"));
  }
}
