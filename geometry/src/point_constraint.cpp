#include "contactrod/geometry/point_constraint.hpp"

namespace contactrod {

PointConstraint::PointConstraint(std::string id, const Eigen::Vector3d& corner, std::optional<ArcLengthRegion> region)
    : WallConstraint(std::move(id), region, "point"), corner_(corner) {
  requireFinite("point", "position", corner_);
}

SurfaceQuery PointConstraint::query(const Eigen::Vector3d& p) const {
  SurfaceQuery q;
  const Eigen::Vector3d r = p - corner_;
  q.distance = r.norm();
  q.normal = q.distance > 0.0 ? Eigen::Vector3d(r / q.distance) : Eigen::Vector3d::UnitX();
  q.closest = corner_;
  return q;
}

}  // namespace contactrod
