#include "contactrod/solver/navigation_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace contactrod {

NavigationSolver::NavigationSolver(const Robot& robot, ForwardOptions options, std::vector<const WallConstraint*> walls,
                                   ContactOptions contact)
    : robot_(robot), solver_(robot, options), walls_(std::move(walls)), contact_(contact) {
  double r_max = 0.0;
  for (const Portion& p : robot.portions()) r_max = std::max(r_max, p.geometry.outer_radius);
  if (contact_.margin <= 0.0) contact_.margin = 2.0 * r_max;
  if (contact_.widen <= 0.0) contact_.widen = robot.length() / 8.0;
  regions_given_ = std::all_of(walls_.begin(), walls_.end(), [](const WallConstraint* w) { return w->region(); });
}

namespace {

/// The loads of a step as one vector in scaled units (forces / F_s, lengths / L, moments / M_s), for the
/// predictor's step ratio; empty when two steps cannot be compared (other cables or point loads).
Eigen::VectorXd loadVector(const LoadCase& lc, double L, double F_s, double M_s) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(lc.tensions.size() + 15 + 4 * lc.point_loads.size()));
  Eigen::Index k = 0;
  // The model quantities an estimate varies (MODEL.md §8: friction, stiffness scale, a free load's s) move
  // the equilibrium as much as the loads do: a step that changes them is no step along a straight path.
  v[k++] = lc.friction.value_or(-1.0);
  v[k++] = lc.stiffness_scale;
  for (double t : lc.tensions) v[k++] = t / F_s;
  v.segment<3>(k) = lc.base_position / L, k += 3;
  v.segment<4>(k) = lc.base_orientation, k += 4;
  v.segment<3>(k) = lc.tip_force / F_s, k += 3;
  v.segment<3>(k) = lc.tip_moment / M_s, k += 3;
  for (const PointLoad& p : lc.point_loads) {
    v.segment<3>(k) = p.force / F_s, k += 3;
    v[k++] = p.s / L;
  }
  return v;
}

/// The contact forces of `from` moved onto the nodes of `to`: each loaded node's force goes to the nearest
/// node of the same wall, so that every wall keeps its resultant (and, to the node spacing, its location).
/// Dropping the forces instead would restart the contact solve from the contact-free shape, which may lie
/// past a corner (a bare corner's distance has no sign: point_constraint.hpp) and end on another equilibrium.
std::vector<double> transferForces(const ContactSet& from, const std::vector<double>& forces, const ContactSet& to) {
  std::vector<double> out(to.nodes().size(), 0.0);
  for (std::size_t i = 0; i < from.nodes().size() && i < forces.size(); ++i) {
    if (!(forces[i] > 0.0)) continue;
    const ContactNode& old = from.nodes()[i];
    const WallConstraint* wall = from.walls()[old.wall];
    std::size_t best = out.size();
    double best_ds = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < to.nodes().size(); ++j) {
      const ContactNode& n = to.nodes()[j];
      if (to.walls()[n.wall] != wall) continue;
      const double ds = std::abs(n.s - old.s);
      if (ds < best_ds) {
        best_ds = ds;
        best = j;
      }
    }
    if (best < out.size()) out[best] += forces[i];
  }
  return out;
}

}  // namespace

void NavigationSolver::predict(const LoadCase& next) {
  if (!last_ || !before_loads_ || !warm_.valid || !before_.valid) return;
  if (next.branch != last_->branch || last_->branch != before_loads_->branch) return;
  if (before_.contact_forces.size() != warm_.contact_forces.size()) return;
  const double L = robot_.length(), F_s = solver_.forceScale(), M_s = solver_.momentScale();
  const Eigen::VectorXd a = loadVector(*before_loads_, L, F_s, M_s), b = loadVector(*last_, L, F_s, M_s),
                        c = loadVector(next, L, F_s, M_s);
  if (a.size() != b.size() || b.size() != c.size()) return;
  const Eigen::VectorXd d_last = b - a, d_next = c - b;
  const double n2 = d_last.squaredNorm();
  if (n2 == 0.0) return;
  // Extrapolate only along a straight path of the loads (a ramp, a steady insertion).
  const double r = d_next.dot(d_last) / n2;
  if (!(r > 0.0 && r <= 2.0) || (d_next - r * d_last).norm() > 1e-6 * d_next.norm()) return;
  warm_.E0 += r * (warm_.E0 - before_.E0);
  warm_.M0 += r * (warm_.M0 - before_.M0);
  for (std::size_t i = 0; i < warm_.contact_forces.size(); ++i)
    warm_.contact_forces[i] = std::max(0.0, warm_.contact_forces[i] + r * (warm_.contact_forces[i] - before_.contact_forces[i]));
}

void NavigationSolver::adopt(const WarmStart& state, const LoadCase& loads, const ContactSet& on) {
  if (!state.valid || !on.sameNodes(contacts_) || state.contact_forces.size() != contacts_.nodes().size()) return;
  warm_ = state;
  // The predictor extrapolates from two steps of a path; the adopted state starts a new one.
  last_ = loads;
  before_loads_.reset();
}

Solution NavigationSolver::step(const LoadCase& loads, const SensitivityRequest* request, Sensitivity* sensitivity) {
  if (sensitivity) *sensitivity = Sensitivity{};
  if (walls_.empty()) return solver_.solve(loads, warm_);
  // Candidate regions from the contact-free shape of this step. Where every wall has its region from the
  // user, the nodes do not depend on the shape, and a warm-started step (which does not start from the
  // contact-free state either) needs no contact-free solve.
  ContactSet next;
  if (regions_given_ && warm_.valid && !contacts_.empty()) {
    next = contacts_;  // the regions' nodes, placed at the first step
  } else {
    const Solution free = solver_.solve(loads, free_warm_);
    if (!free.converged()) return free;
    std::vector<Vec3> positions;
    std::vector<double> s;
    for (const RodNode& n : free.nodes) {
      positions.push_back(n.position);
      s.push_back(n.s);
    }
    next = ContactSet::fromShape(robot_, walls_, positions, s, contact_.margin, contact_.widen, contact_.spacing);
  }
  if (!next.sameNodes(contacts_)) {
    // Other candidate nodes: the forces move to the nearest new node of their wall; the Jacobian's
    // columns belong to the old nodes.
    const bool loaded = std::any_of(warm_.contact_forces.begin(), warm_.contact_forces.end(), [](double f) { return f > 0.0; });
    if (warm_.valid && loaded)
      warm_.contact_forces = transferForces(contacts_, warm_.contact_forces, next);
    else
      warm_.contact_forces.clear();
    warm_.contact_jacobian.clear();
    if (!warm_.valid) warm_ = free_warm_;
  }
  const bool same_nodes = next.sameNodes(contacts_);
  contacts_ = std::move(next);
  WarmStart last = warm_;
  if (same_nodes) predict(loads);
  Solution sol = solver_.solve(loads, warm_, &contacts_, request, sensitivity);
  if (!sol.converged()) {
    warm_ = last;  // the predictor's state is no start for anything
    before_loads_.reset();
    return sol;
  }
  // Remember the last two converged states for the predictor (only for the same candidate nodes).
  if (same_nodes && last.valid) {
    before_ = std::move(last);
    before_loads_ = last_;
  } else {
    before_loads_.reset();
  }
  last_ = loads;
  if (!sol.first_order) reportWalls(sol);  // a first-order solution has no shape to report from
  return sol;
}

Solution NavigationSolver::accept(const Solution& solved, const WarmStart& state, const LoadCase& loads,
                                  const ContactSet& on) {
  if (!regions_given_ || !solved.converged() || solved.first_order || !state.valid || !warm_.valid || !on.sameNodes(contacts_) ||
      state.contact_forces.size() != contacts_.nodes().size()) {
    adopt(state, loads, on);
    return step(loads);
  }
  // What step() would leave after a converged solve on the same nodes: the last two states and loads.
  before_ = std::move(warm_);
  before_loads_ = last_;
  warm_ = state;
  last_ = loads;
  Solution sol = solved;
  reportWalls(sol);
  return sol;
}

void NavigationSolver::reportWalls(Solution& sol) const {
  // Every wall is reported; one without candidate nodes (out of reach) with no force and its clearance
  // over the whole shape.
  if (sol.contacts.empty()) {
    for (const WallConstraint* wall : walls_) {
      WallContact c;
      c.id = wall->id();
      c.min_gap = std::numeric_limits<double>::infinity();
      sol.contacts.push_back(c);
    }
  }
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    WallContact& c = sol.contacts[w];
    if (std::isfinite(c.min_gap)) continue;
    for (const RodNode& n : sol.nodes)
      if (walls_[w]->actsOn(n.s)) c.min_gap = std::min(c.min_gap, walls_[w]->gap(n.position, robot_.outerRadiusAt(n.s)));
  }
}

}  // namespace contactrod
