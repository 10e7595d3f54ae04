// `contactrod synth`: ground truth for estimation studies - the forward model of a scene with true values
// of its uncertain quantities, and the matching estimation scene with noisy tips (MODEL.md §8).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli_common.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/synthetic.hpp"
#include "scene_setup.hpp"

namespace contactrod::cli {
namespace {

struct SynthArgs {
  std::string scene;
  std::string out;
  std::vector<std::string> truths;
  std::string estimation;
  double tip_noise = 0.0;
  double tension_noise = 0.0;
  double tip_direction_noise = -1.0;  // < 0: no tip directions
  std::uint64_t seed = 1;
  bool keep_point_loads = false;
  double max_step = 0.0;
  bool quiet = false;
};

/// PARAM=VALUE with PARAM friction or stiffness_scale.
bool parseTruth(const std::string& text, SyntheticTruth& truth) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos) return false;
  const std::string name = text.substr(0, eq), value = text.substr(eq + 1);
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0' || !std::isfinite(v)) return false;
  if (name == "friction" && v >= 0.0) truth.friction = v;
  else if (name == "stiffness_scale" && v > 0.0) truth.stiffness_scale = v;
  else return false;
  return true;
}

/// The true values of --true, the noise and the seed; false (with a message) for a malformed --true.
bool syntheticTruth(const SynthArgs& args, SyntheticTruth& truth) {
  truth.tip_noise = args.tip_noise;
  truth.tension_noise = args.tension_noise;
  if (args.tip_direction_noise >= 0.0) truth.tip_direction_noise = args.tip_direction_noise;
  truth.seed = args.seed;
  truth.keep_point_loads = args.keep_point_loads;
  for (const std::string& t : args.truths)
    if (!parseTruth(t, truth)) {
      std::fprintf(stderr,
                   "contactrod: --true %s: expected friction=VALUE (>= 0) or stiffness_scale=VALUE (> 0)\n",
                   t.c_str());
      return false;
    }
  return true;
}

/// The forward model of every step with the true values into `results`: kExitOk, or the exit status of
/// the first step that does not converge (a truth with a failed step is no truth: nothing is written).
int solveTruth(const SynthArgs& args, const SceneSetup& setup, const SyntheticTruth& truth,
               std::vector<StepResult>& results) {
  const Scene& scene = setup.scene;
  NavigationSolver solver(*setup.robot, setup.options, setup.wall_list, setup.contact);
  const std::vector<LoadCase> cases = trueLoadCases(scene, truth);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    StepResult st{scene.steps[i].label, cases[i], solver.step(cases[i]), nullptr};
    if (!st.solution.converged()) {
      std::fprintf(stderr, "contactrod: %s: steps[%zu]: the true model does not converge: %s: %s\n",
                   args.scene.c_str(), i, toString(st.solution.status), st.solution.message.c_str());
      return st.solution.status == SolveStatus::InvalidInput ? kExitBadInput : kExitSolveFailed;
    }
    results.push_back(std::move(st));
  }
  return kExitOk;
}

int runSynth(const SynthArgs& args) {
  SyntheticTruth truth;
  if (!syntheticTruth(args, truth)) return kExitBadInput;
  SceneSetup setup;
  if (const int status = setUpScene(args.scene, args.max_step, setup, args.estimation); status != kExitOk)
    return status;
  std::vector<StepResult> results;
  if (const int status = solveTruth(args, setup, truth, results); status != kExitOk) return status;
  std::vector<Vec3> tips;
  for (const StepResult& st : results) tips.push_back(st.solution.tip().position);
  const std::vector<Vec3> measured = noisyTips(tips, args.tip_noise, args.seed);
  std::vector<Vec3> directions;  // the true tips' tangents, noised, when asked for
  if (truth.tip_direction_noise) {
    for (const StepResult& st : results) directions.push_back(st.solution.tip().tangent());
    directions = noisyDirections(directions, *truth.tip_direction_noise, args.seed);
  }
  try {
    const std::string yaml = estimationSceneYaml(setup.scene, measured, truth, args.estimation, directions);
    // The truth and the estimation scene as one unit: a failure leaves neither half of the study.
    RunInfo info{"synth", args.scene, false};
    std::vector<std::pair<std::string, std::string>> files =
        resultFiles(args.out + "/truth", info, setup.scene, *setup.robot, results);
    files.emplace_back(args.out + "/estimate.yaml", yaml);
    writeFilesAtomically(files);
  } catch (const SceneError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitBadInput;
  } catch (const ResultWriteError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitInternal;
  }
  if (!args.quiet)
    std::fprintf(stderr, "contactrod: %zu true steps; wrote %s/truth/result.json and %s/estimate.yaml\n",
                 results.size(), args.out.c_str(), args.out.c_str());
  return kExitOk;
}

}  // namespace

Command addSynthCommand(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth",
      "Write a synthetic ground truth for an estimation study: the forward model of every step of\n"
      "SCENE with the true values given by --true (OUTDIR/truth/result.json, in the format simulate\n"
      "writes), and the matching estimation scene OUTDIR/estimate.yaml whose steps carry the true tip\n"
      "plus Gaussian noise of --tip-noise per axis, and its measured tensions with the Gaussian noise of\n"
      "--tension-noise (then also the block's tension_sigma). The estimation block (priors, free loads)\n"
      "is the one of --estimation, else the scene's, else the defaults. When it declares free loads, the\n"
      "steps' point loads are left out of estimate.yaml (the free loads stand for them) unless\n"
      "--keep-point-loads. Then: contactrod estimate OUTDIR/estimate.yaml -o EST; contactrod compare\n"
      "EST/result.json OUTDIR/truth/result.json. Exit status 3, with nothing written, when the true\n"
      "model of a step does not converge (the message names the step).");
  cmd->add_option("scene", args->scene, "Scene file (YAML), e.g. scenes/case1_point_plane.yaml")->required();
  cmd->add_option("-o,--out", args->out, "Output folder (created if missing)")->required()->check(nonEmptyPath());
  cmd->add_option("--true", args->truths,
                  "A true value, PARAM=VALUE with PARAM friction (the friction coefficient of every\n"
                  "cable) or stiffness_scale (every stiffness scaled by VALUE); repeatable");
  cmd->add_option("--estimation", args->estimation,
                  "A YAML file holding an estimation block (docs/scene-format.md) to use instead of the\n"
                  "scene's own");
  // Bounded so that what synth writes estimate reads: noisy tips within the readers' 10 km, and directions
  // whose normalisation does not overflow to zero.
  cmd->add_option("--tip-noise", args->tip_noise,
                  "Sigma of the tip noise per axis, m, at most 1 (default 0: exact tips)")
      ->check(finiteIn(0.0, 1.0));
  cmd->add_option("--tension-noise", args->tension_noise,
                  "Sigma of the noise of each measured tension, N (default 0: the true tensions); when > 0 it\n"
                  "becomes the estimation block's tension_sigma, with 0 the block's own (default 0.05 N) stays")
      ->check(finiteNonNegative());
  cmd->add_option("--tip-direction-noise", args->tip_direction_noise,
                  "Also measure the tip direction (the tip's tangent, as a 5-DOF EM sensor's axis): each step\n"
                  "gets tip_direction with Gaussian noise of this sigma per component, rad (0: exact), and it\n"
                  "becomes the estimation block's tip_direction_sigma (1e-3 rad for exact directions); at most pi")
      ->check(finiteIn(0.0, M_PI));
  cmd->add_option("--seed", args->seed,
                  "Seed of the noise (default 1); the same seed gives the same tips, with or without\n"
                  "tension noise")
      ->check(nonNegativeInteger());
  cmd->add_flag("--keep-point-loads", args->keep_point_loads,
                "Keep the steps' point loads in estimate.yaml as known loads");
  cmd->add_option("--max-step", args->max_step, "Integration step of the softest portion, m (as simulate)")
      ->check(finitePositive());
  cmd->add_flag("-q,--quiet", args->quiet, "No summary line");
  return {cmd, [args] { return runSynth(*args); }};
}

}  // namespace contactrod::cli
