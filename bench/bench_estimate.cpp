// Speed of one estimation step (issue 4 item 6): case 1 at its last step, where the corner and the wall
// both push (two contacts, as in the step before), tips measured exactly from a truth with friction 0.05
// (the accuracy benchmark's) and every stiffness 5 % high; friction (prior 0.15), stiffness scale (prior 1)
// and tension uncertain. The accuracy benchmark's own truth (10 % soft) rests on the corner alone since the
// corner has its solid (docs/estimation.md), and so does a truth of nominal stiffness.
//   warm: the estimator has estimated the six steps before (warm start, carried posterior);
//   cold: a new estimator meets this step first (contact-free shape, candidate regions, contact solve).
#include <benchmark/benchmark.h>

#include "case_one.hpp"

namespace {

using namespace contactrod;
using bench::CaseOne;
using bench::caseOne;
using bench::kStep;

void BM_EstimationStepWarm(benchmark::State& state) {
  const CaseOne& c = caseOne();
  if (c.truth_contacts[kStep] != 2) state.SkipWithError("the truth of the benchmarked step has not two contacts");
  Estimator prepared(c.robot, {}, c.list, c.contact, c.setup);
  for (int i = 0; i < kStep; ++i) prepared.step(c.steps[i], i);
  for (auto _ : state) {
    state.PauseTiming();  // a copy of the prepared estimator per iteration: the harness, not the step
    Estimator e = prepared;
    state.ResumeTiming();
    const StepEstimate est = e.step(c.steps[kStep], kStep);
    benchmark::DoNotOptimize(est.cost);
    state.counters["forward_solves"] = est.forward_solves;
    state.counters["iterations"] = est.iterations;
  }
}
BENCHMARK(BM_EstimationStepWarm)->Unit(benchmark::kMillisecond)->Iterations(3);

// The same warm step with every step's tip direction measured too (0.005 rad, about a 5-DOF EM sensor's):
// six residuals per step, and no first-order end of the model at the initial guess.
void BM_EstimationStepWarmWithDirection(benchmark::State& state) {
  const CaseOne& c = caseOne();
  if (c.truth_contacts[kStep] != 2) state.SkipWithError("the truth of the benchmarked step has not two contacts");
  std::vector<StepMeasurement> steps = c.steps;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    steps[i].tip_direction = c.truth_tangents[i];
    steps[i].tip_direction_sigma = 0.005;
  }
  Estimator prepared(c.robot, {}, c.list, c.contact, c.setup);
  for (int i = 0; i < kStep; ++i) prepared.step(steps[i], i);
  for (auto _ : state) {
    state.PauseTiming();
    Estimator e = prepared;
    state.ResumeTiming();
    const StepEstimate est = e.step(steps[kStep], kStep);
    if (est.status != EstimateStatus::Converged) state.SkipWithError("the step did not converge");
    benchmark::DoNotOptimize(est.cost);
    state.counters["forward_solves"] = est.forward_solves;
    state.counters["iterations"] = est.iterations;
  }
}
BENCHMARK(BM_EstimationStepWarmWithDirection)->Unit(benchmark::kMillisecond)->Iterations(3);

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

// A whole estimate as `contactrod estimate` runs it: the seven steps of case 1 from tips with noise of
// 0.1 mm (the accuracy benchmark's seed 1 at its truth, friction 0.05 and every stiffness 10 % low, kept in
// tests/data), sequential (argument 0) or joint (1). Where the single steps take most of their time: the
// first two (a cold start, and a minimum on a kink of the tip map), and the joint problem's start from the
// priors' means (docs/estimation.md, Speed).
void BM_EstimateSequence(benchmark::State& state) {
  static const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/tests/data/case1_seed1.estimate.yaml");
  static const Robot robot = Robot::build(scene.robot);
  static const std::vector<std::unique_ptr<WallConstraint>> walls = makeConstraints(scene.environment);
  std::vector<const WallConstraint*> list;
  for (const auto& w : walls) list.push_back(w.get());
  ContactOptions contact;
  contact.spacing = scene.solver.contact_spacing;
  EstimationSetup setup = scene.estimation->setup;
  setup.joint = state.range(0) != 0;
  const std::vector<StepMeasurement> steps = loadMeasurements(scene);
  for (auto _ : state) {
    Estimator e(robot, {}, list, contact, setup);
    const std::vector<StepEstimate> estimates = e.sequence(steps);
    int iterations = 0, solves = 0, converged = 0;
    for (const StepEstimate& est : estimates) {
      iterations += est.iterations;
      solves += est.forward_solves;
      converged += est.status == EstimateStatus::Converged;
    }
    if (converged != static_cast<int>(steps.size())) state.SkipWithError("a step did not converge");
    // The sequential steps' own counts; a joint estimate's steps report the joint solve's iterations each
    // and their sequential forward solves, which sum to nothing meaningful.
    if (!setup.joint) {
      state.counters["iterations"] = iterations;
      state.counters["forward_solves"] = solves;
    }
  }
}
BENCHMARK(BM_EstimateSequence)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
