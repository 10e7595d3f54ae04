#pragma once
// A spherical wall: the lumen of an aneurysm sac or a ventricle (robot inside), or a spherical obstacle such
// as a calcification (robot outside).
#include "contactrod/geometry/wall_constraint.hpp"

namespace contactrod {

/// Sphere of centre c and radius R. With r = |p - c| and u = (p - c)/r:
///   inside:  d = R - r, normal = -u;      outside: d = r - R, normal = u;      closest = c + R u (both sides).
/// Exact everywhere. At p = c (d not differentiable there) u is taken as +x, so no NaN appears.
class SphereConstraint final : public WallConstraint {
 public:
  /// `centre` (m) must be finite, `radius` (m) finite and > 0.
  SphereConstraint(std::string id, const Eigen::Vector3d& centre, double radius, RobotSide side,
                   std::optional<ArcLengthRegion> region = {});

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "sphere"; }
  std::unique_ptr<WallConstraint> clone() const override { return std::make_unique<SphereConstraint>(*this); }

  const Eigen::Vector3d& centre() const { return centre_; }
  double radius() const { return radius_; }
  RobotSide side() const { return side_; }

 private:
  Eigen::Vector3d centre_;
  double radius_;
  RobotSide side_;
};

}  // namespace contactrod
