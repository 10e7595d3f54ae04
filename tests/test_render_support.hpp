#pragma once
// What the renderer's tests (tests/test_render.cpp) and benchmark (bench/bench_render.cpp) share: the result
// document of a scene, solved in-process the way `contactrod simulate` solves it.
#include <string>
#include <vector>

#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/navigation_solver.hpp"

namespace contactrod::test {

/// result.json text of the scene file at `path` (relative to the source tree, e.g. "scenes/vsnc_wall.yaml"),
/// without timing (the same text every time).
inline std::string solveSceneResult(const std::string& path) {
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/" + path);
  const Robot robot = Robot::build(scene.robot);
  const auto walls = makeConstraints(scene.environment);
  std::vector<const WallConstraint*> list;
  for (const auto& w : walls) list.push_back(w.get());
  ForwardOptions options;
  options.max_step = scene.solver.max_step;
  options.tolerance = scene.solver.tolerance;
  ContactOptions contact;
  contact.spacing = scene.solver.contact_spacing;
  NavigationSolver solver(robot, options, list, contact);  // warm-starts each step from the last, like simulate
  std::vector<StepResult> steps;
  const std::vector<LoadCase> cases = loadCases(scene);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    StepResult step;  // by member: the fields a simulate step does not use keep their defaults
    step.label = scene.steps[i].label;
    step.loads = cases[i];
    step.solution = solver.step(cases[i]);
    steps.push_back(std::move(step));
  }
  return resultJson(RunInfo{"simulate", path, false}, scene, robot, steps);
}

}  // namespace contactrod::test
