#pragma once
// A sharp corner of the wall (e.g. the carina of a bifurcation or the rim of an ostium): the robot centreline
// must stay at least r_rod away from the corner point x_o.
#include <optional>

#include "contactrod/geometry/wall_constraint.hpp"

namespace contactrod {

/// The solid behind a corner: a circular cone with its apex at the corner, `axis` (unit) pointing into the
/// solid and `half_angle` in (0, pi/2). A corner of a vessel wall is the tip of a solid (a septum, a
/// carina) with lumen on one side only; the cone says which side.
struct CornerSolid {
  Eigen::Vector3d axis;
  double half_angle;
};

/// Without a solid: d(p) = |p - x_o| (never negative), normal = (p - x_o)/|p - x_o|, closest = x_o. At
/// p = x_o the distance is 0 and the normal is an arbitrary unit vector (+x); d is not differentiable there.
///
/// With a solid cone (apex x_o, axis a, half-angle alpha): d is the exact signed distance to the cone,
/// negative inside it. With r = p - x_o, t = a.r (along the axis), rho = |r - t a| (off the axis, unit
/// direction e), in the meridian half-plane (t, rho) the cone is the wedge below the generator
/// f = (cos alpha, sin alpha), whose outward normal is m = (-sin alpha, cos alpha):
///   - f.(t, rho) < 0 (the apex is the nearest point of the cone): d = |r|, normal r/|r|, as without a solid;
///   - otherwise (beside the cone, or inside it): d = m.(t, rho) = rho cos alpha - t sin alpha, the distance to
///     the nearest generator (negative inside), normal -sin alpha a + cos alpha e.
/// Both branches agree, with their gradients, where f.(t, rho) = 0, so d is C1 outside the cone. A rod that
/// has swung through the corner into the solid thus sees a negative gap instead of an open one on the far side.
class PointConstraint final : public WallConstraint {
 public:
  /// `corner` x_o in world coordinates (m), must be finite; `solid` optional (axis any non-zero length,
  /// half-angle in (0, pi/2) rad).
  PointConstraint(std::string id, const Eigen::Vector3d& corner, std::optional<ArcLengthRegion> region = {},
                  std::optional<CornerSolid> solid = {});

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "point"; }
  std::unique_ptr<WallConstraint> clone() const override { return std::make_unique<PointConstraint>(*this); }

  const Eigen::Vector3d& corner() const { return corner_; }
  /// The solid behind the corner (axis normalised), if given.
  const std::optional<CornerSolid>& solid() const { return solid_; }

 private:
  Eigen::Vector3d corner_;
  std::optional<CornerSolid> solid_;
  double cos_half_ = 1.0, sin_half_ = 0.0;  ///< of the solid's half angle (query runs for every candidate node)
};

}  // namespace contactrod
