#pragma once
// Private: the shared, immutable data of a MeshWallConstraint. The CGAL AABB tree and the FCL BVH are opaque here
// so that each is compiled in one translation unit only (mesh_wall.cpp, capsule_chain.cpp).
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "contactrod/meshes/mesh_wall.hpp"

namespace contactrod {

struct AabbIndex;  // mesh_wall.cpp
struct FclIndex;   // capsule_chain.cpp

/// Builds the FCL BVH (OBBRSS) of the triangles of `mesh`.
std::shared_ptr<const FclIndex> buildFclIndex(const TriangleMesh& mesh);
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
  std::shared_ptr<const AabbIndex> walls;      ///< AABB tree of the wall triangles (with caps if caps_are_walls)
  std::shared_ptr<const AabbIndex> surface;    ///< AABB tree of the whole closed surface (side near open ends)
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
