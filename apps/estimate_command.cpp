// `contactrod estimate`: the shape and the contact forces of every step from its measured tip position
// (MODEL.md §8), with 1-sigma uncertainties and an honest status per step.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/solver/estimator.hpp"
#include "scene_setup.hpp"

namespace contactrod::cli {
namespace {

struct EstimateArgs {
  std::string scene;
  std::string out;
  double max_step = 0.0;
  bool quiet = false;
  bool no_timing = false;
  bool render = false;
  bool joint = false;
};

std::string withSigma(double value, const std::optional<double>& sigma, double unit, const char* format) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value * unit);
  std::string s = buf;
  if (sigma) {
    std::snprintf(buf, sizeof buf, format, *sigma * unit);
    s += std::string("+-") + buf;
  }
  return s;
}

void printProgress(std::size_t i, std::size_t n, const std::string& label, const StepEstimate& e) {
  std::string forces;
  for (std::size_t w = 0; w < e.solution.contacts.size(); ++w) {
    const WallContact& c = e.solution.contacts[w];
    if (c.magnitude <= 0.0) continue;
    const std::optional<double> sd = w < e.contact_uncertainty.size() ? e.contact_uncertainty[w].magnitude_sigma
                                                                      : std::nullopt;
    forces += "  " + c.id + " " + withSigma(c.magnitude, sd, 1e3, "%.0f") + " mN";
  }
  for (const FreeLoadEstimate& f : e.free_loads)
    forces += "  " + f.id + " " + withSigma(f.magnitude, f.magnitude_sigma, 1e3, "%.0f") + " mN at " +
              withSigma(f.location, f.location_sigma, 1e3, "%.2f") + " mm";
  std::fprintf(stderr, "[%3zu/%zu] %-12s %-13s %2d it %8.2f ms  tip residual %.3f mm (%.1f sigma)%s\n", i + 1, n,
               label.c_str(), toString(e.status), e.iterations, e.time_s * 1e3, e.tip_residual.norm() * 1e3,
               e.tip_residual.norm() / e.tip_sigma, forces.c_str());
  if (e.status != EstimateStatus::Converged && !e.message.empty()) std::fprintf(stderr, "          %s\n", e.message.c_str());
}

// The joint problem may have more than one minimum (docs/estimation.md, accuracy): when its starts end
// apart, the user is told where each went, and which one the steps report. Apart means that a usable start
// ended more than a tenth of a constant's sigma (the kept solution's) from the kept one (without a sigma, by
// more than 1e-6 relative): starts that end nearer than that lie in the same minimum as far as the data can
// tell, as on a kink of the tip map, where the solves stop wherever their chi^2 stalls (ChiSquareStall).
void reportJointStarts(const std::vector<Estimator::JointStart>& starts) {
  if (!starts.empty() && std::none_of(starts.begin(), starts.end(), [](const auto& s) { return s.usable; })) {
    std::fprintf(stderr, "contactrod: the joint problem failed from each of its %zu starts (its model fails there): "
                         "the steps report their sequential estimates\n", starts.size());
    return;
  }
  if (starts.size() < 2) return;
  const auto kept = std::find_if(starts.begin(), starts.end(), [](const auto& s) { return s.kept; });
  const Estimator::JointStart& ref = kept != starts.end() ? *kept : starts[0];
  bool apart = false;
  for (const Estimator::JointStart& s : starts) {
    if (!s.usable) continue;
    for (std::size_t k = 0; k < s.end.size() && k < ref.end.size(); ++k) {
      const double resolved = k < ref.sigma.size() ? 0.1 * ref.sigma[k] : 1e-6 * std::max(1.0, std::abs(ref.end[k]));
      apart = apart || std::abs(s.end[k] - ref.end[k]) > resolved;
    }
  }
  if (!apart) return;
  std::string text = "contactrod: the joint problem has more than one minimum:";
  for (const Estimator::JointStart& s : starts) {
    text += std::string(s.kept ? " [reported]" : "") + " from the " + s.from + ",";
    for (std::size_t k = 0; k < s.end.size(); ++k) text += " " + s.names[k] + " " + std::to_string(s.end[k]);
    text += " (chi^2/2 " + (s.usable ? std::to_string(s.cost) : std::string("not usable")) + ");";
  }
  text.back() = '\n';
  std::fputs(text.c_str(), stderr);
}

int runEstimate(const EstimateArgs& args) {
  SceneSetup setup;
  if (const int status = setUpScene(args.scene, args.max_step, setup); status != kExitOk) return status;
  std::vector<StepMeasurement> measurements;
  try {
    measurements = loadMeasurements(setup.scene);
  } catch (const SceneError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitBadInput;
  }
  const Scene& scene = setup.scene;
  EstimationSetup estimation = scene.estimation->setup;
  if (args.joint) estimation.joint = true;
  Estimator estimator(*setup.robot, setup.options, setup.wall_list, setup.contact, estimation);
  const bool progress = !args.quiet && ::isatty(STDERR_FILENO);
  std::vector<StepEstimate> estimates;
  if (estimation.joint) {
    if (progress) std::fprintf(stderr, "contactrod: %zu steps, sequential pass then the joint estimate\n", measurements.size());
    // On a terminal: each sequential step as it is done, then each start of the joint problem on a line of
    // its own and its iterations on a short line that they overwrite (a joint estimate can take a minute).
    // The lowest chi^2/2 so far is shown: the cost at an iterate can rise, where a step's contacts change
    // branch, and Ceres keeps the best point.
    bool line_open = false;
    std::string start;
    double best = 0.0;
    auto report = [&](const Estimator::Progress& p) {
      if (p.step >= 0) {
        std::fprintf(stderr, "contactrod: sequential pass [%d/%zu] %s: %s\n", p.step + 1, measurements.size(),
                     scene.steps[static_cast<std::size_t>(p.step)].label.c_str(), toString(p.estimate->status));
        return;
      }
      if (p.joint_start != start || !line_open) {
        if (line_open) std::fputc('\n', stderr);
        std::fprintf(stderr, "contactrod: joint estimate from the %s\n", p.joint_start.c_str());
        start = p.joint_start;
        best = p.cost;
      }
      best = std::min(best, p.cost);
      std::fprintf(stderr, "\r  iteration %d, lowest chi^2/2 %.6g\033[K", p.iteration, best);
      line_open = true;
    };
    estimates = progress ? estimator.sequence(measurements, report) : estimator.sequence(measurements);
    if (line_open) std::fputc('\n', stderr);
    if (!args.quiet) reportJointStarts(estimator.jointStarts());
  } else {
    for (std::size_t i = 0; i < measurements.size(); ++i) {
      estimates.push_back(estimator.step(measurements[i], static_cast<int>(i)));
      if (progress) printProgress(i, measurements.size(), scene.steps[i].label, estimates.back());
    }
  }
  std::vector<StepResult> results;
  std::size_t failed = 0, doubtful = 0;
  for (std::size_t i = 0; i < estimates.size(); ++i) {
    auto est = std::make_shared<StepEstimate>(std::move(estimates[i]));
    if (est->solution.status == SolveStatus::InvalidInput) {
      std::fprintf(stderr, "contactrod: %s: steps[%zu]: %s\n", args.scene.c_str(), i, est->solution.message.c_str());
      return kExitBadInput;
    }
    if (est->status == EstimateStatus::Failed || est->status == EstimateStatus::NotConverged) ++failed;
    if (est->status == EstimateStatus::IllPosed || est->status == EstimateStatus::Inconsistent) ++doubtful;
    if (progress && estimation.joint) printProgress(i, estimates.size(), scene.steps[i].label, *est);
    StepResult st{scene.steps[i].label, est->loads, est->solution, est};
    results.push_back(std::move(st));
  }
  const std::string summary = std::to_string(estimates.size() - failed) + " of " + std::to_string(estimates.size()) +
                              " steps estimated (" + std::to_string(doubtful) + " ill-posed or inconsistent, " +
                              std::to_string(failed) + " not converged or failed)";
  const RunInfo info{"estimate", args.scene, !args.no_timing, estimation.joint ? estimator.jointStarts()
                                                                                  : std::vector<Estimator::JointStart>{}};
  const int written = writeRun(args.out, info, setup, results, summary, args.quiet,
                               args.render);
  if (written != kExitOk) return written;
  return failed ? kExitSolveFailed : kExitOk;
}

}  // namespace

Command addEstimateCommand(CLI::App& app) {
  auto args = std::make_shared<EstimateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "estimate",
      "Estimate the shape and the contact forces of every step from its measured tip position, and its\n"
      "tip direction where a step gives one (tip_direction: a 5-DOF sensor's axis)\n"
      "(docs/estimation.md): a weighted least-squares fit of the uncertain quantities of the scene's\n"
      "`estimation` block (by default the friction coefficient, a stiffness scale and the cable\n"
      "tension, plus any free point loads) to the tip, with the contact equilibrium solved exactly\n"
      "for every trial. Each step reports its estimate with 1-sigma, the tip residual, the\n"
      "observability and a status: converged, ill_posed (the measurements and priors cannot\n"
      "determine some quantity), inconsistent (the fit converged with the tip out of the model's\n"
      "reach, or reached only with a tension, friction or stiffness more than 5 sigma from its\n"
      "measurement or prior), not_converged (a tip the fit cannot approach within max_iterations)\n"
      "or failed. Writes OUTDIR/result.json and OUTDIR/shape.csv (docs/result-format.md).\n"
      "Exit status 3 when a step failed or did not converge; ill-posed and inconsistent steps are\n"
      "results (exit 0) and are counted in the summary line.");
  cmd->add_option("scene", args->scene, "Estimation scene (YAML) with measured tips, e.g. one written by synth")
      ->required();
  cmd->add_option("-o,--out", args->out, "Output folder (created if missing)")->required()->check(nonEmptyPath());
  cmd->add_option("--max-step", args->max_step, "Integration step of the softest portion, m (as simulate)")
      ->check(finitePositive());
  cmd->add_flag("--joint", args->joint,
                "Estimate the sequence constants (friction, stiffness scale) from all steps together after\n"
                "the sequential pass (as estimation.joint: true), solved from the sequential estimates and from\n"
                "the priors' means (with estimation.joint_search also from one sigma either side of the better\n"
                "along the direction the tips leave open); the lowest cost is kept, and all are printed when\n"
                "they differ. The steps are then reported at the end");
  cmd->add_flag("-q,--quiet", args->quiet,
                "No progress lines, no summary, and no report of a joint problem's several minima or of its\n"
                "failed starts (they are in result.json, `joint`)");
  cmd->add_flag("--no-timing", args->no_timing, "Write solve times as 0 (byte-identical reruns)");
  cmd->add_flag("--render", args->render, "Also render every step into OUTDIR/render/ (as contactrod render)");
  return {cmd, [args] { return runEstimate(*args); }};
}

}  // namespace contactrod::cli
