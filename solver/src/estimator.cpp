#include "contactrod/solver/estimator.hpp"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "contactrod/solver/tip_measurement.hpp"
#include "estimator_detail.hpp"

namespace contactrod {

const char* toString(EstimateStatus status) {
  switch (status) {
    case EstimateStatus::Converged: return "converged";
    case EstimateStatus::IllPosed: return "ill_posed";
    case EstimateStatus::Inconsistent: return "inconsistent";
    case EstimateStatus::NotConverged: return "not_converged";
    case EstimateStatus::Failed: return "failed";
  }
  return "unknown";
}

namespace {
using Kind = UncertainParameters::Kind;
using namespace estimation_detail;

bool isFixed(const std::vector<int>& fixed, int k) { return std::find(fixed.begin(), fixed.end(), k) != fixed.end(); }

/// Two converged solutions on the same candidate nodes that load the same nodes.
bool sameLoadedNodes(const Solution& a, const Solution& b) {
  if (a.contact_force.size() != b.contact_force.size()) return false;
  for (std::size_t i = 0; i < a.contact_force.size(); ++i)
    if ((a.contact_force[i] > 0.0) != (b.contact_force[i] > 0.0)) return false;
  return true;
}
}  // namespace

Estimator::Estimator(const Robot& robot, ForwardOptions options, std::vector<const WallConstraint*> walls,
                     ContactOptions contact, EstimationSetup setup)
    : robot_(robot),
      solver_(robot, options),
      initial_(std::in_place, robot, options, walls, contact),
      setup_(std::move(setup)),
      contact_(contact),
      options_(options),
      walls_(walls),
      friction_(setup_.friction),
      stiffness_(setup_.stiffness_scale) {}

StepEstimate Estimator::step(const StepMeasurement& m, int index) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool warm = initial_->warmStart().valid;
  StepEstimate out = estimateStep(m, index);
  // A model warm-started from the step before follows its branch of equilibria, and on that branch no
  // estimate may reach the tip (case 2 with tips at 0.5 mm, seed 3: two steps 8.7 and 7.7 mm from their
  // tips with 5.4 N on the septum, where the truth has 0.35 N). Such a step is estimated again from the
  // contact-free shape (the paper's procedure, as the joint estimate restarts it); that estimate is kept,
  // with what it leaves for the next step, when it reaches the tip at a lower cost.
  if (warm && out.status == EstimateStatus::Inconsistent && !out.unreachable &&
      out.outOfReach(setup_.inconsistent_sigmas)) {
    // What the first attempt left (the model, the predictor's history), in case it is kept.
    NavigationSolver first_model = std::move(*initial_);
    std::optional<EstimatedState> first_before = std::move(before_), first_latest = std::move(latest_);
    initial_.emplace(robot_, options_, walls_, contact_);
    before_.reset();
    latest_.reset();
    StepEstimate again = estimateStep(m, index);
    // Kept only as an estimate (a failed or unconverged one has no cost), and both attempts' work counted.
    const bool estimated = again.status == EstimateStatus::Converged || again.status == EstimateStatus::IllPosed ||
                           again.status == EstimateStatus::Inconsistent;
    const int iterations = out.iterations + again.iterations, solves = out.forward_solves + again.forward_solves;
    const bool reached = estimated && !again.outOfReach(setup_.inconsistent_sigmas);
    if (reached && again.cost < out.cost) {
      out = std::move(again);
      out.restarted = true;
    } else {
      out.message += reached ? "; estimated again from the contact-free shape it reached the tip at a higher cost"
                             : std::string("; nor when estimated again from the contact-free shape (") +
                                   toString(again.status) + ")";
      initial_.emplace(std::move(first_model));
      before_ = std::move(first_before);
      latest_ = std::move(first_latest);
    }
    out.iterations = iterations;
    out.forward_solves = solves;
  }
  // What the kept estimate passes on: its posterior as the next step's priors, and its quantities as the
  // next initial guess unless they contradict its measurements.
  if (out.status == EstimateStatus::Converged && setup_.carry_posterior) carryPosterior(out);
  if (out.status != EstimateStatus::NotConverged && out.status != EstimateStatus::Failed && !out.unreachable &&
      !out.priorConflict(setup_.inconsistent_sigmas))
    last_ = out.quantities;
  out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

// Why no shape of the model reaches the measured tip by less than `sigmas` of its sigma, or empty. The tip
// lies on the free side of every wall that acts at it, where the distance to the free side's boundary
// (1-Lipschitz, WallConstraint::freeSideDistance) is positive. And the tip lies within kReachPerLength L of
// the base: a centreline twice as long as its arc is a strain of 100 %, beyond every material of the model
// (the superelastic tables end at 9 %, a tube's axial strain under its cable is 1e-4 to 1e-3; a soft generic
// section may stretch by several per cent, so not 1.01 L). A measured tip beyond either by more than
// `sigmas` sigma is at least that far from every tip the model has.
// Estimating it anyway searches through ever more extreme quantities, each trial a contact solve: a tip
// 13.6 mm past case 1's wall took 13 s for one step, one 1 m away did not end.
std::string Estimator::unreachableTip(const StepMeasurement& m) const {
  const double allowance = setup_.inconsistent_sigmas * m.tip_sigma, L = robot_.length();
  char buf[256];
  const double from_base = (m.tip - m.loads.base_position).norm(), reach = from_base - kReachPerLength * L;
  if (reach > allowance) {
    std::snprintf(buf, sizeof buf, "the measured tip lies %.4g mm from the base, %.3g mm (%.1f sigma) beyond the "
                  "%.4g mm the robot reaches", from_base * 1e3, reach * 1e3, reach / m.tip_sigma,
                  kReachPerLength * L * 1e3);
    return buf;
  }
  for (const WallConstraint* wall : walls_) {
    if (!wall->actsOn(L) && !wall->actsOn(L * (1.0 - 1e-12))) continue;  // a region that ends at L to rounding
    const std::optional<double> side = wall->freeSideDistance(m.tip);
    if (side && -*side > allowance) {
      std::snprintf(buf, sizeof buf, "the measured tip lies %.3g mm (%.1f sigma) past wall '%s', where the robot "
                    "cannot be", -*side * 1e3, -*side / m.tip_sigma, wall->id().c_str());
      return buf;
    }
  }
  return {};
}

StepEstimate Estimator::estimateStep(const StepMeasurement& m, int index) {
  StepEstimate out;
  out.measured_tip = m.tip;
  out.tip_sigma = m.tip_sigma;
  out.measured_tip_direction = m.tip_direction;
  out.tip_direction_sigma = m.tip_direction_sigma;
  const UncertainParameters params(setup_, friction_, stiffness_, m, index);
  const int P = params.size();
  std::vector<double> theta = initialGuess(params);
  predict(m, params, theta);
  if (const std::string why = unreachableTip(m); !why.empty()) {
    out.status = EstimateStatus::Inconsistent;
    out.unreachable = true;
    out.message = why + " (not estimated: the model at the initial guess)";
    out.loads = params.apply(theta.data());
    out.solution = initial_->step(out.loads);
    out.forward_solves = 1;
    if (out.solution.converged()) {
      out.tip_residual = out.solution.tip().position - m.tip;
      out.tip_direction_residual = tipDirectionResidual(out.solution, m);
      out.cost = 0.5 * out.tip_residual.squaredNorm() / (m.tip_sigma * m.tip_sigma);  // the tip's part alone
    } else {
      out.status = EstimateStatus::Failed;
      out.message += std::string("; the model fails there: ") + out.solution.message;
    }
    return out;
  }
  // The model at the initial guess (contact-free shape, candidate regions, contact solve), and its
  // sensitivity when the contact solve differentiated it on the way (Ceres asks for it first). Ceres needs
  // its tip and derivatives only: the solve may end to first order, without the value pass that would
  // confirm its last Newton step and record a shape (SensitivityRequest::first_order_end).
  const ParameterSeeds seeds = params.seeds();
  // (A measured tip direction needs the tip's orientation, which a first-order end does not hold.)
  const SensitivityRequest request{&seeds, P, false, !m.tip_direction};
  Sensitivity start_sensitivity;
  Solution start = initial_->step(params.apply(theta.data()), P > 0 ? &request : nullptr, &start_sensitivity);
  if (!start.converged()) {
    out.status = EstimateStatus::Failed;
    out.message = std::string("the model fails at the initial guess: ") + toString(start.status) + ": " + start.message;
    out.loads = params.apply(theta.data());
    out.solution = std::move(start);
    return out;
  }
  StepProblem sp;
  solveStep(params, m, theta, start, start_sensitivity, sp, out);
  out.loads = params.apply(theta.data());
  out.solution = sp.solution;
  if (!sp.solution.converged()) {
    out.status = EstimateStatus::Failed;
    out.message = std::string("the model fails at the estimate: ") + sp.solution.message;
    return out;
  }
  // The covariance problem uses the final candidate nodes.
  if (!initial_->contactSet().sameNodes(sp.contacts)) {
    sp.contacts = initial_->contactSet();
    sp.problem = stepProblem(params, m, sp.contacts, theta, sp.solution, Sensitivity{}, &sp.tip);
  }
  out.tip_residual = sp.solution.tip().position - m.tip;
  out.tip_direction_residual = tipDirectionResidual(sp.solution, m);
  const Sensitivity known = uncertainty(params, theta, sp, out);
  remember(m, params, theta, known);
  return out;
}

// Warm start along the sequence: the quantities of the step before (not the tensions: measured anew),
// clamped to their bounds, else the initial values of `params` (UncertainParameters::initial).
std::vector<double> Estimator::initialGuess(const UncertainParameters& params) const {
  std::vector<double> theta = params.initial();
  for (int k = 0; k < params.size(); ++k) {
    const auto& e = params.entries()[k];
    if (e.kind == Kind::Tension) continue;
    for (const EstimatedQuantity& q : last_)
      if (q.name == e.name) theta[k] = std::clamp(q.value, e.lower, e.upper);
  }
  return theta;
}

// The step's problem solved from theta (the model there is `start`), into `sp`: the estimate in theta, the
// model at it with the candidate nodes it selects itself. At most two rounds: a second one when the
// candidate nodes at the estimate differ from those at the start.
void Estimator::solveStep(const UncertainParameters& params, const StepMeasurement& m, std::vector<double>& theta,
                          const Solution& start, const Sensitivity& start_sensitivity, StepProblem& sp,
                          StepEstimate& out) {
  const int P = params.size();
  ceres::Solver::Summary summary;
  for (int round = 0; round < 2; ++round) {
    sp.contacts = initial_->contactSet();
    sp.problem = stepProblem(params, m, sp.contacts, theta, round == 0 ? start : sp.solution,
                             round == 0 ? start_sensitivity : Sensitivity{}, &sp.tip);
    ChiSquareStall stall;
    ceres::Solver::Options options = solverOptions(setup_.max_iterations, stall);
    std::vector<const ceres::CostFunction*> costs;
    std::vector<ceres::ResidualBlockId> blocks;
    sp.problem->GetResidualBlocks(&blocks);
    for (ceres::ResidualBlockId b : blocks) costs.push_back(sp.problem->GetCostFunctionForResidualBlock(b));
    PredictedChiSquareConvergence predicted(std::move(costs), theta.data(), P);
    options.update_state_every_iteration = true;
    options.callbacks.push_back(&predicted);
    ceres::Solve(options, sp.problem.get(), &summary);
    out.iterations += static_cast<int>(summary.iterations.size()) - 1;
    out.forward_solves += sp.tip->forwardSolves();
    // The reported model at the estimate, with the candidate nodes it selects itself: the trial solve's
    // equilibrium there, which is that model when the nodes are the same (given regions), or the start of
    // its solve. A start that ended to first order (the estimate stayed at the initial guess) has no shape:
    // accept() solves it anew from its state.
    const LoadCase at_estimate = params.apply(theta.data());
    if (const Solution* eq = sp.tip->equilibrium(theta.data()))
      sp.solution = initial_->accept(*eq, sp.tip->warmStart(), at_estimate, sp.contacts);
    else
      sp.solution = initial_->step(at_estimate);
    if (!sp.solution.converged() || initial_->contactSet().sameNodes(sp.contacts)) break;
  }
  sp.not_converged = converged(summary) ? std::string() : summary.message;
}

// The uncertainty of a converged step (MODEL.md §8) and its report: the observability of the whitened
// Jacobian at the estimate, the Gauss-Newton covariance of theta (ceres::Covariance) with the undetermined
// coordinates held fixed, and through it the sigmas of the contacts. Returns the contact sensitivities
// the report used when they were the covariance's (else not ok).
Sensitivity Estimator::uncertainty(const UncertainParameters& params, std::vector<double>& theta,
                                   StepProblem& sp, StepEstimate& out) {
  const int P = params.size();
  const std::vector<int> fixed = undeterminedCoordinates(params, theta);
  std::vector<int> kept;
  for (int k = 0; k < P; ++k)
    if (!isFixed(fixed, k)) kept.push_back(k);
  const Eigen::MatrixXd J = denseJacobian(*sp.problem, &out.cost);
  out.observability = observe(J, kept, 0, sp.tip->num_residuals());  // the tip's block is added first
  const bool ill_posed = out.observability.rank < out.observability.parameters;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(P, P);
  const bool have_cov = !ill_posed && P > 0 && covarianceOf(*sp.problem, theta, fixed, cov);
  // The contact sensitivities of the report: those the covariance was taken with, when that equilibrium
  // loads the same candidate nodes as the reported one (the same solution on the same grid, reached from
  // another start); else they are differentiated anew at the reported one.
  Sensitivity known;
  if (P > 0)
    if (const Solution* eq = sp.tip->equilibrium(theta.data()); eq && sameLoadedNodes(*eq, sp.solution))
      known = sp.tip->sensitivity(theta.data());
  report(out, params, theta, cov, have_cov, fixed, initial_->contactSet(), initial_->warmStart(), ill_posed,
         sp.not_converged, &known);
  return known;
}

void Estimator::remember(const StepMeasurement& m, const UncertainParameters& params, const std::vector<double>& theta,
                         const Sensitivity& sensitivity) {
  if (!sensitivity.ok || !initial_->warmStart().valid) {
    before_.reset();
    latest_.reset();
    return;
  }
  EstimatedState e{initial_->warmStart(), initial_->contactSet(), m.loads, {}, theta, sensitivity};
  for (const auto& entry : params.entries()) e.names.push_back(entry.name);
  before_ = std::move(latest_);
  latest_ = std::move(e);
}

// The start of a step's model along a sequence (predictAlongSequence): the contact solve starts there
// instead of at the last estimate's equilibrium. Only the start moves; the solve and its acceptance are the
// same.
void Estimator::predict(const StepMeasurement& m, const UncertainParameters& params, const std::vector<double>& theta) {
  if (!before_ || !latest_) return;
  const int P = params.size();
  for (const EstimatedState* e : {&*before_, &*latest_}) {
    if (static_cast<int>(e->names.size()) != P) return;
    for (int k = 0; k < P; ++k)
      if (e->names[k] != params.entries()[k].name) return;
  }
  if (const std::optional<WarmStart> start = predictAlongSequence(*before_, *latest_, m.loads, theta, robot_.length(),
                                                                  solver_.forceScale(), solver_.momentScale()))
    initial_->adopt(*start, params.apply(theta.data()), latest_->nodes);
}

// One step's problem: the tip residual on the candidate nodes `contacts` (warm-started from the model at
// the initial guess), the priors, and the bounds.
std::unique_ptr<ceres::Problem> Estimator::stepProblem(const UncertainParameters& params, const StepMeasurement& m,
                                                       const ContactSet& contacts, std::vector<double>& theta,
                                                       const Solution& at_theta,
                                                       const Sensitivity& at_theta_sensitivity,
                                                       TipMeasurementCost** tip) const {
  auto problem = std::make_unique<ceres::Problem>();
  *tip = new TipMeasurementCost(solver_, &contacts, params, m.tip, m.tip_sigma, initial_->warmStart());
  if (m.tip_direction) (*tip)->measureDirection(*m.tip_direction, m.tip_direction_sigma);
  // The model's solution at theta, which the navigation solver has just found on these nodes.
  (*tip)->remember(theta.data(), at_theta, at_theta_sensitivity);
  problem->AddResidualBlock(*tip, nullptr, theta.data());
  if (ceres::CostFunction* prior = priorCost(params)) problem->AddResidualBlock(prior, nullptr, theta.data());
  for (int k = 0; k < params.size(); ++k) {
    const auto& e = params.entries()[k];
    if (e.lower > -1e299) problem->SetParameterLowerBound(theta.data(), k, e.lower);
    if (e.upper < 1e299) problem->SetParameterUpperBound(theta.data(), k, e.upper);
  }
  return problem;
}

// The posterior of the sequence constants becomes the next step's prior (a recursive estimate).
void Estimator::carryPosterior(const StepEstimate& out) {
  for (const EstimatedQuantity& q : out.quantities) {
    if (!q.sigma || !(*q.sigma > 0.0)) continue;
    if (q.name == "friction" && friction_) friction_ = Prior{q.value, *q.sigma, friction_->lower, friction_->upper};
    if (q.name == "stiffness_scale" && stiffness_)
      stiffness_ = Prior{q.value, *q.sigma, stiffness_->lower, stiffness_->upper};
  }
}

namespace {

/// The 1-sigma of a linear function g theta of the estimate, from its covariance (none without one).
struct LinearPropagation {
  const Eigen::MatrixXd& cov;
  bool have_cov;
  std::optional<double> operator()(const Eigen::RowVectorXd& g) const {
    if (!have_cov) return std::nullopt;
    return std::sqrt(std::max(0.0, (g * cov * g.transpose())(0, 0)));
  }
};

/// The estimated quantities with their sigma (none for an undetermined one, held fixed) and priors.
void reportQuantities(StepEstimate& out, const UncertainParameters& params, const std::vector<double>& theta,
                      const std::vector<int>& fixed, const LinearPropagation& sigmaOf) {
  const int P = params.size();
  for (int k = 0; k < P; ++k) {
    const auto& e = params.entries()[k];
    EstimatedQuantity q;
    q.name = e.name;
    q.value = theta[k];
    if (!isFixed(fixed, k)) q.sigma = sigmaOf(Eigen::RowVectorXd::Unit(P, k));
    if (e.prior) {
      q.prior = e.prior->mean;
      q.prior_sigma = e.prior->sigma;
    }
    out.quantities.push_back(q);
  }
}

/// The free loads: force, magnitude and location with their sigmas (the magnitude's through the unit
/// direction of a load whose force components are estimated).
void reportFreeLoads(StepEstimate& out, const UncertainParameters& params, const std::vector<int>& fixed,
                     const LinearPropagation& sigmaOf) {
  const int P = params.size();
  for (int j = 0; j < static_cast<int>(params.freeLoads().size()); ++j) {
    FreeLoadEstimate f;
    f.id = params.freeLoads()[j]->id;
    const PointLoad& pl = out.loads.point_loads[params.pointLoadIndex(j)];
    f.force = pl.force;
    f.magnitude = pl.force.norm();
    f.location = pl.s;
    Eigen::RowVectorXd g = Eigen::RowVectorXd::Zero(P);
    if (const int k = params.find(Kind::LoadMagnitude, j); k >= 0) g[k] = 1.0;
    for (int axis = 0; axis < 3; ++axis)
      if (const int k = params.find(Kind::LoadForce, j, axis); k >= 0 && f.magnitude > 0.0)
        g[k] = pl.force[axis] / f.magnitude;
    f.magnitude_sigma = sigmaOf(g);
    if (const int k = params.find(Kind::LoadLocation, j); k >= 0) {
      if (!isFixed(fixed, k)) f.location_sigma = sigmaOf(Eigen::RowVectorXd::Unit(P, k));
    } else {
      f.location_sigma = 0.0;  // a known location
    }
    out.free_loads.push_back(f);
  }
}

/// The 1-sigma of wall w's magnitude and location (MODEL.md §8): the covariance through the exact
/// sensitivities d lambda / d theta of its loaded nodes, the magnitude along the resultant's direction,
/// the location as the force-weighted mean s, with the node spacing's own uniform error (h^2 / 12) added.
ContactUncertainty wallUncertainty(const StepEstimate& out, std::size_t w, const ContactSet& set,
                                   const Sensitivity& sens, const LinearPropagation& sigmaOf, double L, int P) {
  const WallContact& c = out.solution.contacts[w];
  ContactUncertainty u;
  if (c.active_nodes == 0 || c.magnitude <= 0.0) {
    u.magnitude_sigma = 0.0;  // no contact; a one-sided quantity at its bound
    return u;
  }
  const Vec3 dir = c.force / c.magnitude;
  Eigen::RowVectorXd g_mag = Eigen::RowVectorXd::Zero(P), g_loc = Eigen::RowVectorXd::Zero(P);
  double total = 0.0, spacing = L;
  double prev_s = -1.0;
  for (std::size_t i = 0; i < set.nodes().size(); ++i) {
    const ContactNode& node = set.nodes()[i];
    if (node.wall != static_cast<int>(w) || i >= out.solution.contact_force.size()) continue;
    if (prev_s >= 0.0) spacing = std::min(spacing, node.s - prev_s);
    prev_s = node.s;
    const double lambda = out.solution.contact_force[i];
    if (!(lambda > 0.0)) continue;
    Vec3 p = Vec3::Zero();
    for (const RodNode& rn : out.solution.nodes)
      if (std::abs(rn.s - node.s) < 1e-12) p = rn.position;
    const Vec3 n = set.walls()[node.wall]->query(p).normal;
    g_mag += dir.dot(n) * sens.contact_force.row(static_cast<Eigen::Index>(i));
    g_loc += (node.s - c.location) * sens.contact_force.row(static_cast<Eigen::Index>(i));
    total += lambda;
  }
  u.magnitude_sigma = sigmaOf(g_mag);
  if (total > 0.0) {
    const std::optional<double> s = sigmaOf(g_loc / total);
    if (s) u.location_sigma = std::sqrt(*s * *s + spacing * spacing / 12.0);
  }
  return u;
}

/// The quantities of a measured or prior value (tension, friction, stiffness scale) farther from it than
/// `bound` prior sigmas, farthest first, as (z, index). Free loads' magnitude priors are the
/// regularisation of MODEL.md §8, not a belief.
std::vector<std::pair<double, int>> priorConflicts(const UncertainParameters& params, const std::vector<double>& theta,
                                                   double bound) {
  std::vector<std::pair<double, int>> conflicts;
  for (int k = 0; k < params.size(); ++k) {
    const auto& e = params.entries()[k];
    if (!e.prior || !(e.prior->sigma > 0.0)) continue;
    if (e.kind != Kind::Tension && e.kind != Kind::Friction && e.kind != Kind::StiffnessScale) continue;
    const double z = std::abs(theta[k] - e.prior->mean) / e.prior->sigma;
    if (z > bound) conflicts.emplace_back(z, k);
  }
  std::sort(conflicts.rbegin(), conflicts.rend());
  return conflicts;
}

/// "the tip is reached only with tension[0] = ... (... sigma from its measured ...) and ...: ...".
std::string conflictMessage(const UncertainParameters& params, const std::vector<double>& theta,
                            const std::vector<std::pair<double, int>>& conflicts) {
  std::string message = "the tip is reached only with ";
  for (std::size_t c = 0; c < conflicts.size(); ++c) {
    const auto& e = params.entries()[conflicts[c].second];
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s%s = %.4g (%.1f sigma from its %s %.4g, sigma %.3g)",
                  c == 0 ? "" : c + 1 == conflicts.size() ? " and " : ", ", e.name.c_str(),
                  theta[conflicts[c].second], conflicts[c].first, e.kind == Kind::Tension ? "measured" : "prior",
                  e.prior->mean, e.prior->sigma);
    message += buf;
  }
  return message + ": the measurements and the priors contradict each other";
}

/// The step's status and message, in order of precedence: ill-posed, not converged, a tip (or tip
/// direction) the model cannot reach, quantities that contradict their measurements or priors, converged.
void reportStatus(StepEstimate& out, const UncertainParameters& params, const std::vector<double>& theta,
                  bool ill_posed, const std::string& not_converged, double inconsistent_sigmas) {
  const double residual_sigmas = out.tipResidualSigmas();
  const std::vector<std::pair<double, int>> conflicts = priorConflicts(params, theta, inconsistent_sigmas);
  if (ill_posed) {  // first: an ill-posed problem need not converge, and that is not the news
    out.status = EstimateStatus::IllPosed;
    out.message = "the tip and the priors determine only " + std::to_string(out.observability.rank) + " of " +
                  std::to_string(out.observability.parameters) +
                  " estimated quantities: add a prior or a measurement";
  } else if (!not_converged.empty()) {
    out.status = EstimateStatus::NotConverged;
    char buf[96];
    std::snprintf(buf, sizeof buf, " (tip residual %.3g mm = %.1f sigma)", out.tip_residual.norm() * 1e3,
                  residual_sigmas);
    out.message = not_converged + buf;
  } else if (residual_sigmas > inconsistent_sigmas) {
    out.status = EstimateStatus::Inconsistent;
    char buf[160];
    std::snprintf(buf, sizeof buf, "the model cannot reach the measured tip: residual %.3g mm = %.1f sigma",
                  out.tip_residual.norm() * 1e3, residual_sigmas);
    out.message = buf;
  } else if (out.tipDirectionResidualSigmas() > inconsistent_sigmas) {
    out.status = EstimateStatus::Inconsistent;
    char buf[160];
    std::snprintf(buf, sizeof buf, "the model cannot reach the measured tip direction: %.3g deg = %.1f sigma",
                  *out.tip_direction_residual * 180.0 / M_PI, out.tipDirectionResidualSigmas());
    out.message = buf;
  } else if (!conflicts.empty()) {
    // The tip is reached, but only by quantities far from their measurements or priors: the measurements
    // contradict each other (a wrong tension reading, a wrong scene), and the estimate is no result.
    out.status = EstimateStatus::Inconsistent;
    out.message = conflictMessage(params, theta, conflicts);
  } else {
    out.status = EstimateStatus::Converged;
  }
}

}  // namespace

// What a step reports at its estimate theta with covariance `cov` (MODEL.md §8): the estimated quantities,
// the free loads and the contacts with their 1-sigma (linear propagation through the exact sensitivities of
// the contact forces), and the status.
void Estimator::report(StepEstimate& out, const UncertainParameters& params, const std::vector<double>& theta,
                       const Eigen::MatrixXd& cov, bool have_cov, const std::vector<int>& fixed,
                       const ContactSet& set, const WarmStart& warm, bool ill_posed,
                       const std::string& not_converged, const Sensitivity* known) const {
  const int P = params.size();
  const LinearPropagation sigmaOf{cov, have_cov};
  reportQuantities(out, params, theta, fixed, sigmaOf);
  reportFreeLoads(out, params, fixed, sigmaOf);
  out.contact_uncertainty.assign(out.solution.contacts.size(), {});
  const Sensitivity sens = known && known->ok ? *known
                           : P > 0             ? solver_.sensitivity(out.loads, warm, &set, params.seeds(), P)
                                               : Sensitivity{};
  if (have_cov && sens.ok)
    for (std::size_t w = 0; w < out.solution.contacts.size(); ++w)
      out.contact_uncertainty[w] = wallUncertainty(out, w, set, sens, sigmaOf, robot_.length(), P);
  reportStatus(out, params, theta, ill_posed, not_converged, setup_.inconsistent_sigmas);
}

}  // namespace contactrod
