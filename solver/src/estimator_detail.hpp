#pragma once
// Pieces the single-step and the whole-sequence estimates share (estimator.cpp, estimator_sequence.cpp).
#include <ceres/ceres.h>
#include <ceres/normal_prior.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "contactrod/solver/estimator.hpp"
#include "contactrod/solver/uncertain_parameters.hpp"

namespace contactrod::estimation_detail {


/// The priors of the entries that live in one parameter block, as one ceres::NormalPrior r = A (x - b),
/// A = diag(1 / sigma) on the rows of the entries that have a prior with a sigma. block_of[k] is entry k's
/// index in the block (-1: not in it); null when no entry of the block has a prior.
inline ceres::CostFunction* blockPrior(const UncertainParameters& params, const std::vector<int>& block_of, int size) {
  std::vector<int> rows;
  for (int k = 0; k < params.size(); ++k)
    if (block_of[k] >= 0 && params.entries()[k].prior && params.entries()[k].prior->sigma > 0.0) rows.push_back(k);
  if (rows.empty() || size == 0) return nullptr;
  ceres::Matrix A = ceres::Matrix::Zero(static_cast<int>(rows.size()), size);
  ceres::Vector b = ceres::Vector::Zero(size);
  for (int r = 0; r < static_cast<int>(rows.size()); ++r) {
    const Prior& prior = *params.entries()[rows[r]].prior;
    A(r, block_of[rows[r]]) = 1.0 / prior.sigma;
    b[block_of[rows[r]]] = prior.mean;
  }
  return new ceres::NormalPrior(A, b);
}

/// The priors of a step whose whole theta is one block.
inline ceres::CostFunction* priorCost(const UncertainParameters& params) {
  std::vector<int> identity(params.size());
  for (int k = 0; k < params.size(); ++k) identity[k] = k;
  return blockPrior(params, identity, params.size());
}

/// Coordinates the data cannot see whatever the measurement: the location of a free load that the estimate
/// has set to zero (a zero force has no place). They are held fixed for the covariance and reported without
/// a sigma.
inline std::vector<int> undeterminedCoordinates(const UncertainParameters& params, const std::vector<double>& theta) {
  std::vector<int> out;
  for (int j = 0; j < static_cast<int>(params.freeLoads().size()); ++j) {
    double magnitude = 0.0;
    for (int k = 0; k < params.size(); ++k) {
      const auto& e = params.entries()[k];
      if (e.index != j) continue;
      if (e.kind == UncertainParameters::Kind::LoadMagnitude) magnitude = std::abs(theta[k]);
      if (e.kind == UncertainParameters::Kind::LoadForce) magnitude = std::hypot(magnitude, theta[k]);
    }
    const int loc = params.find(UncertainParameters::Kind::LoadLocation, j);
    if (loc >= 0 && magnitude < 1e-6) out.push_back(loc);
  }
  return out;
}

/// The angle between a solution's tip tangent and the measured one (rad); none when not measured.
inline std::optional<double> tipDirectionResidual(const Solution& sol, const StepMeasurement& m) {
  if (!m.tip_direction) return std::nullopt;
  const Vec3 t = sol.tip().tangent();
  const Vec3 d = m.tip_direction->normalized();
  return std::atan2(t.cross(d).norm(), t.dot(d));
}

/// Rank and condition of the whitened Jacobian (rows: tip, then priors) of the determined coordinates, with
/// unit-norm columns so that the answer does not depend on units.
/// The tip's rows are tip_rows from tip_row (3, or 6 with a measured direction).
inline Observability observe(const Eigen::MatrixXd& J, const std::vector<int>& kept, int tip_row, int tip_rows) {
  Observability o;
  o.parameters = static_cast<int>(kept.size());
  if (kept.empty()) return o;
  // A Jacobian that could not be evaluated (empty) observes nothing: rank 0.
  const bool inside = tip_row >= 0 && tip_row + tip_rows <= J.rows() &&
                      std::all_of(kept.begin(), kept.end(), [&](int c) { return c >= 0 && c < J.cols(); });
  if (!inside || !J.allFinite()) {
    o.condition = std::numeric_limits<double>::infinity();
    return o;
  }
  Eigen::MatrixXd A(J.rows(), static_cast<Eigen::Index>(kept.size()));
  for (std::size_t c = 0; c < kept.size(); ++c) {
    A.col(c) = J.col(kept[c]);
    const double n = A.col(c).norm();
    if (n > 0.0) A.col(c) /= n;
  }
  auto rankOf = [](const Eigen::MatrixXd& M, double* condition) {
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(M);
    const Eigen::VectorXd sv = svd.singularValues();
    int r = 0;
    for (int i = 0; i < sv.size(); ++i) r += sv[i] > 1e-8 * sv[0] ? 1 : 0;
    if (condition)
      *condition = (r < M.cols() || sv.size() < M.cols()) ? std::numeric_limits<double>::infinity()
                                                          : sv[0] / sv[sv.size() - 1];
    return r;
  };
  o.rank = rankOf(A, &o.condition);
  o.tip_rank = rankOf(A.middleRows(tip_row, tip_rows), nullptr);
  return o;
}


/// Converged once a Gauss-Newton step, valid and not restricted by the trust region (whose radius is at
/// least Ceres's initial one, so that Levenberg-Marquardt's damping is negligible), changes the cost,
/// 1/2 chi^2 (the residuals are whitened), by less than kChiSquareChange / 2, accepted or not: the data
/// cannot tell such estimates apart. Ceres's relative function tolerance alone lies below the rounding of
/// the inner contact solve (1e-11 scaled): a warm step of bench_estimate went on for four more iterations
/// of 7e-10 in theta, whose cost changes of 1e-16 were accepted or refused by chance, each costing a
/// solve and its derivatives.
class ChiSquareConvergence : public ceres::IterationCallback {
 public:
  static constexpr double kChiSquareChange = 1e-8;
  static constexpr double kOpenTrustRegion = 1e4;
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (s.iteration > 0 && s.step_is_valid && s.trust_region_radius >= kOpenTrustRegion &&
        std::abs(s.cost_change) < 0.5 * kChiSquareChange)
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    return ceres::SOLVER_CONTINUE;
  }
};

/// Converged when the trust region has closed (its radius below Ceres's initial one: the Gauss-Newton model
/// keeps overpredicting) and the lowest cost, 1/2 chi^2, has come down by less than kChange over the last
/// kWindow iterations: a solve crawling along a kink of the tip map, where a contact moves between two
/// candidate nodes and the tip's derivative jumps. There Levenberg-Marquardt's steps shrink geometrically,
/// each taken or refused by a cost change of 1e-5 to 1e-10, until Ceres's parameter tolerance ends the solve
/// (docs/estimation.md, Convergence: case 1's second step, 80 iterations, of which this test keeps 16, the
/// estimate moving by 4e-4 in friction, about a hundredth of its sigma). The data cannot tell those estimates
/// apart: their likelihoods differ by a factor below exp(1e-4) over the window. The window must hold a step
/// taken (after the start): steps that are only refused (a trial whose solve fails, the model's region
/// shrinking around the start) are not a stall but a solve that has not begun, which Ceres's own tests end.
/// A smooth minimum ends by ChiSquareConvergence instead, with the trust region open. One object per solve.
class ChiSquareStall : public ceres::IterationCallback {
 public:
  static constexpr int kWindow = 5;
  static constexpr double kChange = 1e-4;
  // Ceres 2.1 (trust_region_minimizer.cc): iteration 0 is "successful" with the initial cost; a refused step
  // carries its candidate's cost (DBL_MAX when the evaluation failed); the radius is the updated one.
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    const bool taken = s.iteration > 0 && s.step_is_successful;
    const bool improved = s.iteration == 0 || (taken && s.cost < lowest_.back());
    lowest_.push_back(improved ? s.cost : lowest_.back());
    const std::size_t k = lowest_.size() - 1;
    if (taken) last_taken_ = k;
    if (k >= kWindow && last_taken_ > k - kWindow && s.trust_region_radius < ChiSquareConvergence::kOpenTrustRegion &&
        lowest_[k - kWindow] - lowest_[k] < kChange)
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::vector<double> lowest_;  ///< the lowest cost after each iteration
  std::size_t last_taken_ = 0;  ///< the last iteration whose step was taken (0: none yet)
};

/// Converged when no step can change the cost by kChiSquareChange / 2 or more by the Gauss-Newton model at
/// the present estimate: the decrease of the Gauss-Newton step, 1/2 |J J^+ r|^2, bounds that of every step
/// of the model, damped (Levenberg-Marquardt) or held by bounds, so the data cannot tell the estimates that
/// step would reach from this one. It ends a warm step one iteration before ChiSquareConvergence can, which
/// judges a step taken: that step's solve and its derivatives are saved. The cost functions (all on the one
/// parameter block theta) are evaluated at the present estimate, which Ceres has just evaluated with its
/// Jacobian (TipMeasurementCost remembers both), so this costs no solve. Needs
/// Solver::Options::update_state_every_iteration, for theta to hold the present estimate.
class PredictedChiSquareConvergence : public ceres::IterationCallback {
 public:
  PredictedChiSquareConvergence(std::vector<const ceres::CostFunction*> costs, const double* theta, int size)
      : costs_(std::move(costs)), theta_(theta), size_(size) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (size_ == 0) return ceres::SOLVER_CONTINUE;
    int rows = 0;
    for (const ceres::CostFunction* c : costs_) rows += c->num_residuals();
    Eigen::MatrixXd J(rows, size_);
    Eigen::VectorXd r(rows);
    int row = 0;
    for (const ceres::CostFunction* c : costs_) {
      const int m = c->num_residuals();
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Jc(m, size_);
      double* jacobians[] = {Jc.data()};
      const double* parameters[] = {theta_};
      if (!c->Evaluate(parameters, r.data() + row, jacobians)) return ceres::SOLVER_CONTINUE;
      J.middleRows(row, m) = Jc;
      row += m;
    }
    if (!J.allFinite() || !r.allFinite()) return ceres::SOLVER_CONTINUE;
    const Eigen::VectorXd step = J.completeOrthogonalDecomposition().solve(r);
    const double decrease = 0.5 * (J * step).squaredNorm();
    return decrease < 0.5 * ChiSquareConvergence::kChiSquareChange ? ceres::SOLVER_TERMINATE_SUCCESSFULLY
                                                                    : ceres::SOLVER_CONTINUE;
  }

 private:
  std::vector<const ceres::CostFunction*> costs_;
  const double* theta_;
  int size_;
};

/// The measured loads that theta does not replace (tensions are theta's), in scaled units (forces / F_s,
/// moments / M_s, lengths / L), for the predictor's step ratio.
inline Eigen::VectorXd measuredPath(const LoadCase& lc, double L, double F_s, double M_s) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(13 + 4 * lc.point_loads.size()));
  v.segment<3>(0) = lc.base_position / L;
  v.segment<4>(3) = lc.base_orientation;
  v.segment<3>(7) = lc.tip_force / F_s;
  v.segment<3>(10) = lc.tip_moment / M_s;
  for (std::size_t j = 0; j < lc.point_loads.size(); ++j) {
    const auto k = static_cast<Eigen::Index>(13 + 4 * j);
    v.segment<3>(k) = lc.point_loads[j].force / F_s;
    v[k + 3] = lc.point_loads[j].s / L;
  }
  return v;
}

/// First-order prediction of the equilibrium z (base unknowns E0, M0 and contact forces) of the next step
/// of a sequence from the estimates a, b of the two steps before (same theta entries, same candidate
/// nodes). z depends on the measured loads n and on theta; b's sensitivity S_b takes out of the change
/// from a to b the part that theta's change caused, and the rest is continued along n:
///   z(n', theta') ~ z_b + r [z_b - z_a - S_b (theta_b - theta_a)] + S_b (theta' - theta_b),
/// where n' - n_b = r (n_b - n_a), 0 < r <= 2, on a straight path of the measured loads (an insertion at a
/// steady rate), and r = 0 when they stay. Forces stay on the nodes b loads, and >= 0. Empty when the steps
/// do not lie on such a path.
inline std::optional<WarmStart> predictAlongSequence(const EstimatedState& a, const EstimatedState& b,
                                                     const LoadCase& measured, const std::vector<double>& theta,
                                                     double L, double F_s, double M_s) {
  const auto P = static_cast<Eigen::Index>(theta.size());
  const std::size_t n = b.state.contact_forces.size();
  if (static_cast<Eigen::Index>(a.theta.size()) != P || static_cast<Eigen::Index>(b.theta.size()) != P ||
      !b.sensitivity.ok || b.sensitivity.base.cols() != P || !a.nodes.sameNodes(b.nodes) ||
      a.state.contact_forces.size() != n || static_cast<std::size_t>(b.sensitivity.contact_force.rows()) != n)
    return std::nullopt;
  const Eigen::VectorXd pa = measuredPath(a.measured, L, F_s, M_s), pb = measuredPath(b.measured, L, F_s, M_s),
                        pc = measuredPath(measured, L, F_s, M_s);
  if (pa.size() != pb.size() || pb.size() != pc.size()) return std::nullopt;
  const Eigen::VectorXd d_last = pb - pa, d_next = pc - pb;
  double r = 0.0;
  if (d_next.squaredNorm() > 0.0) {
    const double n2 = d_last.squaredNorm();
    if (n2 == 0.0) return std::nullopt;
    r = d_next.dot(d_last) / n2;
    if (!(r > 0.0 && r <= 2.0) || (d_next - r * d_last).norm() > 1e-6 * d_next.norm()) return std::nullopt;
  }
  const Eigen::Map<const Eigen::VectorXd> ta(a.theta.data(), P), tb(b.theta.data(), P), tc(theta.data(), P);
  const Eigen::VectorXd along = b.sensitivity.base * (tb - ta), next = b.sensitivity.base * (tc - tb);
  WarmStart start = b.state;
  start.E0 += r * (b.state.E0 - a.state.E0 - along.head<3>()) + next.head<3>();
  start.M0 += r * (b.state.M0 - a.state.M0 - along.tail<3>()) + next.tail<3>();
  const Eigen::VectorXd f_along = b.sensitivity.contact_force * (tb - ta);
  const Eigen::VectorXd f_next = b.sensitivity.contact_force * (tc - tb);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(b.state.contact_forces[i] > 0.0)) continue;
    const auto ii = static_cast<Eigen::Index>(i);
    const double change = b.state.contact_forces[i] - a.state.contact_forces[i] - f_along[ii];
    start.contact_forces[i] = std::max(0.0, b.state.contact_forces[i] + r * change + f_next[ii]);
  }
  // The cable pieces' directions the same way (Sensitivity::directions), so that the first pass's pieces
  // start near their own.
  const std::vector<Eigen::VectorXd> dir_along = directionChange(b.sensitivity, tb - ta, start.directions),
                                     dir_next = directionChange(b.sensitivity, tc - tb, start.directions);
  if (a.state.directions.size() == start.directions.size())
    for (std::size_t c = 0; c < dir_next.size(); ++c) {
      if (dir_next[c].size() == 0 || a.state.directions[c].size() != start.directions[c].size()) continue;
      for (std::size_t g = 0; g < start.directions[c].size(); ++g) {
        const auto k = static_cast<Eigen::Index>(3 * g);
        const Vec3 change = b.state.directions[c][g] - a.state.directions[c][g] - dir_along[c].segment<3>(k);
        start.directions[c][g] += r * change + dir_next[c].segment<3>(k);
      }
    }
  return start;
}

/// Ceres's own convergence tests or the ones above.
inline bool converged(const ceres::Solver::Summary& summary) {
  return summary.termination_type == ceres::CONVERGENCE || summary.termination_type == ceres::USER_SUCCESS;
}

/// Levenberg-Marquardt with bounds, dense (a few to a few tens of quantities), one thread; `stall` is the
/// solve's own ChiSquareStall.
inline ceres::Solver::Options solverOptions(int max_iterations, ChiSquareStall& stall) {
  static ChiSquareConvergence converged;  // stateless
  ceres::Solver::Options options;
  options.minimizer_type = ceres::TRUST_REGION;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-12;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.callbacks.push_back(&converged);
  options.callbacks.push_back(&stall);
  return options;
}

/// The problem's whitened Jacobian, dense, at its current parameters.
inline Eigen::MatrixXd denseJacobian(ceres::Problem& problem, double* cost, const ceres::Problem::EvaluateOptions& eo = {}) {
  ceres::CRSMatrix crs;
  problem.Evaluate(eo, cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) J(r, crs.cols[i]) = crs.values[i];
  return J;
}

/// The Gauss-Newton covariance of the single block `theta` (ceres::Covariance, dense SVD) with the
/// coordinates `fixed` held by a subset manifold; false when it cannot be computed.
inline bool covarianceOf(ceres::Problem& problem, std::vector<double>& theta, const std::vector<int>& fixed,
                         Eigen::MatrixXd& cov) {
  const int P = static_cast<int>(theta.size());
  if (!fixed.empty()) problem.SetManifold(theta.data(), new ceres::SubsetManifold(P, fixed));
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  options.num_threads = 1;
  ceres::Covariance covariance(options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{theta.data(), theta.data()}};
  if (!covariance.Compute(blocks, &problem)) return false;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(P, P);
  covariance.GetCovarianceBlock(theta.data(), theta.data(), c.data());
  cov = c;
  return cov.allFinite();
}

}  // namespace contactrod::estimation_detail
