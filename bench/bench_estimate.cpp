// Speed of one estimation step (issue 4 item 6): case 1 at its last step, where the corner and the wall
// both push (two contacts, as in the step before), tips measured exactly from a truth with friction 0.05
// (the accuracy benchmark's) and every stiffness 5 % high; friction (prior 0.15), stiffness scale (prior 1)
// and tension uncertain. The accuracy benchmark's own truth (10 % soft) rests on the corner alone since the
// corner has its solid (docs/estimation.md), and so does a truth of nominal stiffness.
//   warm: the estimator has estimated the six steps before (warm start, carried posterior);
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
  std::vector<int> truth_contacts;  ///< walls that push in the truth, per step
  CaseOne() {
    for (const auto& w : walls) list.push_back(w.get());
    contact.spacing = scene.solver.contact_spacing;
    setup.friction = Prior{0.15, 0.1, 0.0, 0.6};
    setup.stiffness_scale = Prior{1.0, 0.1, 0.5, 2.0};
    NavigationSolver truth(robot, {}, list, contact);
    for (const LoadCase& nominal : loadCases(scene)) {
      LoadCase lc = nominal;  // the truth: friction 0.05, stiffness 5 % high
      lc.friction = 0.05;
      lc.stiffness_scale = 1.05;
      StepMeasurement m;
      m.loads = nominal;
      m.tension_sigma = {0.05};
      const Solution sol = truth.step(lc);
      m.tip = sol.tip().position;
      int loaded = 0;
      for (const WallContact& wc : sol.contacts) loaded += wc.magnitude > 0.0;
      truth_contacts.push_back(loaded);
      m.tip_sigma = 1e-4;
      steps.push_back(m);
    }
  }
};

const CaseOne& caseOne() {
  static const CaseOne c;
  return c;
}

constexpr int kStep = 6;

void BM_EstimationStepWarm(benchmark::State& state) {
  const CaseOne& c = caseOne();
  if (c.truth_contacts[kStep] != 2) state.SkipWithError("the truth of the benchmarked step has not two contacts");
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
  if (c.truth_contacts[kStep] != 2) state.SkipWithError("the truth of the benchmarked step has not two contacts");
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
