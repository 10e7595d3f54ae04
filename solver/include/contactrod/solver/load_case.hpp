#pragma once
// What one equilibrium problem applies to the robot: base pose, cable tensions, external loads (SI, world).
#include <optional>
#include <vector>

#include "contactrod/model/material.hpp"
#include "contactrod/model/quaternion.hpp"

namespace contactrod {

/// A dead point force at the centreline point p(s), 0 < s <= L, world frame (hanging weights, known loads).
struct PointLoad {
  double s = 0.0;
  Vec3 force = Vec3::Zero();
};

struct LoadCase {
  Vec3 base_position = Vec3::Zero();
  Quat base_orientation = quatIdentity();  ///< (w, x, y, z)
  std::vector<double> tensions;            ///< proximal tension T_0 per cable, N
  Vec3 tip_force = Vec3::Zero();           ///< world frame, N
  Vec3 tip_moment = Vec3::Zero();          ///< world frame, N m
  std::vector<PointLoad> point_loads;
  Branch branch = Branch::Loading;  ///< material and friction branch of this step (MODEL.md §4, §5)
  /// Uncertain model quantities that an estimate varies from solve to solve (MODEL.md §8):
  /// every stiffness and stress-strain curve of the robot scaled by this factor (> 0) ...
  double stiffness_scale = 1.0;
  /// ... and, when set, the friction coefficient of every cable in place of the robot's own.
  std::optional<double> friction;

  /// The same loads scaled by lambda (base pose and branch unchanged): load continuation.
  LoadCase scaled(double lambda) const {
    LoadCase c = *this;
    for (double& t : c.tensions) t *= lambda;
    c.tip_force *= lambda;
    c.tip_moment *= lambda;
    for (PointLoad& p : c.point_loads) p.force *= lambda;
    return c;
  }
};

}  // namespace contactrod
