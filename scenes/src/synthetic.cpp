#include "contactrod/scenes/synthetic.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>

namespace contactrod {

namespace {

YAML::Node loadYaml(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    throw SceneError(path, e.mark.line + 1, e.mark.column + 1, "(syntax)", e.msg);
  } catch (const YAML::Exception& e) {
    throw SceneError(path, 0, 0, "(file)", std::string("cannot read the file: ") + e.what());
  } catch (const std::exception& e) {  // the stream's own failures (an unreadable file)
    throw SceneError(path, 0, 0, "(file)", std::string("cannot read the file: ") + e.what());
  }
}

/// The scene's YAML with the estimation block of `block_path` in place of its own.
YAML::Node mergedScene(const std::string& scene_path, const std::string& block_path) {
  YAML::Node root = loadYaml(scene_path);
  if (!block_path.empty()) {
    const YAML::Node block = loadYaml(block_path);
    if (!block.IsMap()) throw SceneError(block_path, 1, 1, "(document)", "expected a map: the keys of an estimation block");
    root["estimation"] = block;
  }
  return root;
}

}  // namespace

Scene loadSceneWithEstimation(const std::string& scene_path, const std::string& block_path) {
  // The block on its own, so that its errors name its file and line (the merged document's lines are
  // the emitter's, in neither file).
  Scene scene = loadSceneWithoutEstimation(scene_path);
  scene.estimation = loadEstimationBlock(block_path, scene);
  return scene;
}

std::vector<LoadCase> trueLoadCases(const Scene& scene, const SyntheticTruth& truth) {
  std::vector<LoadCase> cases = loadCases(scene);
  for (LoadCase& lc : cases) {
    if (truth.friction) lc.friction = *truth.friction;
    if (truth.stiffness_scale) lc.stiffness_scale = *truth.stiffness_scale;
  }
  return cases;
}

std::vector<Vec3> noisyTips(const std::vector<Vec3>& truth, double sigma, std::uint64_t seed) {
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Vec3> out;
  for (const Vec3& p : truth) {
    Vec3 n;
    for (int i = 0; i < 3; ++i) n[i] = normal(engine);
    out.push_back(p + sigma * n);
  }
  return out;
}

std::vector<Vec3> noisyDirections(const std::vector<Vec3>& truth, double sigma, std::uint64_t seed) {
  constexpr std::uint64_t kDirectionStream = 0x6469726563740000ULL;  // "direct"
  std::mt19937_64 engine(seed ^ kDirectionStream);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Vec3> out;
  for (const Vec3& t : truth) {
    Vec3 n;
    for (int i = 0; i < 3; ++i) n[i] = normal(engine);
    out.push_back((t + sigma * n).normalized());
  }
  return out;
}

std::vector<std::vector<double>> noisyTensions(const Scene& scene, double sigma, std::uint64_t seed) {
  // Its own stream: the tips' draws (noisyTips, seeded with `seed` alone) stay as they were.
  constexpr std::uint64_t kTensionStream = 0x74656e73696f6e00ULL;  // "tension"
  std::mt19937_64 engine(seed ^ kTensionStream);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<std::vector<double>> out;
  for (const StepDescription& st : scene.steps) {
    out.push_back(st.tensions);
    if (sigma > 0.0)
      for (double& t : out.back()) t = std::max(0.0, t + sigma * normal(engine));
  }
  return out;
}

namespace {

YAML::Node sequence(const Eigen::Ref<const Eigen::VectorXd>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (int i = 0; i < v.size(); ++i) n.push_back(v[i]);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

YAML::Node stepNode(const StepDescription& st, const std::vector<double>& tensions, const Vec3& tip, bool keep_loads,
                    std::optional<Branch> branch, const Vec3* direction) {
  YAML::Node n;
  n["label"] = st.label;
  YAML::Node t(YAML::NodeType::Sequence);
  for (double x : tensions) t.push_back(x);
  t.SetStyle(YAML::EmitterStyle::Flow);
  n["tension"] = t;
  if (st.insertion != 0.0) n["insertion"] = st.insertion;
  if (st.rotation != 0.0) n["rotation"] = st.rotation;
  if (st.tip_force) n["tip_force"] = sequence(*st.tip_force);
  if (st.tip_moment) n["tip_moment"] = sequence(*st.tip_moment);
  YAML::Node loads(YAML::NodeType::Sequence);
  if (keep_loads && st.point_loads)
    for (const PointLoad& p : *st.point_loads) {
      YAML::Node l;
      l["s"] = p.s;
      l["force"] = sequence(p.force);
      l.SetStyle(YAML::EmitterStyle::Flow);
      loads.push_back(l);
    }
  if (st.point_loads || !keep_loads) n["point_loads"] = loads;
  if (branch) n["branch"] = *branch == Branch::Loading ? "loading" : "unloading";
  n["tip"] = sequence(tip);
  if (st.tip_sigma) n["tip_sigma"] = *st.tip_sigma;
  if (direction) n["tip_direction"] = sequence(*direction);
  return n;
}

}  // namespace

std::string estimationSceneYaml(const Scene& scene, const std::vector<Vec3>& tips, const SyntheticTruth& truth,
                                const std::string& block_path, const std::vector<Vec3>& directions) {
  YAML::Node root = mergedScene(scene.source_path, block_path);
  const bool free_loads = scene.estimation && !scene.estimation->setup.free_loads.empty();
  const bool keep_loads = truth.keep_point_loads || !free_loads;
  // Known loads that free loads stand for leave the scene defaults too.
  if (!keep_loads && root["loads"] && root["loads"]["point_loads"]) root["loads"].remove("point_loads");
  const std::vector<std::vector<double>> tensions = noisyTensions(scene, truth.tension_noise, truth.seed);
  // Noisy tensions do not rise and fall as the true ones do, and a step without a `branch` takes its
  // hysteresis branch from that (scene-format.md): each step then states the true path's branch, which is
  // the direction the cable was driven in, a command and not a measurement.
  const bool noisy = truth.tension_noise > 0.0;
  const std::vector<LoadCase> cases = noisy ? loadCases(scene) : std::vector<LoadCase>{};
  YAML::Node steps(YAML::NodeType::Sequence);
  for (std::size_t i = 0; i < scene.steps.size(); ++i) {
    const std::optional<Branch> branch = noisy ? std::optional<Branch>(cases[i].branch) : scene.steps[i].branch;
    steps.push_back(stepNode(scene.steps[i], tensions[i], tips[i], keep_loads, branch,
                             i < directions.size() ? &directions[i] : nullptr));
  }
  root["steps"] = steps;
  if (!root["estimation"]) root["estimation"] = YAML::Node(YAML::NodeType::Map);
  if (truth.tension_noise > 0.0) root["estimation"]["tension_sigma"] = truth.tension_noise;
  if (!directions.empty())  // exact directions still need a weight: 1e-3 rad
    root["estimation"]["tip_direction_sigma"] =
        truth.tip_direction_noise && *truth.tip_direction_noise > 0.0 ? *truth.tip_direction_noise : 1e-3;
  if (truth.tip_noise > 0.0) {
    root["estimation"]["tip_sigma"] = truth.tip_noise;
  } else if (!root["estimation"]["tip_sigma"]) {
    root["estimation"]["tip_sigma"] = 1e-4;  // noise-free tips still need a weight: 0.1 mm
  }
  // Mesh files are named relative to the scene (the loader resolved them); the estimation scene lives
  // elsewhere, so it names them by absolute path.
  for (std::size_t i = 0; i < scene.environment.size() && root["environment"]; ++i) {
    const auto file = scene.environment[i].options.find("file");
    if (scene.environment[i].kind != "mesh" || file == scene.environment[i].options.end()) continue;
    std::error_code ec;
    const std::filesystem::path absolute = std::filesystem::absolute(file->second, ec);
    if (!ec) root["environment"][i]["file"] = absolute.lexically_normal().string();
  }
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << root;
  std::ostringstream text;
  text << "# Estimation scene written by contactrod synth from " << scene.source_path << "\n"
       << "# truth: friction " << (truth.friction ? std::to_string(*truth.friction) : std::string("as the scene"))
       << ", stiffness_scale " << (truth.stiffness_scale ? std::to_string(*truth.stiffness_scale) : std::string("1"))
       << "; tip noise sigma " << truth.tip_noise << " m per axis"
       << (truth.tension_noise > 0.0 ? ", tension noise sigma " + std::to_string(truth.tension_noise) + " N" : std::string())
       << (directions.empty() ? std::string()
                              : ", tip direction noise sigma " + std::to_string(truth.tip_direction_noise.value_or(0.0)) +
                                    " rad per component")
       << ", seed " << truth.seed << "\n"
       << (keep_loads ? "" : "# the steps' point loads are left to the free loads of the estimation block\n")
       << out.c_str() << "\n";
  return text.str();
}

}  // namespace contactrod
