#pragma once
// The vessel wall as a triangle mesh: a WallConstraint of kind "mesh" (MODEL.md §6). The signed distance is the
// Euclidean distance to the nearest wall triangle (CGAL AABB tree), positive on the free side; the side is taken
// from the angle-weighted pseudo-normal of the nearest feature (face, edge or vertex) of the closed (capped)
// surface, which is exact for a closed, consistently oriented manifold (Baerentzen and Aanaes 2005). Candidate
// contact regions come from an FCL BVH against a capsule chain along the shape. CGAL and FCL stay in
// meshes/src/mesh_wall.cpp and meshes/src/capsule_chain.cpp.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "contactrod/geometry/constraints.hpp"
#include "contactrod/geometry/wall_constraint.hpp"
#include "contactrod/meshes/triangle_mesh.hpp"

namespace contactrod {

/// Clearance of one capsule of a capsule chain (see MeshWallConstraint::capsuleClearances).
struct CapsuleClearance {
  double s0 = 0.0, s1 = 0.0;  ///< arc lengths of the segment ends, m
  double clearance = 0.0;     ///< distance from the capsule surface to the wall, m (< 0: touching or past it)
  bool exact = false;         ///< true when computed by FCL; false when a cheaper lower bound already exceeded the cut-off
};

class MeshWallConstraint final : public WallConstraint {
 public:
  /// `mesh`: a repaired wall (repairMesh/importMesh; metres, faces pointing out of the lumen). `side`: Inside
  /// for a robot in the lumen (the free side is the enclosed volume), Outside for an obstacle. `caps_are_walls`:
  /// whether the caps closing the open ends of the input act as walls too (they always decide the side).
  MeshWallConstraint(std::string id, const RepairedMesh& mesh, WallSide side = WallSide::Inside,
                     std::optional<ArcLengthRegion> region = std::nullopt, bool caps_are_walls = false);

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  double distance(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "mesh"; }
  std::unique_ptr<WallConstraint> clone() const override;

  /// Capsule chain: the segment between consecutive shape nodes, of radius max(radii[i], radii[i+1]), against
  /// the wall BVH. An interval [s_i, s_i+1] is a candidate when its capsule comes within `margin` of the wall or
  /// either node is past the wall. Returns sorted, merged intervals.
  std::vector<ArcLengthRegion> candidateRegions(const std::vector<Eigen::Vector3d>& positions,
                                                const std::vector<double>& s, const std::vector<double>& radii,
                                                double margin) const override;
  /// Per-segment clearances of the capsule chain; segments whose lower bound (from the node distances) is at
  /// least `cutoff` are not sent to FCL (clearance = that bound, exact = false).
  std::vector<CapsuleClearance> capsuleClearances(const std::vector<Eigen::Vector3d>& positions,
                                                  const std::vector<double>& s, const std::vector<double>& radii,
                                                  double cutoff) const;

  WallSide side() const;
  std::size_t triangleCount() const;  ///< wall triangles (those that act as walls)
  const MeshReport& report() const;

  /// The shared immutable mesh data (private to meshes/src); clones and constraints built from the same file share it.
  struct Data;
  MeshWallConstraint(std::string id, std::shared_ptr<const Data> data, std::optional<ArcLengthRegion> region);

 private:
  std::shared_ptr<const Data> data_;
};

/// Registers kind "mesh" with makeConstraint() (idempotent). Parameters of a "mesh" ConstraintDescription:
///   options  file (R: path; relative paths are relative to the working directory - the scene loader makes them
///            relative to the scene file), side (o: "inside" (default) | "outside"), caps (o: "open" (default,
///            the caps of open ends only decide the side) | "walls" (they push too))
///   scalars  scale (R: file units to metres, e.g. 0.001 for mm)
///   vectors  offset (o: added after scaling, m)
/// Imported meshes are cached by file, modification time and scale, so that loading a scene and building its
/// walls reads each file once.
void registerMeshConstraintKind();

/// Builds a MeshWallConstraint from such a description (what the registered factory calls).
std::unique_ptr<WallConstraint> makeMeshConstraint(const ConstraintDescription& description);

}  // namespace contactrod
