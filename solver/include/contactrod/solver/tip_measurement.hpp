#pragma once
// The tip-position measurement of an estimate (MODEL.md §8) as a Ceres cost function:
//   r(theta) = (p(L; theta) - p_measured) / sigma,
// with p(L; theta) the tip of the exact contact equilibrium at theta (complementarity exact in the inner
// solve) and dr/dtheta its implicit-function derivative (ForwardSolver::sensitivity): automatic
// derivatives of the shooting pass, no numeric differentiation.
#include <ceres/cost_function.h>

#include "contactrod/solver/forward_solver.hpp"
#include "contactrod/solver/uncertain_parameters.hpp"

namespace contactrod {

class TipMeasurementCost : public ceres::CostFunction {
 public:
  /// `warm` is the converged state the first solve starts from; `contacts` may be null (free space).
  TipMeasurementCost(const ForwardSolver& solver, const ContactSet* contacts, const UncertainParameters& parameters,
                     const Vec3& measured, double sigma, const WarmStart& warm);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// The equilibrium at theta (solved, or the last one when theta is unchanged); null when it fails.
  const Solution* equilibrium(const double* theta) const;
  /// The converged state of the last equilibrium() that succeeded.
  const WarmStart& warmStart() const { return warm_; }
  /// d lambda / d theta and d p(L) / d theta at theta.
  Sensitivity sensitivity(const double* theta) const;
  int forwardSolves() const { return solves_; }

 private:
  const ForwardSolver& solver_;
  const ContactSet* contacts_;
  const UncertainParameters& parameters_;
  Vec3 measured_;
  double sigma_;
  // The cache of the last equilibrium: Ceres evaluates the Jacobian at the point whose residual it has.
  mutable std::vector<double> theta_;
  mutable Solution solution_;
  mutable WarmStart warm_;
  mutable bool cached_ = false;
  // The derivatives at sensitivity_theta_ (valid when sensitivity_.ok), for repeated requests and the
  // predictor of the next solve.
  mutable std::vector<double> sensitivity_theta_;
  mutable Sensitivity sensitivity_;
  void predict(const double* theta, WarmStart& trial) const;
  mutable int solves_ = 0;
};

}  // namespace contactrod
