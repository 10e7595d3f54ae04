// `contactrod simulate`: the forward model of every step of a scene, with its environment's contacts.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "cli_common.hpp"
#include "scene_setup.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/navigation_solver.hpp"

namespace contactrod::cli {
namespace {

struct SimulateArgs {
  std::string scene;
  std::string out;
  double max_step = 0.0;
  bool quiet = false;
  bool no_timing = false;
  bool render = false;
};

std::string tensionsText(const std::vector<double>& t) {
  std::string s;
  for (std::size_t i = 0; i < t.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%s%.3g", i ? "," : "", t[i]);
    s += buf;
  }
  return s.empty() ? "-" : s;
}

void printProgress(std::size_t i, std::size_t n, const StepResult& st) {
  const Solution& sol = st.solution;
  if (sol.converged()) {
    std::string contacts;
    for (const WallContact& c : sol.contacts)
      if (c.magnitude > 0.0) contacts += "  " + c.id + " " + std::to_string(static_cast<int>(std::lround(c.magnitude * 1e3))) + " mN";
    std::fprintf(stderr, "[%3zu/%zu] %-12s T=%s N  converged  %2d it  %7.3f ms  bend %6.1f deg%s\n", i + 1, n,
                 st.label.c_str(), tensionsText(st.loads.tensions).c_str(), sol.iterations, sol.solve_time_s * 1e3,
                 tipBendAngle(sol, st.loads) * 180.0 / M_PI, contacts.c_str());
  } else {
    std::fprintf(stderr, "[%3zu/%zu] %-12s T=%s N  FAILED: %s: %s\n", i + 1, n, st.label.c_str(),
                 tensionsText(st.loads.tensions).c_str(), toString(sol.status), sol.message.c_str());
  }
}

int runSimulate(const SimulateArgs& args) {
  SceneSetup setup;
  if (const int status = setUpScene(args.scene, args.max_step, setup); status != kExitOk) return status;
  const Scene& scene = setup.scene;
  const Robot& robot = *setup.robot;
  NavigationSolver solver(robot, setup.options, setup.wall_list, setup.contact);  // warm-starts each step

  const std::vector<LoadCase> cases = loadCases(scene);
  const bool progress = !args.quiet && ::isatty(STDERR_FILENO);
  std::vector<StepResult> results;
  std::size_t failed = 0;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    StepResult st{scene.steps[i].label, cases[i], solver.step(cases[i]), nullptr};
    if (st.solution.status == SolveStatus::InvalidInput) {
      std::fprintf(stderr, "contactrod: %s: steps[%zu]: %s\n", args.scene.c_str(), i, st.solution.message.c_str());
      return kExitBadInput;
    }
    if (!st.solution.converged()) ++failed;
    if (progress) printProgress(i, cases.size(), st);
    results.push_back(std::move(st));
  }
  const std::string summary = std::to_string(cases.size() - failed) + " of " + std::to_string(cases.size()) +
                              " steps converged";
  const int written = writeRun(args.out, {"simulate", args.scene, !args.no_timing}, setup, results, summary, args.quiet,
                               args.render);
  if (written != kExitOk) return written;
  return failed ? kExitSolveFailed : kExitOk;
}

}  // namespace

Command addSimulateCommand(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* simulate = app.add_subcommand(
      "simulate",
      "Solve the equilibrium of every step of a scene, with the contact forces of its environment\n"
      "(exact complementarity at candidate nodes), warm-starting each step from the previous one, and\n"
      "write OUTDIR/result.json (states, contacts, cable tensions, base reactions, strains) and\n"
      "OUTDIR/shape.csv (centreline of every step).");
  simulate->add_option("scene", args->scene, "Scene file (YAML), e.g. scenes/vsnc.yaml")->required();
  simulate->add_option("-o,--out", args->out, "Output folder (created if missing)")->required()->check(nonEmptyPath());
  simulate
      ->add_option("--max-step", args->max_step,
                   "Integration step of the softest portion, m; stiffer portions take longer steps in\n"
                   "proportion to their bending stiffness (overrides the scene's solver.max_step;\n"
                   "default L/48)")
      ->check(finitePositive());
  simulate->add_flag("-q,--quiet", args->quiet, "No progress lines and no summary");
  simulate->add_flag("--no-timing", args->no_timing,
                     "Write solve times as 0, so that reruns give byte-identical result files");
  simulate->add_flag("--render", args->render,
                     "Also render every step into OUTDIR/render/ (as `contactrod render OUTDIR/result.json\n"
                     "-o OUTDIR/render`: PNGs, plots, glTF and PLY)");
  return {simulate, [args] { return runSimulate(*args); }};
}

}  // namespace contactrod::cli
