#include "scene_setup.hpp"

#include <cstdio>

#include "cli_common.hpp"

namespace contactrod::cli {

int setUpScene(const std::string& path, double max_step, SceneSetup& out, const std::string& estimation_block) {
  try {
    out.scene = estimation_block.empty() ? loadScene(path) : loadSceneWithEstimation(path, estimation_block);
  } catch (const SceneError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitBadInput;
  }
  try {
    out.robot.emplace(Robot::build(out.scene.robot));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "contactrod: %s: robot: %s\n", path.c_str(), e.what());
    return kExitBadInput;
  }
  out.options.max_step = max_step > 0.0 ? max_step : out.scene.solver.max_step;
  if (out.options.max_step > 0.0 && out.options.max_step < out.robot->length() * 1e-6) {
    std::fprintf(stderr, "contactrod: max_step %g m is below L/1e6 for a %g m robot\n", out.options.max_step,
                 out.robot->length());
    return kExitBadInput;
  }
  out.options.tolerance = out.scene.solver.tolerance;
  // The scene loader has validated every wall already.
  out.walls = makeConstraints(out.scene.environment);
  out.wall_list.clear();
  for (const auto& w : out.walls) out.wall_list.push_back(w.get());
  out.contact.spacing = out.scene.solver.contact_spacing;
  return kExitOk;
}

int writeRun(const std::string& out, const RunInfo& info, const SceneSetup& setup, const std::vector<StepResult>& steps,
             const std::string& summary, bool quiet, bool render) {
  try {
    writeResultFiles(out, info, setup.scene, *setup.robot, steps);
  } catch (const ResultWriteError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitInternal;
  }
  if (!quiet)
    std::fprintf(stderr, "contactrod: %s; wrote %s/result.json and %s/shape.csv\n", summary.c_str(), out.c_str(),
                 out.c_str());
  // Images, plots and export of the files just written (docs/rendering.md).
  return render ? renderResultFile(out + "/result.json", out + "/render", quiet) : kExitOk;
}

}  // namespace contactrod::cli
