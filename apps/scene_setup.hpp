// What every solving subcommand does first: read the scene, build the robot and its walls, and take the
// numerical settings from the scene (or the command line). Errors are printed as FILE:LINE:COL: FIELD:
// MESSAGE and returned as an exit code.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/scenes/synthetic.hpp"
#include "contactrod/solver/navigation_solver.hpp"

namespace contactrod::cli {

struct SceneSetup {
  Scene scene;
  std::optional<Robot> robot;
  std::vector<std::unique_ptr<WallConstraint>> walls;
  std::vector<const WallConstraint*> wall_list;
  ForwardOptions options;
  ContactOptions contact;
};

/// Loads `path` into `out`; `max_step` > 0 overrides the scene's solver.max_step. Returns kExitOk or the
/// exit code of the error it printed.
/// With `estimation_block`, the scene's own estimation block is replaced by that file's
/// (loadSceneWithEstimation: synth --estimation).
int setUpScene(const std::string& path, double max_step, SceneSetup& out, const std::string& estimation_block = "");

/// Writes OUTDIR/result.json and OUTDIR/shape.csv, prints `summary` (unless quiet) and, with `render`, renders
/// them into OUTDIR/render. Returns kExitOk or the exit code of the error it printed.
int writeRun(const std::string& out, const RunInfo& info, const SceneSetup& setup, const std::vector<StepResult>& steps,
             const std::string& summary, bool quiet, bool render);

}  // namespace contactrod::cli
