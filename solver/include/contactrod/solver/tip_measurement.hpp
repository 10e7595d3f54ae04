#pragma once
// The tip-position measurement of an estimate (MODEL.md §8) as a Ceres cost function:
//   r(theta) = (p(L; theta) - p_measured) / sigma,
// and, when the tip's direction is measured too (a 5-DOF sensor's axis), three more residuals
//   r_t(theta) = (t(L; theta) - t_measured) / sigma_t,   t = R(L) e_z,
// whose component along t_measured is of second order in the angle: in effect two, the angle's.
// with p(L; theta) the tip of the exact contact equilibrium at theta (complementarity exact in the inner
// solve) and dr/dtheta its implicit-function derivative (ForwardSolver::sensitivity): automatic
// derivatives of the shooting pass, no numeric differentiation.
#include <ceres/cost_function.h>

#include <algorithm>
#include <optional>
#include <vector>

#include "contactrod/solver/forward_solver.hpp"
#include "contactrod/solver/uncertain_parameters.hpp"

namespace contactrod {

class TipMeasurementCost : public ceres::CostFunction {
 public:
  /// `warm` is the converged state the first solve starts from; `contacts` may be null (free space).
  TipMeasurementCost(const ForwardSolver& solver, const ContactSet* contacts, const UncertainParameters& parameters,
                     const Vec3& measured, double sigma, const WarmStart& warm);
  /// Also measure the tip's tangent (unit, world) with sigma in rad: six residuals instead of three.
  void measureDirection(const Vec3& direction, double sigma);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// Remember `solution`, solved elsewhere at theta on these candidate nodes and converged, whose state is
  /// the `warm` of the constructor: the start's equilibrium (the model at the initial guess), which Ceres
  /// asks for first; with its `sensitivity` when the solve differentiated it on the way (ok).
  void remember(const double* theta, const Solution& solution, const Sensitivity& sensitivity = {});
  /// The equilibrium at theta (solved, or remembered when theta is one of the last two); null when it fails.
  const Solution* equilibrium(const double* theta) const;
  /// The converged state of the last equilibrium() that succeeded.
  const WarmStart& warmStart() const { return current().warm; }
  /// d lambda / d theta and d p(L) / d theta at theta.
  Sensitivity sensitivity(const double* theta) const;
  int forwardSolves() const { return solves_; }

 private:
  const ForwardSolver& solver_;
  const ContactSet* contacts_;
  const UncertainParameters& parameters_;
  ParameterSeeds seeds_;  ///< parameters_.seeds()
  Vec3 measured_;
  double sigma_;
  std::optional<Vec3> direction_;  ///< measureDirection
  double direction_sigma_ = 0.0;
  /// One remembered equilibrium and, once asked for, its derivatives.
  struct Entry {
    std::vector<double> theta;
    Solution solution;
    WarmStart warm;
    bool solved = false;
    Sensitivity sensitivity;  ///< valid when sensitivity.ok
    bool at(const double* t) const { return solved && std::equal(theta.begin(), theta.end(), t); }
  };
  // The last two equilibria: Ceres evaluates the Jacobian at the point whose residual it has, and after its
  // last step it returns the point before (whose derivatives the covariance and the observability ask for
  // again). entries_[current_] is the last one asked for: the start and predictor of the next solve.
  mutable Entry entries_[2];
  mutable int current_ = 0;
  const Entry& current() const { return entries_[current_]; }
  /// Moves `trial` to the first-order prediction at theta and returns the predicted move of the tip in
  /// units of sigma; infinity (and `trial` unchanged) when there are no derivatives to predict with.
  double predict(const double* theta, WarmStart& trial) const;
  /// The equilibrium at theta by continuation in the parameters from the last one (tip_measurement.cpp),
  /// with its state in `trial` and its derivatives in `sensitivity`.
  Solution continueTo(const double* theta, WarmStart& trial, Sensitivity& sensitivity) const;
  /// The prediction's error is of second order in the step: measured on case 1's estimation step, the
  /// start's residual is about the square of the predicted tip move in sigmas (3e-11 at 1.6e-4, 1.6e-7 at
  /// 5.6e-4, 1.2e-4 at 1.3e-2). A start predicted over a move below this is differentiated at once; a
  /// longer step's start lies too far from its solution for the solution's derivatives (contact_solver.cpp,
  /// kDifferentiateBelow) and is only evaluated.
  static constexpr double kDifferentiatedStartMove = 2e-3;
  mutable int solves_ = 0;
};

}  // namespace contactrod
