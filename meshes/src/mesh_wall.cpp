// The mesh wall constraint: signed distance from the nearest wall triangle (a point search over FCL's hierarchy,
// PointTree in mesh_wall_data.hpp) plus angle-weighted pseudo-normals.
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <numeric>
#include <set>
#include <sstream>

#include "mesh_wall_data.hpp"

namespace contactrod {

int PointTree::nearestFace(const Eigen::Vector3d& p) const {
  // Depth first, the nearer child first, pruning a node whose bound exceeds the best distance found. Squared
  // distances between triangles (exact ties compare equal), a node pruned only when strictly further: every face
  // at the smallest distance is reached, and the lowest index among them wins whatever the order of the search.
  struct Pending {
    int node;
    double bound;
  };
  Pending local[128];
  std::vector<Pending> deep;  // only for a tree deeper than 128 levels (the stack holds one entry per level)
  Pending* stack = local;
  if (depth > 128) {
    deep.resize(static_cast<std::size_t>(depth));
    stack = deep.data();
  }
  int top = 0;
  int face = -1;
  double best_sq = INFINITY, best = INFINITY;
  int node = 0;
  for (;;) {
    const Node& n = nodes[static_cast<std::size_t>(node)];
    if (n.child < 0) {
      const int f = -n.child - 1;
      const auto& t = corners[static_cast<std::size_t>(f)];
      int feature = 6;
      const double d_sq = (p - closestOnTriangle(p, t[0], t[1], t[2], feature)).squaredNorm();
      if (d_sq < best_sq || (d_sq == best_sq && f < face)) {
        best_sq = d_sq;
        best = std::sqrt(d_sq);
        face = f;
      }
    } else {
      const Node& a = nodes[static_cast<std::size_t>(n.child)];
      const Node& b = nodes[static_cast<std::size_t>(n.child) + 1];
      const double da = a.rectangleDistance(p) - a.radius, db = b.rectangleDistance(p) - b.radius;
      const bool open_a = da <= best, open_b = db <= best;
      if (open_a && open_b) {  // the nearer first, the other deferred
        const bool a_first = da <= db;
        stack[top++] = {a_first ? n.child + 1 : n.child, a_first ? db : da};
        node = a_first ? n.child : n.child + 1;
        continue;
      }
      if (open_a || open_b) {
        node = open_a ? n.child : n.child + 1;
        continue;
      }
    }
    // Next: the most recently deferred node that can still hold a face as near as the best.
    for (;;) {
      if (top == 0) return face;
      const Pending next = stack[--top];
      if (next.bound <= best) {
        node = next.node;
        break;
      }
    }
  }
}

namespace {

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

/// The wall faces around each vertex, in CSR form (Data::faces_around_start, faces_around).
void buildFacesAround(MeshWallConstraint::Data& d, std::size_t wall_faces) {
  const std::size_t nv = d.closed.vertices.size();
  d.faces_around_start.assign(nv + 1, 0);
  for (std::size_t f = 0; f < wall_faces; ++f)
    for (int v : d.closed.triangles[f]) ++d.faces_around_start[static_cast<std::size_t>(v) + 1];
  for (std::size_t v = 0; v < nv; ++v) d.faces_around_start[v + 1] += d.faces_around_start[v];
  d.faces_around.resize(static_cast<std::size_t>(d.faces_around_start[nv]));
  std::vector<int> fill(d.faces_around_start.begin(), d.faces_around_start.end() - 1);
  for (std::size_t f = 0; f < wall_faces; ++f)
    for (int v : d.closed.triangles[f]) d.faces_around[static_cast<std::size_t>(fill[static_cast<std::size_t>(v)]++)] = static_cast<int>(f);
}

/// An eighth of the median sagitta w phi / 8 over the wall edges that are curved (dihedral phi above 1e-6 rad) but not
/// sharp (below 45 deg), w the mean height of their two faces over the edge: the chord error of a tessellated
/// smooth wall. 0 for a wall without curved edges.
double automaticSmoothing(const MeshWallConstraint::Data& d) {
  std::unordered_map<std::uint64_t, std::pair<int, int>> edge_faces;
  for (std::size_t f = 0; f < d.wall_count; ++f)
    for (int k = 0; k < 3; ++k) {
      const auto& t = d.closed.triangles[f];
      auto& e = edge_faces.try_emplace(MeshWallConstraint::Data::edgeKey(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)]), -1, -1).first->second;
      (e.first < 0 ? e.first : e.second) = static_cast<int>(f);
    }
  std::vector<double> sagitta;
  for (const auto& [key, faces] : edge_faces) {
    if (faces.second < 0) continue;
    const double phi = std::acos(std::clamp(d.face_normal[static_cast<std::size_t>(faces.first)].dot(
                                                d.face_normal[static_cast<std::size_t>(faces.second)]), -1.0, 1.0));
    if (!(phi > 1e-6 && phi < M_PI / 4)) continue;
    const double length = (d.closed.vertices[key >> 32] - d.closed.vertices[key & 0xFFFFFFFFu]).norm();
    const auto area_of = [&](int f) {
      const auto& t = d.closed.triangles[static_cast<std::size_t>(f)];
      const auto& v = d.closed.vertices;
      return 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm();
    };
    const double area = area_of(faces.first) + area_of(faces.second);
    sagitta.push_back((area / length) * phi / 8.0);  // mean face height over the edge = (2 A0 + 2 A1) / (2 l)
  }
  if (sagitta.empty()) return 0.0;
  std::nth_element(sagitta.begin(), sagitta.begin() + static_cast<long>(sagitta.size() / 2), sagitta.end());
  return 0.125 * sagitta[sagitta.size() / 2];
}

/// Groups of adjacent coplanar wall faces (normals within 1e-12 in cosine, each far vertex within 1e-12 of the
/// diagonal of the other's plane), labelled by their smallest face.
void buildFacePlanes(MeshWallConstraint::Data& d, std::size_t wall_faces) {
  std::vector<int> parent(wall_faces);
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&](int x) {
    while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
    return x;
  };
  std::unordered_map<std::uint64_t, int> first_face;
  for (std::size_t f = 0; f < wall_faces; ++f)
    for (int k = 0; k < 3; ++k) {
      const auto& t = d.closed.triangles[f];
      const auto [it, inserted] = first_face.try_emplace(
          MeshWallConstraint::Data::edgeKey(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)]), static_cast<int>(f));
      if (inserted) continue;
      const int g = it->second;
      const Eigen::Vector3d& n = d.face_normal[f];
      const auto& tg = d.closed.triangles[static_cast<std::size_t>(g)];
      bool coplanar = n.dot(d.face_normal[static_cast<std::size_t>(g)]) > 1.0 - 1e-12;
      for (int v : tg) coplanar = coplanar && std::abs(n.dot(d.closed.vertices[v] - d.closed.vertices[t[0]])) <= 1e-12 * d.diagonal;
      if (coplanar) {
        const int a = root(static_cast<int>(f)), b = root(g);
        parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
      }
    }
  d.face_plane.resize(wall_faces);
  for (std::size_t f = 0; f < wall_faces; ++f) d.face_plane[f] = root(static_cast<int>(f));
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
      // try_emplace with an explicit zero: operator[] would value-initialise an Eigen::Vector3d, which leaves it
      // uninitialised, and every edge normal would start from whatever the freed heap block held.
      d->edge_normal
          .try_emplace(MeshWallConstraint::Data::edgeKey(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)]),
                       Eigen::Vector3d::Zero())
          .first->second += n;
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
  TriangleMesh wall_only;
  wall_only.vertices = d->closed.vertices;
  wall_only.triangles.assign(d->closed.triangles.begin(), d->closed.triangles.begin() + static_cast<long>(wall_faces));
  d->fcl = buildFclIndex(wall_only);
  d->walls = buildPointTree(*d->fcl, wall_only);
  // The closed surface's own tree only when the caps are not walls (its BVH is dropped once copied).
  d->surface = wall_faces == nf ? d->walls : buildPointTree(*buildFclIndex(d->closed), d->closed);
  buildFacesAround(*d, wall_faces);
  buildFacePlanes(*d, wall_faces);
  d->default_smoothing = automaticSmoothing(*d);
  return d;
}

}  // namespace

MeshWallConstraint::MeshWallConstraint(std::string id, const RepairedMesh& mesh, WallSide side,
                                       std::optional<ArcLengthRegion> region, bool caps_are_walls,
                                       MeshSmoothing smoothing)
    : MeshWallConstraint(std::move(id), buildData(mesh, side, caps_are_walls), region, smoothing) {}

MeshWallConstraint::MeshWallConstraint(std::string id, std::shared_ptr<const Data> data,
                                       std::optional<ArcLengthRegion> region, MeshSmoothing smoothing)
    : WallConstraint(std::move(id), region, "mesh"), data_(std::move(data)) {
  if (!(std::isfinite(smoothing.length) && smoothing.length >= 0.0))
    reject("mesh", "smoothing", "must be a finite length >= 0 (0: automatic)");
  if (smoothing.enabled) smoothing_ = smoothing.length > 0.0 ? smoothing.length : data_->default_smoothing;
}

std::unique_ptr<WallConstraint> MeshWallConstraint::clone() const {
  return std::unique_ptr<WallConstraint>(new MeshWallConstraint(id(), data_, region(), MeshSmoothing{smoothing_ > 0.0, smoothing_}));
}

WallSide MeshWallConstraint::side() const { return data_->side; }
std::size_t MeshWallConstraint::triangleCount() const {
  return data_->caps_are_walls ? data_->closed.triangles.size() : data_->wall_count;
}
const MeshReport& MeshWallConstraint::report() const { return data_->report; }

namespace {

/// The soft minimum's pieces at most (one per coplanar group of the ring around the nearest face).
constexpr int kMaxSoftPieces = 64;

/// Soft minimum S = -tau ln sum_f exp(-d_f/tau) of the distances d_f from p to the wall faces around the vertices
/// of face `nearest` (distance `d_min`), and its exact gradient sum_f w_f (p - c_f)/d_f with the softmax weights
/// w_f. Faces beyond that ring are ignored: on a smooth wall they are many tau further, and their weight
/// exp(-(d_f - d_min)/tau) is negligible.
struct SoftMinimum {
  double value = 0.0;
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
};
SoftMinimum softMinimum(const MeshWallConstraint::Data& d, int nearest, const Eigen::Vector3d& p, double d_min,
                        double tau) {
  // Distances to the faces of the ring, one per coplanar group (the nearest face of the group: the distance to
  // the flat piece of wall the group forms).
  struct Piece {
    int face = -1, plane = -1;
    double distance = 0.0;
    Eigen::Vector3d offset;  ///< p - its closest point
  };
  Piece pieces[kMaxSoftPieces];
  int n = 0;
  for (int v : d.closed.triangles[static_cast<std::size_t>(nearest)]) {
    for (int i = d.faces_around_start[static_cast<std::size_t>(v)]; i < d.faces_around_start[static_cast<std::size_t>(v) + 1]; ++i) {
      const int f = d.faces_around[static_cast<std::size_t>(i)];
      const int plane = d.face_plane[static_cast<std::size_t>(f)];
      Piece* same = std::find_if(pieces, pieces + n, [&](const Piece& x) { return x.plane == plane; });
      if (same != pieces + n && same->face == f) continue;  // a face of two ring vertices
      const auto& t = d.closed.triangles[static_cast<std::size_t>(f)];
      int feature = 6;
      const Eigen::Vector3d offset =
          p - closestOnTriangle(p, d.closed.vertices[t[0]], d.closed.vertices[t[1]], d.closed.vertices[t[2]], feature);
      const double distance = offset.norm();
      if (same == pieces + n) {
        if (n == kMaxSoftPieces) continue;
        ++n;
      } else if (distance >= same->distance) {
        continue;
      }
      *same = {f, plane, distance, offset};
    }
  }
  // Log-sum-exp, written relative to d_min (no overflow); the value and gradient do not depend on which piece is
  // the nearest, so they stay continuous where the nearest triangle changes.
  double weights = 0.0;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    const double w = std::exp(-(pieces[k].distance - d_min) / tau);
    weights += w;
    direction += (w / pieces[k].distance) * pieces[k].offset;
  }
  return {d_min - tau * std::log(weights), direction / weights};
}

}  // namespace

SurfaceQuery MeshWallConstraint::query(const Eigen::Vector3d& p) const {
  const Data& d = *data_;
  const int nearest = d.walls->nearestFace(p);
  const Nearest wall = nearestFeature(d, nearest, p);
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
  const double sign = free ? 1.0 : -1.0;
  if (dist > 1e-12 * d.diagonal && smoothing_ > 0.0) {
    // gap = d - chi(d) (d - S): the soft minimum S away from the wall, the exact distance d on it (see
    // MeshSmoothing); chi is the C1 smoothstep of d / (8 tau).
    const SoftMinimum soft = softMinimum(d, nearest, p, dist, smoothing_);
    const double band = 8.0 * smoothing_, t = std::min(dist / band, 1.0);
    const double chi = t * t * (3.0 - 2.0 * t), dchi = t < 1.0 ? 6.0 * t * (1.0 - t) / band : 0.0;
    const double excess = dist - soft.value;
    q.distance = sign * (dist - chi * excess);
    q.normal = sign * ((1.0 - chi - dchi * excess) * u / dist + chi * soft.gradient);
  } else if (dist > 1e-12 * d.diagonal) {
    q.normal = sign * u / dist;
  } else {
    const double into_free = d.side == WallSide::Inside ? -1.0 : 1.0;
    q.normal = into_free * wall.pseudo_normal.normalized();
  }
  return q;
}

double MeshWallConstraint::distance(const Eigen::Vector3d& p) const { return query(p).distance; }

// S = -tau ln sum_k exp(-d_k/tau) over at most kMaxSoftPieces faces of the closed surface, each no nearer than that
// surface, so S >= d_closed - tau ln kMaxSoftPieces; on the free side the exact distance d to the wall is at least
// d_closed too (the closed surface contains the wall), and the gap d - chi (d - S) (chi in [0, 1]) lies between
// the two. d_closed there is freeSideDistance().
double MeshWallConstraint::freeSideSlack() const { return smoothing_ * std::log(static_cast<double>(kMaxSoftPieces)); }

std::optional<double> MeshWallConstraint::freeSideDistance(const Eigen::Vector3d& p) const {
  const Data& d = *data_;
  // The nearest feature of the closed surface decides the side (its pseudo-normal test is exact there,
  // Baerentzen & Aanaes 2005), and its distance is the distance to the boundary between the two sides.
  const Nearest surface = nearestFeature(d, d.surface->nearestFace(p), p);
  const bool outside_closed = (p - surface.point).dot(surface.pseudo_normal) > 0.0;
  const bool free = d.side == WallSide::Inside ? !outside_closed : outside_closed;
  const double dist = (p - surface.point).norm();
  return free ? dist : -dist;
}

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

/// A mesh wall's parameters (docs/scene-format.md, `mesh`), checked.
struct MeshParameters {
  std::string path;
  double scale = 1.0;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  WallSide side = WallSide::Inside;
  bool caps_are_walls = false;
  MeshSmoothing smoothing;
};

MeshParameters meshParameters(const ConstraintDescription& desc) {
  const std::string& id = desc.id;
  auto fail = [&](const std::string& parameter, const std::string& problem) -> void {
    throw std::invalid_argument("constraint '" + id + "' (mesh): parameter '" + parameter + "' " + problem);
  };
  if (id.empty()) throw std::invalid_argument("constraint of kind 'mesh' needs a non-empty id");
  // Each parameter in its one form: a known name in another form is named as such (`smoothing: abc`
  // read "not used by this kind").
  const std::map<std::string, std::string> forms = {{"scale", "scalar"},  {"smoothing", "scalar"},
                                                    {"offset", "vector"}, {"file", "option"},
                                                    {"side", "option"},   {"caps", "option"},
                                                    {"smooth_normals", "option"}};
  auto check = [&](const std::string& name, const std::string& form) {
    const auto it = forms.find(name);
    if (it == forms.end()) fail(name, "(" + form + ") is not used by this kind");
    auto a = [](const std::string& f) { return (f == "option" ? "an " : "a ") + f; };
    if (it->second != form) fail(name, "must be " + a(it->second) + " (got " + a(form) + ")");
  };
  for (const auto& e : desc.scalars) check(e.first, "scalar");
  for (const auto& e : desc.vectors) check(e.first, "vector");
  for (const auto& e : desc.matrices) check(e.first, "matrix");
  for (const auto& e : desc.options) check(e.first, "option");
  MeshParameters m;
  const auto file_it = desc.options.find("file");
  if (file_it == desc.options.end()) fail("file", "is required (an option: the mesh file)");
  m.path = file_it->second;
  const auto scale_it = desc.scalars.find("scale");
  if (scale_it == desc.scalars.end())
    fail("scale", "is required (a scalar: file units to metres, e.g. 0.001 for a file in mm)");
  m.scale = scale_it->second;
  if (!(std::isfinite(m.scale) && m.scale > 0.0)) fail("scale", "must be a finite number > 0");
  if (const auto it = desc.vectors.find("offset"); it != desc.vectors.end()) m.offset = it->second;
  if (!m.offset.allFinite()) fail("offset", "must be finite (NaN or infinite component)");
  if (const auto it = desc.options.find("side"); it != desc.options.end()) {
    if (it->second == "outside") m.side = WallSide::Outside;
    else if (it->second != "inside") fail("side", "must be 'inside' or 'outside' (got '" + it->second + "')");
  }
  if (const auto it = desc.options.find("caps"); it != desc.options.end()) {
    if (it->second == "walls") m.caps_are_walls = true;
    else if (it->second != "open") fail("caps", "must be 'open' or 'walls' (got '" + it->second + "')");
  }
  if (const auto it = desc.options.find("smooth_normals"); it != desc.options.end()) {
    if (it->second == "false") m.smoothing.enabled = false;
    else if (it->second != "true") fail("smooth_normals", "must be true or false (got '" + it->second + "')");
  }
  if (const auto it = desc.scalars.find("smoothing"); it != desc.scalars.end()) {
    if (!(std::isfinite(it->second) && it->second > 0.0)) fail("smoothing", "must be a finite length > 0 (m)");
    if (!m.smoothing.enabled) fail("smoothing", "is given but smooth_normals is false");
    m.smoothing.length = it->second;
  }
  return m;
}

/// A vessel wall lies within kFarthestWall of the world origin once scaled and offset. Far beyond it the
/// coordinates swamp the wall's own extent in double precision: an offset of 1e20 m collapsed the wall (a
/// success exit with the robot outside it), one of 1e300 m crashed the distance tree's fit.
constexpr double kFarthestWall = 1e3;  // m
void checkPlacement(const RepairedMesh& mesh, const MeshParameters& m, const std::string& id) {
  double scaled = 0.0, placed = 0.0;
  for (const Eigen::Vector3d& v : mesh.closed.vertices) {
    scaled = std::max(scaled, v.cwiseAbs().maxCoeff());
    placed = std::max(placed, (v + m.offset).cwiseAbs().maxCoeff());
  }
  auto fail = [&](const char* parameter, double distance) {
    char where[160];
    std::snprintf(where, sizeof where, "%g m from the origin (more than %g m", distance, kFarthestWall);
    throw std::invalid_argument("constraint '" + id + "' (mesh): parameter '" + parameter + "' puts the wall " + where +
                                ": check the mesh's scale and offset)");
  };
  if (!(scaled <= kFarthestWall)) fail("scale", scaled);
  if (!(placed <= kFarthestWall)) fail("offset", placed);
}

/// The imported wall's data, shared by every constraint of the same file (path and modification time),
/// scale, offset, side and caps: the last 8 are kept, so a scene loaded again does not import anew.
std::shared_ptr<const MeshWallConstraint::Data> meshData(const MeshParameters& m, const std::string& id) {
  std::error_code ec;
  const auto stamp = std::filesystem::last_write_time(m.path, ec);
  std::ostringstream key;
  key.precision(17);
  key << std::filesystem::absolute(m.path, ec).string() << '|' << (ec ? 0 : stamp.time_since_epoch().count()) << '|'
      << m.scale << '|' << m.offset.transpose() << '|' << (m.side == WallSide::Inside) << m.caps_are_walls;
  {
    const std::lock_guard<std::mutex> lock(cacheMutex());
    for (const auto& e : cache())
      if (e.key == key.str()) return e.data;
  }
  RepairedMesh mesh;
  try {
    mesh = importMesh(m.path, ImportOptions{m.scale});
  } catch (const MeshError& e) {
    throw std::invalid_argument("constraint '" + id + "' (mesh): parameter 'file' cannot be used: " +
                                std::string(e.what()));
  }
  checkPlacement(mesh, m, id);
  if (m.offset != Eigen::Vector3d::Zero()) {
    for (auto& v : mesh.wall.vertices) v += m.offset;
    for (auto& v : mesh.closed.vertices) v += m.offset;
  }
  std::shared_ptr<const MeshWallConstraint::Data> data = buildData(mesh, m.side, m.caps_are_walls);
  const std::lock_guard<std::mutex> lock(cacheMutex());
  cache().push_back({key.str(), data});
  if (cache().size() > 8) cache().erase(cache().begin());
  return data;
}

}  // namespace

std::unique_ptr<WallConstraint> makeMeshConstraint(const ConstraintDescription& desc) {
  const MeshParameters m = meshParameters(desc);
  return std::unique_ptr<WallConstraint>(new MeshWallConstraint(desc.id, meshData(m, desc.id), desc.region, m.smoothing));
}

void registerMeshConstraintKind() {
  static std::once_flag once;
  std::call_once(once, [] { registerConstraintKind("mesh", makeMeshConstraint); });
}

}  // namespace contactrod
