#pragma once
// A wall given by an implicit quadric surface: elliptic vessel cross-sections, tapering (conical) segments,
// flaring (hyperboloidal) segments, or a local quadric fit of a curved wall patch (e.g. the outer wall of a bend).
#include <Eigen/Core>

#include "contactrod/geometry/wall_constraint.hpp"

namespace contactrod {

/// How QuadricConstraint::query() measures the distance.
enum class QuadricDistance {
  /// d = s F(p)/|grad F(p)| (first-order, "Sampson" estimate) and normal = grad d, the exact gradient of that
  /// estimate. Exact on the surface (d = 0, normal = the unit surface normal); away from it d deviates from the
  /// Euclidean distance by O(d^2 * curvature) and |normal| = 1 + O(d * curvature). Unbounded where grad F = 0
  /// off the surface (the axis of an elliptic cylinder, the centre of an ellipsoid): there d = +-infinity and
  /// normal = 0. Cheap, smooth, no iteration for d and normal.
  FirstOrder,
  /// Exact signed Euclidean distance to the orthogonal foot point x* (the nearest surface point):
  /// d = n . (p - x*), normal = s grad F(x*)/|grad F(x*)| (unit). This normal is the exact gradient of d wherever
  /// the nearest point is unique; d is continuous everywhere and only kinks on the medial set (e.g. the axis of a
  /// cylinder), like the exact cylinder and sphere types. Costs a safeguarded 1-D Newton solve.
  Exact
};

/// Wall F(x) = y^T A y + b^T y + c = 0 with y = x - origin (A symmetric, symmetrised if not), free side s F > 0
/// for the given free_side s = +1 or -1.
///
/// query(p) returns, in both distance modes, the exact orthogonal foot point as `closest`: the global minimiser of
/// |x - p| over F(x) = 0. In the principal frame of A the Lagrange condition gives
/// x = (I + 2 lambda A)^-1 (p - lambda b); the global minimum is the unique root of F(x(lambda)) in the interval where I + 2 lambda A is positive
/// semi-definite (the optimality condition of a distance problem with one quadratic constraint), found by a
/// safeguarded Newton iteration (typically 5-10 steps, ~0.3 us), with the degenerate "hard case" (p on the medial
/// set, e.g. the axis of a cylinder, where the nearest point is not unique) handled explicitly. So `closest` lies on
/// the surface to round-off in both modes; in FirstOrder mode it is NOT p - d * normal away from the surface.
///
/// The first-order estimate is invariant to scaling F by a constant but depends on which F describes a surface:
/// for a circular cylinder of radius R written as F = rho^2/R^2 - 1, d = (R^2 - rho^2)/(2 rho) (inside) against the
/// exact R - rho, i.e. a relative error (R - rho)/(2 rho); for A = k I (sphere) the same holds with rho = |p - c|.
class QuadricConstraint final : public WallConstraint {
 public:
  /// F(x) = x^T A x + b^T x + c (origin at the world origin).
  QuadricConstraint(std::string id, const Eigen::Matrix3d& A, const Eigen::Vector3d& b, double c, int free_side,
                    QuadricDistance mode = QuadricDistance::FirstOrder, std::optional<ArcLengthRegion> region = {});
  /// F(x) = (x - origin)^T A (x - origin) + b^T (x - origin) + c. Writing the quadric about a point near the
  /// surface avoids the cancellation of large coefficients in SI units far from the world origin.
  QuadricConstraint(std::string id, const Eigen::Vector3d& origin, const Eigen::Matrix3d& A, const Eigen::Vector3d& b,
                    double c, int free_side, QuadricDistance mode = QuadricDistance::FirstOrder,
                    std::optional<ArcLengthRegion> region = {});

  /// Elliptic cylinder, robot inside: axis through `axis_point` along `axis_direction` (normalised), semi-axis
  /// `semi_axis_1` along `first_semi_axis_direction` (its component normal to the axis, normalised) and
  /// `semi_axis_2` along axis x first direction. F = (y.u)^2/a1^2 + (y.v)^2/a2^2 - 1 about the axis point, s = -1.
  static QuadricConstraint ellipticCylinder(std::string id, const Eigen::Vector3d& axis_point,
                                            const Eigen::Vector3d& axis_direction, double semi_axis_1,
                                            double semi_axis_2, const Eigen::Vector3d& first_semi_axis_direction,
                                            QuadricDistance mode = QuadricDistance::FirstOrder,
                                            std::optional<ArcLengthRegion> region = {});

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  /// In FirstOrder mode this skips the nearest-point iteration (no `closest`).
  double distance(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "quadric"; }
  bool isExactDistance() const override { return mode_ == QuadricDistance::Exact; }
  std::unique_ptr<WallConstraint> clone() const override { return std::make_unique<QuadricConstraint>(*this); }

  /// F(x).
  double implicitValue(const Eigen::Vector3d& x) const;
  /// grad F(x) = 2 A (x - origin) + b.
  Eigen::Vector3d implicitGradient(const Eigen::Vector3d& x) const;
  /// The nearest point of the surface to p (the `closest` of query()).
  Eigen::Vector3d footPoint(const Eigen::Vector3d& p) const;

  const Eigen::Matrix3d& A() const { return A_; }
  const Eigen::Vector3d& b() const { return b_; }
  double c() const { return c_; }
  const Eigen::Vector3d& origin() const { return origin_; }
  /// s = +1: the free side is F > 0; s = -1: F < 0.
  int freeSide() const { return free_side_; }
  QuadricDistance distanceMode() const { return mode_; }

 private:
  void validate(const Eigen::Matrix3d& A_given, const Eigen::Vector3d& b_given, double c_given, int free_side);

  Eigen::Vector3d origin_;
  Eigen::Matrix3d A_;
  Eigen::Vector3d b_;
  double c_ = 0.0;
  int free_side_ = 1;
  QuadricDistance mode_;
  // Principal frame of A: A = Q diag(mu) Q^T, beta = Q^T b.
  Eigen::Matrix3d Q_;
  Eigen::Vector3d mu_;
  Eigen::Vector3d beta_;
};

}  // namespace contactrod
