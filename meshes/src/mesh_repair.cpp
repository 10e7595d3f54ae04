// Repair, orientation and capping with CGAL Polygon_mesh_processing. This is one of the few translation units that
// include CGAL (it takes about a minute to compile); keep CGAL out of headers.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <string>
#include <vector>

#include "contactrod/meshes/triangle_mesh.hpp"

namespace contactrod {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

TriangleMesh toTriangleMesh(const Mesh& m) {
  TriangleMesh out;
  std::vector<int> index(m.number_of_vertices() + m.number_of_removed_vertices(), -1);
  for (const auto v : m.vertices()) {
    index[v.idx()] = static_cast<int>(out.vertices.size());
    const Point& p = m.point(v);
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (const auto f : m.faces()) {
    std::array<int, 3> t{};
    int k = 0;
    for (const auto v : CGAL::vertices_around_face(m.halfedge(f), m)) {
      if (k < 3) t[static_cast<std::size_t>(k)] = index[v.idx()];
      ++k;
    }
    if (k == 3) out.triangles.push_back(t);
  }
  return out;
}

/// A stray vertex (an exporter's garbage, a flipped byte of a binary STL) far from the rest sets the bounding
/// box, and with it the weld tolerance (a fraction of its diagonal): the whole vessel would weld into a point
/// and be reported as degenerate. It is named instead. The bulk is the box between the 1st and 99th
/// percentiles of each coordinate; a vertex more than 100 times its diagonal outside it is stray.
void rejectStrayVertices(const TriangleMesh& mesh, const std::string& name) {
  const std::size_t n = mesh.vertices.size();
  if (n < 100) return;  // too few vertices for percentiles
  Eigen::Vector3d lo, hi;
  std::vector<double> c(n);
  const std::size_t k = n / 100;
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < n; ++i) c[i] = mesh.vertices[i][a];
    std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(k), c.end());
    lo[a] = c[k];
    std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(n - 1 - k), c.end());
    hi[a] = c[n - 1 - k];
  }
  const double bulk = (hi - lo).norm();
  if (!(bulk > 0.0)) return;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& v = mesh.vertices[i];
    const double outside = (v - hi).cwiseMax(lo - v).cwiseMax(0.0).norm();
    if (outside > 100.0 * bulk) {
      char buf[240];
      std::snprintf(buf, sizeof buf,
                    "vertex %zu at (%.4g, %.4g, %.4g) lies %.3g m outside the bulk of the mesh (%.3g m across): "
                    "a stray vertex; remove it, or crop the mesh",
                    i, v.x(), v.y(), v.z(), outside, bulk);
      throw MeshError(name, buf);
    }
  }
}

/// Refuse what no repair can use: no triangles, non-finite or stray vertices, zero extent.
void checkUsable(const TriangleMesh& input, const std::string& name) {
  if (input.triangles.empty()) throw MeshError(name, "the mesh has no triangles");
  for (const auto& v : input.vertices)
    if (!v.allFinite()) throw MeshError(name, "a vertex has a NaN or infinite coordinate");
  rejectStrayVertices(input, name);
  const double diag = input.diagonal();
  if (!std::isfinite(diag))  // finite coordinates whose squares overflow (a scale of 1e300)
    throw MeshError(name, "the mesh's extent overflows (is the scale right?)");
  if (!(diag > 0.0)) throw MeshError(name, "the mesh has zero extent");
}

/// Polygon soup -> repaired soup -> consistently oriented soup -> halfedge mesh; then the geometrically
/// degenerate faces (collinear corners) removed by edge collapses and flips, and the connected components
/// counted (all but the largest dropped when asked).
Mesh orientedMesh(const TriangleMesh& welded, std::size_t input_triangles, const std::string& name,
                  bool keep_largest_component, MeshReport& report) {
  std::vector<Point> points;
  points.reserve(welded.vertices.size());
  for (const auto& v : welded.vertices) points.emplace_back(v.x(), v.y(), v.z());
  std::vector<std::vector<std::size_t>> polygons;
  polygons.reserve(welded.triangles.size());
  for (const auto& f : welded.triangles)
    polygons.push_back({static_cast<std::size_t>(f[0]), static_cast<std::size_t>(f[1]), static_cast<std::size_t>(f[2])});
  PMP::repair_polygon_soup(points, polygons);
  report.removed_triangles = input_triangles - polygons.size();
  if (polygons.empty()) throw MeshError(name, "every triangle is degenerate");
  const std::size_t points_before = points.size();
  PMP::orient_polygon_soup(points, polygons);
  report.non_manifold_vertices = points.size() - points_before;
  if (!PMP::is_polygon_soup_a_polygon_mesh(polygons))
    throw MeshError(name, "the surface is not an orientable manifold and cannot be repaired");
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);

  const std::size_t faces_before = mesh.number_of_faces();
  PMP::remove_degenerate_faces(mesh);
  mesh.collect_garbage();
  report.removed_triangles += faces_before - mesh.number_of_faces();

  auto component = mesh.add_property_map<Mesh::Face_index, std::size_t>("f:component", 0).first;
  report.components = PMP::connected_components(mesh, component);
  if (report.components > 1 && keep_largest_component) {
    PMP::keep_largest_connected_components(mesh, 1);
    mesh.collect_garbage();
  }
  if (mesh.number_of_faces() < 4) throw MeshError(name, "fewer than 4 usable triangles remain after repair");
  return mesh;
}

/// The open ends (boundary loops) of `mesh`, each reported with its centroid, mean radius and edge count.
std::vector<Mesh::Halfedge_index> openEnds(const Mesh& mesh, MeshReport& report) {
  std::vector<Mesh::Halfedge_index> cycles;
  PMP::extract_boundary_cycles(mesh, std::back_inserter(cycles));
  report.was_closed = cycles.empty();
  for (const auto h0 : cycles) {
    MeshReport::Loop loop;
    std::vector<Eigen::Vector3d> ring;
    for (const auto h : CGAL::halfedges_around_face(h0, mesh)) {
      const Point& p = mesh.point(mesh.target(h));
      ring.emplace_back(p.x(), p.y(), p.z());
    }
    for (const auto& p : ring) loop.centroid += p;
    loop.centroid /= static_cast<double>(ring.size());
    for (const auto& p : ring) loop.mean_radius += (p - loop.centroid).norm();
    loop.mean_radius /= static_cast<double>(ring.size());
    loop.edges = ring.size();
    report.boundary_loops.push_back(loop);
  }
  return cycles;
}

/// `mesh` with every open end capped; the caps' faces follow the wall's.
Mesh capped(const Mesh& mesh, const std::vector<Mesh::Halfedge_index>& cycles, const std::string& name) {
  Mesh closed = mesh;
  // The caps must not depend on the process's allocation history. CGAL's default search (the triangles of a 3D
  // Delaunay triangulation of the loop) tries the candidates of each edge in the order of the heap addresses of the
  // Delaunay cells (CGAL reports an edge through its cell of lowest address) and keeps the first of equally good
  // ones: on a near-planar end, where diagonals weigh exactly the same, the cap changed with what had been
  // allocated before. A loop within CGAL's planarity threshold (a quarter of its bounding-box height from its
  // least-squares plane) is instead triangulated by a constrained Delaunay triangulation in that plane, whose
  // flips are ordered by coordinates; any other loop by the cubic search over all triangles, in index order.
  const auto deterministic =
      CGAL::parameters::use_2d_constrained_delaunay_triangulation(true).use_delaunay_triangulation(false);
  for (const auto h0 : cycles) {
    std::vector<Mesh::Face_index> patch;
    PMP::triangulate_hole(closed, h0, std::back_inserter(patch), deterministic);
    if (patch.empty()) throw MeshError(name, "an open end (boundary loop) could not be capped");
  }
  if (!CGAL::is_closed(closed)) throw MeshError(name, "the surface could not be closed by capping its open ends");
  return closed;
}

/// Both surfaces turned so that the closed one encloses a positive volume (normals outward).
void turnOutward(RepairedMesh& out, const std::string& name) {
  double volume = out.closed.signedVolume();
  if (volume < 0.0) {
    out.wall.flip();
    out.closed.flip();
    out.report.flipped = true;
    volume = -volume;
  }
  out.report.volume = volume;
  if (!(volume > 0.0)) throw MeshError(name, "the closed surface encloses no volume");
}

}  // namespace

RepairedMesh repairMesh(const TriangleMesh& input, const std::string& name, double weld_tolerance,
                        bool keep_largest_component) {
  RepairedMesh out;
  MeshReport& report = out.report;
  report.input_triangles = input.triangles.size();
  report.input_vertices = input.vertices.size();
  checkUsable(input, name);
  TriangleMesh welded = input;
  report.welded_vertices = weldVertices(welded, weld_tolerance * input.diagonal());
  const Mesh mesh = orientedMesh(welded, input.triangles.size(), name, keep_largest_component, report);
  const std::vector<Mesh::Halfedge_index> cycles = openEnds(mesh, report);
  out.wall = toTriangleMesh(mesh);
  out.closed = toTriangleMesh(capped(mesh, cycles, name));
  // Surface_mesh keeps face order and appends new faces; check that the wall is the prefix of the closed mesh.
  if (out.closed.triangles.size() < out.wall.triangles.size() || out.closed.vertices.size() != out.wall.vertices.size())
    throw MeshError(name, "internal: capping changed the vertices");
  for (std::size_t t = 0; t < out.wall.triangles.size(); ++t)
    if (out.closed.triangles[t] != out.wall.triangles[t]) throw MeshError(name, "internal: capping reordered faces");
  turnOutward(out, name);
  return out;
}

}  // namespace contactrod
