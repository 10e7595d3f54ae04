#pragma once
// A sharp corner of the wall (e.g. the carina of a bifurcation or the rim of an ostium): the robot centreline
// must stay at least r_rod away from the corner point x_o.
#include "contactrod/geometry/wall_constraint.hpp"

namespace contactrod {

/// d(p) = |p - x_o| (never negative), normal = (p - x_o)/|p - x_o|, closest = x_o.
/// At p = x_o the distance is 0 and the normal is an arbitrary unit vector (+x); d is not differentiable there.
class PointConstraint final : public WallConstraint {
 public:
  /// `corner` x_o in world coordinates (m), must be finite.
  PointConstraint(std::string id, const Eigen::Vector3d& corner, std::optional<ArcLengthRegion> region = {});

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "point"; }
  std::unique_ptr<WallConstraint> clone() const override { return std::make_unique<PointConstraint>(*this); }

  const Eigen::Vector3d& corner() const { return corner_; }

 private:
  Eigen::Vector3d corner_;
};

}  // namespace contactrod
