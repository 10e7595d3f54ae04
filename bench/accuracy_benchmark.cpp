// The accuracy benchmark of the estimate (issue 4, MODEL.md §8): for each scene, a synthetic truth with
// friction 0.05 (nominal 0.15) and every stiffness 10 % low (scale 0.9), tips measured with 0.1 mm noise
// per axis, N seeds; each noisy sequence is estimated as `contactrod estimate` would (the scene with its
// estimation block from bench/accuracy/) and compared with the truth as `contactrod compare` does. Prints
// the mean metrics per scene over the seeds and writes them to OUTDIR/accuracy.json.
//
//   build/bench/accuracy_benchmark [--seeds 20] [--first-seed 1] [--sequential] [--stiffness-scale 0.9]
//                                  [--tension-noise 0] [--blocks DIR] [-o out/accuracy] [SCENE ...]
//
// SCENE is case1, case2 or exp1 (default: all three). Every run's files stay in OUTDIR/SCENE/seedK/.
// --blocks names another directory of estimation blocks (SCENE.estimation.yaml), to study other priors.
// --tension-noise adds Gaussian noise of that sigma (N) to the measured tensions and makes it their
// tension_sigma (the benchmark's tensions are exact: issue 4 item 5 names tip noise only).
// --stiffness-scale sets the truth's scale (the benchmark's is 0.9; 1.1 is the other "10 % off nominal",
// under which case 1 also reaches the wall: docs/estimation.md).
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "contactrod/scenes/result_compare.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/synthetic.hpp"
#include "contactrod/solver/estimator.hpp"

using namespace contactrod;

namespace {

struct Case {
  std::string name, scene, block;
};

struct Tally {
  int runs = 0, steps = 0, converged = 0, ill_posed = 0, other = 0;
  double shape = 0.0, force = 0.0, location = 0.0, time = 0.0;
  int with_force = 0, with_location = 0;
  double force_sigma = 0.0;  ///< sum of the estimate's own 1-sigma of each loaded contact or free load, N
  int with_sigma = 0;
};

std::vector<const WallConstraint*> pointers(const std::vector<std::unique_ptr<WallConstraint>>& walls) {
  std::vector<const WallConstraint*> out;
  for (const auto& w : walls) out.push_back(w.get());
  return out;
}

/// One scene over all seeds.
Tally runCase(const Case& c, int first_seed, int seeds, bool joint, double stiffness_scale, double tension_noise,
              const std::string& out_dir) {
  Tally t;
  SyntheticTruth truth;
  truth.friction = 0.05;
  truth.stiffness_scale = stiffness_scale;
  truth.tip_noise = 1e-4;
  truth.tension_noise = tension_noise;
  const Scene scene = loadSceneWithEstimation(c.scene, c.block);
  const Robot robot = Robot::build(scene.robot);
  const auto walls = makeConstraints(scene.environment);
  ContactOptions contact;
  contact.spacing = scene.solver.contact_spacing;
  ForwardOptions options;
  options.max_step = scene.solver.max_step;
  NavigationSolver truth_solver(robot, options, pointers(walls), contact);
  std::vector<StepResult> truth_steps;
  std::vector<Vec3> tips;
  const std::vector<LoadCase> cases = trueLoadCases(scene, truth);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    truth_steps.push_back({scene.steps[i].label, cases[i], truth_solver.step(cases[i]), nullptr});
    tips.push_back(truth_steps.back().solution.tip().position);
  }
  for (int seed = first_seed; seed < first_seed + seeds; ++seed) {
    truth.seed = static_cast<std::uint64_t>(seed);
    const std::string dir = out_dir + "/" + c.name + "/seed" + std::to_string(seed);
    writeResultFiles(dir + "/truth", {"synth", c.scene, false}, scene, robot, truth_steps);
    writeFileAtomically(dir + "/estimate.yaml", estimationSceneYaml(scene, noisyTips(tips, truth.tip_noise, truth.seed), truth, c.block));
    const Scene est_scene = loadScene(dir + "/estimate.yaml");
    EstimationSetup setup = est_scene.estimation->setup;
    setup.joint = joint;
    Estimator estimator(robot, options, pointers(walls), contact, setup);
    std::vector<StepEstimate> estimates = estimator.sequence(loadMeasurements(est_scene));
    std::vector<StepResult> steps;
    for (std::size_t i = 0; i < estimates.size(); ++i) {
      auto e = std::make_shared<StepEstimate>(std::move(estimates[i]));
      t.time += e->time_s;
      ++t.steps;
      if (e->status == EstimateStatus::Converged) {
        ++t.converged;
        // What the estimate says of its own force error: set beside the measured error, it tells whether the
        // error is the estimator's or the information's (a tip alone cannot pin a force better than this).
        for (std::size_t w = 0; w < e->contact_uncertainty.size(); ++w)
          if (e->contact_uncertainty[w].magnitude_sigma && e->solution.contacts[w].magnitude > 0.0)
            t.force_sigma += *e->contact_uncertainty[w].magnitude_sigma, ++t.with_sigma;
        for (const FreeLoadEstimate& f : e->free_loads)
          if (f.magnitude_sigma && f.magnitude > 0.0) t.force_sigma += *f.magnitude_sigma, ++t.with_sigma;
      }
      else if (e->status == EstimateStatus::IllPosed) ++t.ill_posed;
      else ++t.other;
      steps.push_back({est_scene.steps[i].label, e->loads, e->solution, e});
    }
    writeResultFiles(dir + "/estimate", {"estimate", dir + "/estimate.yaml", false}, est_scene, robot, steps);
    const Comparison cmp = compareResultFiles(dir + "/estimate/result.json", dir + "/truth/result.json");
    ++t.runs;
    t.shape += cmp.shape_error_mean;
    if (cmp.contacts_compared) t.force += cmp.force_error_mean, ++t.with_force;
    if (cmp.locations_compared) t.location += cmp.location_error_mean, ++t.with_location;
    std::fprintf(stderr, "%s seed %2d: shape %.4f mm, force %.2f mN, location %.3f mm\n", c.name.c_str(), seed,
                 cmp.shape_error_mean * 1e3, cmp.force_error_mean * 1e3, cmp.location_error_mean * 1e3);
  }
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 20, first_seed = 1;
  double stiffness_scale = 0.9, tension_noise = 0.0;
  bool joint = true;
  std::string out = "out/accuracy";
  std::string blocks = std::string(CONTACTROD_SOURCE_DIR) + "/bench/accuracy";
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) seeds = std::atoi(argv[++i]);
    else if (a == "--first-seed" && i + 1 < argc) first_seed = std::atoi(argv[++i]);
    else if (a == "--sequential") joint = false;
    else if (a == "--stiffness-scale" && i + 1 < argc) stiffness_scale = std::atof(argv[++i]);
    else if ((a == "-o" || a == "--out") && i + 1 < argc) out = argv[++i];
    else if (a == "--blocks" && i + 1 < argc) blocks = argv[++i];
    else if (a == "--tension-noise" && i + 1 < argc) tension_noise = std::atof(argv[++i]);
    else if (a == "case1" || a == "case2" || a == "exp1") names.push_back(a);
    else {
      std::fprintf(stderr,
                   "usage: accuracy_benchmark [--seeds N] [--first-seed K] [--sequential] [--stiffness-scale K] "
                   "[--tension-noise SIGMA] [--blocks DIR] [-o DIR] [case1|case2|exp1 ...]\n");
      return 2;
    }
  }
  if (seeds < 1 || first_seed < 1 || !(stiffness_scale > 0.0) || !(tension_noise >= 0.0)) return 2;
  if (names.empty()) names = {"case1", "case2", "exp1"};
  const std::string src = CONTACTROD_SOURCE_DIR;
  const std::vector<Case> all = {{"case1", src + "/scenes/case1_point_plane.yaml", blocks + "/case1.estimation.yaml"},
                                 {"case2", src + "/scenes/case2_curved_plane.yaml", blocks + "/case2.estimation.yaml"},
                                 {"exp1", src + "/scenes/exp1_point_loads.yaml", blocks + "/exp1.estimation.yaml"}};
  nlohmann::json doc = {{"format", "contactrod-accuracy"},
                        {"truth", {{"friction", 0.05}, {"stiffness_scale", stiffness_scale}, {"tip_noise", 1e-4}, {"tension_noise", tension_noise}}},
                        {"seeds", seeds},
                        {"first_seed", first_seed},
                        {"joint", joint},
                        {"blocks", blocks},
                        {"scenes", nlohmann::json::array()}};
  std::printf("%-6s %5s %6s %9s %10s %14s %14s %14s %16s %12s\n", "scene", "seeds", "steps", "converged", "ill-posed",
              "shape mean mm", "force mean mN", "force sigma mN", "location mean mm", "time/step s");
  try {
    for (const Case& c : all) {
      if (std::find(names.begin(), names.end(), c.name) == names.end()) continue;
      const Tally t = runCase(c, first_seed, seeds, joint, stiffness_scale, tension_noise, out);
      const double shape = t.shape / t.runs, force = t.with_force ? t.force / t.with_force : 0.0,
                   location = t.with_location ? t.location / t.with_location : 0.0,
                   force_sigma = t.with_sigma ? t.force_sigma / t.with_sigma : 0.0;
      std::printf("%-6s %5d %6d %9d %10d %14.4f %14.2f %14.2f %16.4f %12.3f\n", c.name.c_str(), t.runs, t.steps,
                  t.converged, t.ill_posed, shape * 1e3, force * 1e3, force_sigma * 1e3, location * 1e3,
                  t.time / t.steps);
      doc["scenes"].push_back({{"scene", c.name},
                               {"runs", t.runs},
                               {"steps", t.steps},
                               {"converged", t.converged},
                               {"ill_posed", t.ill_posed},
                               {"other", t.other},
                               {"shape_error_mean", shape},
                               {"force_error_mean", force},
                               {"location_error_mean", location},
                               {"force_sigma_mean", force_sigma},
                               {"time_per_step_s", t.time / t.steps}});
    }
    writeFileAtomically(out + "/accuracy.json", doc.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "accuracy_benchmark: %s\n", e.what());
    return 1;
  }
  return 0;
}
