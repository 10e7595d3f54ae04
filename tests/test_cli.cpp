// End-to-end tests of the command-line tool: they run the built `contactrod` binary on scene files and
// check its exit status, its messages and the result files it writes (docs/scene-format.md, result_io.hpp).
//
// Every test works in its own fresh folder under the system temporary directory, writes small scenes there,
// runs the binary with stdout and stderr redirected to files in that folder (so stderr is never a
// terminal) and removes the folder afterwards.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kCli = CONTACTROD_CLI;
const std::string kVsnc = std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml";

// ---------------------------------------------------------------------------------------------------
// Helpers

void writeFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << "cannot write " << p;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

/// Names of the entries of a folder (empty if it does not exist).
std::string describe(const std::set<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return "{" + s + "}";
}

/// A fresh, uniquely named folder under the system temporary directory, removed on destruction.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    std::random_device rd;
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string tag = info ? std::string(info->test_suite_name()) + "." + info->name() : "suite";
    for (char& c : tag)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_') c = '_';
    for (;;) {
      path_ = fs::temp_directory_path() / ("contactrod_cli_" + std::to_string(::getpid()) + "_" +
                                           std::to_string(counter++) + "_" + std::to_string(rd() % 100000) +
                                           "_" + tag);
      if (fs::create_directory(path_)) break;
    }
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

using contactrod::test::CliRun;
using contactrod::test::entries;
using contactrod::test::readFile;
using contactrod::test::shellQuote;

/// Run `contactrod ARGS...` with stdin from /dev/null and stdout/stderr into files in `logs`.
CliRun runCli(const std::vector<std::string>& args, const fs::path& logs) {
  return contactrod::test::runProgram(kCli, args, logs);
}

json readJson(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);  // throws on a malformed document
}

bool isNumberArray(const json& a, std::size_t n) {
  if (!a.is_array() || a.size() != n) return false;
  for (const json& v : a)
    if (!v.is_number()) return false;
  return true;
}

double norm(const json& a) {
  double s = 0.0;
  for (const json& v : a) s += v.get<double>() * v.get<double>();
  return std::sqrt(s);
}

std::string replaceOnce(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test scene does not contain '" << from << "'";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

/// 1-based line of the first occurrence of `marker` in `text` (0 if absent).
int lineOf(const std::string& text, const std::string& marker) {
  const std::size_t at = text.find(marker);
  if (at == std::string::npos) return 0;
  int line = 1;
  for (std::size_t i = 0; i < at; ++i) line += text[i] == '\n';
  return line;
}

// ---------------------------------------------------------------------------------------------------
// Scenes

// A 1-notch linear-elastic tube with one cable and a 3-step tension ramp (0, 0.25, 0.5 N). ~0.05 s.
const std::string kSmallScene = R"(name: small
description: one notch, one cable, three steps
robot:
  material: {type: linear, youngs_modulus: 60e9}
  sections:
    - name: notched
      type: notched
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
      notch: {count: 1, depth: 1.5e-3, height: 0.6e-3, spacing: 0.5e-3, offset: 2e-3}
  cables:
    - name: pull
      offset: [0.7e-3, 0]
      friction: 0.1
steps:
  ramp: {from: 0, to: 0.5, count: 3}
)";

// A plain tube without cables, used where a scene must be valid but the content does not matter.
const std::string kPlainTubeScene = R"(name: plain
robot:
  material: {type: linear, youngs_modulus: 60e9}
  sections:
    - type: tube
      length: 10e-3
      outer_diameter: 1.0e-3
      inner_diameter: 0
steps:
  - {label: rest}
)";

// Two cables routed through discrete guides at different spacings: the solver refuses it.
const std::string kTwoGuideSetsScene = R"(name: two-guide-sets
robot:
  material: {type: linear, youngs_modulus: 60e9}
  sections:
    - type: tube
      length: 20e-3
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
  cables:
    - offset: [0.7e-3, 0]
      routing: guide_spacing
      guide_spacing: 2e-3
    - offset: [-0.7e-3, 0]
      routing: guide_spacing
      guide_spacing: 3e-3
steps:
  - tension: [1.0, 1.0]
)";

// A soft pre-curved rod (rest curvature 40 rad/m over 30 mm, about 69 degrees at rest) with guides every
// 10 mm and friction 3: the three loading steps converge (mu*tan(dtheta/2) ~ 0.6 < 1 at every guide), but
// on the unloading step the friction multiplies the tension toward the tip, the rod bends further and the
// cable locks (mu*tan(dtheta/2) >= 1). Found by experiment; it also fails the same way with other
// max_step values and with friction 2.
const std::string kFrictionLockScene = R"(name: friction-lock
robot:
  material: {type: linear, youngs_modulus: 60e9}
  sections:
    - type: generic
      length: 30e-3
      rest_curvature: [0, 40, 0]
      stiffness: {EI_x: 1e-5, EI_y: 1e-5, GJ: 1e-5, EA: .inf, GA: .inf}
  cables:
    - offset: [1e-3, 0]
      friction: 3.0
      routing: guide_spacing
      guide_spacing: 10e-3
steps:
  - {label: load 1, tension: 0.0666666666666667}
  - {label: load 2, tension: 0.133333333333333}
  - {label: load 3, tension: 0.2}
  - {label: release, tension: 0.1, branch: unloading}
)";

// ---------------------------------------------------------------------------------------------------
// 1. Command line

TEST(CliUsage, HelpExitsZeroAndListsTheSubcommand) {
  TempDir tmp;
  const CliRun r = runCli({"--help"}, tmp.path());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE((r.out + r.err).find("simulate"), std::string::npos) << r.out;
}

TEST(CliUsage, SimulateHelpListsEveryOption) {
  TempDir tmp;
  const CliRun r = runCli({"simulate", "--help"}, tmp.path());
  EXPECT_EQ(r.code, 0) << r.err;
  const std::string text = r.out + r.err;
  for (const char* opt : {"-o", "--out", "--max-step", "-q", "--quiet", "--no-timing"})
    EXPECT_NE(text.find(opt), std::string::npos) << "simulate --help does not mention " << opt << ":\n" << text;
}

TEST(CliUsage, VersionExitsZero) {
  TempDir tmp;
  const CliRun r = runCli({"--version"}, tmp.path());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE((r.out + r.err).find("contactrod"), std::string::npos);
}

TEST(CliUsage, NoArgumentsIsBadInput) {
  TempDir tmp;
  const CliRun r = runCli({}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(r.err.empty());
}

TEST(CliUsage, UnknownOptionIsBadInput) {
  TempDir tmp;
  const CliRun top = runCli({"--no-such-option"}, tmp.path());
  EXPECT_EQ(top.code, 2) << top.err;
  writeFile(tmp / "plain.yaml", kPlainTubeScene);
  const CliRun sub =
      runCli({"simulate", (tmp / "plain.yaml").string(), "-o", (tmp / "out").string(), "--no-such-option"},
             tmp.path());
  EXPECT_EQ(sub.code, 2) << sub.err;
  EXPECT_NE(sub.err.find("--no-such-option"), std::string::npos) << sub.err;
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST(CliUsage, UnknownSubcommandIsBadInput) {
  TempDir tmp;
  const CliRun r = runCli({"simulat", kVsnc, "-o", (tmp / "out").string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST(CliUsage, MissingOutputOptionIsBadInput) {
  TempDir tmp;
  writeFile(tmp / "plain.yaml", kPlainTubeScene);
  const CliRun r = runCli({"simulate", (tmp / "plain.yaml").string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
}

TEST(CliUsage, NonPositiveMaxStepIsBadInput) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  for (const char* v : {"0", "-1e-4", "abc", "inf"}) {
    const fs::path out = tmp / "out";
    const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", out.string(), "--max-step", v}, tmp.path());
    EXPECT_EQ(r.code, 2) << "--max-step " << v << ": " << r.err;
    EXPECT_NE(r.err.find("--max-step"), std::string::npos) << r.err;
    EXPECT_TRUE(entries(out).empty()) << "--max-step " << v;
  }
}

TEST(CliUsage, NanMaxStepIsBadInput) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const fs::path out = tmp / "out";
  const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", out.string(), "--max-step", "nan"}, tmp.path());
  EXPECT_EQ(r.code, 2)
      << "BUG (apps/contactrod.cpp:125 and :69): `--max-step nan` is accepted (CLI::PositiveNumber lets NaN "
         "through) and then silently replaced by the scene's max_step because `args.max_step > 0.0` is false "
         "for NaN; it should be refused with exit status 2 like 0, -1 or inf. stderr: "
      << r.err;
  EXPECT_TRUE(entries(out).empty()) << "result files were written for --max-step nan: " << describe(entries(out));
}

// CLI11's range checks let NaN through, and an unsigned option took "-1" as 2^64 - 1 (fuzz audit F6):
// synth wrote NaN tips, render drew an empty picture, constraints failed as an internal error. Every
// numeric option is now checked for a finite value before anything runs.
TEST(CliUsage, NanAndNegativeSeedsInNumericOptionsAreBadInput) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const std::string scene = (tmp / "small.yaml").string(), out = (tmp / "out").string();
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"synth", scene, "--true", "friction=0.1", "--tip-noise", "nan", "-o", out}, "--tip-noise: 'nan' must be"},
      {{"synth", scene, "--true", "friction=0.1", "--tension-noise", "nan", "-o", out}, "--tension-noise: 'nan'"},
      {{"synth", scene, "--true", "friction=0.1", "--tip-direction-noise", "nan", "-o", out}, "--tip-direction-noise"},
      {{"synth", scene, "--true", "friction=0.1", "--seed", "-1", "-o", out}, "--seed: '-1' is not a whole number"},
      {{"render", "r.json", "--azimuth", "nan", "-o", out}, "--azimuth: 'nan' must be a finite number in [-360, 360]"},
      {{"render", "r.json", "--elevation", "nan", "-o", out}, "--elevation: 'nan'"},
      {{"render", "r.json", "--eye", "nan,0,0", "--target", "0,0,0", "-o", out}, "--eye: 'nan' must be a finite number"},
      {{"constraints", "m.stl", "--epsilon", "nan", "-o", out}, "--epsilon: 'nan'"},
      {{"constraints", "m.stl", "--sharp-angle", "nan", "-o", out}, "--sharp-angle: 'nan'"},
      // An empty output path is bad input too (it was an I/O error, exit 1).
      {{"simulate", scene, "-o", ""}, "--out: an empty path names no file or folder"},
      {{"compare", "a.json", "b.json", "-o", ""}, "--out: an empty path"},
      // Values so large the framing overflows drew a blank picture with exit 0, and --step -1 read as 2^64 - 1
      // (session 25's audit).
      {{"render", "r.json", "--eye", "1e308,0,0", "--target", "0,0,0", "-o", out}, "--eye: '1e308' must be a finite number in [-10000, 10000]"},
      {{"render", "r.json", "--force-scale", "1e308", "-o", out}, "--force-scale: '1e308' must be a finite number in [0, 1000]"},
      {{"render", "r.json", "--zoom", "1e300", "-o", out}, "--zoom: '1e300'"},
      {{"render", "r.json", "--step", "-1", "-o", out}, "--step: '-1' is not a whole number >= 0"},
  };
  for (const auto& [args, message] : cases) {
    const CliRun r = runCli(args, tmp.path());
    EXPECT_EQ(r.code, 2) << args[0] << " " << message << ": " << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST(CliUsage, MaxStepRefinesTheShape) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const CliRun coarse = runCli({"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "coarse").string(), "-q"},
                            tmp.path());
  const CliRun fine = runCli(
      {"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "fine").string(), "-q", "--max-step", "5e-5"},
      tmp.path());
  ASSERT_EQ(coarse.code, 0) << coarse.err;
  ASSERT_EQ(fine.code, 0) << fine.err;
  const json c = readJson(tmp / "coarse" / "result.json");
  const json f = readJson(tmp / "fine" / "result.json");
  const json& cs = c["steps"].back()["shape"]["s"];
  const json& fs_ = f["steps"].back()["shape"]["s"];
  EXPECT_GT(fs_.size(), cs.size());
  // The requested step is used at least where the rod is softest. (Whether it also bounds the steps of
  // the stiffer portions depends on the solver: "--max-step" is documented as the longest step, while
  // ShootingGrid::build now scales it up with the bending stiffness of each portion.)
  double shortest = 1.0;
  for (std::size_t i = 1; i < fs_.size(); ++i) shortest = std::min(shortest, fs_[i].get<double>() - fs_[i - 1].get<double>());
  EXPECT_LE(shortest, 5e-5 * (1 + 1e-9));
  // The results agree with the coarse run to discretisation accuracy.
  const json& tc = c["steps"].back()["tip"]["position"];
  const json& tf = f["steps"].back()["tip"]["position"];
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(tc[k].get<double>(), tf[k].get<double>(), 1e-6) << k;
}

TEST(CliUsage, TinyMaxStepIsNotSilentlyCoarsened) {
  // A max step far below anything that can be integrated must either be refused or honoured; it must not
  // produce a result that is coarser than the default grid.
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const CliRun def = runCli({"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "default").string(), "-q"},
                         tmp.path());
  ASSERT_EQ(def.code, 0) << def.err;
  const std::size_t default_nodes = readJson(tmp / "default" / "result.json")["steps"].back()["shape"]["s"].size();
  const CliRun tiny = runCli(
      {"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "tiny").string(), "-q", "--max-step", "1e-30"},
      tmp.path());
  if (tiny.code == 0) {
    const std::size_t tiny_nodes = readJson(tmp / "tiny" / "result.json")["steps"].back()["shape"]["s"].size();
    EXPECT_GE(tiny_nodes, default_nodes)
        << "BUG: `--max-step 1e-30` is accepted and gives a COARSER shape (" << tiny_nodes << " nodes) than the "
        << "default (" << default_nodes << " nodes). ShootingGrid::build (solver/src/shooting.cpp) computes "
        << "static_cast<int>(ceil(length / max_step)), which overflows int (undefined behaviour; here it becomes "
        << "1 sub-step per interval). The CLI (apps/contactrod.cpp:122-125) should refuse a max step that needs "
        << "an absurd number of steps (exit 2), or the solver should refuse/saturate it.";
  } else {
    EXPECT_EQ(tiny.code, 2) << tiny.err;
  }
}

// ---------------------------------------------------------------------------------------------------
// 2. The default scene (one run shared by the tests of this suite)

class DefaultScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    run_ = new CliRun(runCli({"simulate", kVsnc, "-o", (dir_->path() / "out").string()}, dir_->path()));
  }
  static void TearDownTestSuite() {
    delete run_;
    delete dir_;
    run_ = nullptr;
    dir_ = nullptr;
  }
  static fs::path out() { return dir_->path() / "out"; }
  static const CliRun& run() { return *run_; }
  static json result() { return readJson(out() / "result.json"); }

  static TempDir* dir_;
  static CliRun* run_;
};
TempDir* DefaultScene::dir_ = nullptr;
CliRun* DefaultScene::run_ = nullptr;

TEST_F(DefaultScene, ExitsZeroAndWritesBothFiles) {
  EXPECT_EQ(run().code, 0) << run().err;
  EXPECT_EQ(entries(out()), (std::set<std::string>{"result.json", "shape.csv"}))
      << "unexpected files: " << describe(entries(out()));
}

TEST_F(DefaultScene, ResultHeaderAndSummary) {
  ASSERT_EQ(run().code, 0) << run().err;
  json doc;
  ASSERT_NO_THROW(doc = result());
  EXPECT_EQ(doc["format"], "contactrod-result");
  EXPECT_EQ(doc["format_version"], 1);
  EXPECT_EQ(doc["command"], "simulate");
  EXPECT_EQ(doc["scene"]["name"], "vsnc");
  EXPECT_EQ(doc["scene"]["file"], kVsnc);
  EXPECT_NEAR(doc["robot"]["length"].get<double>(), 26.08e-3, 1e-12);
  EXPECT_EQ(doc["robot"]["cables"], 1);
  EXPECT_EQ(doc["summary"]["steps"], 22);
  EXPECT_EQ(doc["summary"]["converged"], 22);
  EXPECT_EQ(doc["summary"]["failed"], 0);
}

TEST_F(DefaultScene, EveryStepIsComplete) {
  ASSERT_EQ(run().code, 0) << run().err;
  const json doc = result();
  ASSERT_TRUE(doc["steps"].is_array());
  ASSERT_EQ(doc["steps"].size(), 22u);
  const double length = doc["robot"]["length"].get<double>();
  for (std::size_t i = 0; i < doc["steps"].size(); ++i) {
    SCOPED_TRACE("step " + std::to_string(i));
    const json& st = doc["steps"][i];
    EXPECT_EQ(st["index"], i);
    EXPECT_EQ(st["status"], "converged");
    EXPECT_EQ(st["converged"], true);
    EXPECT_TRUE(st["iterations"].is_number_integer());
    EXPECT_TRUE(st["solve_time_s"].is_number());
    EXPECT_GT(st["solve_time_s"].get<double>(), 0.0) << "timing was requested (no --no-timing)";
    // Tension of the ramp 0.2 .. 4.4 N in 22 steps.
    ASSERT_TRUE(isNumberArray(st["input"]["tension"], 1));
    EXPECT_NEAR(st["input"]["tension"][0].get<double>(), 0.2 + 4.2 * static_cast<double>(i) / 21.0, 1e-12);

    const json& tip = st["tip"];
    ASSERT_TRUE(isNumberArray(tip["position"], 3)) << tip.dump();
    ASSERT_TRUE(isNumberArray(tip["quaternion_wxyz"], 4)) << tip.dump();
    EXPECT_NEAR(norm(tip["quaternion_wxyz"]), 1.0, 1e-12);
    ASSERT_TRUE(tip["bend_angle_deg"].is_number());

    const json& shape = st["shape"];
    ASSERT_TRUE(shape["s"].is_array());
    ASSERT_TRUE(shape["position"].is_array());
    ASSERT_TRUE(shape["quaternion_wxyz"].is_array());
    const std::size_t n = shape["s"].size();
    ASSERT_GE(n, 2u);
    EXPECT_EQ(shape["position"].size(), n);
    EXPECT_EQ(shape["quaternion_wxyz"].size(), n);
    for (std::size_t k = 0; k < n; ++k) {
      ASSERT_TRUE(shape["s"][k].is_number()) << k;
      ASSERT_TRUE(isNumberArray(shape["position"][k], 3)) << k;
      ASSERT_TRUE(isNumberArray(shape["quaternion_wxyz"][k], 4)) << k;
      EXPECT_NEAR(norm(shape["quaternion_wxyz"][k]), 1.0, 1e-12) << k;
      if (k) {
        EXPECT_GT(shape["s"][k].get<double>(), shape["s"][k - 1].get<double>()) << k;
      }
    }
    EXPECT_NEAR(shape["s"][0].get<double>(), 0.0, 1e-15);
    EXPECT_NEAR(shape["s"][n - 1].get<double>(), length, 1e-12);
    // The tip is the last node of the shape.
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(shape["position"][n - 1][c].get<double>(), tip["position"][c].get<double>(), 1e-12);

    ASSERT_TRUE(st["cable"]["tension"].is_array()) << st["cable"].dump();
    EXPECT_FALSE(st["cable"]["tension"].empty());
    for (const json& t : st["cable"]["tension"]) EXPECT_TRUE(t.is_number());
    EXPECT_TRUE(isNumberArray(st["base"]["force"], 3)) << st["base"].dump();
    EXPECT_TRUE(isNumberArray(st["base"]["moment"], 3)) << st["base"].dump();
  }
}

TEST_F(DefaultScene, LastStepIsBentPast150Degrees) {
  ASSERT_EQ(run().code, 0) << run().err;
  const json doc = result();
  ASSERT_EQ(doc["steps"].size(), 22u);
  EXPECT_GT(doc["steps"].back()["tip"]["bend_angle_deg"].get<double>(), 150.0);
  // The first step (0.2 N) is nearly straight.
  EXPECT_LT(doc["steps"].front()["tip"]["bend_angle_deg"].get<double>(), 30.0);
}

TEST_F(DefaultScene, ShapeCsvMatchesResultJson) {
  ASSERT_EQ(run().code, 0) << run().err;
  const json doc = result();
  const std::vector<std::string> rows = lines(readFile(out() / "shape.csv"));
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows.front(), "step,s,x,y,z,qw,qx,qy,qz");
  // Parse every data row; count the rows of every step.
  std::vector<std::size_t> count(doc["steps"].size(), 0);
  std::vector<std::vector<double>> last;  // rows of the last step: s, x, y, z, qw, qx, qy, qz
  const std::size_t last_index = doc["steps"].size() - 1;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    std::istringstream in(rows[r]);
    std::vector<std::string> cells;
    for (std::string c; std::getline(in, c, ',');) cells.push_back(c);
    ASSERT_EQ(cells.size(), 9u) << "row " << r << ": " << rows[r];
    const std::size_t step = std::stoul(cells[0]);
    ASSERT_LT(step, count.size()) << rows[r];
    ++count[step];
    if (step == last_index) {
      std::vector<double> v;
      for (std::size_t c = 1; c < cells.size(); ++c) v.push_back(std::stod(cells[c]));
      last.push_back(v);
    }
  }
  for (std::size_t i = 0; i < count.size(); ++i)
    EXPECT_EQ(count[i], doc["steps"][i]["shape"]["s"].size()) << "rows of step " << i;
  const json& shape = doc["steps"][last_index]["shape"];
  ASSERT_EQ(last.size(), shape["position"].size());
  for (std::size_t k = 0; k < last.size(); ++k) {
    EXPECT_NEAR(last[k][0], shape["s"][k].get<double>(), 1e-12) << k;
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(last[k][1 + c], shape["position"][k][c].get<double>(), 1e-12) << k;
    for (int c = 0; c < 4; ++c)
      EXPECT_NEAR(last[k][4 + c], shape["quaternion_wxyz"][k][c].get<double>(), 1e-12) << k;
  }
}

// ---------------------------------------------------------------------------------------------------
// 3. Determinism

TEST(CliDeterminism, NoTimingRerunsAreByteIdentical) {
  TempDir tmp;
  const CliRun a = runCli({"simulate", kVsnc, "-o", (tmp / "a").string(), "--no-timing", "-q"}, tmp.path());
  const CliRun b = runCli({"simulate", kVsnc, "-o", (tmp / "b").string(), "--no-timing", "-q"}, tmp.path());
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const std::string ja = readFile(tmp / "a" / "result.json"), jb = readFile(tmp / "b" / "result.json");
  const std::string ca = readFile(tmp / "a" / "shape.csv"), cb = readFile(tmp / "b" / "shape.csv");
  EXPECT_FALSE(ja.empty());
  EXPECT_FALSE(ca.empty());
  EXPECT_TRUE(ja == jb) << "result.json differs between two --no-timing runs";
  EXPECT_TRUE(ca == cb) << "shape.csv differs between two --no-timing runs";
  for (const json& st : json::parse(ja)["steps"]) EXPECT_EQ(st["solve_time_s"].get<double>(), 0.0);
}

TEST(CliDeterminism, RerunIntoTheSameFolderReplacesTheFiles) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const std::vector<std::string> args = {"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "out").string(),
                                         "--no-timing", "-q"};
  const CliRun a = runCli(args, tmp.path());
  ASSERT_EQ(a.code, 0) << a.err;
  const std::string first = readFile(tmp / "out" / "result.json");
  const CliRun b = runCli(args, tmp.path());
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_TRUE(first == readFile(tmp / "out" / "result.json"));
  EXPECT_EQ(entries(tmp / "out"), (std::set<std::string>{"result.json", "shape.csv"}))
      << "leftover files: " << describe(entries(tmp / "out"));
}

// ---------------------------------------------------------------------------------------------------
// 4. Bad scenes

struct BadScene {
  const char* name;
  std::string text;    ///< scene text; empty = the file does not exist
  std::string marker;  ///< text on the line the error must point at (empty: line 0, file not found)
  std::string field;   ///< the FIELD part of the message
};

std::vector<BadScene> badScenes() {
  return {
      {"missing_field",
       replaceOnce(kSmallScene, "{type: linear, youngs_modulus: 60e9}", "{type: linear}"),
       "{type: linear}", "robot.material.youngs_modulus"},
      {"unknown_key", replaceOnce(kSmallScene, "      friction: 0.1\n", "      friction: 0.1\n      frction: 0.2\n"),
       "frction", "robot.cables[0].frction"},
      {"nan", replaceOnce(kSmallScene, "friction: 0.1", "friction: .nan"), ".nan", "robot.cables[0].friction"},
      {"negative_length", replaceOnce(kPlainTubeScene, "length: 10e-3", "length: -10e-3"), "-10e-3",
       "robot.sections[0].length"},
      {"notch_deeper_than_tube", replaceOnce(kSmallScene, "depth: 1.5e-3", "depth: 1.9e-3"), "depth: 1.9e-3",
       "robot.sections[0].notch.depth"},
      {"yaml_syntax_error", replaceOnce(kSmallScene, "friction: 0.1", "friction: 0.1: 2"), "0.1: 2", "(syntax)"},
      {"quoted_number", replaceOnce(kSmallScene, "friction: 0.1", "friction: \"0.1\""), "\"0.1\"",
       "robot.cables[0].friction"},
      {"nonexistent_file", "", "", "(file)"},
      {"boolean_yes", replaceOnce(kSmallScene, "  ramp: {from: 0, to: 0.5, count: 3}\n",
                                  "  ramp: {from: 0, to: 0.5, count: 3, return: yes}\n"),
       "return: yes", "steps.ramp.return"},
      {"insertion_beyond_1000_m", replaceOnce(kSmallScene, "  ramp: {from: 0, to: 0.5, count: 3}\n",
                                              "  - {tension: 0.5, insertion: 20000}\n"),
       "insertion: 20000", "steps[0].insertion"},
  };
}

class CliBadScene : public ::testing::TestWithParam<BadScene> {};

TEST_P(CliBadScene, IsRefusedWithFileLineAndNoOutput) {
  const BadScene& bad = GetParam();
  TempDir tmp;
  const fs::path scene = tmp / (std::string(bad.name) + ".yaml");
  if (!bad.text.empty()) writeFile(scene, bad.text);
  const fs::path out = tmp / "out";
  const CliRun r = runCli({"simulate", scene.string(), "-o", out.string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  const int line = bad.marker.empty() ? 0 : lineOf(bad.text, bad.marker);
  ASSERT_TRUE(bad.marker.empty() || line > 0);
  // FILE:LINE:COLUMN: FIELD: MESSAGE
  const std::string where = scene.string() + ":" + std::to_string(line) + ":";
  EXPECT_NE(r.err.find(where), std::string::npos) << "expected '" << where << "' in stderr:\n" << r.err;
  EXPECT_NE(r.err.find(": " + bad.field + ": "), std::string::npos) << "expected field " << bad.field << ":\n"
                                                                     << r.err;
  EXPECT_EQ(lines(r.err).size(), 1u) << "one message line expected:\n" << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(entries(out).empty()) << "output folder holds " << describe(entries(out));
  // Nothing else appeared next to the scene either.
  std::set<std::string> expected;
  if (!bad.text.empty()) expected.insert(scene.filename().string());
  EXPECT_EQ(entries(tmp.path()), expected) << describe(entries(tmp.path()));
}

INSTANTIATE_TEST_SUITE_P(Scenes, CliBadScene, ::testing::ValuesIn(badScenes()),
                         [](const ::testing::TestParamInfo<BadScene>& p) { return std::string(p.param.name); });

TEST(CliBadInput, SceneThatIsADirectoryIsBadInput) {
  TempDir tmp;
  fs::create_directory(tmp / "scene.yaml");
  const CliRun r = runCli({"simulate", (tmp / "scene.yaml").string(), "-o", (tmp / "out").string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find((tmp / "scene.yaml").string() + ":0:0:"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST(CliBadInput, SceneThatIsADeviceOrAFifoIsBadInputNotAnEndlessRead) {
  TempDir tmp;
  const fs::path fifo = tmp / "fifo.yaml";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& scene : {std::string("/dev/zero"), fifo.string()}) {
    const CliRun r = runCli({"simulate", scene, "-o", (tmp / "out").string()}, tmp.path());
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(scene + ":0:0: (file): is not a regular file"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp / "out"));
  }
}

TEST(CliBadInput, AnUnloadingCurveAboveTheLoadingCurveIsBadInput) {
  TempDir tmp;
  const std::string text = readFile(kVsnc);
  const std::string row = "unloading: [[0, 0], [0.005, 200.0e6], [0.055, 250.0e6], [0.09, 900.0e6]]";
  ASSERT_NE(text.find(row), std::string::npos);
  const fs::path scene = tmp / "above.yaml";
  writeFile(scene, replaceOnce(text, row, "unloading: [[0, 0], [0.005, 200.0e6], [0.055, 650.0e6], [0.09, 900.0e6]]"));
  const CliRun r = runCli({"simulate", scene.string(), "-o", (tmp / "out").string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("robot.material.unloading: lies above the loading table at strain 0.06 "), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(scene.string() + ":" + std::to_string(lineOf(text, row)) + ":"), std::string::npos) << r.err;
}

TEST(CliBadInput, AMistypedSubcommandIsNamed) {
  TempDir tmp;
  const CliRun r = runCli({"simulat", kVsnc, "-o", (tmp / "out").string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("contactrod: unknown subcommand 'simulat' (one of simulate, estimate"), std::string::npos) << r.err;
  const CliRun o = runCli({"simulate", kVsnc}, tmp.path());  // CLI11's own messages carry the prefix too
  EXPECT_EQ(o.code, 2) << o.err;
  EXPECT_EQ(o.err.rfind("contactrod: ", 0), 0u) << o.err;
}

TEST(CliBadInput, ACableOutsideTheTubeIsBadInput) {
  // It failed in the solve instead (exit 3: "a cable piece folded back on itself").
  TempDir tmp;
  const fs::path scene = tmp / "outside.yaml";
  writeFile(scene, replaceOnce(kSmallScene, "offset: [0.7e-3, 0]", "offset: [5e-3, 0]"));
  const CliRun r = runCli({"simulate", scene.string(), "-o", (tmp / "out").string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("robot: cable"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("lies outside section"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

// ---------------------------------------------------------------------------------------------------
// 5. Atomicity and output-folder errors

TEST(CliAtomicity, BadSceneLeavesThePreviousResultUntouched) {
  TempDir tmp;
  writeFile(tmp / "good.yaml", kSmallScene);
  writeFile(tmp / "bad.yaml", replaceOnce(kSmallScene, "friction: 0.1", "friction: -0.1"));
  const fs::path out = tmp / "out";
  const CliRun good = runCli({"simulate", (tmp / "good.yaml").string(), "-o", out.string(), "-q"}, tmp.path());
  ASSERT_EQ(good.code, 0) << good.err;
  const std::string json_before = readFile(out / "result.json");
  const std::string csv_before = readFile(out / "shape.csv");
  const auto time_before = fs::last_write_time(out / "result.json");
  ASSERT_FALSE(json_before.empty());

  const CliRun bad = runCli({"simulate", (tmp / "bad.yaml").string(), "-o", out.string()}, tmp.path());
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_NE(bad.err.find("bad.yaml:"), std::string::npos) << bad.err;
  EXPECT_TRUE(readFile(out / "result.json") == json_before) << "result.json was changed by a refused run";
  EXPECT_TRUE(readFile(out / "shape.csv") == csv_before) << "shape.csv was changed by a refused run";
  EXPECT_TRUE(fs::last_write_time(out / "result.json") == time_before);
  EXPECT_EQ(entries(out), (std::set<std::string>{"result.json", "shape.csv"})) << describe(entries(out));
}

TEST(CliAtomicity, InvalidSolverInputLeavesThePreviousResultUntouched) {
  TempDir tmp;
  writeFile(tmp / "good.yaml", kSmallScene);
  writeFile(tmp / "two.yaml", kTwoGuideSetsScene);
  const fs::path out = tmp / "out";
  ASSERT_EQ(runCli({"simulate", (tmp / "good.yaml").string(), "-o", out.string(), "-q"}, tmp.path()).code, 0);
  const std::string json_before = readFile(out / "result.json");
  const CliRun r = runCli({"simulate", (tmp / "two.yaml").string(), "-o", out.string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_TRUE(readFile(out / "result.json") == json_before);
  EXPECT_EQ(entries(out), (std::set<std::string>{"result.json", "shape.csv"})) << describe(entries(out));
}

TEST(CliAtomicity, OutputUnderARegularFileIsAnIoError) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  writeFile(tmp / "plainfile", "not a folder\n");
  const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "plainfile" / "out").string()},
                       tmp.path());
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find((tmp / "plainfile").string()), std::string::npos) << r.err;
  EXPECT_EQ(readFile(tmp / "plainfile"), "not a folder\n");
  EXPECT_EQ(entries(tmp.path()), (std::set<std::string>{"small.yaml", "plainfile"})) << describe(entries(tmp.path()));
}

TEST(CliAtomicity, OutputThatIsARegularFileIsAnIoError) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  writeFile(tmp / "plainfile", "not a folder\n");
  const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "plainfile").string()}, tmp.path());
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(readFile(tmp / "plainfile"), "not a folder\n");
  EXPECT_EQ(entries(tmp.path()), (std::set<std::string>{"small.yaml", "plainfile"})) << describe(entries(tmp.path()));
}

// A scene whose name is not UTF-8 (a label with a Latin-1 byte, a file name in another encoding) was an
// internal error while writing result.json, with an empty output folder left behind: JSON text is UTF-8,
// and the bad byte is written as U+FFFD (session 25's audit).
TEST(CliAtomicity, AScenesTextThatIsNotUtf8IsWrittenWithAReplacementCharacter) {
  TempDir tmp;
  const std::string name = "small\xff.yaml";
  writeFile(tmp / name, replaceOnce(kSmallScene, "name: small", "name: sm\xe4ll"));
  const CliRun r = runCli({"simulate", (tmp / name).string(), "-o", (tmp / "out").string(), "-q"}, tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(readFile(tmp / "out" / "result.json"));
  EXPECT_EQ(doc["scene"]["name"], "sm\xef\xbf\xbdll");
}

// result.json cannot be put in place (a non-empty folder of that name is in the way): the run must fail
// with exit status 1, say why, and leave no half result behind.
TEST(CliAtomicity, FailedWriteOfResultJsonSaysWhy) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const fs::path out = tmp / "out";
  fs::create_directories(out / "result.json" / "blocker");
  const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", out.string()}, tmp.path());
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("result.json"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(": Success"), std::string::npos)
      << "BUG (scenes/src/result_io.cpp:118-119): when the rename fails, writeAtomically calls "
         "std::filesystem::remove(tmp, ec) with the SAME error_code before formatting the message, so the "
         "reason of the failed rename is overwritten and the message ends in 'Success'. It should report the "
         "rename error (e.g. 'Is a directory'); use a second error_code for the cleanup. stderr: "
      << r.err;
}

TEST(CliAtomicity, FailedWriteOfResultJsonLeavesNoHalfResult) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const fs::path out = tmp / "out";
  fs::create_directories(out / "result.json" / "blocker");
  const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", out.string(), "-q"}, tmp.path());
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(entries(out), (std::set<std::string>{"result.json"}))
      << "BUG (scenes/src/result_io.cpp:179-180): writeResultFiles renames shape.csv into place BEFORE it "
         "writes result.json, so when result.json cannot be written the run fails (exit 1) but a NEW shape.csv "
         "is left behind, next to no (or an OLD) result.json: half a result, which result_io.hpp promises "
         "never happens. It should write both temporary files first, rename only when both are complete, and "
         "remove/restore shape.csv when the second rename fails. Folder holds: "
      << describe(entries(out));
  EXPECT_EQ(entries(out / "result.json"), (std::set<std::string>{"blocker"}));
}

// ---------------------------------------------------------------------------------------------------
// 6. Failed and refused solves

TEST(CliSolve, CablesWithDifferentGuidesAreBadInput) {
  TempDir tmp;
  writeFile(tmp / "two.yaml", kTwoGuideSetsScene);
  const fs::path out = tmp / "out";
  const CliRun r = runCli({"simulate", (tmp / "two.yaml").string(), "-o", out.string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("share the guide positions"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find((tmp / "two.yaml").string()), std::string::npos) << r.err;
  EXPECT_TRUE(entries(out).empty()) << describe(entries(out));
}

TEST(CliSolve, SizesThatOverflowTheBendingLawAreBadInput) {
  // 1e300 m passes the field's own checks (finite, positive, larger than the bore and the notch); the
  // moments of its bending table overflow. A bad input naming the file and the section, not an internal error.
  TempDir tmp;
  writeFile(tmp / "huge.yaml", replaceOnce(kSmallScene, "outer_diameter: 1.8e-3", "outer_diameter: 1e300"));
  const fs::path out = tmp / "out";
  const CliRun r = runCli({"simulate", (tmp / "huge.yaml").string(), "-o", out.string()}, tmp.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find((tmp / "huge.yaml").string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("section 'notched'"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_TRUE(entries(out).empty()) << describe(entries(out));
}

TEST(CliSolve, FrictionLockOnUnloadingExitsThreeAndMarksTheStep) {
  TempDir tmp;
  writeFile(tmp / "lock.yaml", kFrictionLockScene);
  const fs::path out = tmp / "out";
  const CliRun r = runCli({"simulate", (tmp / "lock.yaml").string(), "-o", out.string()}, tmp.path());
  ASSERT_EQ(r.code, 3) << "expected a non-converged step: " << r.err;
  EXPECT_NE(r.err.find("3 of 4 steps converged"), std::string::npos) << r.err;
  EXPECT_EQ(entries(out), (std::set<std::string>{"result.json", "shape.csv"})) << describe(entries(out));

  const json doc = readJson(out / "result.json");
  EXPECT_EQ(doc["summary"]["steps"], 4);
  EXPECT_EQ(doc["summary"]["converged"], 3);
  EXPECT_EQ(doc["summary"]["failed"], 1);
  ASSERT_EQ(doc["steps"].size(), 4u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(doc["steps"][i]["status"], "converged") << i;
    EXPECT_EQ(doc["steps"][i]["branch"], "loading") << i;
    EXPECT_TRUE(doc["steps"][i].contains("tip")) << i;
  }
  const json& failed = doc["steps"][3];
  EXPECT_EQ(failed["index"], 3);
  EXPECT_EQ(failed["label"], "release");
  EXPECT_EQ(failed["branch"], "unloading");
  EXPECT_EQ(failed["converged"], false);
  ASSERT_TRUE(failed["status"].is_string());
  const std::string status = failed["status"];
  EXPECT_NE(status, "converged");
  EXPECT_EQ(status.rfind("cable friction lock", 0), 0u) << status;
  // A failed step reports its inputs and status, never numbers that look like a solution.
  for (const char* key : {"tip", "shape", "base", "cable", "cables", "residual", "strain"})
    EXPECT_FALSE(failed.contains(key)) << "failed step has '" << key << "'";
  EXPECT_NEAR(failed["input"]["tension"][0].get<double>(), 0.1, 1e-15);

  // shape.csv holds the converged steps only.
  std::set<std::string> steps_in_csv;
  const std::vector<std::string> rows = lines(readFile(out / "shape.csv"));
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows.front(), "step,s,x,y,z,qw,qx,qy,qz");
  for (std::size_t k = 1; k < rows.size(); ++k) steps_in_csv.insert(rows[k].substr(0, rows[k].find(',')));
  EXPECT_EQ(steps_in_csv, (std::set<std::string>{"0", "1", "2"}));
}

TEST(CliSolve, FrictionLockIsReportedInQuietModeToo) {
  TempDir tmp;
  writeFile(tmp / "lock.yaml", kFrictionLockScene);
  const CliRun r = runCli({"simulate", (tmp / "lock.yaml").string(), "-o", (tmp / "out").string(), "-q"}, tmp.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
}

// ---------------------------------------------------------------------------------------------------
// 7. Progress and summary (stderr is a file here, not a terminal)

TEST(CliProgress, NotATerminalGivesOneSummaryLine) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  const fs::path out = tmp / "out";
  const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", out.string()}, tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> l = lines(r.err);
  ASSERT_EQ(l.size(), 1u) << "exactly one summary line expected:\n" << r.err;
  EXPECT_NE(l[0].find("3 of 3 steps converged"), std::string::npos) << l[0];
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(CliProgress, QuietIsSilent) {
  TempDir tmp;
  writeFile(tmp / "small.yaml", kSmallScene);
  for (const char* q : {"-q", "--quiet"}) {
    const CliRun r = runCli({"simulate", (tmp / "small.yaml").string(), "-o", (tmp / "out").string(), q}, tmp.path());
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << q << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << q << ": " << r.out;
    EXPECT_TRUE(fs::exists(tmp / "out" / "result.json"));
  }
}

}  // namespace
