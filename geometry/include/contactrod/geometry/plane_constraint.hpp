#pragma once
// An unbounded planar wall (a flat vessel floor, the wall of a phantom, a table the robot rests on).
#include "contactrod/geometry/wall_constraint.hpp"

namespace contactrod {

/// Plane through `point` a with unit normal m pointing into the free side: d(p) = m . (p - a), normal = m,
/// closest = p - d m. Exact everywhere.
class PlaneConstraint final : public WallConstraint {
 public:
  /// `point` a (m) and `normal` (any non-zero length; normalised here) must be finite.
  PlaneConstraint(std::string id, const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                  std::optional<ArcLengthRegion> region = {});

  SurfaceQuery query(const Eigen::Vector3d& p) const override;
  std::string kind() const override { return "plane"; }
  std::unique_ptr<WallConstraint> clone() const override { return std::make_unique<PlaneConstraint>(*this); }

  const Eigen::Vector3d& point() const { return point_; }
  /// Unit normal into the free side.
  const Eigen::Vector3d& normal() const { return normal_; }

 private:
  Eigen::Vector3d point_;
  Eigen::Vector3d normal_;
};

}  // namespace contactrod
