#include "contactrod/solver/forward_solver.hpp"

#include <Eigen/LU>
#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <type_traits>

namespace contactrod {
namespace {


std::string validate(const Robot& robot, const LoadCase& lc) {
  if (lc.tensions.size() != robot.cables().size())
    return "the load case gives " + std::to_string(lc.tensions.size()) + " cable tensions for " +
           std::to_string(robot.cables().size()) + " cables";
  for (double t : lc.tensions)
    if (!std::isfinite(t) || t < 0.0) return "cable tensions must be finite and >= 0";
  if (!lc.tip_force.allFinite() || !lc.tip_moment.allFinite()) return "tip loads must be finite";
  if (!lc.base_position.allFinite() || !lc.base_orientation.allFinite() ||
      std::abs(lc.base_orientation.norm() - 1.0) > 1e-9)
    return "the base pose needs a finite position and a unit quaternion";
  if (!std::isfinite(lc.stiffness_scale) || !(lc.stiffness_scale > 0.0)) return "the stiffness scale must be finite and > 0";
  if (lc.friction && (!std::isfinite(*lc.friction) || *lc.friction < 0.0))
    return "the friction coefficient must be finite and >= 0";
  for (const PointLoad& p : lc.point_loads)
    if (!(p.s > 0.0 && p.s <= robot.length() + 1e-12) || !p.force.allFinite())
      return "point loads need 0 < s <= L and a finite force";
  return {};
}

}  // namespace

ForwardSolver::ForwardSolver(const Robot& robot, ForwardOptions options) : robot_(robot), options_(options) {
  if (!(options_.max_step > 0.0)) options_.max_step = robot_.length() / 48.0;
  options_.max_step = std::max(options_.max_step, robot_.length() * 1e-6);
  const double L = robot_.length(), EI = robot_.referenceBendingStiffness();
  force_scale_ = EI / (L * L);
  moment_scale_ = EI / L;
  unloaded_grid_ = ShootingGrid::build(robot_, LoadCase{}, options_.max_step);
  mirror_symmetric_ = mirrorSymmetric();
}

bool ForwardSolver::mirrorSymmetric() const {
  // The reflection y -> -y maps the rod's equations to themselves when nothing of the robot has a y
  // offset: the law (constitutive.hpp) is diagonal in the body frame, so it commutes with the reflection
  // once the centroid has no y and the rest curvature (an axial vector) no x or z component.
  for (const CableRoute& c : robot_.cables())
    if (c.offset.y() != 0.0) return false;
  for (const Portion& p : robot_.portions())
    if (p.law.centroid.y() != 0.0 || p.law.rest_curvature.x() != 0.0 || p.law.rest_curvature.z() != 0.0)
      return false;
  return true;
}

bool ForwardSolver::planar(const LoadCase& lc, const Vec3& E0, const Vec3& M0) const {
  if (!mirror_symmetric_) return false;
  // Forces in the plane (no component along its normal y_w), moments along y_w, to rounding.
  const Vec3 normal = quatToRotation(lc.base_orientation).col(1);
  constexpr double kRound = 1e-14;
  auto inPlane = [&](const Vec3& f) { return std::abs(f.dot(normal)) <= kRound * f.norm(); };
  auto alongNormal = [&](const Vec3& m) { return m.cross(normal).norm() <= kRound * m.norm(); };
  if (!inPlane(lc.tip_force) || !inPlane(E0) || !alongNormal(lc.tip_moment) || !alongNormal(M0)) return false;
  for (const PointLoad& p : lc.point_loads)
    if (!inPlane(p.force)) return false;
  return true;
}

template <int NC>
PassOutput ForwardSolver::valuePass(const LoadCase& lc, const ShootingGrid& grid, const CableDirections& directions,
                                    const Vec3& E0, const Vec3& M0, Vec3& E_tip, Vec3& M_tip, PassRecord* record,
                                    bool& try_planar, const ContactSet* contacts, const double* forces,
                                    std::vector<double>* gaps, const PieceTensions* warm_tensions,
                                    FarGaps far_gaps) const {
  auto run = [&](auto jet, auto pieces) {
    using V = decltype(jet);
    constexpr int P = decltype(pieces)::value;
    Vec3T<V> E = E0.cast<V>(), M = M0.cast<V>(), EL, ML;
    PassOutput out;
    if (contacts) {
      const std::size_t n = contacts->nodes().size();
      std::vector<V> f(n), g;
      for (std::size_t i = 0; i < n; ++i) f[i] = V(forces[i]);
      out = shootWithContacts<0, P * NC, P>(robot_, grid, lc, directions, *contacts, f, g, E, M, EL, ML, record,
                                            options_.piece_tolerance, nullptr, nullptr, nullptr, nullptr, nullptr,
                                            far_gaps);
      gaps->resize(n);
      for (std::size_t i = 0; i < n && out.ok; ++i) (*gaps)[i] = g[i].a;
    } else {
      out = shoot<0, P * NC, P>(robot_, grid, lc, directions, E, M, EL, ML, record, options_.piece_tolerance,
                                warm_tensions);
    }
    for (int i = 0; i < 3; ++i) {
      E_tip[i] = EL[i].a;
      M_tip[i] = ML[i].a;
    }
    return out;
  };
  // A planar pass carries one local slot per piece instead of two (a 2-slot Jet to a 1-slot one). Contact
  // forces act along the walls' normals, which planar() does not see: a wall that pushes the shape out of
  // the plane shows as a piece off the plane, once per solve.
  if (try_planar && planar(lc, E0, M0)) {
    PassOutput out = run(ceres::Jet<double, NC>(), std::integral_constant<int, 1>());
    if (!out.off_plane) return out;
    try_planar = false;
  }
  return run(ceres::Jet<double, 2 * NC>(), std::integral_constant<int, 2>());
}

const ShootingGrid& ForwardSolver::freeGrid(const LoadCase& lc, ShootingGrid& scratch) const {
  if (lc.point_loads.empty()) return unloaded_grid_;
  scratch = ShootingGrid::build(robot_, lc, options_.max_step);
  return scratch;
}

WarmStart ForwardSolver::straightStart(const LoadCase& lc) const {
  // External loads on the straight rod: their resultant and moment about the base.
  WarmStart w;
  const Vec3 axis = quatToRotation(lc.base_orientation).col(2);
  w.E0 = lc.tip_force;
  w.M0 = lc.tip_moment + (robot_.length() * axis).cross(lc.tip_force);
  for (const PointLoad& p : lc.point_loads) {
    w.E0 += p.force;
    w.M0 += (p.s * axis).cross(p.force);
  }
  w.directions = straightCableDirections(robot_);
  w.valid = true;
  return w;
}

int ForwardSolver::jetCables() const {
  // Cables with at least one piece between discrete guides need two local Jet slots each (one in a planar
  // value pass).
  int n = 0;
  for (const CableRoute& c : robot_.cables())
    for (bool continuous : c.opens_continuous)
      if (!continuous) {
        ++n;
        break;
      }
  return n;
}

ForwardSolver::Attempt ForwardSolver::newton(const LoadCase& lc, const ShootingGrid& grid, WarmStart& st,
                                             PassRecord* record) const {
  const int n = jetCables();
  if (n <= 1) return newtonWith<1>(lc, grid, st, record);
  if (n == 2) return newtonWith<2>(lc, grid, st, record);
  if (n <= 4) return newtonWith<4>(lc, grid, st, record);
  Attempt a;
  a.status = SolveStatus::InvalidInput;
  a.message = "at most 4 cables may be routed through discrete guides";
  return a;
}

// Newton's method on the six scaled base unknowns. Each iteration first runs a value pass (Jets that
// carry only the local cable-piece slots), which also records the state; only when its residual is not
// yet converged does a Jacobian pass (six more slots) follow. A pure cable load is thus solved by one
// value pass: its external resultant and moment are known at the base.
template <int NC>
ForwardSolver::Attempt ForwardSolver::newtonWith(const LoadCase& lc, const ShootingGrid& grid, WarmStart& st,
                                                 PassRecord* record) const {
  Attempt a;
  Eigen::Matrix<double, 6, 1> y;
  y << st.E0 / force_scale_, st.M0 / moment_scale_;
  bool try_planar = true;
  for (int it = 0; it <= options_.max_iterations; ++it) {
    a.iterations = it;
    const Vec3 E0d = y.head<3>() * force_scale_, M0d = y.tail<3>() * moment_scale_;
    Vec3 EL, ML;
    const PassOutput pass = valuePass<NC>(lc, grid, st.directions, E0d, M0d, EL, ML, record, try_planar, nullptr,
                                          nullptr, nullptr, &st.piece_tensions);
    if (!pass.ok) {
      a.status = pass.failure;
      a.message = pass.message;
      return a;
    }
    Eigen::Matrix<double, 6, 1> r;
    for (int i = 0; i < 3; ++i) {
      r[i] = (EL[i] - lc.tip_force[i]) / force_scale_;
      r[3 + i] = (ML[i] - lc.tip_moment[i]) / moment_scale_;
    }
    a.residual = r.lpNorm<Eigen::Infinity>();
    a.piece_residual = pass.piece_residual;
    st.directions = pass.directions;
    st.piece_tensions = pass.tensions;
    st.E0 = E0d;
    st.M0 = M0d;
    if (!std::isfinite(a.residual) || a.residual > 1e8) {
      a.status = SolveStatus::Diverged;
      a.message = "the tip residual grew without bound";
      return a;
    }
    if (a.residual < options_.tolerance) {
      a.converged = true;
      a.status = SolveStatus::Converged;
      return a;
    }
    const std::optional<Eigen::Matrix<double, 6, 6>> jac = jacobian<NC>(lc, grid, st, y);
    if (!jac) {
      a.status = SolveStatus::Diverged;
      a.message = "the Jacobian pass failed";
      return a;
    }
    Eigen::Matrix<double, 6, 1> step = -jac->fullPivLu().solve(r);
    if (!step.allFinite()) {
      a.status = SolveStatus::Diverged;
      a.message = "singular Jacobian of the shooting residual";
      return a;
    }
    const double size = step.lpNorm<Eigen::Infinity>();
    if (size > options_.max_scaled_step) step *= options_.max_scaled_step / size;
    y += step;
  }
  a.status = SolveStatus::NotConverged;
  a.message = "no convergence in " + std::to_string(options_.max_iterations) + " Newton iterations (residual " +
              std::to_string(a.residual) + ")";
  return a;
}

/// d(scaled tip residual)/d(scaled base unknowns) from a pass whose Jets also carry the six base slots.
template <int NC>
std::optional<Eigen::Matrix<double, 6, 6>> ForwardSolver::jacobian(const LoadCase& lc, const ShootingGrid& grid,
                                                                   const WarmStart& st,
                                                                   const Eigen::Matrix<double, 6, 1>& y) const {
  constexpr int kSlots = 6 + 2 * NC;
  using J = ceres::Jet<double, kSlots>;
  Vec3T<J> E0, M0, EL, ML;
  for (int i = 0; i < 3; ++i) {
    E0[i] = J(y[i] * force_scale_, i);
    E0[i].v *= force_scale_;
    M0[i] = J(y[3 + i] * moment_scale_, 3 + i);
    M0[i].v *= moment_scale_;
  }
  const PassOutput pass =
      shoot<6, kSlots>(robot_, grid, lc, st.directions, E0, M0, EL, ML, nullptr, options_.piece_tolerance);
  if (!pass.ok) return std::nullopt;
  Eigen::Matrix<double, 6, 6> jac;
  for (int i = 0; i < 3; ++i) {
    jac.row(i) = EL[i].v.template head<6>().transpose() / force_scale_;
    jac.row(3 + i) = ML[i].v.template head<6>().transpose() / moment_scale_;
  }
  return jac;
}

ForwardSolver::Attempt ForwardSolver::freeSpace(const LoadCase& lc, const ShootingGrid& grid, WarmStart& st,
                                                PassRecord& rec, Solution& sol) const {
  Attempt att = newton(lc, grid, st, &rec);
  sol.iterations += att.iterations;
  if (att.converged || att.status == SolveStatus::FrictionLock || att.status == SolveStatus::InvalidInput) return att;
  st = straightStart(lc.scaled(0.0));
  return continueLoads(lc, st, sol, [&](const LoadCase& scaled, WarmStart& trial) {
    return newton(scaled, grid, trial, &rec);
  });
}

template <class Solve>
ForwardSolver::Attempt ForwardSolver::continueLoads(const LoadCase& lc, WarmStart& st, Solution& sol,
                                                    Solve solve) const {
  // Load continuation from the unloaded state in st, with adaptive increments: doubled after a success,
  // halved after a failure down to 1/4096 of the load. The halving is of the increment that failed, which
  // the end of the path may have shortened: halving the nominal one could retry the same last stage.
  Attempt att;
  double done = 0.0, inc = 0.25;
  int failed_inside = 0;
  double first_depth = 0.0;
  while (done < 1.0) {
    const double next = std::min(1.0, done + inc);
    WarmStart trial = st;
    att = solve(lc.scaled(next), trial);
    sol.iterations += att.iterations;
    if (att.converged) {
      st = trial;
      done = next;
      inc = std::min(1.0, 2.0 * inc);
      ++sol.continuation_stages;
    } else {
      inc = 0.5 * (next - done);
      if (inc < 1.0 / 4096 || sol.continuation_stages > options_.max_continuation_stages) break;
      // A first stage whose start lies inside a wall (Attempt::start_depth) does not start from an
      // equilibrium. Where the depth does not shrink with the load (the wall misplaced, not the shape bent
      // into it by the load), a smaller load leaves the walls' push out of the solid as it was, and halving
      // the first increment down to 1/4096 only repeats the failure (a mesh wall misplaced by 10 mm: 11
      // failed stages, 9 s a step). Two such failures (at 1/4 and 1/8 of the load, the depth at the second
      // at least 0.9 of the first) end it; where a continuation from inside a wall succeeds (the tests, the
      // scenes, the accuracy benchmark), its first stage did at the first or the second try.
      if (done == 0.0 && att.start_depth > 0.0) {
        if (++failed_inside >= 2 && att.start_depth >= 0.9 * first_depth) break;
        if (failed_inside == 1) first_depth = att.start_depth;
      }
    }
  }
  if (done < 1.0) {
    att.converged = false;
    if (att.status == SolveStatus::Converged) att.status = SolveStatus::NotConverged;
    if (att.message.empty()) att.message = "load continuation stalled";
  }
  if (done > 0.0) att.start_depth = 0.0;  // where a start lay inside a wall matters only if none was left
  return att;
}

Solution ForwardSolver::solve(const LoadCase& lc, WarmStart& warm, const ContactSet* contacts,
                              const SensitivityRequest* request, Sensitivity* sensitivity) const {
  if (sensitivity) *sensitivity = Sensitivity{};
  const auto t0 = std::chrono::steady_clock::now();
  Solution sol;
  auto finish = [&]() -> Solution {
    sol.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return sol;
  };
  auto failWith = [&](const Attempt& att) -> Solution {
    sol.residual = att.residual;
    sol.status = att.status == SolveStatus::Converged ? SolveStatus::NotConverged : att.status;
    sol.message = att.message;
    return finish();
  };
  const bool with_contacts = contacts && !contacts->empty();
  std::string why = validate(robot_, lc);
  if (why.empty() && with_contacts) why = infeasibleBase(lc, *contacts);
  if (!why.empty()) {
    sol.status = SolveStatus::InvalidInput;
    sol.message = why;
    return finish();
  }
  PassRecord rec;
  WarmStart st = warm;
  const std::size_t n_nodes = with_contacts ? contacts->nodes().size() : 0;
  const bool warm_contacts = warm.valid && with_contacts && warm.contact_forces.size() == n_nodes;
  if (!warm_contacts) {
    // Without contacts, or without a contact warm start: the contact-free equilibrium first.
    if (!st.valid) st = straightStart(lc);
    ShootingGrid scratch;
    const Attempt att = freeSpace(lc, freeGrid(lc, scratch), st, rec, sol);
    if (!att.converged) return failWith(att);
    sol.residual = att.residual;
    sol.cable_consistency = att.piece_residual;
  }
  std::vector<double> gaps;
  if (with_contacts) {
    const Attempt att = contactEquilibrium(lc, *contacts, warm_contacts, st, rec, gaps, sol, request, sensitivity);
    if (!att.converged) return failWith(att);
    sol.residual = att.residual;
    sol.cable_consistency = att.piece_residual;
    if (att.first_order_tip) {  // a first-order end (SensitivityRequest): no shape was recorded
      sol.first_order = true;
      RodNode tip;
      tip.s = robot_.length();
      tip.position = *att.first_order_tip;
      sol.nodes.assign(1, tip);
      sol.contact_force = st.contact_forces;
      sol.contact_gap = gaps;
    }
  }

  sol.status = SolveStatus::Converged;
  if (!sol.first_order) {  // the converged state is the one the last value pass recorded
    sol.nodes = std::move(rec.nodes);
    sol.guides = std::move(rec.guides);
    sol.peak_strain = std::move(rec.peak_strain);
    if (with_contacts) fillContacts(*contacts, st, gaps, sol);
  }
  baseReaction(lc, st, sol);
  warm = st;
  return finish();
}

// A robot whose base already lies past a wall has no admissible shape: the message, or empty.
std::string ForwardSolver::infeasibleBase(const LoadCase& lc, const ContactSet& contacts) const {
  for (const WallConstraint* wall : contacts.walls()) {
    if (wall->actsOn(0.0)) {
      if (wall->gap(lc.base_position, robot_.outerRadiusAt(0.0)) < 0.0)
        return "the robot base lies past wall '" + wall->id() + "' (infeasible start)";
      continue;
    }
    // A wall that acts from its first candidate node s1 on only. The rod's point at s1 is no farther than
    // s1 (1 + e) from the base (e the centreline's axial strain, far below 1 %), and the distance to the
    // free side's boundary is 1-Lipschitz (WallConstraint::freeSideDistance): a base deeper than 1.01 s1
    // past that boundary leaves the node past it, whatever the shape, and no equilibrium exists (a misplaced
    // plane: the contact solve searched for 28 s; a misplaced mesh wall for 72 s). For a mesh wall the
    // boundary is its capped surface: its distance to the wall alone jumps across an open end.
    if (!wall->region()) continue;
    const std::optional<double> side = wall->freeSideDistance(lc.base_position);
    if (!side) continue;
    double s1 = std::numeric_limits<double>::infinity();
    for (const ContactNode& node : contacts.nodes())
      if (contacts.walls()[node.wall] == wall) s1 = std::min(s1, node.s);
    if (!std::isfinite(s1)) continue;
    if (*side + 1.01 * s1 < 0.0)
      return "wall '" + wall->id() + "' lies farther from the robot base than its first candidate node (s = " +
             std::to_string(s1) + " m) can reach: no shape brings that node out of it (infeasible start)";
  }
  return {};
}

// The contact equilibrium from `st`: the warm state of a sequence (`warm_contacts`) or the contact-free
// shape, by the contact solve (newtonContact), else by load continuation with the walls present.
ForwardSolver::Attempt ForwardSolver::contactEquilibrium(const LoadCase& lc, const ContactSet& contacts,
                                                         bool warm_contacts, WarmStart& st, PassRecord& rec,
                                                         std::vector<double>& gaps, Solution& sol,
                                                         const SensitivityRequest* request,
                                                         Sensitivity* sensitivity) const {
  const std::size_t n_nodes = contacts.nodes().size();
  if (st.contact_forces.size() != n_nodes) {
    st.contact_forces.assign(n_nodes, 0.0);
    st.contact_jacobian.clear();
  }
  // From the contact-free shape, a start inside a wall goes straight to the load continuation below. A
  // warm start (a sequence) may follow an equilibrium branch that ends at a fold: it may restart past it.
  using LoadContinuation = SensitivityRequest::LoadContinuation;
  const LoadContinuation continuation =
      request && warm_contacts ? request->load_continuation : LoadContinuation::AfterWarmSolve;
  Attempt att;  // not converged: straight to the load continuation when it is the only one asked for
  if (continuation != LoadContinuation::Only) {
    att = newtonContact(lc, contacts, st, &rec, gaps, !warm_contacts, warm_contacts, request, sensitivity);
    sol.iterations += att.iterations;
  }
  if (att.converged || continuation == LoadContinuation::None || att.status == SolveStatus::InvalidInput ||
      att.status == SolveStatus::FrictionLock)
    return att;
  // Too far from the solution (a deep penetration of the contact-free shape, or a warm start from far
  // away): load continuation with the walls present, from the unloaded straight rod.
  st = straightStart(lc.scaled(0.0));
  st.contact_forces.assign(n_nodes, 0.0);
  st.contact_jacobian.clear();
  if (sensitivity) *sensitivity = Sensitivity{};
  Attempt out = continueLoads(lc, st, sol, [&](const LoadCase& scaled, WarmStart& trial) {
    return newtonContact(scaled, contacts, trial, &rec, gaps);
  });
  if (!out.converged && out.start_depth > 0.0) out.message = insideStart(contacts, out);
  return out;
}

// Why a load continuation ended at its first stage, whose start lay inside a wall: where, how deep, and
// the likeliest cause when the start lies deep in a wall at a fraction of the load, a misplaced or
// misscaled wall.
std::string ForwardSolver::insideStart(const ContactSet& contacts, const Attempt& att) {
  const ContactNode& node = contacts.nodes()[static_cast<std::size_t>(att.start_node)];
  char where[160];
  std::snprintf(where, sizeof where, "its centreline %.3g mm past the wall at s = %.6g m", att.start_depth * 1e3,
                node.s);
  return "the load continuation's first stage starts with the rod inside wall '" + contacts.walls()[node.wall]->id() +
         "' (" + where + ") and failed (" + att.message + "); is the wall placed and scaled right?";
}

// Base reaction (derivation in docs/model.md): the fixture balances the external loads (contacts
// included) and the cable, which pulls the tube back along the base axis at its entry point.
void ForwardSolver::baseReaction(const LoadCase& lc, const WarmStart& st, Solution& sol) const {
  const Mat3 R0 = quatToRotation(lc.base_orientation);
  sol.base_force = -st.E0;
  sol.base_moment = -st.M0;
  for (std::size_t c = 0; c < robot_.cables().size(); ++c) {
    const Vec3 pull = lc.tensions[c] * R0.col(2);
    sol.base_force += pull;
    sol.base_moment += (R0 * robot_.cables()[c].offset).cross(pull);
  }
}

// The contact solve (contact_solver.cpp) runs its value passes through the same function.
template PassOutput ForwardSolver::valuePass<1>(const LoadCase&, const ShootingGrid&, const CableDirections&,
                                                const Vec3&, const Vec3&, Vec3&, Vec3&, PassRecord*, bool&,
                                                const ContactSet*, const double*, std::vector<double>*,
                                                const PieceTensions*, FarGaps) const;
template PassOutput ForwardSolver::valuePass<2>(const LoadCase&, const ShootingGrid&, const CableDirections&,
                                                const Vec3&, const Vec3&, Vec3&, Vec3&, PassRecord*, bool&,
                                                const ContactSet*, const double*, std::vector<double>*,
                                                const PieceTensions*, FarGaps) const;
template PassOutput ForwardSolver::valuePass<4>(const LoadCase&, const ShootingGrid&, const CableDirections&,
                                                const Vec3&, const Vec3&, Vec3&, Vec3&, PassRecord*, bool&,
                                                const ContactSet*, const double*, std::vector<double>*,
                                                const PieceTensions*, FarGaps) const;

}  // namespace contactrod
