// Speed of one 1024x768 frame of the renderer (OSMesa llvmpipe, LP_NUM_THREADS=1: one core), on the last step of
// scenes/vsnc_wall.yaml (notched robot, wall patch, corner marker, one force arrow). Issue 6: <= 200 ms per frame.
#include <benchmark/benchmark.h>

#include "contactrod/render/renderer.hpp"
#include "contactrod/render/result_document.hpp"
#include "contactrod/render/scene_geometry.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/navigation_solver.hpp"

using namespace contactrod;

namespace {

const render::ResultDocument& wallDocument() {
  static const render::ResultDocument doc = [] {
    const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc_wall.yaml");
    const Robot robot = Robot::build(scene.robot);
    const auto walls = makeConstraints(scene.environment);
    std::vector<const WallConstraint*> list;
    for (const auto& w : walls) list.push_back(w.get());
    ForwardOptions options;
    options.tolerance = scene.solver.tolerance;
    ContactOptions contact;
    contact.spacing = scene.solver.contact_spacing;
    NavigationSolver solver(robot, options, list, contact);
    std::vector<StepResult> steps;
    const std::vector<LoadCase> cases = loadCases(scene);
    for (std::size_t i = 0; i < cases.size(); ++i) steps.push_back({scene.steps[i].label, cases[i], solver.step(cases[i])});
    return render::parseResultDocument(resultJson(RunInfo{"simulate", "vsnc_wall.yaml", false}, scene, robot, steps),
                                       "vsnc_wall");
  }();
  return doc;
}

/// Geometry of the frame + GL render + read-back + text + downsampling (no PNG): samples = range(0).
void BM_RenderFrame(benchmark::State& state) {
  const render::ResultDocument& doc = wallDocument();
  const render::SequenceGeometry geo(doc, nullptr);
  render::ViewOptions view;
  view.samples = static_cast<int>(state.range(0));
  const render::Camera cam = render::frameCamera(geo.focusBox(), geo.wallBox(), geo.baseFrame(), view);
  render::Renderer renderer;
  for (auto _ : state) {
    const render::Image img = renderer.render(geo.frame(doc.steps.size() - 1), cam, view);
    benchmark::DoNotOptimize(img.rgb.data());
  }
  state.SetLabel(renderer.rendererName());
}
BENCHMARK(BM_RenderFrame)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->UseRealTime();

/// The whole frame as `contactrod render` makes it with its defaults (2x2 supersampling), PNG encoding included.
void BM_RenderFrameAndPng(benchmark::State& state) {
  const render::ResultDocument& doc = wallDocument();
  const render::SequenceGeometry geo(doc, nullptr);
  render::ViewOptions view;
  const render::Camera cam = render::frameCamera(geo.focusBox(), geo.wallBox(), geo.baseFrame(), view);
  render::Renderer renderer;
  for (auto _ : state) {
    const std::vector<std::uint8_t> png = render::encodePng(renderer.render(geo.frame(doc.steps.size() - 1), cam, view));
    benchmark::DoNotOptimize(png.data());
  }
}
BENCHMARK(BM_RenderFrameAndPng)->Unit(benchmark::kMillisecond)->UseRealTime();

/// The static part, once per sequence: wall patches (marching tetrahedra) and the framing box.
void BM_SequenceGeometry(benchmark::State& state) {
  const render::ResultDocument& doc = wallDocument();
  for (auto _ : state) {
    const render::SequenceGeometry geo(doc, nullptr);
    benchmark::DoNotOptimize(&geo);
  }
}
BENCHMARK(BM_SequenceGeometry)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
