#include "contactrod/geometry/point_constraint.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace contactrod {

PointConstraint::PointConstraint(std::string id, const Eigen::Vector3d& corner, std::optional<ArcLengthRegion> region,
                                 std::optional<CornerSolid> solid)
    : WallConstraint(std::move(id), region, "point"), corner_(corner), solid_(solid) {
  requireFinite("point", "position", corner_);
  if (solid_) {
    solid_->axis = requireDirection("point", "solid_axis", solid_->axis);
    requireFinite("point", "solid_half_angle", solid_->half_angle);
    if (!(solid_->half_angle > 0.0 && solid_->half_angle < 0.5 * M_PI))
      reject("point", "solid_half_angle", "must lie in (0, pi/2) rad (got " + formatValue(solid_->half_angle) + ")");
    cos_half_ = std::cos(solid_->half_angle);
    sin_half_ = std::sin(solid_->half_angle);
  }
}

SurfaceQuery PointConstraint::query(const Eigen::Vector3d& p) const {
  SurfaceQuery q;
  const Eigen::Vector3d r = p - corner_;
  q.closest = corner_;
  if (solid_) {
    // The meridian half-plane of p (header): axial t, radial rho along e.
    const Eigen::Vector3d& a = solid_->axis;
    const double t = a.dot(r);
    const Eigen::Vector3d w = r - t * a;
    const double rho = w.norm();
    const Eigen::Vector3d e = rho > 0.0 ? Eigen::Vector3d(w / rho) : a.unitOrthogonal();
    const double c = cos_half_, s = sin_half_;
    if (t * c + rho * s >= 0.0) {  // a generator is nearest: beside or inside the cone
      q.distance = rho * c - t * s;
      q.normal = -s * a + c * e;
      q.closest = p - q.distance * q.normal;
      return q;
    }
  }
  q.distance = r.norm();
  q.normal = q.distance > 0.0 ? Eigen::Vector3d(r / q.distance) : Eigen::Vector3d::UnitX();
  return q;
}

}  // namespace contactrod
