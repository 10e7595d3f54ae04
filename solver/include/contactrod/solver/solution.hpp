#pragma once
// The result of one equilibrium solve: an honest status plus the state along the rod.
#include <string>
#include <vector>

#include "contactrod/model/quaternion.hpp"
#include "contactrod/solver/contact.hpp"

namespace contactrod {

enum class SolveStatus { Converged, NotConverged, Diverged, FrictionLock, InvalidInput };
const char* toString(SolveStatus status);

/// State at one node of the integration grid. Forces and moments are the internal ones (distal part on
/// proximal part), world frame; strains are body-frame.
struct RodNode {
  double s = 0.0;
  Vec3 position = Vec3::Zero();
  Quat quaternion = quatIdentity();
  Vec3 force = Vec3::Zero(), moment = Vec3::Zero();
  Vec3 v = Vec3::UnitZ(), u = Vec3::Zero();
  int portion = 0;
  /// The centreline's body z axis R e_z (the tip's is what a 5-DOF sensor's axis measures).
  Vec3 tangent() const { return quatToRotation(quaternion).col(2); }
};

/// One point where a cable touches the tube (MODEL.md §5). t_in/t_out are the unit directions of the
/// proximal and distal cable pieces; the load on the tube is T_out t_out - T_in t_in at `point`.
struct GuideState {
  double s = 0.0;
  Vec3 point = Vec3::Zero();
  Vec3 t_in = Vec3::UnitZ(), t_out = Vec3::UnitZ();
  double tension_in = 0.0, tension_out = 0.0;
  double normal_force = 0.0;
  bool anchor = false;  ///< the anchor: tension_out = 0, load -T_in t_in
  /// The cable is routed continuously from here to the next guide: that span loads the tube with
  /// T t at its exit and -T t at its entry (the distributed Rucker-Webster load integrates to this).
  bool continuous_after = false;
};

struct Solution {
  SolveStatus status = SolveStatus::NotConverged;
  std::string message;            ///< why it did not converge, empty when it did
  int iterations = 0;             ///< Newton iterations, all continuation stages included
  int continuation_stages = 0;    ///< 0 = solved directly
  double solve_time_s = 0.0;
  double residual = 0.0;          ///< max-norm of the scaled tip residual
  double cable_consistency = 0.0; ///< largest local chord mismatch of a cable piece before its correction
  std::vector<RodNode> nodes;
  std::vector<std::vector<GuideState>> guides;  ///< per cable, base entry first, anchor last
  Vec3 base_force = Vec3::Zero();   ///< reaction of the base fixture on the tube, world, N
  Vec3 base_moment = Vec3::Zero();  ///< about the base point, N m
  std::vector<double> peak_strain;  ///< per portion, max |axial strain| over its fibres
  std::vector<double> contact_force;  ///< per candidate node of the ContactSet: lambda_i >= 0, N
  std::vector<double> contact_gap;    ///< per candidate node: g_i = d(p) - r_rod, m (>= 0 up to 1e-11 L)
  std::vector<WallContact> contacts;  ///< per wall of the ContactSet
  /// The state is the Newton step from an exact Jacobian close to the solution, not evaluated
  /// (SensitivityRequest::first_order_end): the tip position and the contact forces and gaps are those of
  /// the solution to O(residual^2), but there is no shape: `nodes` holds the tip node alone, of which only s and the
  /// position are known, and neither `guides`, `peak_strain` nor `contacts` are filled.
  bool first_order = false;
  bool converged() const { return status == SolveStatus::Converged; }
  const RodNode& tip() const { return nodes.back(); }
};

}  // namespace contactrod
