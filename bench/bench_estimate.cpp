// Speed of one estimation step (issue 4 item 6): case 1 at its fifth step, where the corner and the wall
// both push (two contacts), tips measured exactly from the truth of the accuracy benchmark (friction 0.05,
// stiffness scale 0.9), friction (prior 0.15), stiffness scale (prior 1) and tension uncertain.
//   warm: the estimator has estimated the four steps before (warm start, carried posterior);
//   cold: a new estimator meets this step first (contact-free shape, candidate regions, contact solve).
#include <benchmark/benchmark.h>

#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/estimator.hpp"

namespace {

using namespace contactrod;

struct CaseOne {
  Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/case1_point_plane.yaml");
  Robot robot = Robot::build(scene.robot);
  std::vector<std::unique_ptr<WallConstraint>> walls = makeConstraints(scene.environment);
  std::vector<const WallConstraint*> list;
  ContactOptions contact;
  EstimationSetup setup;
  std::vector<StepMeasurement> steps;
  CaseOne() {
    for (const auto& w : walls) list.push_back(w.get());
    contact.spacing = scene.solver.contact_spacing;
    setup.friction = Prior{0.15, 0.1, 0.0, 0.6};
    setup.stiffness_scale = Prior{1.0, 0.1, 0.5, 2.0};
    NavigationSolver truth(robot, {}, list, contact);
    for (const LoadCase& nominal : loadCases(scene)) {
      LoadCase lc = nominal;  // the truth of the accuracy benchmark: friction 0.05, stiffness 10 % low
      lc.friction = 0.05;
      lc.stiffness_scale = 0.9;
      StepMeasurement m;
      m.loads = nominal;
      m.tension_sigma = {0.05};
      m.tip = truth.step(lc).tip().position;
      m.tip_sigma = 1e-4;
      steps.push_back(m);
    }
  }
};

const CaseOne& caseOne() {
  static const CaseOne c;
  return c;
}

constexpr int kStep = 4;

void BM_EstimationStepWarm(benchmark::State& state) {
  const CaseOne& c = caseOne();
  Estimator prepared(c.robot, {}, c.list, c.contact, c.setup);
  for (int i = 0; i < kStep; ++i) prepared.step(c.steps[i], i);
  for (auto _ : state) {
    Estimator e = prepared;
    const StepEstimate est = e.step(c.steps[kStep], kStep);
    benchmark::DoNotOptimize(est.cost);
    state.counters["forward_solves"] = est.forward_solves;
    state.counters["iterations"] = est.iterations;
  }
}
BENCHMARK(BM_EstimationStepWarm)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_EstimationStepCold(benchmark::State& state) {
  const CaseOne& c = caseOne();
  for (auto _ : state) {
    Estimator e(c.robot, {}, c.list, c.contact, c.setup);
    const StepEstimate est = e.step(c.steps[kStep], kStep);
    benchmark::DoNotOptimize(est.cost);
    state.counters["forward_solves"] = est.forward_solves;
    state.counters["iterations"] = est.iterations;
  }
}
BENCHMARK(BM_EstimationStepCold)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
