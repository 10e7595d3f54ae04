#pragma once
// A sequence of steps in an environment (issue: contact-aware navigation): each step is solved with the
// walls, warm-started from the step before; candidate contact regions come from the user or, for walls
// without a region, from the contact-free shape of the step (MODEL.md §6, the paper's procedure).
#include <optional>
#include <vector>

#include "contactrod/solver/forward_solver.hpp"

namespace contactrod {

struct ContactOptions {
  double spacing = 0.0;  ///< candidate node spacing, m; 0 = L/96
  double margin = 0.0;   ///< a wall without region is a candidate where the free shape is closer than this; 0 = 2 r_max
  double widen = 0.0;    ///< and that stretch is widened by this on both sides; 0 = L/8
};

class NavigationSolver {
 public:
  NavigationSolver(const Robot& robot, ForwardOptions options, std::vector<const WallConstraint*> walls,
                   ContactOptions contact = {});

  /// Solve the next step of the sequence. The contact set used is contactSet() afterwards. With a
  /// `request`, the sensitivity of the solution when the contact solve differentiated it on the way
  /// (ForwardSolver::solve); else `sensitivity->ok` is false. A request with first_order_end may return a
  /// first-order solution (Solution::first_order), whose walls are not reported.
  Solution step(const LoadCase& loads, const SensitivityRequest* request = nullptr, Sensitivity* sensitivity = nullptr);
  const ContactSet& contactSet() const { return contacts_; }
  /// The converged state of the last successful step (for the contact set contactSet()).
  const WarmStart& warmStart() const { return warm_; }
  /// Take `state` under `loads` on the candidate nodes `on` as the last step, so that the next step starts
  /// from it: an equilibrium solved elsewhere (an estimate's trial solve at the estimate), or a prediction of
  /// the next one (Estimator::predict). Ignored when `on` is not the present candidate set (the state's
  /// forces belong to other nodes). The secant predictor of step() starts anew from it.
  void adopt(const WarmStart& state, const LoadCase& loads, const ContactSet& on);
  /// The step at `loads` when `solved` (with its state) is already its converged solution on the nodes `on`,
  /// solved elsewhere (an estimate's trial solve at the estimate): taken as it is, with the walls reported as
  /// step() reports them, when `on` are the nodes the step would place (every wall has a user-given region
  /// and the set is the present one); otherwise, and for a first-order `solved` (it has no shape), step()
  /// from it (adopt).
  Solution accept(const Solution& solved, const WarmStart& state, const LoadCase& loads, const ContactSet& on);

 private:
  const Robot& robot_;
  ForwardSolver solver_;
  std::vector<const WallConstraint*> walls_;
  ContactOptions contact_;
  /// Secant predictor along the sequence: the contact solve starts from the last state extrapolated by
  /// the change of the step before, in proportion to the change of the loads.
  void predict(const LoadCase& next);
  /// Every wall in sol.contacts, and the clearance of those without candidate nodes.
  void reportWalls(Solution& sol) const;

  bool regions_given_ = false;  ///< every wall has a user-given region: the nodes do not depend on the shape
  ContactSet contacts_;
  WarmStart warm_, free_warm_;
  WarmStart before_;                          ///< converged state of the step before the last
  std::optional<LoadCase> last_, before_loads_;  ///< loads of the last and of the step before
};

}  // namespace contactrod
