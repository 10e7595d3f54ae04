#pragma once
// The vessel wall as a triangle mesh: a WallConstraint of kind "mesh" (MODEL.md §6). The signed distance is the
// Euclidean distance to the nearest wall triangle (a point search over the bounding-volume hierarchy FCL builds),
// positive on the free side; the side is taken from the angle-weighted pseudo-normal of the nearest feature (face,
// edge or vertex) of the closed (capped) surface, which is exact for a closed, consistently oriented manifold
// (Baerentzen and Aanaes 2005). Candidate contact regions come from that FCL BVH against a capsule chain along the
// shape. FCL stays in meshes/src/capsule_chain.cpp.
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

/// How the mesh wall smooths its gap across the edges of the facets.
///
/// The exact distance to a faceted wall is the smallest of the distances to its triangles; inside a curved
/// vessel its gradient (the contact normal) jumps by the dihedral angle where the nearest triangle changes, and a
/// robot node pressed into such a valley has no single normal that balances it (the semismooth Newton solve
/// stalls). With smoothing the gap is the soft minimum of the distances d_f to the triangles around the nearest
/// one (one per coplanar group), S = -tau ln sum_f exp(-d_f / tau) (log-sum-exp): infinitely differentiable
/// wherever the triangle distances are, its normal the exp(-d_f/tau)-weighted mean of their unit directions,
/// turning continuously from face to face over a band of a few tau / dihedral angle, and never above the exact
/// distance, by at most tau ln k for k triangles equally near (and by a negligible exp(-x) tau where the others
/// are x tau further). Within 8 tau of the wall the exact distance is blended back in (C1 smoothstep), so that
/// the gap is continuous through the wall and exactly 0 on it (there the normal keeps the kinks of the facets).
/// `normal` is the exact gradient of this gap (its length is below 1 by O(dihedral angle^2) where it turns).
struct MeshSmoothing {
  bool enabled = true;
  /// tau, m; 0 = automatic: an eighth of the median sagitta w phi / 8 of the wall edges that are curved but not
  /// sharp (phi the dihedral angle, w the mean height of the two faces over the edge), i.e. of the tessellation
  /// error of a tessellated smooth wall: small enough that near the middle of a facet (where the facets are
  /// furthest from the true wall) the neighbouring facets, about 16 tau further at the contact offset, lower the
  /// gap by nothing measurable, so that it stays within the tessellation error of the true wall. A larger tau
  /// turns the normal over a wider band, at the price of a gap up to tau ln 2 lower near the facet edges.
  double length = 0.0;
};

class MeshWallConstraint final : public WallConstraint {
 public:
  /// `mesh`: a repaired wall (repairMesh/importMesh; metres, faces pointing out of the lumen). `side`: Inside
  /// for a robot in the lumen (the free side is the enclosed volume), Outside for an obstacle. `caps_are_walls`:
  /// whether the caps closing the open ends of the input act as walls too (they always decide the side).
  MeshWallConstraint(std::string id, const RepairedMesh& mesh, WallSide side = WallSide::Inside,
                     std::optional<ArcLengthRegion> region = std::nullopt, bool caps_are_walls = false,
                     MeshSmoothing smoothing = {});

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  double distance(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "mesh"; }
  /// Exact Euclidean distance only without smoothing.
  bool isExactDistance() const override { return smoothing_ == 0.0; }
  /// The signed distance to the capped (closed) surface, with or without smoothing: the wall's distance takes its
  /// sign from that surface, and jumps across an open end, where only the cap lies between the two sides.
  std::optional<double> freeSideDistance(const Eigen::Vector3d& p) const override;
  /// tau ln 64: the soft minimum of at most 64 faces of the closed surface lies at most that far below the distance
  /// to it, and so does its blend with the exact distance near the wall; 0 without smoothing.
  double freeSideSlack() const override;
  /// False: the distance to the wall alone jumps across an open end; the capped surface's does not.
  bool distanceIsFreeSideDistance() const override { return false; }
  /// The smoothing length tau in use (m); 0 = the exact distance.
  double smoothingLength() const { return smoothing_; }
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
  MeshWallConstraint(std::string id, std::shared_ptr<const Data> data, std::optional<ArcLengthRegion> region,
                     MeshSmoothing smoothing);

 private:
  std::shared_ptr<const Data> data_;
  double smoothing_ = 0.0;  ///< tau, m (0: exact distance)
};

/// Registers kind "mesh" with makeConstraint() (idempotent). Parameters of a "mesh" ConstraintDescription:
///   options  file (R: path; relative paths are relative to the working directory - the scene loader makes them
///            relative to the scene file), side (o: "inside" (default) | "outside"), caps (o: "open" (default,
///            the caps of open ends only decide the side) | "walls" (they push too)), smooth_normals (o: "true"
///            (default) | "false": MeshSmoothing::enabled)
///   scalars  scale (R: file units to metres, e.g. 0.001 for mm), smoothing (o: MeshSmoothing::length, m, > 0)
///   vectors  offset (o: added after scaling, m)
/// Imported meshes are cached by file, modification time and scale, so that loading a scene and building its
/// walls reads each file once.
void registerMeshConstraintKind();

/// Builds a MeshWallConstraint from such a description (what the registered factory calls).
std::unique_ptr<WallConstraint> makeMeshConstraint(const ConstraintDescription& description);

}  // namespace contactrod
