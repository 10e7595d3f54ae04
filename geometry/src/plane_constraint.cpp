#include "contactrod/geometry/plane_constraint.hpp"

namespace contactrod {

PlaneConstraint::PlaneConstraint(std::string id, const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                                 std::optional<ArcLengthRegion> region)
    : WallConstraint(std::move(id), region, "plane"), point_(point) {
  requireFinite("plane", "point", point_);
  normal_ = requireDirection("plane", "normal", normal);
}

SurfaceQuery PlaneConstraint::query(const Eigen::Vector3d& p) const {
  SurfaceQuery q;
  q.distance = normal_.dot(p - point_);
  q.normal = normal_;
  q.closest = p - q.distance * normal_;
  return q;
}

}  // namespace contactrod
