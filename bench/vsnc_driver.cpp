// Deterministic driver for instruction-count profiling (valgrind --tool=callgrind) and result checks:
// `vsnc_driver N` solves the vsnc scene's last step warm-started from the previous one N times (plus
// one cold solve when N < 0 is not given) and prints the tip position of the last step to 17 digits.
#include <cstdio>
#include <cstdlib>

#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/forward_solver.hpp"

using namespace contactrod;

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 20;
  const bool cold = argc > 2 && std::atoi(argv[2]) != 0;
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  const std::vector<LoadCase> cases = loadCases(scene);
  const ForwardSolver solver(robot);
  WarmStart previous;
  const Solution before = solver.solve(cases[cases.size() - 2], previous);
  Solution sol = solver.solve(cases.back());
  for (int i = 0; i < n; ++i) {
    if (cold) {
      sol = solver.solve(cases.back());
    } else {
      WarmStart warm = previous;
      sol = solver.solve(cases.back(), warm);
    }
  }
  const Vec3 tip = sol.tip().position;
  std::printf("%s %.17g %.17g %.17g iters=%d\n", sol.converged() ? "ok" : "FAIL", tip.x(), tip.y(), tip.z(),
              sol.iterations);
  // Also every step of the sequence, warm-started, as the app runs it.
  WarmStart w;
  double maxp[3] = {0, 0, 0};
  for (const LoadCase& lc : cases) {
    const Solution s = solver.solve(lc, w);
    if (!s.converged()) std::printf("FAIL step\n");
    for (int i = 0; i < 3; ++i) maxp[i] = s.tip().position[i];
  }
  std::printf("seq-last %.17g %.17g %.17g\n", maxp[0], maxp[1], maxp[2]);
  (void)before;
  return 0;
}
