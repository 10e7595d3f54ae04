#include "contactrod/solver/tip_measurement.hpp"

#include <algorithm>
#include <limits>

namespace contactrod {

TipMeasurementCost::TipMeasurementCost(const ForwardSolver& solver, const ContactSet* contacts,
                                       const UncertainParameters& parameters, const Vec3& measured, double sigma,
                                       const WarmStart& warm)
    : solver_(solver),
      contacts_(contacts),
      parameters_(parameters),
      seeds_(parameters.seeds()),
      measured_(measured),
      sigma_(sigma) {
  set_num_residuals(3);
  mutable_parameter_block_sizes()->push_back(parameters.size());
  entries_[current_].warm = warm;
}

void TipMeasurementCost::measureDirection(const Vec3& direction, double sigma) {
  direction_ = direction.normalized();
  direction_sigma_ = sigma;
  set_num_residuals(6);
}

void TipMeasurementCost::remember(const double* theta, const Solution& solution, const Sensitivity& sensitivity) {
  if (!solution.converged()) return;
  Entry& e = entries_[current_];
  e.theta.assign(theta, theta + parameters_.size());
  e.solution = solution;
  e.solved = true;
  e.sensitivity = sensitivity.ok ? sensitivity : Sensitivity{};
}

// The iteration budget of a trial's warm solve from the last equilibrium (SensitivityRequest::warm_iterations).
// In the accuracy benchmark (4 seeds a scene, session 27: 8023 such solves) 99.1 % of those that converge
// do so within 12 iterations. The 0.9 % that fail (most after the solver's 40 iterations, two after restarts
// past a fold) took 13 of the study's 25 s, and the continuation in the parameters that follows each of them
// converged in 3 to 50 ms.
constexpr int kTrialIterations = 12;

const Solution* TipMeasurementCost::equilibrium(const double* theta) const {
  const int P = parameters_.size();
  if (current().at(theta)) return &current().solution;
  if (entries_[1 - current_].at(theta)) {
    current_ = 1 - current_;
    return &current().solution;
  }
  WarmStart trial = current().warm;  // from the last converged state: the next theta is near it
  // A start predicted to first order over a short step is differentiated at once, with the parameters:
  // the sensitivity on the way (ForwardSolver::solve), which Ceres asks for when it accepts the step.
  const double move = predict(theta, trial);
  SensitivityRequest request{&seeds_, P, move < kDifferentiatedStartMove};
  Sensitivity sensitivity;
  // A trial whose warm solve fails continues in the parameters from the last equilibrium (continueTo), and
  // only then by the load continuation from the straight rod (ForwardSolver::solve).
  const bool from_last = current().solved;
  if (from_last) {
    request.load_continuation = SensitivityRequest::LoadContinuation::None;
    request.warm_iterations = kTrialIterations;
  }
  Solution sol = solver_.solve(parameters_.apply(theta), trial, contacts_, &request, &sensitivity);
  ++solves_;
  if (!sol.converged() && from_last) sol = continueTo(theta, trial, sensitivity);
  if (!sol.converged()) return nullptr;
  // The new equilibrium replaces the older entry and becomes the current one.
  Entry& e = entries_[1 - current_];
  e.theta.assign(theta, theta + P);
  e.solution = std::move(sol);
  e.warm = std::move(trial);
  e.solved = true;
  e.sensitivity = sensitivity.ok ? std::move(sensitivity) : Sensitivity{};
  current_ = 1 - current_;
  return &e.solution;
}

// A trial the warm solve does not reach (a long step of the trust region): the equilibrium at theta by
// continuation in the parameters, along the segment from the last equilibrium theta_0 in 2, then 4 equal
// steps, each solve warm-started from the one before, so that it follows the last equilibrium's branch.
// Else by the load continuation from the straight rod that every failed warm contact solve falls back to. (Session 22: in case
// 1's accuracy study 379 trial solves fell back to the load continuation, 39 % of its time.)
Solution TipMeasurementCost::continueTo(const double* theta, WarmStart& trial, Sensitivity& sensitivity) const {
  const Entry& last = current();
  const int P = parameters_.size();
  SensitivityRequest along{&seeds_, P, false};
  along.load_continuation = SensitivityRequest::LoadContinuation::None;
  std::vector<double> at(static_cast<std::size_t>(P));
  for (int steps : {2, 4}) {
    WarmStart w = last.warm;
    bool reached = true;
    for (int k = 1; k < steps && reached; ++k) {
      for (int j = 0; j < P; ++j) at[j] = last.theta[j] + (theta[j] - last.theta[j]) * k / steps;
      Sensitivity unused;
      reached = solver_.solve(parameters_.apply(at.data()), w, contacts_, &along, &unused).converged();
      ++solves_;
    }
    if (!reached) continue;
    Solution sol = solver_.solve(parameters_.apply(theta), w, contacts_, &along, &sensitivity);
    ++solves_;
    if (sol.converged()) {
      trial = std::move(w);
      return sol;
    }
  }
  // The warm solve from the last equilibrium has failed already (equilibrium()): the load continuation alone.
  SensitivityRequest loads{&seeds_, P, false};
  loads.load_continuation = SensitivityRequest::LoadContinuation::Only;
  trial = last.warm;
  Solution sol = solver_.solve(parameters_.apply(theta), trial, contacts_, &loads, &sensitivity);
  ++solves_;
  return sol;
}

// First-order predictor of the equilibrium at theta from the derivatives at the last equilibrium (the
// implicit-function theorem again): the base unknowns and the loaded nodes' forces move by their
// sensitivities times the change of theta, so that the contact solve starts within O(|dtheta|^2).
double TipMeasurementCost::predict(const double* theta, WarmStart& trial) const {
  const Entry& last = current();
  if (!last.solved || !last.sensitivity.ok) return std::numeric_limits<double>::infinity();
  const int P = parameters_.size();
  Eigen::VectorXd d(P);
  for (int k = 0; k < P; ++k) d[k] = theta[k] - last.theta[k];
  const Eigen::VectorXd base = last.sensitivity.base * d;
  trial.E0 += base.head<3>();
  trial.M0 += base.tail<3>();
  const Eigen::VectorXd dlambda = last.sensitivity.contact_force * d;
  for (std::size_t i = 0; i < trial.contact_forces.size() && i < static_cast<std::size_t>(dlambda.size()); ++i)
    if (trial.contact_forces[i] > 0.0) trial.contact_forces[i] = std::max(0.0, trial.contact_forces[i] + dlambda[i]);
  // The cable pieces' directions too, which the contact solve's passes take as their guesses: a piece that
  // starts within O(|dtheta|^2) is accepted with a correction exact to rounding, so the first
  // differentiated pass's Newton step lands at the solution (docs/model.md §7, the sensitivity on the way).
  const std::vector<Eigen::VectorXd> moved = directionChange(last.sensitivity, d, trial.directions);
  for (std::size_t c = 0; c < moved.size(); ++c)
    if (moved[c].size() > 0)
      for (std::size_t g = 0; g < trial.directions[c].size(); ++g)
        trial.directions[c][g] += moved[c].segment<3>(static_cast<Eigen::Index>(3 * g));
  return (last.sensitivity.tip_position * d).norm() / sigma_;
}

Sensitivity TipMeasurementCost::sensitivity(const double* theta) const {
  if (!equilibrium(theta)) return {};
  // Ceres asks for the Jacobian at the same theta more than once (and so do the covariance and the
  // observability): the derivatives of one equilibrium are computed once.
  Entry& e = entries_[current_];
  if (!e.sensitivity.ok)
    e.sensitivity =
        solver_.sensitivity(parameters_.apply(theta), e.warm, contacts_, seeds_, parameters_.size());
  return e.sensitivity;
}

bool TipMeasurementCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* theta = parameters[0];
  const Solution* sol = equilibrium(theta);
  if (!sol) return false;  // Ceres rejects the step and shrinks its trust region
  const Vec3 r = (sol->tip().position - measured_) / sigma_;
  std::copy(r.data(), r.data() + 3, residuals);
  if (direction_) {
    // A first-order end (SensitivityRequest::first_order_end) holds no orientation: the estimator asks
    // for none when the direction is measured.
    if (sol->first_order) return false;
    const Vec3 rt = (sol->tip().tangent() - *direction_) / direction_sigma_;
    std::copy(rt.data(), rt.data() + 3, residuals + 3);
  }
  if (jacobians && jacobians[0]) {
    const Sensitivity sens = sensitivity(theta);
    if (!sens.ok) return false;
    const int P = parameters_.size();
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < P; ++k) jacobians[0][i * P + k] = sens.tip_position(i, k) / sigma_;  // row-major
    if (direction_)
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < P; ++k) jacobians[0][(3 + i) * P + k] = sens.tip_axis(i, k) / direction_sigma_;
  }
  return true;
}

}  // namespace contactrod
