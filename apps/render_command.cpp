// `contactrod render`: off-screen images of every step of a result file, plots and 3-D export (docs/rendering.md).
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <optional>

#include "cli_common.hpp"
#include "contactrod/render/render_run.hpp"

namespace contactrod::cli {
namespace {

struct RenderArgs {
  std::string result;
  std::string out;
  std::string truth;
  std::string measurement;
  render::RunOptions run;
  std::vector<double> eye, target;
  bool no_plots = false, no_export = false, no_labels = false, quiet = false;
};

std::optional<Eigen::Vector3d> vector3(const std::vector<double>& v) {
  if (v.size() != 3) return std::nullopt;
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

int runRender(RenderArgs& args) {
  if (args.eye.empty() != args.target.empty()) {
    std::fprintf(stderr, "contactrod: --eye and --target go together\n");
    return kExitBadInput;
  }
  args.run.view.eye = vector3(args.eye);
  args.run.view.target = vector3(args.target);
  if (args.run.view.eye && (*args.run.view.eye - *args.run.view.target).norm() <= 0.0) {
    std::fprintf(stderr, "contactrod: --eye and --target must differ\n");
    return kExitBadInput;
  }
  args.run.plots = !args.no_plots;
  args.run.exports = !args.no_export;
  args.run.view.labels = !args.no_labels;
  const int samples = args.run.view.samples;
  if (static_cast<long>(args.run.view.width) * samples > 16384 || static_cast<long>(args.run.view.height) * samples > 16384) {
    std::fprintf(stderr, "contactrod: --width/--height times --samples must stay within 16384 pixels\n");
    return kExitBadInput;
  }
  // The documents (and the measurement) are read and checked in full before anything is written.
  std::optional<render::ResultDocument> doc, truth;
  try {
    doc = render::readResultDocument(args.result);
    if (!args.truth.empty()) truth = render::readResultDocument(args.truth);
    if (!args.measurement.empty()) render::attachMeasurement(*doc, args.measurement);
  } catch (const render::ResultFormatError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitBadInput;
  }
  for (std::size_t i : args.run.steps)
    if (i >= doc->steps.size()) {
      std::fprintf(stderr, "contactrod: --step %zu: %s has %zu steps (indices from 0)\n", i, args.result.c_str(),
                   doc->steps.size());
      return kExitBadInput;
    }
  const bool progress = !args.quiet && ::isatty(STDERR_FILENO);
  render::RunReport report;
  try {
    report = render::renderResult(*doc, truth ? &*truth : nullptr, args.run, args.out, [&](std::size_t k, std::size_t n) {
      if (progress) std::fprintf(stderr, "\r[%3zu/%zu] rendered", k + 1, n);
      if (progress && k + 1 == n) std::fprintf(stderr, "\n");
    });
  } catch (const render::RenderError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitInternal;
  }
  for (const std::string& note : report.notes) std::fprintf(stderr, "contactrod: note: %s\n", note.c_str());
  if (!args.quiet)
    std::fprintf(stderr, "contactrod: wrote %zu files to %s (%.0f ms per frame)\n", report.files.size(),
                 args.out.c_str(), report.seconds_per_frame * 1e3);
  return kExitOk;
}

}  // namespace

int renderResultFile(const std::string& result_json, const std::string& out_dir, bool quiet) {
  RenderArgs args;
  args.result = result_json;
  args.out = out_dir;
  args.quiet = quiet;
  return runRender(args);
}

Command addRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Draw every step of a result file off-screen (OSMesa, no display or GPU needed) into\n"
      "DIR/step_NNN.png: the walls and fitted constraints, the robot as a tube with its notches,\n"
      "each contact force as an arrow with its value in mN, the tip, the ground truth when --truth\n"
      "is given, and an experiment's measured centreline points with --measurement. Also\n"
      "DIR/forces.png (force per constraint against step, when the result has walls),\n"
      "DIR/shape_error.png (with --truth), and per step DIR/step_NNN.glb (glTF) and\n"
      "DIR/step_NNN.ply (+ _centreline.ply).\n"
      "The same input gives the same pixels. See docs/rendering.md.");
  cmd->add_option("result", args->result, "Result file (result.json of simulate or estimate), or the folder that holds it")->required();
  cmd->add_option("-o,--out", args->out, "Output folder (created if missing)")->required()->check(nonEmptyPath());
  cmd->add_option("--truth", args->truth, "Ground-truth result file (or its folder): drawn as a green tube, and the shape error plotted");
  cmd->add_option("--measurement", args->measurement,
                  "An experiment's measurement file (format contactrod-measurement, docs/metrics.md): its measured\n"
                  "centreline points drawn as translucent cyan beads on every step");
  cmd->add_option("--width", args->run.view.width,
                  "Image width in pixels, 16 to 8192 (default 1024); width and height times --samples at most 16384")
      ->check(CLI::Range(16, 8192));
  cmd->add_option("--height", args->run.view.height, "Image height in pixels, 16 to 8192 (default 768)")
      ->check(CLI::Range(16, 8192));
  cmd->add_option("--samples", args->run.view.samples,
                  "Anti-aliasing: supersampling factor per axis, 1 (off) to 4 (default 2)")
      ->check(CLI::Range(1, 4));
  cmd->add_option("--step", args->run.steps, "Render only these step indices (from 0; repeatable)")
      ->check(nonNegativeInteger());
  cmd->add_option("--azimuth", args->run.view.azimuth_deg,
                  "View direction about the base z axis, degrees from base -y toward base +x, -360 to 360\n"
                  "(default 35)")
      ->check(finiteIn(-360.0, 360.0));
  cmd->add_option("--elevation", args->run.view.elevation_deg, "View elevation above the base x-y plane, degrees, -90 to 90 (default 20)")
      ->check(finiteIn(-90.0, 90.0));
  // Bounded like the result files' positions (within 10 km of the origin): beyond, the framing
  // overflows and the picture comes out blank with exit 0.
  cmd->add_option("--eye", args->eye,
                  "Camera position x,y,z in m, each within 10 km (with --target; replaces azimuth/elevation)")
      ->expected(3)->delimiter(',')->check(finiteIn(-1e4, 1e4));
  cmd->add_option("--target", args->target, "Point the camera looks at, x,y,z in m, each within 10 km (with --eye)")
      ->expected(3)->delimiter(',')->check(finiteIn(-1e4, 1e4));
  cmd->add_option("--zoom", args->run.view.zoom, "Magnification of the automatic framing, up to 10^6 (default 1)")
      ->check(finitePositive())->check(finiteIn(0.0, 1e6));
  cmd->add_option("--force-scale", args->run.content.force_scale,
                  "Arrow length per force, m/N, up to 1000 (default: the largest force of the run is 35 % of the\n"
                  "robot length)")
      ->check(finitePositive())->check(finiteIn(0.0, 1e3));
  cmd->add_flag("--no-plots", args->no_plots, "Do not write forces.png and shape_error.png");
  cmd->add_flag("--no-export", args->no_export, "Do not write the glTF and PLY files");
  cmd->add_flag("--no-labels", args->no_labels, "No title, force values, legend or scale bar in the images");
  cmd->add_flag("-q,--quiet", args->quiet, "No progress and no summary line");
  return {cmd, [args] { return runRender(*args); }};
}

}  // namespace contactrod::cli
