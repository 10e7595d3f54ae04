// Deterministic driver for instruction-count profiling (valgrind --tool=callgrind) and result checks:
// `vsnc_driver N [COLD] [SCENE] [MAX_STEP] [STEP]` solves one step of the scene (default scenes/vsnc.yaml)
// N times: the last, or STEP (counted from 0, at least 1). It is warm-started from the solution of the
// step before (COLD = 1: from nothing; COLD = 2: as `simulate` runs it, a navigation step with its
// predictor after the steps before), with the scene's environment as contacts when it has one. MAX_STEP
// is the integration step in m (0 or none: the scene's, or L/48). STEP 4 of case1_point_plane.yaml is
// BM_CaseOneTwoContacts's step. It prints the tip position of the last solve to 17 digits and its Newton
// iterations.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/navigation_solver.hpp"

using namespace contactrod;

int main(int argc, char** argv) {
  const int n = std::max(1, argc > 1 ? std::atoi(argv[1]) : 20);
  const int mode = argc > 2 ? std::atoi(argv[2]) : 0;  // 0 warm, 1 cold, 2 a navigation step
  const std::string path = argc > 3 ? argv[3] : CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml";
  const Scene scene = loadScene(path);
  const Robot robot = Robot::build(scene.robot);
  std::vector<LoadCase> cases = loadCases(scene);
  const int last = argc > 5 ? std::atoi(argv[5]) : -1;
  if (last >= 1 && last < static_cast<int>(cases.size())) cases.resize(static_cast<std::size_t>(last) + 1);
  const auto walls = makeConstraints(scene.environment);
  std::vector<const WallConstraint*> list;
  for (const auto& w : walls) list.push_back(w.get());
  const ContactSet contacts(robot, list, scene.solver.contact_spacing);
  const ContactSet* with = list.empty() ? nullptr : &contacts;
  ForwardOptions options;
  const double max_step = argc > 4 ? std::atof(argv[4]) : 0.0;
  options.max_step = max_step > 0.0 ? max_step : scene.solver.max_step;
  const ForwardSolver solver(robot, options);
  Solution sol;
  if (mode == 2) {
    ContactOptions contact;
    contact.spacing = scene.solver.contact_spacing;
    NavigationSolver before(robot, options, list, contact);
    for (std::size_t i = 0; i + 1 < cases.size(); ++i) before.step(cases[i]);
    for (int i = 0; i < n; ++i) {
      NavigationSolver step = before;
      sol = step.step(cases.back());
    }
  } else {
    WarmStart previous;
    solver.solve(cases[cases.size() - 2], previous, with);
    for (int i = 0; i < n; ++i) {
      WarmStart warm = mode == 1 ? WarmStart{} : previous;
      sol = solver.solve(cases.back(), warm, with);
    }
  }
  const Vec3 tip = sol.tip().position;
  std::printf("%s %.17g %.17g %.17g iters=%d\n", sol.converged() ? "ok" : "FAIL", tip.x(), tip.y(), tip.z(),
              sol.iterations);
  return sol.converged() ? 0 : 1;
}
