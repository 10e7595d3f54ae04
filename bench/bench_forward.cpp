// Free-space forward solves (issue 2 targets on one core: vsnc warm <= 50 us, cold <= 1 ms).
#include <benchmark/benchmark.h>

#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/forward_solver.hpp"
#include "contactrod/solver/navigation_solver.hpp"

namespace {

using namespace contactrod;

const Scene& vsncScene() {
  static const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  return scene;
}

const Robot& vsncRobot() {
  static const Robot robot = Robot::build(vsncScene().robot);
  return robot;
}

/// The scene's last (highest-tension) step, and the one before it for warm starts.
LoadCase vsncStep(int from_end) {
  const std::vector<LoadCase> cases = loadCases(vsncScene());
  return cases[cases.size() - 1 - from_end];
}

void BM_VsncCold(benchmark::State& state) {
  const ForwardSolver solver(vsncRobot());
  const LoadCase lc = vsncStep(0);
  for (auto _ : state) {
    Solution sol = solver.solve(lc);
    if (!sol.converged()) state.SkipWithError("did not converge");
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK(BM_VsncCold)->Unit(benchmark::kMicrosecond);

void BM_VsncWarm(benchmark::State& state) {
  // One step of the scene's sequence: from the converged previous tension to the next one.
  const ForwardSolver solver(vsncRobot());
  WarmStart previous;
  solver.solve(vsncStep(1), previous);
  const LoadCase lc = vsncStep(0);
  for (auto _ : state) {
    WarmStart warm = previous;
    Solution sol = solver.solve(lc, warm);
    if (!sol.converged()) state.SkipWithError("did not converge");
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK(BM_VsncWarm)->Unit(benchmark::kMicrosecond);

/// A 0.4 m solid NiTi rod (2 mm) with one tendon on spacer disks at 10 mm offset every 20 mm and a
/// lateral tip force.
Robot tendonRod() {
  RobotDescription d;
  d.material.kind = MaterialDescription::Kind::Linear;
  d.material.youngs_modulus = 60e9;
  SectionDescription s;
  s.kind = SectionDescription::Kind::Tube;
  s.length = 0.4;
  s.outer_diameter = 2e-3;
  s.inner_diameter = 0.0;
  d.sections = {s};
  CableDescription c;
  c.offset = Eigen::Vector2d(10e-3, 0.0);
  c.routing = CableRouting::GuideSpacing;
  c.guide_spacing = 0.02;
  c.friction = 0.1;
  d.cables = {c};
  return Robot::build(d);
}

LoadCase tendonLoads(double T) {
  LoadCase lc;
  lc.tensions = {T};
  lc.tip_force = Vec3(0.0, 0.05, -0.1);
  return lc;
}

void BM_TendonRodCold(benchmark::State& state) {
  const Robot robot = tendonRod();
  const ForwardSolver solver(robot);
  for (auto _ : state) {
    Solution sol = solver.solve(tendonLoads(2.0));
    if (!sol.converged()) state.SkipWithError("did not converge");
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK(BM_TendonRodCold)->Unit(benchmark::kMicrosecond);

void BM_TendonRodWarm(benchmark::State& state) {
  const Robot robot = tendonRod();
  const ForwardSolver solver(robot);
  WarmStart previous;
  solver.solve(tendonLoads(1.9), previous);
  for (auto _ : state) {
    WarmStart warm = previous;
    Solution sol = solver.solve(tendonLoads(2.0), warm);
    if (!sol.converged()) state.SkipWithError("did not converge");
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK(BM_TendonRodWarm)->Unit(benchmark::kMicrosecond);

/// scenes/vsnc_wall.yaml: the vsnc robot against a flat wall (one wall active, a corner out of reach).
struct VsncWall {
  Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc_wall.yaml");
  Robot robot = Robot::build(scene.robot);
  std::vector<std::unique_ptr<WallConstraint>> walls = makeConstraints(scene.environment);
  std::vector<LoadCase> cases = loadCases(scene);
  std::vector<const WallConstraint*> list() const {
    std::vector<const WallConstraint*> out;
    for (const auto& w : walls) out.push_back(w.get());
    return out;
  }
};
const VsncWall& vsncWall() {
  static const VsncWall scene;
  return scene;
}

void BM_VsncWallContact(benchmark::State& state, bool warm_start) {
  const VsncWall& wall = vsncWall();
  const Robot& robot = wall.robot;
  const std::vector<const WallConstraint*> list = wall.list();
  const std::vector<LoadCase>& cases = wall.cases;
  const ForwardSolver solver(robot);
  const ContactSet contacts(robot, list);
  WarmStart previous;
  solver.solve(cases[cases.size() - 2], previous, &contacts);
  for (auto _ : state) {
    WarmStart warm = warm_start ? previous : WarmStart{};
    Solution sol = solver.solve(cases.back(), warm, &contacts);
    if (!sol.converged()) state.SkipWithError("did not converge");
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK_CAPTURE(BM_VsncWallContact, cold, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_VsncWallContact, warm, true)->Unit(benchmark::kMillisecond);

/// Issue 3's case: two active constraints. Case 1's fifth step (scenes/case1_point_plane.yaml), where the
/// corner and the wall both push (about 133 and 161 mN), cold (contact-free shape first, the paper's
/// procedure), warm-started from the fourth step's solution, or from the equilibrium 10 um of insertion
/// before the step (0.24 mm, reached from the fourth): a real-time loop's increment (10 mm/s at 1 kHz),
/// where the fourth step is a whole scene step (0.1 mm) away. `tracking` is not the benchmark.
enum class Start { Cold, Warm, Tracking };
void BM_CaseOneTwoContacts(benchmark::State& state, Start start) {
  static const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/case1_point_plane.yaml");
  static const Robot robot = Robot::build(scene.robot);
  static const std::vector<std::unique_ptr<WallConstraint>> walls = makeConstraints(scene.environment);
  std::vector<const WallConstraint*> list;
  for (const auto& w : walls) list.push_back(w.get());
  const std::vector<LoadCase> cases = loadCases(scene);
  const ForwardSolver solver(robot);
  const ContactSet contacts(robot, list, scene.solver.contact_spacing);
  WarmStart previous;
  for (int i = 0; i < 4; ++i) solver.solve(cases[static_cast<std::size_t>(i)], previous, &contacts);
  if (start == Start::Tracking) {
    LoadCase near = cases[4];
    near.base_position = cases[3].base_position + 0.9 * (cases[4].base_position - cases[3].base_position);
    if (!solver.solve(near, previous, &contacts).converged()) state.SkipWithError("the start did not converge");
  }
  int active = 0;
  for (auto _ : state) {
    WarmStart warm = start == Start::Cold ? WarmStart{} : previous;
    Solution sol = solver.solve(cases[4], warm, &contacts);
    if (!sol.converged()) state.SkipWithError("did not converge");
    active = 0;
    for (const WallContact& c : sol.contacts) active += c.magnitude > 0.0;
    benchmark::DoNotOptimize(sol);
  }
  state.counters["active_constraints"] = active;
}
BENCHMARK_CAPTURE(BM_CaseOneTwoContacts, cold, Start::Cold)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_CaseOneTwoContacts, warm, Start::Warm)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_CaseOneTwoContacts, tracking, Start::Tracking)->Unit(benchmark::kMillisecond);

// One navigation step as simulate runs it (contact-free shape, candidate nodes, predictor, contact solve),
// the last of the vsnc_wall ramp after the others.
void BM_VsncWallNavigationStep(benchmark::State& state) {
  const VsncWall& wall = vsncWall();
  const Robot& robot = wall.robot;
  const std::vector<const WallConstraint*> list = wall.list();
  const std::vector<LoadCase>& cases = wall.cases;
  NavigationSolver before(robot, ForwardOptions{}, list);
  for (std::size_t i = 0; i + 1 < cases.size(); ++i) before.step(cases[i]);
  for (auto _ : state) {
    state.PauseTiming();  // a copy of the prepared sequence per iteration: the harness, not the step
    NavigationSolver solver = before;
    state.ResumeTiming();
    Solution sol = solver.step(cases.back());
    if (!sol.converged()) state.SkipWithError("did not converge");
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK(BM_VsncWallNavigationStep)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
