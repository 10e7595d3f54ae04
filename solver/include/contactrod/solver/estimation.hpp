#pragma once
// What an estimate from the tip position knows and what it reports (MODEL.md §8): the uncertain model
// quantities with their priors, the free point loads that no geometry explains, one step's measurements,
// and the estimate of one step with its 1-sigma uncertainty and an honest status.
#include <optional>
#include <string>
#include <vector>

#include "contactrod/solver/load_case.hpp"
#include "contactrod/solver/solution.hpp"

namespace contactrod {

/// A Gaussian prior N(mean, sigma^2) on a scalar quantity, and the bounds it must stay within.
struct Prior {
  double mean = 0.0;
  double sigma = 0.0;  ///< > 0; the quantity is estimated
  double lower = -1e300, upper = 1e300;
};

/// A point load at an unknown place of a candidate interval (weights, obstacles no wall explains):
/// magnitude >= 0 along a given direction, or a free force vector. A prior N(0, magnitude_sigma^2) on
/// its magnitude ("minimum force") regularises it; without one (sigma 0) only the tip determines it.
struct FreeLoad {
  std::string id;
  double s_min = 0.0, s_max = 0.0;     ///< candidate interval of its location, m (equal: a known location)
  std::optional<Vec3> direction;       ///< unit, world frame; empty: the direction is estimated too
  double magnitude_sigma = 0.0;        ///< N; 0 = no regularising prior
  std::vector<int> steps;              ///< indices of the steps it acts in; empty: all
  bool actsIn(int step) const;
};

/// The uncertain quantities of an estimate. Sequence constants (friction, stiffness scale) carry their
/// posterior of one step into the next as its prior when `carry_posterior` is set (a recursive Bayesian
/// estimate of constants); the cable tension is measured anew at every step.
struct EstimationSetup {
  std::optional<Prior> friction;         ///< friction coefficient of every cable
  std::optional<Prior> stiffness_scale;  ///< every stiffness and stress-strain curve scaled by this
  bool tension_uncertain = true;         ///< proximal tensions within the step's tension_sigma
  std::vector<FreeLoad> free_loads;
  bool carry_posterior = true;
  /// Estimate the sequence constants from all steps together after the sequential pass (Estimator::sequence).
  bool joint = false;
  /// Also start the joint problem one sigma either side of its better first solution along the direction
  /// the tips leave open (Estimator::sequence). It finds lower minima that the data cannot tell apart,
  /// at up to several times the joint solve's time; off by default.
  bool joint_search = false;
  /// Trust-region iterations per problem (a step, or the joint problem). Where a contact moves from one
  /// candidate node to the next the tip is a kinked function of theta, and near a minimum on such a kink
  /// the steps shrink until the parameter tolerance ends them: 55-80 iterations in the sequential steps of
  /// case 1 and case 2 (session 26; with 50, 8 of 10 synthetic runs had a step end not_converged with its
  /// tip at 0.8 sigma, and the steps after it, without its posterior, took up to 6 times as long).
  int max_iterations = 200;
  /// A tip residual beyond this many sigma: the model cannot reach the tip. A tension, friction or stiffness
  /// scale this many prior sigma from its prior: the tip is reached only against the measured tension or
  /// the priors (a conflict of the measurements; free loads' magnitude priors are regularisers, not counted).
  double inconsistent_sigmas = 5.0;
};

/// One step's measurements: the loads as measured (tensions, base pose, known loads) and the tip.
struct StepMeasurement {
  LoadCase loads;
  Vec3 tip = Vec3::Zero();            ///< measured tip position, world, m
  double tip_sigma = 0.0;             ///< m, > 0
  std::vector<double> tension_sigma;  ///< per cable, N (0 = known exactly)
  /// The measured tip tangent (unit, world), e.g. the axis of a 5-DOF electromagnetic sensor at the tip,
  /// with its sigma in rad per component (MODEL.md §8, optional tip orientation); none: not measured.
  std::optional<Vec3> tip_direction;
  double tip_direction_sigma = 0.0;
};

enum class EstimateStatus {
  Converged,     ///< the objective converged and every estimated quantity is determined
  IllPosed,      ///< the measurements and priors cannot determine some quantity (rank deficient)
  Inconsistent,  ///< converged, but the tip residual is far beyond its sigma: the tip is out of the model's reach
  NotConverged,  ///< the trust-region solve stopped without convergence
  Failed         ///< the forward model failed at the start (no estimate)
};
const char* toString(EstimateStatus status);

/// An estimated quantity with its prior and its 1-sigma (empty when ill-posed).
struct EstimatedQuantity {
  std::string name;  ///< e.g. friction, stiffness_scale, tension[0], load.magnitude, load.location
  double value = 0.0;
  std::optional<double> sigma;
  std::optional<double> prior, prior_sigma;
};

/// Rank and condition of the whitened Jacobian of the objective (tip and priors) with respect to the
/// estimated quantities, each scaled by its prior sigma (or by its value's scale without a prior); and the
/// rank the tip measurement alone gives.
struct Observability {
  int parameters = 0;
  int rank = 0;
  int tip_rank = 0;
  double condition = 0.0;  ///< largest over smallest singular value (inf when rank deficient)
};

/// 1-sigma of a wall's reported contact (MODEL.md §8), by linear propagation of the parameter covariance
/// through the exact sensitivities of the contact forces. The location sigma adds the spacing of the
/// candidate nodes (uniform quantisation, h / sqrt(12)): a point contact rests on one node at a time.
struct ContactUncertainty {
  std::optional<double> magnitude_sigma, location_sigma;
};

/// The estimate of a free load in one step.
struct FreeLoadEstimate {
  std::string id;
  Vec3 force = Vec3::Zero();
  double magnitude = 0.0, location = 0.0;
  std::optional<double> magnitude_sigma, location_sigma;
};

struct StepEstimate {
  EstimateStatus status = EstimateStatus::Failed;
  std::string message;
  LoadCase loads;      ///< the load case at the estimate (estimated tensions, free loads as point loads)
  Solution solution;   ///< the forward solution at the estimate
  std::vector<EstimatedQuantity> quantities;
  std::vector<FreeLoadEstimate> free_loads;
  std::vector<ContactUncertainty> contact_uncertainty;  ///< per wall, as solution.contacts
  Vec3 measured_tip = Vec3::Zero();
  double tip_sigma = 0.0;
  Vec3 tip_residual = Vec3::Zero();  ///< estimated minus measured tip, m
  std::optional<Vec3> measured_tip_direction;  ///< when measured (StepMeasurement::tip_direction)
  double tip_direction_sigma = 0.0;             ///< rad
  std::optional<double> tip_direction_residual; ///< angle between the estimated and measured tip tangents, rad
  Observability observability;
  double cost = 0.0;   ///< 1/2 sum of squared whitened residuals at the estimate
  int iterations = 0;  ///< trust-region iterations
  int forward_solves = 0;
  /// The step's model was solved from the contact-free shape, not warm-started from the step before,
  /// because from there its estimate came out inconsistent with the tip out of reach (a branch of
  /// equilibria from which no estimate reached the tip): in a sequential step, whose estimate from the
  /// contact-free shape had the lower cost (Estimator::step), and in a joint estimate, each such step.
  bool restarted = false;
  /// The measured tip lies where no shape of the model can be (farther from the base than the robot reaches,
  /// or past a wall that acts at the tip, by more than inconsistent_sigmas of its sigma): not estimated. The
  /// status is Inconsistent and the solution the model at the initial guess, without quantities.
  bool unreachable = false;
  double time_s = 0.0;

  /// The tip residual in units of the tip's sigma.
  double tipResidualSigmas() const { return tip_sigma > 0.0 ? tip_residual.norm() / tip_sigma : 0.0; }
  /// The tip direction's residual in units of its sigma (0 when not measured).
  double tipDirectionResidualSigmas() const {
    return tip_direction_residual && tip_direction_sigma > 0.0 ? *tip_direction_residual / tip_direction_sigma : 0.0;
  }
  /// The tip (or its measured direction) lies more than this many sigma from the model's.
  bool outOfReach(double inconsistent_sigmas) const {
    return tipResidualSigmas() > inconsistent_sigmas || tipDirectionResidualSigmas() > inconsistent_sigmas;
  }
  /// Inconsistent because a quantity lies too many sigma from its prior, while the tip was reached.
  bool priorConflict(double inconsistent_sigmas) const {
    return status == EstimateStatus::Inconsistent && !outOfReach(inconsistent_sigmas);
  }
};

}  // namespace contactrod
