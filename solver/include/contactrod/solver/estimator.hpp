#pragma once
// Estimation of the shape and the contact forces from the tip position (MODEL.md §8), step by step along
// a sequence. Each step is a weighted nonlinear least-squares problem over the uncertain quantities theta
// (UncertainParameters), solved by Ceres' Levenberg-Marquardt with bounds:
//   min  1/2 |(p(L; theta) - p_measured) / sigma_tip|^2 + 1/2 sum_k ((theta_k - mean_k) / sigma_k)^2,
// where p(L; theta) is the tip of the exact contact equilibrium (TipMeasurementCost). The shape state and
// the contact forces are not Ceres unknowns: for every theta they follow from the forward model with its
// complementarity held exactly (a reduced-space formulation of the full problem with the model equations
// as hard constraints; its optimum is the same, and complementarity never becomes a penalty).
// The uncertainty is the Gauss-Newton covariance of theta (ceres::Covariance) propagated through the
// exact sensitivities of the contact forces.
#include <memory>

#include "contactrod/solver/estimation.hpp"
#include "contactrod/solver/navigation_solver.hpp"

namespace contactrod {

class Estimator {
 public:
  Estimator(const Robot& robot, ForwardOptions options, std::vector<const WallConstraint*> walls,
            ContactOptions contact, EstimationSetup setup);

  /// Estimate step `index` of the sequence from its measurements, warm-started from the step before.
  StepEstimate step(const StepMeasurement& measurement, int index);

 private:
  const Robot& robot_;
  ForwardSolver solver_;
  NavigationSolver initial_;  ///< the model at the initial guess: contact set and warm start (the paper's procedure)
  EstimationSetup setup_;
  ContactOptions contact_;
  std::optional<Prior> friction_, stiffness_;  ///< priors of the next step (posterior carried)
  std::vector<EstimatedQuantity> last_;        ///< the estimate of the step before (initial guess)
};

}  // namespace contactrod
