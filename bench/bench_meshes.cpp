// Vessel meshes (issue 5 targets): constraint extraction on a 100k-triangle mesh <= 5 s, one mesh gap query
// <= 5 us, candidate regions for the vsnc robot <= 1 ms.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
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

/// The axis of the common carotid: the cylinder `contactrod constraints` fits to it (r = 3.05 mm), as in
/// meshes/scenes/carotid_navigation.yaml (its base: the point 2.85 mm above the inlet cap, and the quaternion that
/// turns z onto the axis).
Eigen::Vector3d ccaPoint(double along, double radial, double angle) {
  const Eigen::Vector3d base(1.766034e-3, 5.909120e-3, -29e-3);
  const Eigen::Vector3d axis = Eigen::Quaterniond(0.997902982, 0.050316390, 0.040717316, 0.0).normalized() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  return base + along * axis + radial * (std::cos(angle) * e1 + std::sin(angle) * e2);
}

/// Fails the benchmark unless every point is in the lumen (exact faceted signed gap > 0); returns the smallest gap.
bool allInTheLumen(benchmark::State& state, const std::vector<Eigen::Vector3d>& points) {
  double smallest = INFINITY;
  for (const auto& p : points) smallest = std::min(smallest, carotid(false).distance(p));
  state.counters["min_gap_mm"] = smallest * 1e3;
  if (smallest > 0.0) return true;
  state.SkipWithError("a query point is not in the lumen");
  return false;
}

void BM_MeshGapQuery(benchmark::State& state) {
  // 1024 random points in the lumen of the real carotid (15k triangles), near the centreline of the common
  // carotid: uniform in a disc of 1 mm radius (a third of the lumen radius) around the fitted axis, 2 to 22 mm
  // along it from the base point (z from about -27 to -7 mm, well clear of the inlet cap and the bulb). Each is
  // checked to be inside (signed gap > 0; the smallest gap is the counter min_gap_mm). Argument 1: smoothed gap
  // (default), 0: exact faceted distance.
  const MeshWallConstraint& wall = carotid(state.range(0) != 0);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> along(2e-3, 22e-3), angle(0.0, 2.0 * M_PI), unit(0.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 1024; ++i) {
    const double a = along(rng), r = 1e-3 * std::sqrt(unit(rng));  // sqrt: uniform over the disc's area
    points.push_back(ccaPoint(a, r, angle(rng)));
  }
  if (!allInTheLumen(state, points)) return;
  std::size_t i = 0;
  for (auto _ : state) {
    SurfaceQuery q = wall.query(points[i++ & 1023]);
    benchmark::DoNotOptimize(q);
  }
  state.counters["triangles"] = static_cast<double>(wall.triangleCount());
}
BENCHMARK(BM_MeshGapQuery)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_MeshGapQueryPastTheWall(benchmark::State& state) {
  // The point set BM_MeshGapQuery first had: random points in a 2 mm square prism around x = y = 0.5 mm,
  // z from -25 to -15 mm. They are all past the wall of the common carotid (0.5 to 2.3 mm outside it), which is
  // where a robot node can only be during a Newton iteration; kept because such points are cheaper for the tree
  // (they are near one side of the wall only).
  const MeshWallConstraint& wall = carotid(state.range(0) != 0);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3), z(-25e-3, -15e-3);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 1024; ++i) points.emplace_back(0.5e-3 + u(rng), 0.5e-3 + u(rng), z(rng));
  double largest = -INFINITY;
  for (const auto& p : points) largest = std::max(largest, carotid(false).distance(p));
  state.counters["max_gap_mm"] = largest * 1e3;
  std::size_t i = 0;
  for (auto _ : state) {
    SurfaceQuery q = wall.query(points[i++ & 1023]);
    benchmark::DoNotOptimize(q);
  }
}
BENCHMARK(BM_MeshGapQueryPastTheWall)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_MeshGapQueryAlongAPath(benchmark::State& state) {
  // What the contact solver asks: nodes 0.27 mm apart on the axis of the common carotid (1 to 27 mm from the
  // base point), each asked again and again. (An earlier version of this path ran 2 mm outside the vessel.)
  const MeshWallConstraint& wall = carotid(state.range(0) != 0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 97; ++i) points.push_back(ccaPoint(1e-3 + 0.27e-3 * i, 0.0, 0.0));
  if (!allInTheLumen(state, points)) return;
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
