// End-to-end tests of `contactrod render` and `simulate --render`: they run the built binary in a fresh
// temporary folder and check exit status, messages and the files written (docs/rendering.md).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kCli = CONTACTROD_CLI;
const std::string kScenes = std::string(CONTACTROD_SOURCE_DIR) + "/scenes/";

class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() / ("contactrod_cli_render_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

using contactrod::test::CliRun;
using contactrod::test::entries;
using contactrod::test::readFile;

CliRun run(const std::vector<std::string>& args, const TempDir& dir) {
  return contactrod::test::runProgram(kCli, args, dir.path());
}

/// Width and height from a PNG's IHDR chunk.
std::pair<int, int> pngSize(const fs::path& p) {
  const std::string b = readFile(p);
  if (b.size() < 24 || b.substr(1, 3) != "PNG") return {0, 0};
  auto be32 = [&](std::size_t o) {
    return (static_cast<unsigned char>(b[o]) << 24) | (static_cast<unsigned char>(b[o + 1]) << 16) |
           (static_cast<unsigned char>(b[o + 2]) << 8) | static_cast<unsigned char>(b[o + 3]);
  };
  return {be32(16), be32(20)};
}

/// The vsnc_wall result, simulated once per test program.
const fs::path& wallResult() {
  static TempDir dir;
  static const fs::path result = [] {
    const CliRun r = run({"simulate", kScenes + "vsnc_wall.yaml", "-o", (dir / "sim").string(), "--no-timing", "-q"}, dir);
    EXPECT_EQ(r.code, 0) << r.err;
    return dir / "sim" / "result.json";
  }();
  return result;
}

}  // namespace

TEST(CliRender, WritesAPngPerStepPlotsAndExports) {
  TempDir dir;
  const CliRun r = run({"render", wallResult().string(), "-o", (dir / "out").string(), "--width", "320", "--height", "240"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("wrote 33 files"), std::string::npos) << r.err;  // 8 x (png, glb, ply, centreline) + forces
  const std::set<std::string> files = entries(dir / "out");
  for (int i = 0; i < 8; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "step_%03d", i);
    for (const char* ext : {".png", ".glb", ".ply", "_centreline.ply"})
      EXPECT_TRUE(files.count(std::string(name) + ext)) << name << ext;
    EXPECT_EQ(pngSize(dir / "out" / (std::string(name) + ".png")), std::make_pair(320, 240));
  }
  EXPECT_TRUE(files.count("forces.png"));
  EXPECT_FALSE(files.count("shape_error.png"));
  EXPECT_EQ(files.size(), 33u);
  for (const std::string& f : files) EXPECT_EQ(f.find(".tmp"), std::string::npos) << f;
}

TEST(CliRender, DefaultSizeAndTruthAndStepSelection) {
  TempDir dir;
  const CliRun r = run({"render", wallResult().string(), "-o", (dir / "out").string(), "--truth", wallResult().string(),
                        "--step", "7", "--no-export", "-q"},
                       dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(entries(dir / "out"), (std::set<std::string>{"step_007.png", "forces.png", "shape_error.png"}));
  EXPECT_EQ(pngSize(dir / "out" / "step_007.png"), std::make_pair(1024, 768));
}

// render --measurement draws an experiment's measured centreline points (docs/rendering.md); a bad
// measurement is bad input that names the file and the field, and nothing is written.
TEST(CliRender, AMeasurementIsDrawnAndABadOneIsBadInput) {
  TempDir dir;
  const json sim = json::parse(readFile(wallResult()));
  json steps = json::array();
  for (const json& st : sim["steps"]) steps.push_back({{"shape", {{{"position", st["shape"]["position"][3]}}}}});
  json m = {{"format", "contactrod-measurement"}, {"format_version", 1}, {"steps", steps}};
  std::ofstream(dir / "m.json") << m.dump();
  const CliRun plain = run({"render", wallResult().string(), "-o", (dir / "plain").string(), "--step", "7", "--no-export",
                            "--no-plots", "--width", "320", "--height", "240", "-q"}, dir);
  const CliRun r = run({"render", wallResult().string(), "-o", (dir / "out").string(), "--measurement",
                        (dir / "m.json").string(), "--step", "7", "--no-export", "--no-plots", "--width", "320",
                        "--height", "240", "-q"}, dir);
  ASSERT_EQ(plain.code, 0) << plain.err;
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(readFile(dir / "out" / "step_007.png"), readFile(dir / "plain" / "step_007.png"));
  m["steps"][2]["shape"][0]["position"] = {0.0, 0.0};
  std::ofstream(dir / "bad.json") << m.dump();
  const CliRun b = run({"render", wallResult().string(), "-o", (dir / "bad").string(), "--measurement",
                        (dir / "bad.json").string()}, dir);
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("bad.json: steps[2].shape[0].position: not an array of 3 numbers"), std::string::npos) << b.err;
  EXPECT_FALSE(fs::exists(dir / "bad"));
}

// A render run is one unit (docs/rendering.md): a file that cannot be put in place fails the run, and the
// folder keeps what it held before, an earlier run's frames included; none of the failed run's frames
// stay behind (fuzz audit F9: they did, and an earlier run's frames were replaced before the failure).
TEST(CliRender, AFailedRunLeavesTheFolderAsItWas) {
  TempDir dir;
  const std::vector<std::string> small = {"--no-export", "--width", "160", "--height", "120", "-q"};
  auto render = [&](const fs::path& out, std::vector<std::string> extra) {
    std::vector<std::string> args = {"render", wallResult().string(), "-o", out.string()};
    args.insert(args.end(), small.begin(), small.end());
    args.insert(args.end(), extra.begin(), extra.end());
    return run(args, dir);
  };
  // A new folder holding a folder where step_003.png goes.
  fs::create_directories(dir / "fresh" / "step_003.png");
  const CliRun f = render(dir / "fresh", {});
  EXPECT_EQ(f.code, 1);
  EXPECT_NE(f.err.find("step_003.png"), std::string::npos) << f.err;
  EXPECT_EQ(entries(dir / "fresh"), (std::set<std::string>{"step_003.png"}));
  // An earlier run's folder, whose forces.png is then made a folder: its frames stay as they were.
  ASSERT_EQ(render(dir / "earlier", {"--step", "2"}).code, 0);
  const std::string before = readFile(dir / "earlier" / "step_002.png");
  fs::remove(dir / "earlier" / "forces.png");
  fs::create_directories(dir / "earlier" / "forces.png");
  const CliRun e = render(dir / "earlier", {"--azimuth", "80"});
  EXPECT_EQ(e.code, 1);
  EXPECT_EQ(readFile(dir / "earlier" / "step_002.png"), before);
  EXPECT_EQ(entries(dir / "earlier"), (std::set<std::string>{"step_002.png", "forces.png"}));
  // A step given twice is drawn once (as one unit, the second copy failed the run).
  const CliRun twice = render(dir / "twice", {"--step", "2", "--step", "2", "--no-plots"});
  EXPECT_EQ(twice.code, 0) << twice.err;
  EXPECT_EQ(entries(dir / "twice"), (std::set<std::string>{"step_002.png"}));
}

// A render that was killed leaves its staging folder (.contactrod-render.tmp<PID>); the next render into the
// folder removes those whose process no longer runs (PID 999999999 never does), and not one whose does (ours).
TEST(CliRender, AKilledRunsStagingFolderIsRemovedByTheNext) {
  TempDir dir;
  fs::create_directories(dir / "out" / ".contactrod-render.tmp999999999");
  std::ofstream(dir / "out" / ".contactrod-render.tmp999999999" / "step_000.png") << "half";
  const std::string alive = ".contactrod-render.tmp" + std::to_string(::getpid());
  fs::create_directories(dir / "out" / alive);
  const CliRun r = run({"render", wallResult().string(), "-o", (dir / "out").string(), "--step", "2", "--no-export",
                        "--no-plots", "--width", "160", "--height", "120", "-q"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(entries(dir / "out"), (std::set<std::string>{"step_002.png", alive}));
}

TEST(CliRender, SameInputGivesTheSameBytes) {
  TempDir dir;
  for (const char* out : {"a", "b"})
    ASSERT_EQ(run({"render", wallResult().string(), "-o", (dir / out).string(), "--step", "6", "--width", "400",
                   "--height", "300", "--no-export", "--no-plots"},
                  dir)
                  .code,
              0);
  const std::string a = readFile(dir / "a" / "step_006.png"), b = readFile(dir / "b" / "step_006.png");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, b);
}

TEST(CliRender, MalformedResultIsBadInputNamingFileAndField) {
  TempDir dir;
  json j = json::parse(readFile(wallResult()));
  j["steps"][3]["shape"]["quaternion_wxyz"][2] = "upright";
  const fs::path bad = dir / "bad.json";
  std::ofstream(bad) << j.dump();
  const CliRun r = run({"render", bad.string(), "-o", (dir / "out").string()}, dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("contactrod: " + bad.string() + ": steps[3].shape.quaternion_wxyz[2]: expected an array of 4 numbers"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(entries(dir / "out").empty());  // nothing written, not even the folder
  EXPECT_FALSE(fs::exists(dir / "out"));

  std::ofstream(dir / "garbage.json") << "{\"format\": ";
  const CliRun g = run({"render", (dir / "garbage.json").string(), "-o", (dir / "out").string()}, dir);
  EXPECT_EQ(g.code, 2);
  EXPECT_NE(g.err.find("garbage.json: not valid JSON"), std::string::npos) << g.err;
  const CliRun m = run({"render", (dir / "missing.json").string(), "-o", (dir / "out").string()}, dir);
  EXPECT_EQ(m.code, 2);
  EXPECT_NE(m.err.find("missing.json: cannot be read"), std::string::npos) << m.err;
  const CliRun t = run({"render", wallResult().string(), "--truth", bad.string(), "-o", (dir / "out").string()}, dir);
  EXPECT_EQ(t.code, 2);
  EXPECT_NE(t.err.find("bad.json: steps[3]"), std::string::npos) << t.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(CliRender, BadOptionsAreBadInput) {
  TempDir dir;
  EXPECT_EQ(run({"render", wallResult().string(), "-o", (dir / "o").string(), "--samples", "9"}, dir).code, 2);
  EXPECT_EQ(run({"render", wallResult().string(), "-o", (dir / "o").string(), "--width", "0"}, dir).code, 2);
  EXPECT_EQ(run({"render", wallResult().string(), "-o", (dir / "o").string(), "--step", "8"}, dir).code, 2);
  EXPECT_EQ(run({"render", wallResult().string(), "-o", (dir / "o").string(), "--eye", "0,0,1"}, dir).code, 2);
  EXPECT_EQ(run({"render", wallResult().string()}, dir).code, 2);
  EXPECT_FALSE(fs::exists(dir / "o"));
}

TEST(CliRender, SimulateRenderWritesIntoOutdirRender) {
  TempDir dir;
  const CliRun r = run({"simulate", kScenes + "vsnc.yaml", "-o", (dir / "sim").string(), "--no-timing", "--render", "-q"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::set<std::string> files = entries(dir / "sim" / "render");
  EXPECT_TRUE(files.count("step_000.png"));
  EXPECT_TRUE(files.count("step_021.png"));
  EXPECT_TRUE(files.count("step_021.glb"));
  EXPECT_FALSE(files.count("forces.png"));  // no environment, no force plot
  EXPECT_TRUE(fs::exists(dir / "sim" / "result.json"));
}

TEST(CliRender, HelpListsTheOptions) {
  TempDir dir;
  static std::atomic<int> n{0};
  const fs::path out = dir / ("help" + std::to_string(n++));
  const int status = std::system((contactrod::test::shellQuote(kCli) + " render --help >" + contactrod::test::shellQuote(out.string()) + " 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::string help = readFile(out);
  for (const char* opt : {"--width", "--height", "--samples", "--truth", "--step", "--azimuth", "--eye", "--force-scale"})
    EXPECT_NE(help.find(opt), std::string::npos) << opt;
}

TEST(CliRender, MeshWallsAreDrawnAndAMissingMeshIsBadInput) {
  TempDir dir;
  const CliRun sim = run({"simulate", std::string(CONTACTROD_SOURCE_DIR) + "/meshes/scenes/case1_mesh.yaml", "-o",
                          (dir / "sim").string(), "--no-timing", "-q"},
                         dir);
  ASSERT_EQ(sim.code, 0) << sim.err;
  json j = json::parse(readFile(dir / "sim" / "result.json"));
  const json& wall = j.at("environment").at(0);
  EXPECT_EQ(wall.at("type"), "mesh");
  const fs::path resolved = wall.at("resolved").at("file").get<std::string>();
  EXPECT_TRUE(resolved.is_absolute()) << resolved;
  EXPECT_TRUE(fs::exists(resolved)) << resolved;
  EXPECT_EQ(resolved.filename(), "phantom_case1.stl");

  const CliRun r = run({"render", (dir / "sim" / "result.json").string(), "-o", (dir / "out").string(), "--step", "6",
                        "--width", "320", "--height", "240", "--no-export", "--no-plots"},
                       dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("cannot draw"), std::string::npos) << r.err;  // the wall is drawn, not left out
  EXPECT_EQ(pngSize(dir / "out" / "step_006.png"), std::make_pair(320, 240));

  j["environment"][0]["file"] = "gone.stl";
  j["environment"][0]["resolved"]["file"] = (dir / "gone.stl").string();
  const fs::path bad = dir / "gone.json";
  std::ofstream(bad) << j.dump();
  const CliRun m = run({"render", bad.string(), "-o", (dir / "missing").string()}, dir);
  EXPECT_EQ(m.code, 2);
  EXPECT_NE(m.err.find("contactrod: " + bad.string() + ": environment[0].file: the mesh file gone.stl does not exist"),
            std::string::npos)
      << m.err;
  EXPECT_FALSE(fs::exists(dir / "missing"));  // nothing written
}
