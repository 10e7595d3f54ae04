#pragma once
// Private: the shared, immutable data of a MeshWallConstraint. The FCL BVH is opaque here so that FCL is compiled in
// one translation unit only (capsule_chain.cpp); the point tree of the gap query is plain data.
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "contactrod/meshes/mesh_wall.hpp"

namespace contactrod {

struct FclIndex;  // capsule_chain.cpp

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5) and the feature it
/// lies on: 0-2 a vertex, 3 edge ab, 4 edge bc, 5 edge ca, 6 the interior. The one formula for the nearest-face
/// search and for the gap, so that the face the search picks is the nearest by the very numbers the gap uses.
inline Eigen::Vector3d closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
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

/// The nearest-triangle search of the gap query: FCL's bounding-volume hierarchy of the triangles (the rectangle
/// swept spheres of its OBBRSS nodes), copied into a compact array and searched for a point.
///
/// Why not FCL's own distance query (a BVH against a sphere of radius 0) or CGAL's AABB tree: on points in the
/// lumen of the real carotid (15k triangles, 1.8-3 mm from the wall) both took 18-21 us per query with exact
/// settings (FCL rel_err = abs_err = 0: 157 bounding-volume tests and 6 triangle tests per query, but each test is
/// a general rectangle-rectangle distance with transforms, about 0.1 us; CGAL: 408 box tests and 145 triangle
/// projections, the axis-aligned boxes of a curved tube wall being loose seen from its inside). The distance from
/// a point to a rectangle is a projection and a clamp, so the same hierarchy searched for a point takes about 3 us
/// (72 pairs of nodes and 5 triangles per query; bench/bench_meshes.cpp, BM_MeshGapQuery/0 3.5 us in all).
struct PointTree {
  struct Node {
    double axes[9];       ///< rows: the rectangle's two sides and its normal (unit vectors)
    double origin[3];     ///< a corner of the rectangle
    double length[2];     ///< side lengths
    double radius;        ///< swept-sphere radius: every triangle below the node is within it of the rectangle
    int child;            ///< >= 0: the first of two children (the second follows it); < 0: leaf of face -child - 1

    /// Distance from p to the rectangle; minus the radius, a lower bound of the distance to every triangle below.
    double rectangleDistance(const Eigen::Vector3d& p) const {
      const double x = p.x() - origin[0], y = p.y() - origin[1], z = p.z() - origin[2];
      const double u = axes[0] * x + axes[1] * y + axes[2] * z;
      const double v = axes[3] * x + axes[4] * y + axes[5] * z;
      const double w = axes[6] * x + axes[7] * y + axes[8] * z;
      const double s = std::max(std::max(-u, u - length[0]), 0.0), t = std::max(std::max(-v, v - length[1]), 0.0);
      return std::sqrt(s * s + t * t + w * w);
    }
  };
  std::vector<Node> nodes;                             ///< nodes[0] is the root
  std::vector<std::array<Eigen::Vector3d, 3>> corners;  ///< triangle vertices by face index
  int depth = 0;                                       ///< levels of the tree (the root alone: 1)

  /// The face f minimising (distance from p to triangle f, f): on an exact tie of distances the lowest index. A
  /// function of p alone (no hint, no state), so that answers do not depend on what was asked before or by whom.
  int nearestFace(const Eigen::Vector3d& p) const;
};

/// Builds the FCL BVH (OBBRSS) of the triangles of `mesh`.
std::shared_ptr<const FclIndex> buildFclIndex(const TriangleMesh& mesh);
/// The point tree over the hierarchy of `index` (whose mesh is `mesh`).
std::shared_ptr<const PointTree> buildPointTree(const FclIndex& index, const TriangleMesh& mesh);
/// True when the capsule of `radius` around the segment [a, b] intersects a triangle of the BVH.
bool fclCapsuleHits(const FclIndex& index, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius);
/// Distance from the capsule surface to the BVH (<= 0 when they intersect; then only its sign is meaningful).
double fclCapsuleDistance(const FclIndex& index, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius);

struct MeshWallConstraint::Data {
  WallSide side = WallSide::Inside;
  MeshReport report;
  TriangleMesh closed;       ///< the closed surface, faces outward; its first `wall_count` triangles are the wall
  std::size_t wall_count = 0;
  bool caps_are_walls = false;
  double diagonal = 0.0;
  std::vector<Eigen::Vector3d> face_normal;    ///< outward unit normals of `closed`
  std::vector<Eigen::Vector3d> vertex_normal;  ///< angle-weighted pseudo-normals (outward, unnormalised)
  std::unordered_map<std::uint64_t, Eigen::Vector3d> edge_normal;  ///< sum of the two face normals per edge
  std::vector<char> rim_vertex;                ///< vertex on an open end of the wall
  std::shared_ptr<const PointTree> walls;      ///< point tree of the wall triangles (with caps if caps_are_walls)
  std::shared_ptr<const PointTree> surface;    ///< point tree of the whole closed surface (side near open ends)
  std::shared_ptr<const FclIndex> fcl;         ///< FCL BVH of the wall triangles
  /// The wall faces around each vertex (CSR: faces_around[faces_around_start[v] .. faces_around_start[v + 1]]),
  /// the neighbours whose distances the smoothed gap blends.
  std::vector<int> faces_around_start, faces_around;
  /// Coplanar group of each wall face (adjacent faces in one plane share it): the soft minimum counts a tessellated
  /// flat wall once, however many of its triangles are near.
  std::vector<int> face_plane;
  /// Automatic smoothing length: an eighth of the median sagitta of the curved wall edges (see mesh_wall.hpp).
  double default_smoothing = 0.0;

  static std::uint64_t edgeKey(int a, int b) {
    const auto lo = static_cast<std::uint64_t>(a < b ? a : b), hi = static_cast<std::uint64_t>(a < b ? b : a);
    return (lo << 32) | hi;
  }
};

}  // namespace contactrod
