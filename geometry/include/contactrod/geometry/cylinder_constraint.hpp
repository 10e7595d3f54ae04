#pragma once
// A straight circular vessel segment (robot inside) or a straight circular rod/strut obstacle (robot outside).
#include "contactrod/geometry/wall_constraint.hpp"

namespace contactrod {

/// Infinite circular cylinder with axis through `axis_point` a along the unit direction e, radius R.
/// Radial vector w = (p - a) - ((p - a).e) e, rho = |w|, u = w/rho:
///   inside:  d = R - rho, normal = -u;      outside: d = rho - R, normal = u;
///   closest = a + ((p - a).e) e + R u.
/// Exact everywhere. On the axis (rho = 0, where d is not differentiable) u is a fixed unit vector normal to e,
/// so no NaN appears.
class CylinderConstraint final : public WallConstraint {
 public:
  /// `axis_point` (m) finite, `axis_direction` non-zero (normalised here), `radius` (m) finite and > 0.
  CylinderConstraint(std::string id, const Eigen::Vector3d& axis_point, const Eigen::Vector3d& axis_direction,
                     double radius, RobotSide side, std::optional<ArcLengthRegion> region = {});

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "cylinder"; }
  std::unique_ptr<WallConstraint> clone() const override { return std::make_unique<CylinderConstraint>(*this); }

  const Eigen::Vector3d& axisPoint() const { return axis_point_; }
  /// Unit axis direction.
  const Eigen::Vector3d& axisDirection() const { return axis_; }
  double radius() const { return radius_; }
  RobotSide side() const { return side_; }

 private:
  Eigen::Vector3d axis_point_;
  Eigen::Vector3d axis_;
  double radius_;
  RobotSide side_;
};

}  // namespace contactrod
