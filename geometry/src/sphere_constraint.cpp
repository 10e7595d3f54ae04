#include "contactrod/geometry/sphere_constraint.hpp"

namespace contactrod {

SphereConstraint::SphereConstraint(std::string id, const Eigen::Vector3d& centre, double radius, RobotSide side,
                                   std::optional<ArcLengthRegion> region)
    : WallConstraint(std::move(id), region, "sphere"), centre_(centre), radius_(radius), side_(side) {
  requireFinite("sphere", "centre", centre_);
  requireFinite("sphere", "radius", radius_);
  if (!(radius_ > 0.0)) reject("sphere", "radius", "must be > 0 (got " + formatValue(radius_) + ")");
}

SurfaceQuery SphereConstraint::query(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d r = p - centre_;
  const double rn = r.norm();
  const Eigen::Vector3d u = rn > 0.0 ? Eigen::Vector3d(r / rn) : Eigen::Vector3d::UnitX();
  return roundWallQuery(centre_, u, rn, radius_, side_);
}

}  // namespace contactrod
