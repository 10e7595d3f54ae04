#pragma once
// Code-generated phantoms (closed triangle meshes, faces outward, in millimetres) in the spirit of the reference
// paper's vessels: A, a sharp inner corner plus a flat wall; B, a curved wall plus a flat wall. Also the simple
// solids the tests and benchmarks use.
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "contactrod/meshes/triangle_mesh.hpp"

namespace contactrod {

/// Closed prism: a simple polygon `outline` (2D, counter-clockwise, star-shaped with respect to `kernel`) in the
/// plane spanned by `u` and `v`, extruded along w = u x v over [0, length]. Edges of the outline are split to at
/// most `spacing`, the extrusion too; the two end faces are fans around `kernel`.
/// Without a kernel (std::nullopt) the end faces are left open: repairMesh() caps them (any simple polygon).
TriangleMesh extrudedPolygon(const std::vector<Eigen::Vector2d>& outline, const std::optional<Eigen::Vector2d>& kernel,
                             double length, double spacing, const Eigen::Vector3d& u = Eigen::Vector3d::UnitX(),
                             const Eigen::Vector3d& v = Eigen::Vector3d::UnitY());

/// The vessels of the paper's case scenes (scenes/case1_point_plane.yaml, case2_curved_plane.yaml) as meshes, mm,
/// world frame of those scenes: a hairpin channel in the x-z plane, extruded over y in [-4, 4] with its two y ends
/// left open (repairMesh caps them; with `caps: open` they decide the side only). Branch 1 (x in [-2.32, 2.32])
/// rises from the floor z = -1 around the robot, turns over a septum and comes down branch 2, whose far wall is a
/// plane (x = 6.40 mm in case 1, 6.62 mm in case 2); the roof is z = 30.
/// Case 1: the septum is 0.5 mm thick with a flat top at z = 19: its left top edge (2.32, y, 19) is the sharp
/// corner (the scene's point constraint). Case 2: the septum spans x in [2, 4] and its top is the upper half of
/// the ellipse of semi-axes 1 mm (x) and 1.5 mm (z) about (3, 17.6) (the scene's quadric).
TriangleMesh case1Vessel(double spacing = 0.25);
TriangleMesh case2Vessel(double spacing = 0.25);

/// Vessel A: an L-shaped channel of rectangular cross-section in the x-z plane, extruded over y in [-depth/2,
/// depth/2]. The vertical arm x in [-width/2, width/2], z in [0, rise + width] meets the arm that turns to +x,
/// z in [rise, rise + width], x up to width/2 + reach. The sharp inner corner (a ridge along y) is at
/// x = width/2, z = rise; the flat outer wall of the bend is x = -width/2 and the roof z = rise + width.
struct VesselAParameters {
  double width = 4.0, depth = 6.0, rise = 14.0, reach = 12.0;  // mm
  double spacing = 0.4;                                          // mm, largest edge of the tessellation
};
TriangleMesh vesselA(const VesselAParameters& p = {});
/// The sharp inner corner of vessel A (the ridge midpoint), mm.
Eigen::Vector3d vesselACorner(const VesselAParameters& p = {});

/// Vessel B: a D-shaped tube along z over [0, length]: a circular wall of `radius` about the z axis on the side
/// x < flat_offset, closed by the flat wall x = flat_offset (|flat_offset| < radius).
struct VesselBParameters {
  double radius = 4.0, flat_offset = 2.0, length = 30.0;  // mm
  double spacing = 0.4;                                   // mm
};
TriangleMesh vesselB(const VesselBParameters& p = {});

/// A circular cylinder of `radius` about the z axis, z in [0, length], its circle a regular `sides`-gon.
TriangleMesh tessellatedCylinder(double radius, double length, int sides, double spacing);
/// A sphere about the origin, an icosahedron subdivided `levels` times, vertices on the sphere.
TriangleMesh icoSphere(double radius, int levels);
/// An axis-aligned box [min, max] with faces split to at most `spacing`.
TriangleMesh box(const Eigen::Vector3d& min, const Eigen::Vector3d& max, double spacing);

}  // namespace contactrod
