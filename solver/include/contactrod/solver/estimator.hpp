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
#include <functional>
#include <memory>

#include "contactrod/solver/estimation.hpp"
#include "contactrod/solver/navigation_solver.hpp"
#include "contactrod/solver/uncertain_parameters.hpp"

namespace ceres {
class Problem;
}

namespace contactrod {

class TipMeasurementCost;

/// A step's converged state at its estimate, with what the sequence predictor needs (Estimator::predict).
struct EstimatedState {
  WarmStart state;                 ///< the equilibrium at the estimate (on `nodes`)
  ContactSet nodes;
  LoadCase measured;               ///< the step's measured loads (before theta is applied)
  std::vector<std::string> names;  ///< theta's entries
  std::vector<double> theta;
  Sensitivity sensitivity;         ///< d(E0, M0, lambda) / d theta there
};

class Estimator {
 public:
  Estimator(const Robot& robot, ForwardOptions options, std::vector<const WallConstraint*> walls,
            ContactOptions contact, EstimationSetup setup);

  /// Estimate step `index` of the sequence from its measurements, warm-started from the step before.
  StepEstimate step(const StepMeasurement& measurement, int index);

  /// Estimate a whole sequence. Sequential (the default): step() after step(), each using what the steps
  /// before it measured. With EstimationSetup::joint, the sequence constants (friction, stiffness scale)
  /// are then estimated once from every step together (a sparse problem: the constants and the per-step
  /// quantities), from two starts of the constants, the sequential estimates and the priors' means, of
  /// which the solution of lower cost is kept (jointStarts()).
  ///
  /// `progress`, when given, hears of the work as it goes (the library prints nothing): each step of the
  /// sequential pass when it is estimated, and each iteration of the joint problem from each of its starts.
  struct Progress {
    int step = -1;                           ///< the step of the sequential pass just estimated, else -1
    const StepEstimate* estimate = nullptr;  ///< its estimate
    std::string joint_start;                 ///< else: the joint problem's start (JointStart::from)
    int iteration = 0;                       ///< Ceres' iteration from that start
    double cost = 0.0;                       ///< chi^2 / 2 there
  };
  std::vector<StepEstimate> sequence(const std::vector<StepMeasurement>& measurements,
                                     const std::function<void(const Progress&)>& progress = {});

  /// The joint problem solved from one start of the constants (the last sequence() with joint).
  struct JointStart {
    std::string from;                ///< "sequential estimates" or "priors' means"
    std::vector<std::string> names;  ///< of the constants: "friction", "stiffness_scale" (those estimated)
    std::vector<double> start, end;  ///< the constants at the start and at the solution
    std::vector<double> sigma;       ///< the kept start's: its constants' 1-sigma (empty for the others)
    double cost = 0.0;               ///< final chi^2 / 2 of the whole problem
    bool usable = false, kept = false;
  };
  const std::vector<JointStart>& jointStarts() const { return joint_starts_; }

 private:
  /// A step's least-squares problem as solved (step()). Not movable: the tip residual points to `contacts`.
  struct StepProblem {
    StepProblem() = default;
    StepProblem(const StepProblem&) = delete;
    StepProblem& operator=(const StepProblem&) = delete;
    std::unique_ptr<ceres::Problem> problem;
    TipMeasurementCost* tip = nullptr;  ///< the tip residual, owned by `problem`
    ContactSet contacts;                ///< its candidate nodes
    Solution solution;                  ///< the model at the estimate
    std::string not_converged;          ///< Ceres' message when it did not converge, else empty
  };
  /// One attempt at step(): from the model's state along the sequence, which it advances with the
  /// predictor's history; step() passes the kept estimate's priors and initial guess on.
  StepEstimate estimateStep(const StepMeasurement& measurement, int index);
  /// Why no shape of the model reaches the measured tip (StepEstimate::unreachable), or empty.
  std::string unreachableTip(const StepMeasurement& measurement) const;
  /// The tip lies within this times the robot's length of its base (unreachableTip).
  static constexpr double kReachPerLength = 2.0;
  std::vector<double> initialGuess(const UncertainParameters& params) const;
  void solveStep(const UncertainParameters& params, const StepMeasurement& m, std::vector<double>& theta,
                 const Solution& start, const Sensitivity& start_sensitivity, StepProblem& sp, StepEstimate& out);
  /// (theta is the problem's parameter block.)
  Sensitivity uncertainty(const UncertainParameters& params, std::vector<double>& theta, StepProblem& sp,
                          StepEstimate& out);
  std::unique_ptr<ceres::Problem> stepProblem(const UncertainParameters& params, const StepMeasurement& m,
                                              const ContactSet& contacts, std::vector<double>& theta,
                                              const Solution& at_theta, const Sensitivity& at_theta_sensitivity,
                                              TipMeasurementCost** tip) const;
  void carryPosterior(const StepEstimate& out);
  void report(StepEstimate& out, const UncertainParameters& params, const std::vector<double>& theta,
              const Eigen::MatrixXd& cov, bool have_cov, const std::vector<int>& fixed, const ContactSet& set,
              const WarmStart& warm, bool ill_posed, const std::string& not_converged,
              const Sensitivity* known = nullptr) const;
  /// The joint estimate of a sequence (estimator_sequence.cpp).
  class JointEstimate;
  std::vector<StepEstimate> joint(const std::vector<StepMeasurement>& measurements, std::vector<StepEstimate> seq);
  void remember(const StepMeasurement& m, const UncertainParameters& params, const std::vector<double>& theta,
                const Sensitivity& sensitivity);
  void predict(const StepMeasurement& m, const UncertainParameters& params, const std::vector<double>& theta);

  const Robot& robot_;
  ForwardSolver solver_;
  /// The model at the initial guess: contact set and warm start (the paper's procedure); always held, anew
  /// for a step estimated again from the contact-free shape (step()).
  std::optional<NavigationSolver> initial_;
  EstimationSetup setup_;
  ContactOptions contact_;
  ForwardOptions options_;
  std::vector<const WallConstraint*> walls_;
  std::optional<Prior> friction_, stiffness_;  ///< priors of the next step (posterior carried)
  std::vector<EstimatedQuantity> last_;        ///< the estimate of the step before (initial guess)
  std::optional<EstimatedState> before_, latest_;  ///< the last two steps' estimates (predictor)
  std::vector<JointStart> joint_starts_;
  std::function<void(const Progress&)> progress_;  ///< of the sequence() running
};

}  // namespace contactrod
