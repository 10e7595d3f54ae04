// Speed of one 1024x768 frame of the renderer (OSMesa llvmpipe, LP_NUM_THREADS=1: one core), on the last step of
// scenes/vsnc_wall.yaml (notched robot, wall patch, corner marker, one force arrow) and of
// meshes/scenes/carotid_navigation.yaml (the same robot in the semi-transparent carotid mesh; solving that scene
// for the set-up takes about 2-3 s). Issue 6: <= 200 ms per frame.
#include <benchmark/benchmark.h>

#include "contactrod/render/renderer.hpp"
#include "contactrod/render/result_document.hpp"
#include "contactrod/render/scene_geometry.hpp"
#include "../tests/test_render_support.hpp"

using namespace contactrod;

namespace {

const render::ResultDocument& wallDocument() {
  static const render::ResultDocument doc =
      render::parseResultDocument(test::solveSceneResult("scenes/vsnc_wall.yaml"), "vsnc_wall");
  return doc;
}

const std::string& carotidText() {
  static const std::string text = test::solveSceneResult("meshes/scenes/carotid_navigation.yaml");
  return text;
}

const render::ResultDocument& carotidDocument() {
  static const render::ResultDocument doc = render::parseResultDocument(carotidText(), "carotid_navigation");
  return doc;
}

/// range(1) of the frame benchmarks: 0 = vsnc_wall, 1 = carotid.
const render::ResultDocument& documentOf(const benchmark::State& state) {
  return state.range(1) == 0 ? wallDocument() : carotidDocument();
}

/// Geometry of the frame + GL render + read-back + text + downsampling (no PNG): samples = range(0).
void BM_RenderFrame(benchmark::State& state) {
  const render::ResultDocument& doc = documentOf(state);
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
BENCHMARK(BM_RenderFrame)->ArgsProduct({{1, 2, 3}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

/// The whole frame as `contactrod render` makes it with its defaults (2x2 supersampling), PNG encoding included.
void BM_RenderFrameAndPng(benchmark::State& state) {
  const render::ResultDocument& doc = documentOf(state);
  const render::SequenceGeometry geo(doc, nullptr);
  render::ViewOptions view;
  const render::Camera cam = render::frameCamera(geo.focusBox(), geo.wallBox(), geo.baseFrame(), view);
  render::Renderer renderer;
  for (auto _ : state) {
    const std::vector<std::uint8_t> png = render::encodePng(renderer.render(geo.frame(doc.steps.size() - 1), cam, view));
    benchmark::DoNotOptimize(png.data());
  }
}
BENCHMARK(BM_RenderFrameAndPng)->Args({2, 0})->Args({2, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

/// The static part, once per sequence: wall patches (marching tetrahedra), the carotid cut to the wall box,
/// and the framing box.
void BM_SequenceGeometry(benchmark::State& state) {
  const render::ResultDocument& doc = documentOf(state);
  for (auto _ : state) {
    const render::SequenceGeometry geo(doc, nullptr);
    benchmark::DoNotOptimize(&geo);
  }
}
BENCHMARK(BM_SequenceGeometry)->Args({0, 0})->Args({0, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

/// Reading the carotid result: the JSON and the mesh import (importMesh: weld, repair, orientation), once per run.
void BM_ReadCarotidDocument(benchmark::State& state) {
  for (auto _ : state) {
    const render::ResultDocument doc = render::parseResultDocument(carotidText(), "carotid_navigation");
    benchmark::DoNotOptimize(doc.environment.data());
  }
}
BENCHMARK(BM_ReadCarotidDocument)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
