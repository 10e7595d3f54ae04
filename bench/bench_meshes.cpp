// Vessel meshes (issue 5 targets): constraint extraction on a 100k-triangle mesh <= 5 s, one mesh gap query
// <= 5 us, candidate regions for the vsnc robot <= 1 ms.
#include <benchmark/benchmark.h>

#include <random>

#include "contactrod/meshes/extraction.hpp"
#include "contactrod/meshes/mesh_wall.hpp"
#include "contactrod/meshes/phantoms.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/forward_solver.hpp"

namespace {

using namespace contactrod;

/// Vessel B (mm -> m) tessellated to about 100k triangles (spacing 0.12 mm).
const RepairedMesh& fineVesselB() {
  static const RepairedMesh mesh = [] {
    VesselBParameters p;
    p.spacing = 0.12;
    TriangleMesh m = vesselB(p);
    m.scale(1e-3);
    return repairMesh(m, "vessel B");
  }();
  return mesh;
}

void BM_ExtractConstraints100k(benchmark::State& state) {
  const RepairedMesh& mesh = fineVesselB();
  state.counters["triangles"] = static_cast<double>(mesh.wall.triangles.size());
  for (auto _ : state) {
    auto fitted = extractConstraints(mesh);
    benchmark::DoNotOptimize(fitted);
  }
}
BENCHMARK(BM_ExtractConstraints100k)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ImportRepairExtract100k(benchmark::State& state) {
  // The whole `contactrod constraints` path except file parsing: weld, repair, cap, orient, extract.
  VesselBParameters p;
  p.spacing = 0.12;
  TriangleMesh m = vesselB(p);
  m.scale(1e-3);
  for (auto _ : state) {
    auto fitted = extractConstraints(repairMesh(m, "vessel B"));
    benchmark::DoNotOptimize(fitted);
  }
}
BENCHMARK(BM_ImportRepairExtract100k)->Unit(benchmark::kMillisecond)->Iterations(3);

/// The real carotid; smoothed (the default) or with the exact faceted distance.
const MeshWallConstraint& carotid(bool smooth = true) {
  static const RepairedMesh mesh =
      importMesh(CONTACTROD_SOURCE_DIR "/meshes/data/carotid_bifurcation_sphinxsys.stl", ImportOptions{1e-3});
  static const MeshWallConstraint smoothed("carotid", mesh);
  static const MeshWallConstraint faceted("carotid", mesh, WallSide::Inside, std::nullopt, false, MeshSmoothing{false});
  return smooth ? smoothed : faceted;
}

void BM_MeshGapQuery(benchmark::State& state) {
  // Points in the lumen of the real carotid (15k triangles), near the centreline of the common carotid;
  // argument 1: smoothed gap (default), 0: exact faceted distance.
  const MeshWallConstraint& wall = carotid(state.range(0) != 0);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3), z(-25e-3, -15e-3);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 1024; ++i) points.emplace_back(0.5e-3 + u(rng), 0.5e-3 + u(rng), z(rng));
  std::size_t i = 0;
  for (auto _ : state) {
    SurfaceQuery q = wall.query(points[i++ & 1023]);
    benchmark::DoNotOptimize(q);
  }
  state.counters["triangles"] = static_cast<double>(wall.triangleCount());
}
BENCHMARK(BM_MeshGapQuery)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_MeshGapQueryAlongAPath(benchmark::State& state) {
  // What the contact solver asks: nodes 0.27 mm apart along the common carotid, each asked again and again.
  const MeshWallConstraint& wall = carotid(state.range(0) != 0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 97; ++i) points.emplace_back(0.5e-3, 0.5e-3, -28e-3 + 0.27e-3 * i);
  std::size_t i = 0;
  for (auto _ : state) {
    SurfaceQuery q = wall.query(points[i++ % points.size()]);
    benchmark::DoNotOptimize(q);
  }
}
BENCHMARK(BM_MeshGapQueryAlongAPath)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_CandidateRegionsVsnc(benchmark::State& state) {
  // The contact-free vsnc shape at 2 N inside vessel B (flat wall at x = 2 mm, round wall of 4 mm).
  static const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  static const Robot robot = Robot::build(scene.robot);
  const ForwardSolver solver(robot);
  LoadCase lc = loadCases(scene).front();
  lc.tensions.assign(lc.tensions.size(), 2.0);
  lc.base_position = Eigen::Vector3d(0, 0, 2e-3);
  const Solution sol = solver.solve(lc);
  if (!sol.converged()) {
    state.SkipWithError("free-space solve did not converge");
    return;
  }
  VesselBParameters p;
  TriangleMesh m = vesselB(p);
  m.scale(1e-3);
  const MeshWallConstraint wall("vessel_b", repairMesh(m, "vessel B"));
  std::vector<Eigen::Vector3d> positions;
  std::vector<double> s, radii;
  for (const RodNode& n : sol.nodes) {
    positions.push_back(n.position);
    s.push_back(n.s);
    radii.push_back(robot.outerRadiusAt(n.s));
  }
  std::size_t found = 0;
  for (auto _ : state) {
    auto regions = wall.candidateRegions(positions, s, radii, 2 * radii.front());
    found = regions.size();
    benchmark::DoNotOptimize(regions);
  }
  state.counters["nodes"] = static_cast<double>(positions.size());
  state.counters["regions"] = static_cast<double>(found);
  state.counters["triangles"] = static_cast<double>(wall.triangleCount());
}
BENCHMARK(BM_CandidateRegionsVsnc)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
