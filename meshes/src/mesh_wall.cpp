// The mesh wall constraint: signed distance from a CGAL AABB tree plus angle-weighted pseudo-normals. One of the
// few translation units that include CGAL.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include "mesh_wall_data.hpp"

namespace contactrod {

namespace {
// Plain double arithmetic: distance queries are constructions anyway, and the filtered predicates of Epick
// (rounding-mode switches) made the tree traversal about twice as slow.
using K = CGAL::Simple_cartesian<double>;
using Triangles = std::vector<K::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<K, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
}  // namespace

struct AabbIndex {
  Triangles triangles;
  std::vector<int> face;  ///< index of each tree triangle in Data::closed
  Tree tree;

  AabbIndex(const TriangleMesh& mesh, std::size_t count) {
    triangles.reserve(count);
    for (std::size_t t = 0; t < count; ++t) {
      const auto& f = mesh.triangles[t];
      const auto& a = mesh.vertices[f[0]];
      const auto& b = mesh.vertices[f[1]];
      const auto& c = mesh.vertices[f[2]];
      triangles.emplace_back(K::Point_3(a.x(), a.y(), a.z()), K::Point_3(b.x(), b.y(), b.z()),
                             K::Point_3(c.x(), c.y(), c.z()));
      face.push_back(static_cast<int>(t));
    }
    tree.insert(triangles.cbegin(), triangles.cend());
    tree.build();
    tree.accelerate_distance_queries();
    (void)tree.closest_point(K::Point_3(0, 0, 0));  // builds the search structure now, not in a const query
  }
  AabbIndex(const AabbIndex&) = delete;
  AabbIndex& operator=(const AabbIndex&) = delete;

  /// The face nearest to p. Successive queries of one thread usually come from nearby points (the nodes of a
  /// robot along a Newton solve): the previous answer, when it is closer than the distance it found, seeds the
  /// tree search in place of the kd-tree hint. The result is exact either way.
  int nearestFace(const Eigen::Vector3d& p) const {
    struct Hint {
      std::uint64_t owner = 0;
      K::Point_3 query;
      Tree::Point_and_primitive_id hit;
    };
    thread_local Hint last;
    const K::Point_3 q(p.x(), p.y(), p.z());
    Tree::Point_and_primitive_id hit;
    if (last.owner == serial && CGAL::squared_distance(q, last.query) < CGAL::squared_distance(last.query, last.hit.first))
      hit = tree.closest_point_and_primitive(q, last.hit);
    else
      hit = tree.closest_point_and_primitive(q);
    last.owner = serial;
    last.query = q;
    last.hit = hit;
    return face[static_cast<std::size_t>(hit.second - triangles.cbegin())];
  }

  const std::uint64_t serial = nextSerial();  ///< unique per index, so that a stale hint is never used

 private:
  static std::uint64_t nextSerial() {
    static std::atomic<std::uint64_t> counter{0};
    return ++counter;
  }
};

namespace {

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5) and the feature it
/// lies on: 0-2 a vertex, 3 edge ab, 4 edge bc, 5 edge ca, 6 the interior.
Eigen::Vector3d closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c, int& feature) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) { feature = 0; return a; }
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) { feature = 1; return b; }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) { feature = 3; return a + (d1 / (d1 - d3)) * ab; }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) { feature = 2; return c; }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) { feature = 5; return a + (d2 / (d2 - d6)) * ac; }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    feature = 4;
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  feature = 6;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct Nearest {
  Eigen::Vector3d point;
  Eigen::Vector3d pseudo_normal;  ///< outward
  bool on_rim = false;
};

Nearest nearestFeature(const MeshWallConstraint::Data& d, int f, const Eigen::Vector3d& p) {
  const auto& t = d.closed.triangles[static_cast<std::size_t>(f)];
  int feature = 6;
  Nearest n;
  n.point = closestOnTriangle(p, d.closed.vertices[t[0]], d.closed.vertices[t[1]], d.closed.vertices[t[2]], feature);
  if (feature <= 2) {
    const int v = t[static_cast<std::size_t>(feature)];
    n.pseudo_normal = d.vertex_normal[static_cast<std::size_t>(v)];
    n.on_rim = d.rim_vertex[static_cast<std::size_t>(v)] != 0;
  } else if (feature <= 5) {
    const int a = t[static_cast<std::size_t>(feature - 3)], b = t[static_cast<std::size_t>((feature - 2) % 3)];
    n.pseudo_normal = d.edge_normal.at(MeshWallConstraint::Data::edgeKey(a, b));
    n.on_rim = d.rim_vertex[static_cast<std::size_t>(a)] && d.rim_vertex[static_cast<std::size_t>(b)];
  } else {
    n.pseudo_normal = d.face_normal[static_cast<std::size_t>(f)];
  }
  return n;
}

std::shared_ptr<const MeshWallConstraint::Data> buildData(const RepairedMesh& mesh, WallSide side, bool caps_are_walls) {
  if (mesh.closed.triangles.empty() || mesh.wall.triangles.empty())
    throw std::invalid_argument("mesh wall: the mesh is empty (use repairMesh or importMesh)");
  auto d = std::make_shared<MeshWallConstraint::Data>();
  d->side = side;
  d->report = mesh.report;
  d->closed = mesh.closed;
  d->wall_count = mesh.wall.triangles.size();
  d->caps_are_walls = caps_are_walls;
  d->diagonal = mesh.closed.diagonal();
  const std::size_t nf = d->closed.triangles.size(), nv = d->closed.vertices.size();
  d->face_normal.resize(nf);
  d->vertex_normal.assign(nv, Eigen::Vector3d::Zero());
  for (std::size_t f = 0; f < nf; ++f) {
    const auto& t = d->closed.triangles[f];
    const Eigen::Vector3d n = d->closed.faceNormal(f);
    d->face_normal[f] = n;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& p = d->closed.vertices[t[static_cast<std::size_t>(k)]];
      const Eigen::Vector3d e1 = d->closed.vertices[t[static_cast<std::size_t>((k + 1) % 3)]] - p;
      const Eigen::Vector3d e2 = d->closed.vertices[t[static_cast<std::size_t>((k + 2) % 3)]] - p;
      const double cosine = e1.dot(e2) / std::max(e1.norm() * e2.norm(), 1e-300);
      d->vertex_normal[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])] +=
          std::acos(std::clamp(cosine, -1.0, 1.0)) * n;
      d->edge_normal[MeshWallConstraint::Data::edgeKey(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)])] += n;
    }
  }
  // Rim: vertices of wall edges used by one wall triangle only (the open ends the caps close).
  d->rim_vertex.assign(nv, 0);
  std::unordered_map<std::uint64_t, int> uses;
  for (std::size_t f = 0; f < d->wall_count; ++f)
    for (int k = 0; k < 3; ++k)
      ++uses[MeshWallConstraint::Data::edgeKey(d->closed.triangles[f][static_cast<std::size_t>(k)],
                                               d->closed.triangles[f][static_cast<std::size_t>((k + 1) % 3)])];
  for (const auto& e : uses)
    if (e.second == 1) {
      d->rim_vertex[static_cast<std::size_t>(e.first >> 32)] = 1;
      d->rim_vertex[static_cast<std::size_t>(e.first & 0xFFFFFFFFu)] = 1;
    }
  const std::size_t wall_faces = caps_are_walls ? nf : d->wall_count;
  d->walls = std::make_shared<const AabbIndex>(d->closed, wall_faces);
  d->surface = wall_faces == nf ? d->walls : std::make_shared<const AabbIndex>(d->closed, nf);
  TriangleMesh wall_only;
  wall_only.vertices = d->closed.vertices;
  wall_only.triangles.assign(d->closed.triangles.begin(), d->closed.triangles.begin() + static_cast<long>(wall_faces));
  d->fcl = buildFclIndex(wall_only);
  return d;
}

}  // namespace

MeshWallConstraint::MeshWallConstraint(std::string id, const RepairedMesh& mesh, WallSide side,
                                       std::optional<ArcLengthRegion> region, bool caps_are_walls)
    : MeshWallConstraint(std::move(id), buildData(mesh, side, caps_are_walls), region) {}

MeshWallConstraint::MeshWallConstraint(std::string id, std::shared_ptr<const Data> data,
                                       std::optional<ArcLengthRegion> region)
    : WallConstraint(std::move(id), region, "mesh"), data_(std::move(data)) {}

std::unique_ptr<WallConstraint> MeshWallConstraint::clone() const {
  return std::unique_ptr<WallConstraint>(new MeshWallConstraint(id(), data_, region()));
}

WallSide MeshWallConstraint::side() const { return data_->side; }
std::size_t MeshWallConstraint::triangleCount() const {
  return data_->caps_are_walls ? data_->closed.triangles.size() : data_->wall_count;
}
const MeshReport& MeshWallConstraint::report() const { return data_->report; }

SurfaceQuery MeshWallConstraint::query(const Eigen::Vector3d& p) const {
  const Data& d = *data_;
  const Nearest wall = nearestFeature(d, d.walls->nearestFace(p), p);
  // Which side of the closed surface p is on: the pseudo-normal of the nearest feature of the closed surface.
  // Near an open end whose cap is not a wall, the nearest wall feature is on the rim; ask the closed surface.
  double side_test = (p - wall.point).dot(wall.pseudo_normal);
  if (wall.on_rim && !d.caps_are_walls) {
    const Nearest surface = nearestFeature(d, d.surface->nearestFace(p), p);
    side_test = (p - surface.point).dot(surface.pseudo_normal);
  }
  const bool outside_closed = side_test > 0.0;
  const bool free = d.side == WallSide::Inside ? !outside_closed : outside_closed;
  const Eigen::Vector3d u = p - wall.point;
  const double dist = u.norm();
  SurfaceQuery q;
  q.closest = wall.point;
  q.distance = free ? dist : -dist;
  if (dist > 1e-12 * d.diagonal) {
    q.normal = (free ? 1.0 : -1.0) * u / dist;
  } else {
    const double into_free = d.side == WallSide::Inside ? -1.0 : 1.0;
    q.normal = into_free * wall.pseudo_normal.normalized();
  }
  return q;
}

double MeshWallConstraint::distance(const Eigen::Vector3d& p) const { return query(p).distance; }

// ---- factory ------------------------------------------------------------------------------------------------

namespace {

struct CacheEntry {
  std::string key;
  std::shared_ptr<const MeshWallConstraint::Data> data;
};

std::mutex& cacheMutex() {
  static std::mutex m;
  return m;
}
std::vector<CacheEntry>& cache() {
  static std::vector<CacheEntry> c;
  return c;
}

}  // namespace

std::unique_ptr<WallConstraint> makeMeshConstraint(const ConstraintDescription& desc) {
  const std::string& id = desc.id;
  auto fail = [&](const std::string& parameter, const std::string& problem) -> void {
    throw std::invalid_argument("constraint '" + id + "' (mesh): parameter '" + parameter + "' " + problem);
  };
  if (id.empty()) throw std::invalid_argument("constraint of kind 'mesh' needs a non-empty id");
  for (const auto& e : desc.scalars)
    if (e.first != "scale") fail(e.first, "(scalar) is not used by this kind");
  for (const auto& e : desc.vectors)
    if (e.first != "offset") fail(e.first, "(vector) is not used by this kind");
  for (const auto& e : desc.matrices) fail(e.first, "(matrix) is not used by this kind");
  for (const auto& e : desc.options)
    if (e.first != "file" && e.first != "side" && e.first != "caps") fail(e.first, "(option) is not used by this kind");
  const auto file_it = desc.options.find("file");
  if (file_it == desc.options.end()) fail("file", "is required (an option: the mesh file)");
  const auto scale_it = desc.scalars.find("scale");
  if (scale_it == desc.scalars.end())
    fail("scale", "is required (a scalar: file units to metres, e.g. 0.001 for a file in mm)");
  const double scale = scale_it->second;
  if (!(std::isfinite(scale) && scale > 0.0)) fail("scale", "must be a finite number > 0");
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  if (const auto it = desc.vectors.find("offset"); it != desc.vectors.end()) offset = it->second;
  if (!offset.allFinite()) fail("offset", "must be finite (NaN or infinite component)");
  WallSide side = WallSide::Inside;
  if (const auto it = desc.options.find("side"); it != desc.options.end()) {
    if (it->second == "outside") side = WallSide::Outside;
    else if (it->second != "inside") fail("side", "must be 'inside' or 'outside' (got '" + it->second + "')");
  }
  bool caps_are_walls = false;
  if (const auto it = desc.options.find("caps"); it != desc.options.end()) {
    if (it->second == "walls") caps_are_walls = true;
    else if (it->second != "open") fail("caps", "must be 'open' or 'walls' (got '" + it->second + "')");
  }
  const std::string& path = file_it->second;
  std::error_code ec;
  const auto stamp = std::filesystem::last_write_time(path, ec);
  std::ostringstream key;
  key.precision(17);
  key << std::filesystem::absolute(path, ec).string() << '|' << (ec ? 0 : stamp.time_since_epoch().count()) << '|'
      << scale << '|' << offset.transpose() << '|' << (side == WallSide::Inside) << caps_are_walls;
  std::shared_ptr<const MeshWallConstraint::Data> data;
  {
    const std::lock_guard<std::mutex> lock(cacheMutex());
    for (const auto& e : cache())
      if (e.key == key.str()) data = e.data;
  }
  if (!data) {
    RepairedMesh mesh;
    try {
      mesh = importMesh(path, ImportOptions{scale});
    } catch (const MeshError& e) {
      fail("file", "cannot be used: " + std::string(e.what()));
    }
    if (offset != Eigen::Vector3d::Zero()) {
      for (auto& v : mesh.wall.vertices) v += offset;
      for (auto& v : mesh.closed.vertices) v += offset;
    }
    data = buildData(mesh, side, caps_are_walls);
    const std::lock_guard<std::mutex> lock(cacheMutex());
    cache().push_back({key.str(), data});
    if (cache().size() > 8) cache().erase(cache().begin());
  }
  return std::unique_ptr<WallConstraint>(new MeshWallConstraint(id, data, desc.region));
}

void registerMeshConstraintKind() {
  static std::once_flag once;
  std::call_once(once, [] { registerConstraintKind("mesh", makeMeshConstraint); });
}

}  // namespace contactrod
