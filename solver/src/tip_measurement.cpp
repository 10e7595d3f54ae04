#include "contactrod/solver/tip_measurement.hpp"

#include <algorithm>

namespace contactrod {

TipMeasurementCost::TipMeasurementCost(const ForwardSolver& solver, const ContactSet* contacts,
                                       const UncertainParameters& parameters, const Vec3& measured, double sigma,
                                       const WarmStart& warm)
    : solver_(solver), contacts_(contacts), parameters_(parameters), measured_(measured), sigma_(sigma), warm_(warm) {
  set_num_residuals(3);
  mutable_parameter_block_sizes()->push_back(parameters.size());
}

const Solution* TipMeasurementCost::equilibrium(const double* theta) const {
  const int P = parameters_.size();
  if (cached_ && std::equal(theta_.begin(), theta_.end(), theta)) return &solution_;
  WarmStart trial = warm_;  // from the last converged state: the next theta is near it
  Solution sol = solver_.solve(parameters_.apply(theta), trial, contacts_);
  ++solves_;
  if (!sol.converged()) return nullptr;
  theta_.assign(theta, theta + P);
  solution_ = std::move(sol);
  warm_ = std::move(trial);
  cached_ = true;
  return &solution_;
}

Sensitivity TipMeasurementCost::sensitivity(const double* theta) const {
  if (!equilibrium(theta)) return {};
  return solver_.sensitivity(parameters_.apply(theta), warm_, contacts_, parameters_.seeds(), parameters_.size());
}

bool TipMeasurementCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* theta = parameters[0];
  const Solution* sol = equilibrium(theta);
  if (!sol) return false;  // Ceres rejects the step and shrinks its trust region
  const Vec3 r = (sol->tip().position - measured_) / sigma_;
  std::copy(r.data(), r.data() + 3, residuals);
  if (jacobians && jacobians[0]) {
    const Sensitivity sens = sensitivity(theta);
    if (!sens.ok) return false;
    const int P = parameters_.size();
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < P; ++k) jacobians[0][i * P + k] = sens.tip_position(i, k) / sigma_;  // row-major
  }
  return true;
}

}  // namespace contactrod
