// The accuracy benchmark of the estimate (issue 4, MODEL.md §8): for each scene, a synthetic truth with
// friction 0.05 (nominal 0.15) and every stiffness 10 % low (scale 0.9), tips measured with 0.1 mm noise
// per axis, N seeds; each noisy sequence is estimated as `contactrod estimate` would (the scene with its
// estimation block from bench/accuracy/) and compared with the truth as `contactrod compare` does. Prints
// the mean metrics per scene over the seeds and writes them to OUTDIR/accuracy.json.
//
//   build/bench/accuracy_benchmark [--seeds 20] [--first-seed 1] [--sequential] [--stiffness-scale 0.9]
//                                  [--tension-noise 0] [--tip-direction-noise RAD] [--truth-from-priors]
//                                  [--joint-search] [--blocks DIR] [-o out/accuracy] [SCENE ...]
//
// SCENE is case1, case2 or exp1 (default: all three). Every run's files stay in OUTDIR/SCENE/seedK/.
// --blocks names another directory of estimation blocks (SCENE.estimation.yaml), to study other priors.
// --tension-noise adds Gaussian noise of that sigma (N) to the measured tensions and makes it their
// tension_sigma (the benchmark's tensions are exact: issue 4 item 5 names tip noise only).
// --tip-direction-noise also measures each tip's direction (its tangent, as a 5-DOF EM sensor's axis) with
// Gaussian noise of that sigma per component (rad; 0: exact, weighted with 1e-3 rad): a study of what more
// information per step gives (not the benchmark, which measures the tip position alone).
// --truth-from-priors draws each seed's friction and stiffness scale from the block's priors (within their
// bounds) and noises the tensions by the block's tension_sigma (or --tension-noise): truths the estimate's
// own model of the uncertainty describes, so that its sigmas should be the errors' spread. The last column,
// "force z rms", is the rms of (|F_est| - |F_true|) / sigma over the loaded walls and free loads that
// `contactrod compare` gives a z (docs/metrics.md): 1 when the reported sigmas are the spread of the
// errors, below 1 when they are wider.
// --joint-search sets the estimation's joint_search (two more starts of the joint problem).
// --stiffness-scale sets the truth's scale (the benchmark's is 0.9; 1.1 is the other "10 % off nominal",
// under which case 1 also reaches the wall: docs/estimation.md).
#include <cstdio>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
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
  // Calibration: errors in units of the estimate's own sigma, squared and summed (rms 1 when the sigmas
  // are the errors' spread).
  double force_z2 = 0.0, friction_z2 = 0.0, stiffness_z2 = 0.0;
  int with_force_z = 0, with_friction_z = 0, with_stiffness_z = 0;
};

struct Study {
  int first_seed = 1, seeds = 20;
  bool joint = true;
  double stiffness_scale = 0.9, tension_noise = 0.0;
  double tip_direction_noise = -1.0;  // >= 0: the tip direction is measured too, with this sigma (rad)
  bool from_priors = false;  ///< each seed's truth drawn from the block's priors
  bool joint_search = false;  ///< EstimationSetup::joint_search
};

std::vector<const WallConstraint*> pointers(const std::vector<std::unique_ptr<WallConstraint>>& walls) {
  std::vector<const WallConstraint*> out;
  for (const auto& w : walls) out.push_back(w.get());
  return out;
}

/// A draw from the prior N(mean, sigma^2) restricted to its bounds (by rejection: the estimator's prior is
/// that Gaussian within the same bounds). Bounds that hold almost none of it give the mean clamped into them.
double drawFrom(const Prior& prior, std::mt19937_64& engine) {
  std::normal_distribution<double> normal(prior.mean, prior.sigma);
  for (int tries = 0; tries < 10000; ++tries) {
    const double x = normal(engine);
    if (x >= prior.lower && x <= prior.upper) return x;
  }
  return std::clamp(prior.mean, prior.lower, prior.upper);
}

/// The forward model of the truth, step by step.
std::vector<StepResult> solveTruth(const Scene& scene, const Robot& robot, const std::vector<const WallConstraint*>& walls,
                                   const ForwardOptions& options, const ContactOptions& contact,
                                   const SyntheticTruth& truth) {
  NavigationSolver solver(robot, options, walls, contact);
  std::vector<StepResult> steps;
  const std::vector<LoadCase> cases = trueLoadCases(scene, truth);
  for (std::size_t i = 0; i < cases.size(); ++i) steps.push_back({scene.steps[i].label, cases[i], solver.step(cases[i]), nullptr});
  return steps;
}

/// The calibration of the sequence constants (the first step's, which the joint estimate shares): their
/// errors in units of their sigma. The forces' come from the comparison (compareResultFiles).
void tallyConstants(const StepEstimate& e, const SyntheticTruth& true_values, Tally& t) {
  for (const EstimatedQuantity& q : e.quantities) {
    if (!q.sigma || !(*q.sigma > 0.0)) continue;
    if (q.name == "friction" && true_values.friction) {
      t.friction_z2 += std::pow((q.value - *true_values.friction) / *q.sigma, 2);
      ++t.with_friction_z;
    } else if (q.name == "stiffness_scale" && true_values.stiffness_scale) {
      t.stiffness_z2 += std::pow((q.value - *true_values.stiffness_scale) / *q.sigma, 2);
      ++t.with_stiffness_z;
    }
  }
}

/// One scene over all seeds.
Tally runCase(const Case& c, const Study& study, const std::string& out_dir) {
  Tally t;
  SyntheticTruth truth;
  truth.friction = 0.05;
  truth.stiffness_scale = study.stiffness_scale;
  truth.tip_noise = 1e-4;
  truth.tension_noise = study.tension_noise;
  if (study.tip_direction_noise >= 0.0) truth.tip_direction_noise = study.tip_direction_noise;
  const Scene scene = loadSceneWithEstimation(c.scene, c.block);
  const Robot robot = Robot::build(scene.robot);
  const auto walls = makeConstraints(scene.environment);
  ContactOptions contact;
  contact.spacing = scene.solver.contact_spacing;
  ForwardOptions options;
  options.max_step = scene.solver.max_step;
  std::vector<StepResult> truth_steps;
  if (!study.from_priors) truth_steps = solveTruth(scene, robot, pointers(walls), options, contact, truth);
  for (int seed = study.first_seed; seed < study.first_seed + study.seeds; ++seed) {
    truth.seed = static_cast<std::uint64_t>(seed);
    if (study.from_priors) {
      // A truth of its own per seed, from a stream of its own (the tips' and tensions' draws stay).
      const EstimationSetup& priors = scene.estimation->setup;
      std::mt19937_64 engine(truth.seed ^ 0x7072696f72730000ULL);  // "priors"
      if (priors.friction) truth.friction = drawFrom(*priors.friction, engine);
      if (priors.stiffness_scale) truth.stiffness_scale = drawFrom(*priors.stiffness_scale, engine);
      truth.tension_noise = study.tension_noise > 0.0 ? study.tension_noise : scene.estimation->tension_sigma;
      truth_steps = solveTruth(scene, robot, pointers(walls), options, contact, truth);
    }
    std::vector<Vec3> tips;
    bool truth_ok = true;
    for (const StepResult& st : truth_steps) {
      truth_ok = truth_ok && st.solution.converged();
      tips.push_back(st.solution.tip().position);
    }
    if (!truth_ok) {
      std::fprintf(stderr, "%s seed %2d: the truth (friction %.4f, stiffness scale %.4f) does not converge; skipped\n",
                   c.name.c_str(), seed, truth.friction.value_or(-1.0), truth.stiffness_scale.value_or(1.0));
      continue;
    }
    const std::string dir = out_dir + "/" + c.name + "/seed" + std::to_string(seed);
    std::vector<Vec3> directions;  // --tip-direction-noise
    if (truth.tip_direction_noise) {
      for (const StepResult& st : truth_steps) directions.push_back(st.solution.tip().tangent());
      directions = noisyDirections(directions, *truth.tip_direction_noise, truth.seed);
    }
    // The truth and its estimation scene as one unit, as contactrod synth writes them.
    std::vector<std::pair<std::string, std::string>> files =
        resultFiles(dir + "/truth", {"synth", c.scene, false}, scene, robot, truth_steps);
    files.emplace_back(dir + "/estimate.yaml", estimationSceneYaml(scene, noisyTips(tips, truth.tip_noise, truth.seed),
                                                                   truth, c.block, directions));
    writeFilesAtomically(files);
    const Scene est_scene = loadScene(dir + "/estimate.yaml");
    EstimationSetup setup = est_scene.estimation->setup;
    setup.joint = study.joint;
    setup.joint_search = setup.joint_search || study.joint_search;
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
        if (i == 0) tallyConstants(*e, truth, t);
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
    if (cmp.force_z_rms) t.force_z2 += *cmp.force_z_rms * *cmp.force_z_rms * cmp.z_compared, t.with_force_z += cmp.z_compared;
    std::fprintf(stderr, "%s seed %2d: shape %.4f mm, force %.2f mN, location %.3f mm\n", c.name.c_str(), seed,
                 cmp.shape_error_mean * 1e3, cmp.force_error_mean * 1e3, cmp.location_error_mean * 1e3);
  }
  return t;
}

double rms(double sum2, int n) { return n > 0 ? std::sqrt(sum2 / n) : 0.0; }

}  // namespace

int main(int argc, char** argv) {
  Study study;
  std::string out = "out/accuracy";
  std::string blocks = std::string(CONTACTROD_SOURCE_DIR) + "/bench/accuracy";
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) study.seeds = std::atoi(argv[++i]);
    else if (a == "--first-seed" && i + 1 < argc) study.first_seed = std::atoi(argv[++i]);
    else if (a == "--sequential") study.joint = false;
    else if (a == "--stiffness-scale" && i + 1 < argc) study.stiffness_scale = std::atof(argv[++i]);
    else if ((a == "-o" || a == "--out") && i + 1 < argc) out = argv[++i];
    else if (a == "--blocks" && i + 1 < argc) blocks = argv[++i];
    else if (a == "--tension-noise" && i + 1 < argc) study.tension_noise = std::atof(argv[++i]);
    else if (a == "--tip-direction-noise" && i + 1 < argc) study.tip_direction_noise = std::atof(argv[++i]);
    else if (a == "--truth-from-priors") study.from_priors = true;
    else if (a == "--joint-search") study.joint_search = true;
    else if (a == "case1" || a == "case2" || a == "exp1") names.push_back(a);
    else {
      std::fprintf(stderr,
                   "usage: accuracy_benchmark [--seeds N] [--first-seed K] [--sequential] [--stiffness-scale K] "
                   "[--tension-noise SIGMA] [--tip-direction-noise RAD] [--truth-from-priors] [--joint-search] "
                   "[--blocks DIR] [-o DIR] "
                   "[case1|case2|exp1 ...]\n");
      return 2;
    }
  }
  if (study.seeds < 1 || study.first_seed < 1 || !(study.stiffness_scale > 0.0) || !(study.tension_noise >= 0.0)) {
    std::fprintf(stderr, "accuracy_benchmark: --seeds and --first-seed must be >= 1, --stiffness-scale > 0, "
                         "--tension-noise >= 0\n");
    return 2;
  }
  if (names.empty()) names = {"case1", "case2", "exp1"};
  const std::string src = CONTACTROD_SOURCE_DIR;
  const std::vector<Case> all = {{"case1", src + "/scenes/case1_point_plane.yaml", blocks + "/case1.estimation.yaml"},
                                 {"case2", src + "/scenes/case2_curved_plane.yaml", blocks + "/case2.estimation.yaml"},
                                 {"exp1", src + "/scenes/exp1_point_loads.yaml", blocks + "/exp1.estimation.yaml"}};
  nlohmann::json truth = {{"tip_noise", 1e-4}, {"tension_noise", study.tension_noise}};
  if (study.tip_direction_noise >= 0.0) truth["tip_direction_noise"] = study.tip_direction_noise;
  if (study.from_priors) {
    truth["from_priors"] = true;
  } else {
    truth["friction"] = 0.05;
    truth["stiffness_scale"] = study.stiffness_scale;
  }
  nlohmann::json doc = {{"format", "contactrod-accuracy"},
                        {"truth", truth},
                        {"seeds", study.seeds},
                        {"first_seed", study.first_seed},
                        {"joint", study.joint},
                        {"joint_search", study.joint_search},
                        {"blocks", blocks},
                        {"scenes", nlohmann::json::array()}};
  std::printf("%-6s %5s %6s %9s %10s %14s %14s %14s %16s %12s %12s\n", "scene", "seeds", "steps", "converged",
              "ill-posed", "shape mean mm", "force mean mN", "force sigma mN", "location mean mm", "time/step s",
              "force z rms");
  try {
    for (const Case& c : all) {
      if (std::find(names.begin(), names.end(), c.name) == names.end()) continue;
      const Tally t = runCase(c, study, out);
      const int runs = std::max(1, t.runs), steps = std::max(1, t.steps);
      const double shape = t.shape / runs, force = t.with_force ? t.force / t.with_force : 0.0,
                   location = t.with_location ? t.location / t.with_location : 0.0,
                   force_sigma = t.with_sigma ? t.force_sigma / t.with_sigma : 0.0;
      char z[32] = "-";  // no contact carries force with a sigma
      if (t.with_force_z > 0) std::snprintf(z, sizeof z, "%.3f", rms(t.force_z2, t.with_force_z));
      std::printf("%-6s %5d %6d %9d %10d %14.4f %14.2f %14.2f %16.4f %12.3f %12s\n", c.name.c_str(), t.runs,
                  t.steps, t.converged, t.ill_posed, shape * 1e3, force * 1e3, force_sigma * 1e3, location * 1e3,
                  t.time / steps, z);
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
                               {"force_z_rms", rms(t.force_z2, t.with_force_z)},
                               {"force_z_count", t.with_force_z},
                               {"friction_z_rms", rms(t.friction_z2, t.with_friction_z)},
                               {"stiffness_scale_z_rms", rms(t.stiffness_z2, t.with_stiffness_z)},
                               {"time_per_step_s", t.time / steps}});
    }
    writeFileAtomically(out + "/accuracy.json", doc.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "accuracy_benchmark: %s\n", e.what());
    return 1;
  }
  return 0;
}
