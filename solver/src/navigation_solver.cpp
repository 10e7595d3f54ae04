#include "contactrod/solver/navigation_solver.hpp"

#include <algorithm>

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
    if (!warm_.valid) warm_ = free_warm_;
  }
  contacts_ = std::move(next);
  Solution sol = solver_.solve(loads, warm_, &contacts_);
  return sol;
}

}  // namespace contactrod
