// End-to-end tests of `contactrod constraints`: the built binary on generated phantoms and broken files; its exit
// status, messages, and the environment block it writes (which a scene must load as it is).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "contactrod/meshes/phantoms.hpp"
#include "contactrod/scenes/scene.hpp"

using namespace contactrod;
namespace fs = std::filesystem;

namespace {

const std::string kCli = CONTACTROD_CLI;

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class ConstraintsCli : public ::testing::Test {
 protected:
  void SetUp() override {
    static int counter = 0;
    dir_ = fs::temp_directory_path() / ("contactrod_meshes_cli_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  /// Runs the CLI with `args`; returns the exit status, stderr in err_.
  int run(const std::string& args) {
    const std::string cmd = kCli + " " + args + " >" + (dir_ / "stdout.txt").string() + " 2>" + (dir_ / "stderr.txt").string();
    const int status = std::system(cmd.c_str());
    out_ = readFile(dir_ / "stdout.txt");
    err_ = readFile(dir_ / "stderr.txt");
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
  std::string out_, err_;
};

}  // namespace

TEST_F(ConstraintsCli, VesselAGivesTheCornerAndTheFlatWallsAsALoadableEnvironment) {
  writeStl(vesselA(), path("vessel_a.stl"));
  ASSERT_EQ(run("constraints " + path("vessel_a.stl") + " -o " + path("env.yaml")), 0) << err_;
  EXPECT_NE(err_.find("1 corners"), std::string::npos) << err_;
  const std::string yaml = readFile(path("env.yaml"));
  EXPECT_NE(yaml.find("type: point"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("type: plane"), std::string::npos);
  EXPECT_NE(yaml.find("residual rms"), std::string::npos);
  EXPECT_NE(yaml.find("source region"), std::string::npos);
  // The block goes into a scene as it is.
  const std::string vsnc = readFile(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const Scene scene = parseScene(vsnc + yaml, "env.yaml");
  EXPECT_GE(scene.environment.size(), 5u);
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "temporary file left behind";
}

// Some RANSAC seeds leave a flat patch of vessel A to the quadric fit, whose Taubin eigenproblem is
// singular there: `--seed 0`, 2 and 100 failed as an internal error, writing nothing (session 25's review).
// A flat patch is no quadric; every seed now gives an environment.
TEST_F(ConstraintsCli, EverySeedGivesAnEnvironment) {
  writeStl(vesselA(), path("vessel_a.stl"));
  for (const char* seed : {"0", "1", "2", "100"}) {
    EXPECT_EQ(run("constraints " + path("vessel_a.stl") + " -q --seed " + seed + " -o " + path("env.yaml")), 0)
        << "--seed " << seed << ": " << err_;
    EXPECT_NE(readFile(path("env.yaml")).find("type: point"), std::string::npos) << seed;
  }
}

TEST_F(ConstraintsCli, ScaleAndRegionOfInterest) {
  writeStl(vesselB(), path("vessel_b.stl"));
  // Only the middle of the tube (mm, the file's units): one cylinder (r = 4 mm) and the flat wall.
  ASSERT_EQ(run("constraints " + path("vessel_b.stl") + " --roi -10,-10,5,10,10,25 --no-spheres -o " + path("b.yaml")), 0)
      << err_;
  const Scene scene = parseScene(readFile(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml") + readFile(path("b.yaml")), "b");
  int cylinders = 0;
  for (const auto& d : scene.environment)
    if (d.kind == "cylinder") {
      ++cylinders;
      EXPECT_NEAR(d.scalars.at("radius"), 4e-3, 0.04e-3);
    }
  EXPECT_EQ(cylinders, 1);
  // --scale 1 reads the same file as metres: the radius is then 4 m.
  ASSERT_EQ(run("constraints " + path("vessel_b.stl") + " --scale 1 --roi -10,-10,5,10,10,25 --no-spheres -o " + path("m.yaml")), 0)
      << err_;
  const std::string m = readFile(path("m.yaml"));
  const std::size_t at = m.find("radius: ");
  ASSERT_NE(at, std::string::npos) << m;
  EXPECT_NEAR(std::stod(m.substr(at + 8)), 4.0, 0.04) << m;
}

TEST_F(ConstraintsCli, BadInputsExitWithStatusTwoAndWriteNothing) {
  std::ofstream(path("empty.stl")).close();
  EXPECT_EQ(run("constraints " + path("empty.stl") + " -o " + path("x.yaml")), 2);
  EXPECT_NE(err_.find("empty"), std::string::npos) << err_;
  EXPECT_EQ(run("constraints " + path("missing.stl") + " -o " + path("x.yaml")), 2);
  EXPECT_NE(err_.find("no such file"), std::string::npos) << err_;
  std::ofstream(path("junk.obj")) << "not a mesh at all\n";
  EXPECT_EQ(run("constraints " + path("junk.obj") + " -o " + path("x.yaml")), 2);
  EXPECT_NE(err_.find("junk.obj"), std::string::npos) << err_;
  writeStl(vesselA(), path("a.stl"));
  EXPECT_EQ(run("constraints " + path("a.stl") + " --roi 1,2,3 -o " + path("x.yaml")), 2);
  EXPECT_NE(err_.find("--roi"), std::string::npos) << err_;
  EXPECT_EQ(run("constraints " + path("a.stl") + " --roi 100,100,100,200,200,200 -o " + path("x.yaml")), 2);
  EXPECT_NE(err_.find("region of interest"), std::string::npos) << err_;
  EXPECT_EQ(run("constraints " + path("a.stl") + " --scale -1 -o " + path("x.yaml")), 2);
  // A scale whose coordinates stay finite but whose extent's squares overflow is named as such, not "zero extent".
  EXPECT_EQ(run("constraints " + path("a.stl") + " --scale 1e300 -o " + path("x.yaml")), 2);
  EXPECT_NE(err_.find("extent overflows"), std::string::npos) << err_;
  EXPECT_EQ(run("constraints " + path("a.stl")), 2);  // -o is required
  EXPECT_FALSE(fs::exists(path("x.yaml")));
  // An output folder that cannot be made (a file is in its way): I/O error, status 1, nothing written.
  std::ofstream(path("plain_file")) << "x\n";
  EXPECT_EQ(run("constraints " + path("a.stl") + " -o " + path("plain_file/x.yaml")), 1);
  EXPECT_NE(err_.find("plain_file"), std::string::npos) << err_;
  // One that does not exist yet is created, as every command's output folder is.
  EXPECT_EQ(run("constraints " + path("a.stl") + " -o " + path("new/dir/x.yaml")), 0) << err_;
  EXPECT_TRUE(fs::exists(path("new/dir/x.yaml")));
}

// A mesh wall scaled and offset beyond 1000 m of the origin is bad input naming the parameter: an offset
// of 1e300 m crashed the distance tree's fit, one of 1e20 m collapsed the wall (every coordinate rounded
// to the offset) and the run "succeeded" with the robot outside it (fuzz audit F3).
TEST_F(ConstraintsCli, AMeshWallFarFromTheOriginIsBadInput) {
  std::string scene = readFile(std::string(CONTACTROD_SOURCE_DIR) + "/meshes/scenes/case1_mesh.yaml");
  const std::string file = "file: ../data/phantom_case1.stl, scale: 1.0e-3,";
  const std::size_t at = scene.find(file);
  ASSERT_NE(at, std::string::npos);
  const std::string mesh = std::string(CONTACTROD_SOURCE_DIR) + "/meshes/data/phantom_case1.stl";
  for (const char* offset : {"1.0e300", "1.0e20"}) {
    std::string text = scene;
    text.replace(at, file.size(), "file: " + mesh + ", scale: 1.0e-3, offset: [" + offset + ", 0, 0],");
    std::ofstream(path("far.yaml")) << text;
    EXPECT_EQ(run("simulate " + path("far.yaml") + " -o " + path("out") + " -q"), 2) << offset << ": " << err_;
    EXPECT_NE(err_.find("parameter 'offset' puts the wall"), std::string::npos) << err_;
    EXPECT_FALSE(fs::exists(path("out")));
  }
  // A known parameter in another form is named as such (it read "(option) is not used by this kind").
  std::string text = scene;
  text.replace(at, file.size(), "file: " + mesh + ", scale: 1.0e-3, smoothing: abc,");
  std::ofstream(path("form.yaml")) << text;
  EXPECT_EQ(run("simulate " + path("form.yaml") + " -o " + path("out") + " -q"), 2);
  EXPECT_NE(err_.find("parameter 'smoothing' must be a scalar (got an option)"), std::string::npos) << err_;
}

TEST_F(ConstraintsCli, HelpExplains) {
  ASSERT_EQ(run("constraints --help"), 0);
  for (const char* word : {"environment", "--scale", "--roi", "RANSAC", "residual", "Exit status"})
    EXPECT_NE(out_.find(word), std::string::npos) << word << "\n" << out_;
  ASSERT_EQ(run("--help"), 0);
  EXPECT_NE(out_.find("constraints"), std::string::npos);
}
