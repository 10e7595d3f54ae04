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
}

Solution NavigationSolver::step(const LoadCase& loads) {
  if (walls_.empty()) return solver_.solve(loads, warm_);
  // Candidate regions from the contact-free shape of this step.
  const Solution free = solver_.solve(loads, free_warm_);
  if (!free.converged()) return free;
  std::vector<Vec3> positions;
  std::vector<double> s;
  for (const RodNode& n : free.nodes) {
    positions.push_back(n.position);
    s.push_back(n.s);
  }
  ContactSet next = ContactSet::fromShape(robot_, walls_, positions, s, contact_.margin, contact_.widen, contact_.spacing);
  if (!next.sameNodes(contacts_)) {
    // Contact forces cannot be carried over to other nodes: keep the shape, restart the forces.
    warm_.contact_forces.clear();
    warm_.contact_jacobian.clear();
    if (!warm_.valid) warm_ = free_warm_;
  }
  contacts_ = std::move(next);
  Solution sol = solver_.solve(loads, warm_, &contacts_);
  if (!sol.converged()) return sol;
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
  return sol;
}

}  // namespace contactrod
