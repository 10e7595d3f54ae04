#pragma once
// Constraint extraction (issue 5 item 2): fits planes, spheres and cylinders to the wall (CGAL Efficient RANSAC,
// then a least-squares refinement on the inliers), quadrics to the smooth curved patches none of them explains
// (Taubin + Sampson refinement), and points to sharp ridges that protrude into the lumen (the inner corner of a
// bend or bifurcation), and writes them as a scene `environment:` block.
#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "contactrod/geometry/constraints.hpp"
#include "contactrod/meshes/triangle_mesh.hpp"

namespace contactrod {

struct ExtractionOptions {
  /// Only wall points inside this box (min, max; m) are used; none = the whole wall.
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> roi;
  WallSide side = WallSide::Inside;  ///< the robot is in the lumen
  double epsilon = 0.005;            ///< RANSAC inlier distance, relative to the bounding-box diagonal
  double cluster_epsilon = 0.02;     ///< RANSAC connectivity distance, relative to the diagonal
  double normal_threshold = 0.9;     ///< RANSAC |cos| between point normal and shape normal
  double min_support = 0.02;         ///< smallest shape, as a fraction of the points used
  double sharp_angle_deg = 45.0;     ///< edges whose faces turn by more than this are sharp
  std::size_t min_points = 20000;    ///< area-weighted samples are added to the vertices up to this many points
  bool planes = true, spheres = true, cylinders = true, corners = true;
  /// Fit a quadric to each smooth patch (faces connected across edges that are not sharp) that no single plane,
  /// sphere or cylinder covers (see quadric_coverage) and that the quadric fits (see quadric_rms).
  bool quadrics = true;
  /// A patch is left to the simpler shapes when one of them has at least this fraction of its points.
  double quadric_coverage = 0.9;
  /// A quadric is accepted when its rms distance to the patch is at most this fraction of the RANSAC epsilon and
  /// at least 95 % of the points are within epsilon (the inlier test RANSAC applies to its shapes).
  double quadric_rms = 0.5;
  unsigned seed = 1;  ///< RANSAC and sampling are deterministic for a given seed
};

/// One fitted constraint: the scene description (SI, world frame) plus how well it fits and where it came from.
struct FittedConstraint {
  ConstraintDescription description;
  double rms_residual = 0.0;  ///< root-mean-square distance of its source points to the fitted surface, m
  double max_residual = 0.0;  ///< largest such distance, m
  std::size_t support = 0;    ///< source points (vertices and samples; sharp-edge vertices for a corner)
  Eigen::Vector3d region_min = Eigen::Vector3d::Zero(), region_max = Eigen::Vector3d::Zero();  ///< their box, m
  Eigen::Vector3d region_centroid = Eigen::Vector3d::Zero();
  std::string method;  ///< e.g. "RANSAC + least squares", "sharp ridge (reflex edges > 45 deg)"
  /// Fraction of the wall's vertices that lie past this constraint (deeper than the RANSAC epsilon): a fitted
  /// plane, sphere or cylinder is unbounded, and where the lumen extends beyond it (the inner walls of a bend, the
  /// branches of a bifurcation) it would cut the lumen off. Such entries need a `region` before they can be used;
  /// environmentYaml() writes them commented out.
  double cut_fraction = 0.0;
  bool cutsLumen() const { return cut_fraction > 0.0; }
};

/// Extracts the constraints of a repaired wall (metres). The caps added to close open ends are not used. Throws
/// MeshError when the region of interest holds no wall.
std::vector<FittedConstraint> extractConstraints(const RepairedMesh& mesh, const ExtractionOptions& options = {});

/// Least-squares refinements used after RANSAC (exposed for tests). Points in m; they return the parameters and
/// fill the residuals (rms, max) of the points.
struct PlaneFit { Eigen::Vector3d point, normal; double rms = 0, max = 0; };
struct SphereFit { Eigen::Vector3d centre; double radius = 0, rms = 0, max = 0; };
struct CylinderFit { Eigen::Vector3d axis_point, axis_direction; double radius = 0, rms = 0, max = 0; };
PlaneFit fitPlane(const std::vector<Eigen::Vector3d>& points);
SphereFit fitSphere(const std::vector<Eigen::Vector3d>& points);
/// Gauss-Newton from an initial axis (point, direction) and radius.
CylinderFit fitCylinder(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& axis_point,
                        const Eigen::Vector3d& axis_direction, double radius);
/// F(x) = (x - origin)^T A (x - origin) + b^T (x - origin) + c, scaled so that |grad F| = 1 on average over the
/// points (F is then close to the signed distance near the wall); rms and max are exact Euclidean distances of
/// the points to F = 0. `valid` is false for too few points or a degenerate or empty quadric.
struct QuadricFit {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double c = 0.0, rms = 0.0, max = 0.0;
  bool valid = false;
};
/// Taubin's algebraic fit (the generalised eigenproblem of the monomial moments against their gradient moments),
/// refined by minimising the Sampson distance F/|grad F| with Ceres (coefficients on the unit sphere) when the
/// algebraic fit is within `refine_below` (m, rms) of the points.
QuadricFit fitQuadric(const std::vector<Eigen::Vector3d>& points,
                      double refine_below = std::numeric_limits<double>::infinity());

/// The `environment:` block (YAML): one flow map per constraint, preceded by a comment with its fit residual and
/// source region; `header` lines are written as comments first. Constraints that cut the lumen (cutsLumen()) are
/// written as comments, so that the block can be included as it is.
std::string environmentYaml(const std::vector<FittedConstraint>& constraints, const std::vector<std::string>& header);

}  // namespace contactrod
