#include "contactrod/geometry/cylinder_constraint.hpp"

#include <Eigen/Geometry>

namespace contactrod {

CylinderConstraint::CylinderConstraint(std::string id, const Eigen::Vector3d& axis_point,
                                       const Eigen::Vector3d& axis_direction, double radius, RobotSide side,
                                       std::optional<ArcLengthRegion> region)
    : WallConstraint(std::move(id), region, "cylinder"), axis_point_(axis_point), radius_(radius), side_(side) {
  requireFinite("cylinder", "axis_point", axis_point_);
  axis_ = requireDirection("cylinder", "axis_direction", axis_direction);
  requireFinite("cylinder", "radius", radius_);
  if (!(radius_ > 0.0)) reject("cylinder", "radius", "must be > 0 (got " + formatValue(radius_) + ")");
}

SurfaceQuery CylinderConstraint::query(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d r = p - axis_point_;
  const Eigen::Vector3d on_axis = axis_point_ + r.dot(axis_) * axis_;  // foot of p on the axis
  Eigen::Vector3d w = p - on_axis;
  w -= w.dot(axis_) * axis_;  // second Gram-Schmidt pass: keeps w normal to the axis even when rho ~ round-off
  const double rho = w.norm();
  const Eigen::Vector3d u = rho > 0.0 ? Eigen::Vector3d(w / rho) : Eigen::Vector3d(axis_.unitOrthogonal());
  return roundWallQuery(on_axis, u, rho, radius_, side_);
}

}  // namespace contactrod
