#pragma once
// All wall-constraint types and a factory that builds them from a plain description (what a scene loader fills).
#include <Eigen/Core>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "contactrod/geometry/cylinder_constraint.hpp"
#include "contactrod/geometry/plane_constraint.hpp"
#include "contactrod/geometry/point_constraint.hpp"
#include "contactrod/geometry/quadric_constraint.hpp"
#include "contactrod/geometry/sphere_constraint.hpp"
#include "contactrod/geometry/wall_constraint.hpp"

namespace contactrod {

/// A wall constraint as written in a scene, before validation. SI units, world frame.
///
/// Parameters by kind (R = required, o = optional):
///   point:             vectors  position (R), solid_axis (o); scalars solid_half_angle (o, rad; given
///                      together: the solid cone behind the corner, see point_constraint.hpp)
///   plane:             vectors  point (R), normal (R, into the free side, any length)
///   sphere:            vectors  centre (R); scalars radius (R); options side (R: "inside" | "outside")
///   cylinder:          vectors  axis_point (R), axis_direction (R); scalars radius (R); options side (R)
///   quadric:           matrices A (R); vectors b (o, default 0), origin (o, default 0); scalars c (R),
///                      free_side (R, +1 or -1); options distance (o: "exact" (default) | "first_order")
///   elliptic_cylinder: vectors axis_point (R), axis_direction (R), first_semi_axis_direction (R);
///                      scalars semi_axis_1 (R), semi_axis_2 (R); options distance (o) - a QuadricConstraint
///                      (kind() "quadric") with the robot inside.
/// A parameter that the kind does not use is an error (it is most likely a typo).
struct ConstraintDescription {
  std::string kind;
  std::string id;  ///< must be non-empty
  std::optional<ArcLengthRegion> region;
  std::map<std::string, double> scalars;
  std::map<std::string, Eigen::Vector3d> vectors;
  std::map<std::string, Eigen::Matrix3d> matrices;
  std::map<std::string, std::string> options;
};

/// The built-in kinds makeConstraint() accepts.
const std::vector<std::string>& constraintKinds();

/// Builds a constraint of a kind implemented outside the geometry library (e.g. "mesh" in contactrod::meshes,
/// which registers itself with registerMeshConstraintKind()). Throws std::invalid_argument like makeConstraint().
using ConstraintFactory = std::function<std::unique_ptr<WallConstraint>(const ConstraintDescription&)>;
/// Registers (or replaces) the factory of a kind that is not built in; thread-safe.
void registerConstraintKind(const std::string& kind, ConstraintFactory factory);
/// The kinds registered with registerConstraintKind(), sorted.
std::vector<std::string> registeredConstraintKinds();

/// Builds and validates one constraint. Throws std::invalid_argument with a message naming the constraint id
/// and the offending kind or parameter.
std::unique_ptr<WallConstraint> makeConstraint(const ConstraintDescription& description);

/// Builds all constraints of a scene; additionally rejects duplicate ids.
std::vector<std::unique_ptr<WallConstraint>> makeConstraints(const std::vector<ConstraintDescription>& descriptions);

}  // namespace contactrod
