// End-to-end tests of `contactrod synth` and `contactrod estimate` (MODEL.md §8, docs/estimation.md).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace contactrod::test;

const std::string kScene = CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml";

class CliEstimate : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("contactrod_cli_estimate_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  CliRun run(const std::vector<std::string>& args) const { return runProgram(CONTACTROD_CLI, args, dir); }
  fs::path write(const std::string& name, const std::string& text) const {
    std::ofstream(dir / name) << text;
    return dir / name;
  }
  fs::path dir;
};

TEST_F(CliEstimate, SynthThenEstimateRecoversTheTruthAndReportsSigmas) {
  const CliRun s = run({"synth", kScene, "--true", "stiffness_scale=0.95", "--tip-noise", "1e-5", "--seed", "7", "-o",
                        (dir / "syn").string()});
  ASSERT_EQ(s.code, 0) << s.err;
  ASSERT_TRUE(fs::exists(dir / "syn/truth/result.json"));
  ASSERT_TRUE(fs::exists(dir / "syn/estimate.yaml"));
  const CliRun e = run({"estimate", (dir / "syn/estimate.yaml").string(), "-o", (dir / "est").string(), "-q"});
  ASSERT_EQ(e.code, 0) << e.err;
  const json doc = json::parse(readFile(dir / "est/result.json"));
  EXPECT_EQ(doc["command"], "estimate");
  for (const json& step : doc["steps"]) {
    const json& est = step["estimate"];
    EXPECT_EQ(est["status"], "converged") << est["message"];
    ASSERT_TRUE(step.contains("measured_tip"));
    EXPECT_LT(est["tip_residual_norm"].get<double>(), 5 * 1e-5 * std::sqrt(3.0));
    for (const json& q : est["quantities"]) EXPECT_TRUE(q["sigma"].is_number()) << q["name"];
    EXPECT_EQ(est["observability"]["rank"], est["observability"]["parameters"]);
  }
  // The summary counts the estimates' statuses besides the steps' solves.
  const json& estimates = doc["summary"]["estimates"];
  EXPECT_EQ(estimates["converged"], doc["steps"].size());
  for (const char* other : {"ill_posed", "inconsistent", "not_converged", "failed"})
    EXPECT_EQ(estimates[other], 0) << other;
  // -o into a folder that does not exist yet: created, as the commands' output folders are.
  const CliRun c = run({"compare", (dir / "est/result.json").string(), (dir / "syn/truth/result.json").string(), "-o",
                        (dir / "metrics/new/compare.json").string()});
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("overall"), std::string::npos);
  const json metrics = json::parse(readFile(dir / "metrics/new/compare.json"));
  EXPECT_TRUE(metrics.contains("overall"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "metrics/new"), fs::directory_iterator()), 1);
}

// estimate --joint writes where the joint problem went from each of its starts (docs/result-format.md,
// `joint`), and the steps report the one of lower cost.
TEST_F(CliEstimate, JointEstimateRecordsItsStarts) {
  ASSERT_EQ(run({"synth", kScene, "--true", "friction=0.05", "--true", "stiffness_scale=0.9", "--tip-noise", "1e-5",
                 "--seed", "5", "-o", (dir / "syn").string(), "-q"})
                .code,
            0);
  const CliRun e = run({"estimate", (dir / "syn/estimate.yaml").string(), "--joint", "-o", (dir / "est").string()});
  ASSERT_EQ(e.code, 0) << e.err;
  const json doc = json::parse(readFile(dir / "est/result.json"));
  ASSERT_TRUE(doc.contains("joint"));
  const json& starts = doc["joint"]["starts"];
  ASSERT_EQ(starts.size(), 2u);  // two more with estimation.joint_search (EstimationSequence tests)
  EXPECT_EQ(starts[0]["from"], "sequential estimates");
  EXPECT_EQ(starts[1]["from"], "priors' means");
  EXPECT_EQ(starts[1]["start"]["friction"], 0.15);  // vsnc.yaml's cable friction: the prior's mean
  int kept = -1;
  for (int k = 0; k < 2; ++k)
    if (starts[k]["kept"].get<bool>()) {
      EXPECT_EQ(kept, -1) << "two starts kept";
      kept = k;
    }
  ASSERT_GE(kept, 0);
  for (int k = 0; k < 2; ++k) {
    if (starts[k]["cost"].is_number()) {
      EXPECT_LE(starts[kept]["cost"].get<double>(), starts[k]["cost"].get<double>()) << starts[k]["from"];
    }
  }
  for (const json& step : doc["steps"])
    for (const json& q : step["estimate"]["quantities"]) {
      if (q["name"] != "friction") continue;
      EXPECT_EQ(q["value"], starts[kept]["end"]["friction"]);
    }
  // A sequential estimate writes no `joint`.
  ASSERT_EQ(run({"estimate", (dir / "syn/estimate.yaml").string(), "-o", (dir / "seq").string(), "-q"}).code, 0);
  EXPECT_FALSE(json::parse(readFile(dir / "seq/result.json")).contains("joint"));
  // estimation.joint_search: two more starts, one sigma either side along the direction the tips leave open.
  std::string text = readFile(dir / "syn/estimate.yaml");
  const std::string block = "\nestimation:\n";
  const std::size_t at = text.find(block);
  ASSERT_NE(at, std::string::npos);
  text.insert(at + block.size(), "  joint_search: true\n");
  const fs::path searched = write("searched.yaml", text);
  const CliRun w = run({"estimate", searched.string(), "--joint", "-o", (dir / "search").string(), "-q"});
  ASSERT_EQ(w.code, 0) << w.err;
  const json searched_doc = json::parse(readFile(dir / "search/result.json"));
  const json& four = searched_doc["joint"]["starts"];
  ASSERT_EQ(four.size(), 4u);
  EXPECT_EQ(four[2]["from"], "start one sigma along the open direction (-)");
  EXPECT_EQ(four[3]["from"], "start one sigma along the open direction (+)");
}

// estimate --render draws every step (with the measured tip; the force plot with its 1-sigma band needs
// contacts, tests/test_render.cpp).
TEST_F(CliEstimate, EstimateRenderWritesOneImagePerStep) {
  ASSERT_EQ(run({"synth", kScene, "--tip-noise", "1e-5", "-o", (dir / "syn").string(), "-q"}).code, 0);
  const CliRun e = run({"estimate", (dir / "syn/estimate.yaml").string(), "-o", (dir / "est").string(), "-q",
                        "--render"});
  ASSERT_EQ(e.code, 0) << e.err;
  const std::set<std::string> files = entries(dir / "est/render");
  const json doc = json::parse(readFile(dir / "est/result.json"));
  int pngs = 0;
  for (const std::string& f : files) pngs += f.rfind("step_", 0) == 0 && f.size() > 4 && f.substr(f.size() - 4) == ".png";
  EXPECT_EQ(pngs, static_cast<int>(doc["steps"].size()));
}

TEST_F(CliEstimate, SynthIsDeterministicForTheSameSeed) {
  for (const char* out : {"a", "b"})
    ASSERT_EQ(run({"synth", kScene, "--tip-noise", "1e-4", "--seed", "3", "-o", (dir / out).string(), "-q"}).code, 0);
  EXPECT_EQ(readFile(dir / "a/estimate.yaml"), readFile(dir / "b/estimate.yaml"));
  ASSERT_EQ(run({"synth", kScene, "--tip-noise", "1e-4", "--seed", "4", "-o", (dir / "c").string(), "-q"}).code, 0);
  EXPECT_NE(readFile(dir / "a/estimate.yaml"), readFile(dir / "c/estimate.yaml"));
}

// synth writes its truth and its estimation scene as one unit: when estimate.yaml cannot be written (here a
// folder is in its place), the truth of a study written before stays as it was, and no half study is left.
TEST_F(CliEstimate, SynthThatCannotWriteItsEstimationSceneLeavesNoHalfStudy) {
  const fs::path fresh = dir / "fresh";
  fs::create_directories(fresh / "estimate.yaml");
  const CliRun r = run({"synth", kScene, "--tip-noise", "1e-4", "-o", fresh.string(), "-q"});
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("estimate.yaml"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(fresh / "truth/result.json"));
  EXPECT_FALSE(fs::exists(fresh / "truth/shape.csv"));

  const fs::path old = dir / "old";
  ASSERT_EQ(run({"synth", kScene, "--tip-noise", "1e-4", "--seed", "1", "-o", old.string(), "-q"}).code, 0);
  const std::string truth_before = readFile(old / "truth/result.json");
  fs::remove(old / "estimate.yaml");
  fs::create_directories(old / "estimate.yaml");
  EXPECT_EQ(run({"synth", kScene, "--tip-noise", "1e-4", "--seed", "2", "-o", old.string(), "-q"}).code, 1);
  EXPECT_EQ(readFile(old / "truth/result.json"), truth_before);
  for (const auto& e : fs::directory_iterator(old / "truth"))
    EXPECT_TRUE(e.path().filename() == "result.json" || e.path().filename() == "shape.csv") << e.path();
}

TEST_F(CliEstimate, ASceneWithoutMeasuredTipsIsAClearError) {
  const CliRun e = run({"estimate", kScene, "-o", (dir / "est").string()});
  EXPECT_EQ(e.code, 2);
  EXPECT_NE(e.err.find("estimation"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(dir / "est/result.json"));
}

TEST_F(CliEstimate, AStepWithoutTipNamesTheStep) {
  ASSERT_EQ(run({"synth", kScene, "-o", (dir / "syn").string(), "-q"}).code, 0);
  std::string text = readFile(dir / "syn/estimate.yaml");
  const std::size_t at = text.rfind("tip: [");
  ASSERT_NE(at, std::string::npos);
  text.erase(at, text.find('\n', at) - at);  // the last step loses its tip
  const fs::path broken = write("broken.yaml", text);
  const CliRun e = run({"estimate", broken.string(), "-o", (dir / "est").string()});
  EXPECT_EQ(e.code, 2);
  EXPECT_NE(e.err.find(".tip: missing"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find("broken.yaml:"), std::string::npos) << e.err;
}

// synth's noise options are bounded so that what it writes estimate reads (1e300 wrote tips estimate took as
// infinite residuals, and a zero tip direction it refused).
TEST_F(CliEstimate, SynthRefusesNoiseBeyondWhatAnEstimateCanRead) {
  for (const std::vector<std::string>& extra : {std::vector<std::string>{"--tip-noise", "2"},
                                                std::vector<std::string>{"--tip-direction-noise", "1e300"}}) {
    std::vector<std::string> args = {"synth", kScene, "-o", (dir / "syn").string(), "-q"};
    args.insert(args.end(), extra.begin(), extra.end());
    const CliRun r = run(args);
    EXPECT_EQ(r.code, 2) << extra[0] << ": " << r.err;
    EXPECT_NE(r.err.find(extra[0]), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "syn"));
  }
}

// A tip that no shape of the model can reach is inconsistent at once, not searched for (Estimator::
// unreachableTip): case 1's seed 1 with step 2's tip 1 m away (farther than twice the robot's 26.08 mm) and step 3's 13.6 mm
// past the wall. Before, the first did not end within a minute and the second took 13 s. The other steps are
// estimated as before, sequentially and jointly (the joint problem leaves the two out); a tip just past the
// wall, within the noise, is still estimated.
TEST_F(CliEstimate, ATipTheModelCannotReachIsInconsistentAtOnce) {
  std::string text = readFile(CONTACTROD_SOURCE_DIR "/tests/data/case1_seed1.estimate.yaml");
  auto setTip = [&](int step, const std::string& tip) {
    std::size_t at = 0;
    for (int k = 0; k <= step; ++k) at = text.find("tip: [", at + 1);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, text.find('\n', at) - at, "tip: " + tip);
  };
  setTip(1, "[1, 1, 1]");
  setTip(2, "[0.020, 0, 0.010]");
  const fs::path far = write("far.yaml", text);
  for (const char* mode : {"sequential", "joint"}) {
    std::vector<std::string> args = {"estimate", far.string(), "-o", (dir / mode).string(), "-q", "--no-timing"};
    if (std::string(mode) == "joint") args.push_back("--joint");
    const CliRun e = run(args);
    ASSERT_EQ(e.code, 0) << e.err;
    const json doc = json::parse(readFile(dir / mode / "result.json"));
    ASSERT_EQ(doc["steps"].size(), 7u);
    for (std::size_t i = 0; i < 7; ++i) {
      const json& est = doc["steps"][i]["estimate"];
      const std::string message = est["message"].get<std::string>();
      if (i == 1 || i == 2) {
        EXPECT_EQ(est["status"], "inconsistent") << mode << " step " << i;
        EXPECT_EQ(est["iterations"], 0) << mode << " step " << i;
        EXPECT_NE(message.find(i == 1 ? "beyond the" : "past wall 'wall'"), std::string::npos) << message;
      } else {
        EXPECT_EQ(est["status"], "converged") << mode << " step " << i << ": " << message;
      }
    }
  }
  // 0.05 mm past the wall's plane with a tip sigma of 0.1 mm: within 5 sigma, so it is estimated.
  text = readFile(CONTACTROD_SOURCE_DIR "/tests/data/case1_seed1.estimate.yaml");
  setTip(6, "[0.00645, 0, 0.0194]");
  const fs::path within = write("within.yaml", text);
  const CliRun w = run({"estimate", within.string(), "-o", (dir / "within").string(), "-q", "--no-timing"});
  ASSERT_EQ(w.code, 0) << w.err;
  const json last = json::parse(readFile(dir / "within/result.json"))["steps"][6]["estimate"];
  EXPECT_GT(last["iterations"].get<int>(), 0) << last["message"];
  EXPECT_EQ(last["message"].get<std::string>().find("past wall"), std::string::npos) << last["message"];
}

// synth --tip-direction-noise writes each step's measured tip direction and the block's sigma; estimate
// fits it and reports it; a zero direction or a missing sigma is refused naming the field.
TEST_F(CliEstimate, TipDirectionsAreWrittenFittedAndValidated) {
  ASSERT_EQ(run({"synth", kScene, "--true", "stiffness_scale=0.95", "--tip-noise", "1e-5", "--tip-direction-noise",
                 "0.002", "--seed", "3", "-o", (dir / "syn").string(), "-q"})
                .code,
            0);
  const std::string yaml = readFile(dir / "syn/estimate.yaml");
  std::size_t steps = 0;
  for (std::size_t at = yaml.find("tip_direction:"); at != std::string::npos; at = yaml.find("tip_direction:", at + 1))
    ++steps;
  EXPECT_GT(steps, 0u);
  EXPECT_NE(yaml.find("tip_direction_sigma: 0.002"), std::string::npos);
  const CliRun e = run({"estimate", (dir / "syn/estimate.yaml").string(), "-o", (dir / "est").string(), "-q"});
  ASSERT_EQ(e.code, 0) << e.err;
  const json doc = json::parse(readFile(dir / "est/result.json"));
  ASSERT_EQ(doc["steps"].size(), steps);
  for (const json& step : doc["steps"]) {
    const json& est = step["estimate"];
    EXPECT_EQ(est["status"], "converged") << est["message"];
    ASSERT_TRUE(est["measured_tip_direction"].is_array());
    EXPECT_EQ(est["tip_direction_sigma"], 0.002);
    EXPECT_LT(est["tip_direction_residual"].get<double>(), 5 * 0.002);
  }
  // A zero vector, and a direction without any sigma.
  std::string zero = yaml;
  const std::size_t at = zero.find("tip_direction: [");
  zero.replace(at, zero.find(']', at) - at + 1, "tip_direction: [0, 0, 0]");
  write("zero.yaml", zero);
  const CliRun z = run({"estimate", (dir / "zero.yaml").string(), "-o", (dir / "z").string()});
  EXPECT_EQ(z.code, 2) << z.err;
  EXPECT_NE(z.err.find("tip_direction"), std::string::npos) << z.err;
  std::string unweighted = yaml;
  unweighted.erase(unweighted.find("tip_direction_sigma: 0.002"), std::string("tip_direction_sigma: 0.002").size());
  write("unweighted.yaml", unweighted);
  const CliRun u = run({"estimate", (dir / "unweighted.yaml").string(), "-o", (dir / "u").string()});
  EXPECT_EQ(u.code, 2) << u.err;
  EXPECT_NE(u.err.find("steps[0].tip_direction_sigma"), std::string::npos) << u.err;
  EXPECT_FALSE(fs::exists(dir / "z") || fs::exists(dir / "u"));
}

TEST_F(CliEstimate, BadTruthAndBadEstimationBlocksAreRejected) {
  EXPECT_EQ(run({"synth", kScene, "--true", "colour=3", "-o", (dir / "x").string()}).code, 2);
  EXPECT_EQ(run({"synth", kScene, "--true", "friction=-1", "-o", (dir / "x").string()}).code, 2);
  const fs::path block = write("block.yaml", "tip_sigma: 1e-4\nfriction: {prior: 0.1, sigma: -1}\n");
  const CliRun r = run({"synth", kScene, "--estimation", block.string(), "-o", (dir / "x").string()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("estimation.friction.sigma"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x/estimate.yaml"));
  // The error names the block's own file and line (it named the scene, at a line of neither file: fuzz
  // audit F8), and a folder given as the block is bad input (it was an internal error).
  const fs::path far = write("far.yaml", "tip_sigma: 1e-4\nfree_loads:\n  - {id: f, interval: [0.001, 0.5]}\n");
  const CliRun f = run({"synth", kScene, "--true", "friction=0.1", "--estimation", far.string(), "-o", (dir / "x").string()});
  EXPECT_EQ(f.code, 2);
  EXPECT_NE(f.err.find(far.string() + ":3:"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("estimation.free_loads[0].interval[1]"), std::string::npos) << f.err;
  fs::create_directories(dir / "folder");
  const CliRun d = run({"synth", kScene, "--true", "friction=0.1", "--estimation", (dir / "folder").string(), "-o",
                        (dir / "x").string()});
  EXPECT_EQ(d.code, 2);
  EXPECT_NE(d.err.find("is a directory"), std::string::npos) << d.err;
  EXPECT_FALSE(fs::exists(dir / "x/estimate.yaml"));
  // A prior's bound below what the quantity allows is named at its own line (it pointed at the block).
  for (const char* bad : {"friction: {sigma: 0.1, min: -0.5}", "stiffness_scale: {sigma: 0.1, min: 0}"}) {
    const fs::path bound = write("bound.yaml", std::string("tip_sigma: 1e-4\n") + bad + "\n");
    const CliRun b = run({"synth", kScene, "--estimation", bound.string(), "-o", (dir / "x").string()});
    EXPECT_EQ(b.code, 2) << bad;
    const std::string field = std::string(bad).substr(0, std::string(bad).find(':'));
    EXPECT_NE(b.err.find(bound.string() + ":2:"), std::string::npos) << b.err;
    EXPECT_NE(b.err.find("estimation." + field + ".min: must be"), std::string::npos) << b.err;
  }
  // The block replaces the scene's own, which is then neither read nor validated.
  const fs::path own_bad = write("own_bad.yaml", readFile(kScene) + "estimation: {tip_sigma: -1}\n");
  const fs::path good = write("good.yaml", "tip_sigma: 1e-4\n");
  const CliRun g = run({"synth", own_bad.string(), "--true", "friction=0.1", "--estimation", good.string(), "-o",
                        (dir / "y").string(), "-q"});
  EXPECT_EQ(g.code, 0) << g.err;
}

// The documented workflow on the paper's case 1 with the benchmark's truth (mu 0.05 against 0.15, 10 % soft,
// tips at sigma 0.1 mm) and the default estimation block: every step converges. Where the corner's contact
// moves between candidate nodes the tip is a kinked function of the estimated quantities, and a minimum on
// such a kink was reached by steps that shrink to the parameter tolerance: 80 iterations in seed 1's second
// step, which the earlier default of 50 ended as not_converged (exit 3) with its tip at 0.8 sigma. Since
// session 27 such a solve ends when its chi^2 stalls (checked below).
TEST_F(CliEstimate, TheDefaultBlockConvergesOnCaseOnesSyntheticTruth) {
  const std::string case1 = CONTACTROD_SOURCE_DIR "/scenes/case1_point_plane.yaml";
  const CliRun s = run({"synth", case1, "--true", "friction=0.05", "--true", "stiffness_scale=0.9", "--tip-noise",
                        "1e-4", "--seed", "1", "-o", (dir / "syn").string(), "-q"});
  ASSERT_EQ(s.code, 0) << s.err;
  const CliRun e =
      run({"estimate", (dir / "syn/estimate.yaml").string(), "-o", (dir / "est").string(), "-q", "--no-timing"});
  EXPECT_EQ(e.code, 0) << e.err;
  const json doc = json::parse(readFile(dir / "est/result.json"));
  EXPECT_EQ(doc["summary"]["estimates"]["converged"], 7);
  for (const json& step : doc["steps"])
    EXPECT_EQ(step["estimate"]["status"], "converged") << step["label"] << ": " << step["estimate"]["message"];
  // The second step's minimum lies on a kink of the tip map (a contact moving between candidate nodes):
  // it ends when its chi^2 stalls (ChiSquareStall, docs/estimation.md), at 16 iterations; Ceres' parameter
  // tolerance ended it at 80.
  EXPECT_LE(doc["steps"][1]["estimate"]["iterations"].get<int>(), 30);
}

// Results are the same for the same input (the brief), whatever the heap: Ceres' covariance orders the
// parameter blocks by their addresses, and the joint problem's blocks, allocated one by one, entered its SVD
// in the order the allocator gave them. This file's joint sigmas read other 15th digits with glibc's
// allocator tuned otherwise (3 of 8 exp 1 seeds did). They now lie in one buffer in the steps' order.
TEST_F(CliEstimate, TheJointSigmasDoNotDependOnTheHeap) {
  const std::string scene = CONTACTROD_SOURCE_DIR "/tests/data/exp1_seed6.estimate.yaml";
  const std::vector<std::vector<std::string>> heaps = {
      {}, {"MALLOC_ARENA_MAX=1", "MALLOC_MMAP_THRESHOLD_=65536"}, {"MALLOC_TOP_PAD_=1000000", "MALLOC_PERTURB_=7"}};
  std::vector<std::string> results;
  for (std::size_t k = 0; k < heaps.size(); ++k) {
    std::vector<std::string> args = heaps[k];
    const std::string out = (dir / ("est" + std::to_string(k))).string();
    args.insert(args.end(), {CONTACTROD_CLI, "estimate", scene, "--joint", "--no-timing", "-q", "-o", out});
    const CliRun r = runProgram("/usr/bin/env", args, dir);
    ASSERT_EQ(r.code, 0) << r.err;
    results.push_back(readFile(out + "/result.json"));
    ASSERT_FALSE(results.back().empty());
  }
  // Whole files compared (the sigmas differed in their 15th digit); a difference is named, not printed.
  EXPECT_TRUE(results[1] == results[0]) << "allocator tuned (arena, mmap threshold): another result.json";
  EXPECT_TRUE(results[2] == results[0]) << "allocator tuned (top pad, perturb): another result.json";
}

// A joint estimate whose two starts end apart says so, naming both minima and the one reported; starts
// that end within a tenth of a sigma of each other (case 1's seed 1: a hundredth, on a kink of the tip map,
// where each solve stops where its chi^2 stalls) lie in one minimum as far as the data can tell, and
// nothing is said.
TEST_F(CliEstimate, TheJointMinimaAreReportedApartOnlyWhenTheDataCanTellThem) {
  auto joint = [&](const std::string& file, const std::string& out) {
    const CliRun r = run({"estimate", CONTACTROD_SOURCE_DIR "/tests/data/" + file, "--joint", "--no-timing", "-o",
                          (dir / out).string()});
    EXPECT_EQ(r.code, 0) << r.err;
    return r.err;
  };
  const std::string one = joint("case1_seed1.estimate.yaml", "one");
  EXPECT_EQ(one.find("more than one minimum"), std::string::npos) << one;
  const std::string two = joint("case2_seed4.estimate.yaml", "two");
  const auto at = two.find("the joint problem has more than one minimum");
  ASSERT_NE(at, std::string::npos) << two;
  EXPECT_NE(two.find("[reported] from the sequential estimates", at), std::string::npos) << two;
  EXPECT_NE(two.find("from the priors' means", at), std::string::npos) << two;
}

// compare takes an experiment's measurement as the truth (docs/metrics.md, "Comparing with an
// experiment"): points of a run's own centreline, with their arc length, read no shape error; a point moved
// by 1 mm reads 1 mm; a contact the run does not know is a bad input that names the file and the field.
TEST_F(CliEstimate, CompareTakesAnExperimentsMeasurement) {
  ASSERT_EQ(run({"simulate", kScene, "-o", (dir / "sim").string(), "-q", "--no-timing"}).code, 0);
  const json sim = json::parse(readFile(dir / "sim/result.json"));
  json steps = json::array();
  for (const json& st : sim["steps"]) {
    json shape = json::array();
    const json& s = st["shape"]["s"];
    for (std::size_t k = 0; k < s.size(); k += 10) shape.push_back({{"s", s[k]}, {"position", st["shape"]["position"][k]}});
    steps.push_back({{"shape", shape}});
  }
  json measurement = {{"format", "contactrod-measurement"}, {"format_version", 1}, {"steps", steps}};
  const fs::path own = write("own.json", measurement.dump());
  const CliRun same = run({"compare", (dir / "sim").string(), own.string(), "-o", (dir / "m.json").string()});
  ASSERT_EQ(same.code, 0) << same.err;
  const json m = json::parse(readFile(dir / "m.json"));
  EXPECT_EQ(m["truth_format"], "contactrod-measurement");
  EXPECT_EQ(m["overall"]["shape_steps"], sim["steps"].size());
  EXPECT_LT(m["overall"]["shape_error_max"].get<double>(), 1e-12);
  measurement["steps"][3]["shape"][1]["position"][1] = measurement["steps"][3]["shape"][1]["position"][1].get<double>() + 1e-3;
  const CliRun moved = run({"compare", (dir / "sim").string(), write("moved.json", measurement.dump()).string(), "-o",
                            (dir / "m.json").string()});
  ASSERT_EQ(moved.code, 0) << moved.err;
  EXPECT_NEAR(json::parse(readFile(dir / "m.json"))["overall"]["shape_error_max"].get<double>(), 1e-3, 1e-12);
  measurement["steps"][0]["contacts"] = {{{"constraint", "vessel"}, {"magnitude", 0.1}}};
  const CliRun bad = run({"compare", (dir / "sim").string(), write("bad.json", measurement.dump()).string()});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("bad.json: steps[0].contacts[0].constraint: 'vessel' is no wall"), std::string::npos)
      << bad.err;
}

// compare -o may not name one of its inputs (it replaced the estimate with the metrics, exit 0) or a folder
// (it created the folder, then failed with an I/O error); a device, FIFO or symbolic link at -o is not
// replaced by a regular file (as root, -o /dev/null replaced the system's device). Session 25's audit.
TEST_F(CliEstimate, CompareRefusesAnOutputThatIsAnInputAFolderOrNotARegularFile) {
  ASSERT_EQ(run({"simulate", kScene, "-o", (dir / "sim").string(), "-q", "--no-timing"}).code, 0);
  const std::string result = readFile(dir / "sim/result.json");
  const CliRun onto_input = run({"compare", (dir / "sim").string(), (dir / "sim").string(), "-q", "-o",
                                 (dir / "sim/result.json").string()});
  EXPECT_EQ(onto_input.code, 2) << onto_input.err;
  EXPECT_NE(onto_input.err.find("which the comparison would replace"), std::string::npos) << onto_input.err;
  EXPECT_EQ(readFile(dir / "sim/result.json"), result);
  const CliRun folder = run({"compare", (dir / "sim").string(), (dir / "sim").string(), "-q", "-o",
                             (dir / "newdir/").string()});
  EXPECT_EQ(folder.code, 2) << folder.err;
  EXPECT_NE(folder.err.find("names a folder"), std::string::npos) << folder.err;
  EXPECT_FALSE(fs::exists(dir / "newdir"));
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  fs::create_symlink(dir / "elsewhere.json", dir / "link");
  for (const char* target : {"fifo", "link"}) {
    const CliRun r = run({"compare", (dir / "sim").string(), (dir / "sim").string(), "-q", "-o", (dir / target).string()});
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("is not replaced"), std::string::npos) << r.err;
  }
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(dir / "fifo")));
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dir / "link")));
  EXPECT_FALSE(fs::exists(dir / "elsewhere.json"));
}

}  // namespace
