// The whole-sequence estimate (Estimator::sequence): the sequence constants (friction, stiffness scale)
// are one parameter block shared by every step's tip residual, each step keeps its own block (tension,
// free loads). The normal equations are sparse (an arrow: the constants couple to every step, the steps
// not to each other); at the sizes of a navigation run Ceres' dense QR is the fastest way through them.
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "contactrod/solver/estimator.hpp"
#include "contactrod/solver/tip_measurement.hpp"
#include "estimator_detail.hpp"

namespace contactrod {
namespace {

using namespace estimation_detail;
using Kind = UncertainParameters::Kind;


/// Where each entry of a step's theta lives: in the shared block (the constants) or in the step's own.
struct Layout {
  std::vector<int> shared_of, local_of;  ///< per entry: index in its block, -1 in the other
  int locals = 0;
  Layout(const UncertainParameters& params, const std::vector<Kind>& shared_kinds) {
    for (const auto& e : params.entries()) {
      const auto it = std::find(shared_kinds.begin(), shared_kinds.end(), e.kind);
      shared_of.push_back(it == shared_kinds.end() ? -1 : static_cast<int>(it - shared_kinds.begin()));
      local_of.push_back(it == shared_kinds.end() ? locals++ : -1);
    }
  }
  void assemble(const double* shared, const double* local, std::vector<double>& theta) const {
    theta.resize(shared_of.size());
    for (std::size_t k = 0; k < theta.size(); ++k) theta[k] = shared_of[k] >= 0 ? shared[shared_of[k]] : local[local_of[k]];
  }
};

/// One step's tip residual as a function of (shared constants, the step's own quantities).
class SequenceTipCost : public ceres::CostFunction {
 public:
  SequenceTipCost(std::unique_ptr<TipMeasurementCost> tip, Layout layout, int shared)
      : tip_(std::move(tip)), layout_(std::move(layout)), shared_(shared) {
    set_num_residuals(tip_->num_residuals());
    if (shared_ > 0) mutable_parameter_block_sizes()->push_back(shared_);
    if (layout_.locals > 0) mutable_parameter_block_sizes()->push_back(layout_.locals);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const double* shared = shared_ > 0 ? parameters[0] : nullptr;
    const double* local = layout_.locals > 0 ? parameters[shared_ > 0 ? 1 : 0] : nullptr;
    layout_.assemble(shared, local, theta_);
    const int P = static_cast<int>(theta_.size()), R = num_residuals();
    std::vector<double> full(static_cast<std::size_t>(R * P));
    double* full_jacobians[] = {full.data()};
    const double* blocks[] = {theta_.data()};
    if (!tip_->Evaluate(blocks, residuals, jacobians ? full_jacobians : nullptr)) return false;
    if (!jacobians) return true;
    double* js = shared_ > 0 ? jacobians[0] : nullptr;
    double* jl = layout_.locals > 0 ? jacobians[shared_ > 0 ? 1 : 0] : nullptr;
    if (js) std::fill(js, js + R * shared_, 0.0);
    if (jl) std::fill(jl, jl + R * layout_.locals, 0.0);
    for (int i = 0; i < R; ++i)
      for (int k = 0; k < P; ++k) {
        const double d = full[static_cast<std::size_t>(i * P + k)];
        if (layout_.shared_of[k] >= 0 && js) js[i * shared_ + layout_.shared_of[k]] = d;
        if (layout_.local_of[k] >= 0 && jl) jl[i * layout_.locals + layout_.local_of[k]] = d;
      }
    return true;
  }
  const TipMeasurementCost& tip() const { return *tip_; }

 private:
  std::unique_ptr<TipMeasurementCost> tip_;
  Layout layout_;
  int shared_;
  mutable std::vector<double> theta_;
};


}  // namespace

std::vector<StepEstimate> Estimator::sequence(const std::vector<StepMeasurement>& measurements) {
  std::vector<StepEstimate> seq;
  for (std::size_t i = 0; i < measurements.size(); ++i) seq.push_back(step(measurements[i], static_cast<int>(i)));
  if (!setup_.joint) return seq;
  return joint(measurements, std::move(seq));
}

namespace {

/// The Gauss-Newton covariance of the sequence constants (the first block, `shared`) at the present point of
/// a joint problem: the constants' block of (J^T J)^+ over the constants and every used step's own block,
/// by SVD (a step whose own quantities the tips cannot determine leaves a null direction, which the
/// pseudo-inverse drops). Empty when the problem cannot be evaluated.
Eigen::MatrixXd sharedCovariance(ceres::Problem& problem, std::vector<double>& shared,
                                 std::vector<std::vector<double>>& local, const std::vector<bool>& used,
                                 const std::vector<Layout>& layouts) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(shared.data());
  for (std::size_t i = 0; i < local.size(); ++i)
    if (used[i] && layouts[i].locals > 0) eo.parameter_blocks.push_back(local[i].data());
  double cost = 0.0;
  const Eigen::MatrixXd J = denseJacobian(problem, &cost, eo);
  if (!J.allFinite() || J.cols() < static_cast<Eigen::Index>(shared.size())) return {};
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  Eigen::VectorXd inv2 = Eigen::VectorXd::Zero(sv.size());
  for (Eigen::Index k = 0; k < sv.size(); ++k)
    if (sv[k] > 1e-10 * sv[0]) inv2[k] = 1.0 / (sv[k] * sv[k]);
  const Eigen::Index S = static_cast<Eigen::Index>(shared.size());
  const Eigen::MatrixXd Vs = svd.matrixV().topRows(S);
  return Vs * inv2.asDiagonal() * Vs.transpose();
}

}  // namespace

std::vector<StepEstimate> Estimator::joint(const std::vector<StepMeasurement>& ms, std::vector<StepEstimate> seq) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Kind> shared_kinds;
  if (setup_.friction) shared_kinds.push_back(Kind::Friction);
  if (setup_.stiffness_scale) shared_kinds.push_back(Kind::StiffnessScale);
  const int S = static_cast<int>(shared_kinds.size());
  const int n = static_cast<int>(ms.size());
  // Each step's quantities with the setup's own priors (not the carried posteriors: every step counts once).
  std::vector<std::unique_ptr<UncertainParameters>> params;
  std::vector<Layout> layouts;
  std::vector<std::vector<double>> local(n);
  std::vector<double> shared(S);
  for (int s = 0; s < S; ++s) shared[s] = (shared_kinds[s] == Kind::Friction ? setup_.friction : setup_.stiffness_scale)->mean;
  std::vector<ContactSet> sets(n);
  // The candidate nodes of each step at its estimate, along the sequence. The contact equilibria at given
  // quantities need not be unique (a rod on a corner and a wall can also rest on the wall alone), and a
  // warm start follows the branch of the step before. A step whose sequential estimate came out
  // inconsistent was on a branch from which no estimate reached its tip: its model here starts from the
  // contact-free shape, the paper's procedure (docs/estimation.md: case 1's prior-drawn seed 18, 6.6
  // sigma from the step before, 2.5 sigma from the contact-free shape at the joint estimate).
  std::vector<char> restart(n, 0);
  for (int i = 0; i < n; ++i)
    restart[i] = seq[i].status == EstimateStatus::Inconsistent && seq[i].outOfReach(setup_.inconsistent_sigmas);
  std::optional<NavigationSolver> path;
  auto pathFor = [&](std::optional<NavigationSolver>& p, int i) -> NavigationSolver& {
    if (!p || restart[i]) p.emplace(robot_, options_, walls_, contact_);
    return *p;
  };
  std::vector<WarmStart> warms(n);
  std::vector<bool> used(n, false);
  for (int i = 0; i < n; ++i) {
    params.push_back(std::make_unique<UncertainParameters>(setup_, setup_.friction, setup_.stiffness_scale, ms[i], i));
    layouts.emplace_back(*params[i], shared_kinds);
    std::vector<double> theta = params[i]->initial();
    for (int k = 0; k < params[i]->size(); ++k)
      for (const EstimatedQuantity& q : seq[i].quantities)
        if (q.name == params[i]->entries()[k].name) theta[k] = q.value;
    local[i].resize(layouts[i].locals);
    for (int k = 0; k < params[i]->size(); ++k) {
      if (layouts[i].local_of[k] >= 0) local[i][layouts[i].local_of[k]] = theta[k];
      if (layouts[i].shared_of[k] >= 0 && seq[i].status == EstimateStatus::Converged) shared[layouts[i].shared_of[k]] = theta[k];
    }
    NavigationSolver& walk = pathFor(path, i);
    const Solution sol = walk.step(params[i]->apply(theta.data()));
    used[i] = sol.converged() && seq[i].status != EstimateStatus::Failed;
    sets[i] = walk.contactSet();
    warms[i] = walk.warmStart();
  }
  const int first = static_cast<int>(std::find(used.begin(), used.end(), true) - used.begin());
  if (first >= n) return seq;
  // The joint problem from a start of the constants (the steps' own quantities from the sequential
  // estimates), solved. Each run owns its parameter blocks, which its problem points into.
  struct Run {
    ceres::Problem problem;
    std::vector<double> shared;
    std::vector<std::vector<double>> local;
    ceres::Solver::Summary summary;
    std::vector<int> tip_row;  ///< per step, the first row of its tip residuals in the problem's order
  };
  const ForwardSolver& solver = solver_;
  auto solveFrom = [&](const std::vector<double>& shared_start) {
    auto run = std::make_unique<Run>();
    run->shared = shared_start;
    run->local = local;
    ceres::Problem& problem = run->problem;
    run->tip_row.assign(n, -1);
    int row = 0;  // the rows in the order of the blocks added, which is the order of the Jacobian's rows
    for (int i = 0; i < n; ++i) {
      if (!used[i]) continue;
      auto tip = std::make_unique<TipMeasurementCost>(solver, &sets[i], *params[i], ms[i].tip, ms[i].tip_sigma, warms[i]);
      if (ms[i].tip_direction) tip->measureDirection(*ms[i].tip_direction, ms[i].tip_direction_sigma);
      std::vector<double*> blocks;
      if (S > 0) blocks.push_back(run->shared.data());
      if (layouts[i].locals > 0) blocks.push_back(run->local[i].data());
      run->tip_row[i] = row;
      row += tip->num_residuals();
      problem.AddResidualBlock(new SequenceTipCost(std::move(tip), layouts[i], S), nullptr, blocks);
      if (ceres::CostFunction* prior = blockPrior(*params[i], layouts[i].local_of, layouts[i].locals)) {
        row += prior->num_residuals();
        problem.AddResidualBlock(prior, nullptr, run->local[i].data());
      }
      for (int k = 0; k < params[i]->size(); ++k) {
        const auto& e = params[i]->entries()[k];
        const int j = layouts[i].local_of[k];
        if (j < 0) continue;
        if (e.lower > -1e299) problem.SetParameterLowerBound(run->local[i].data(), j, e.lower);
        if (e.upper < 1e299) problem.SetParameterUpperBound(run->local[i].data(), j, e.upper);
      }
    }
    if (S > 0) {
      if (ceres::CostFunction* prior = blockPrior(*params[first], layouts[first].shared_of, S))
        problem.AddResidualBlock(prior, nullptr, run->shared.data());
      for (int k = 0; k < params[first]->size(); ++k) {
        const int j = layouts[first].shared_of[k];
        if (j < 0) continue;
        const auto& e = params[first]->entries()[k];
        problem.SetParameterLowerBound(run->shared.data(), j, e.lower);
        problem.SetParameterUpperBound(run->shared.data(), j, e.upper);
      }
    }
    ceres::Solve(solverOptions(setup_.max_iterations), &problem, &run->summary);
    return run;
  };
  // The joint problem has several local minima (the contacts of its steps switch between them, and the
  // tips leave a direction of (friction, stiffness) to the priors; docs/estimation.md, accuracy): from the
  // sequential estimates and from the priors' means, the solution of lower cost is kept.
  joint_starts_.clear();
  auto record = [&](const char* from, const std::vector<double>& start, const Run& run) {
    std::vector<std::string> names;
    for (Kind k : shared_kinds) names.push_back(k == Kind::Friction ? "friction" : "stiffness_scale");
    joint_starts_.push_back(
        {from, names, start, run.shared, run.summary.final_cost, run.summary.IsSolutionUsable(), false});
  };
  std::unique_ptr<Run> best = solveFrom(shared);
  record("sequential estimates", shared, *best);
  std::size_t kept = 0;
  if (S > 0) {
    std::vector<double> prior_means(S);
    for (int s = 0; s < S; ++s)
      prior_means[s] = (shared_kinds[s] == Kind::Friction ? setup_.friction : setup_.stiffness_scale)->mean;
    if (prior_means != shared) {
      std::unique_ptr<Run> other = solveFrom(prior_means);
      record("priors' means", prior_means, *other);
      if (other->summary.IsSolutionUsable() &&
          (!best->summary.IsSolutionUsable() || other->summary.final_cost < best->summary.final_cost)) {
        best = std::move(other);
        kept = 1;
      }
    }
  }
  // Along the direction the tips leave open (a softer robot with more friction: docs/estimation.md) the
  // joint problem's minima lie close together: case 2's seeds 5 and 18 (session 19) ended 0.2-0.3 sigma
  // from a lower one. With joint_search the solve also starts one sigma either way from the better of the
  // first two, along the major axis of its covariance of the constants, and keeps the lowest cost of all.
  // Off by default: the minima it finds are 0.07-0.24 lower in chi^2/2, which the data cannot tell apart,
  // and a start there can take 20 times as long as the others (session 20).
  if (setup_.joint_search && S > 0 && best->summary.IsSolutionUsable()) {
    const Eigen::MatrixXd css = sharedCovariance(best->problem, best->shared, best->local, used, layouts);
    if (css.allFinite() && css.rows() == S) {
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(css);
      const double major = eig.eigenvalues()[S - 1];
      if (major > 0.0) {
        const Eigen::VectorXd axis = std::sqrt(major) * eig.eigenvectors().col(S - 1);
        const std::vector<double> centre = best->shared;  // both sides of the same point
        for (double sign : {-1.0, 1.0}) {
          std::vector<double> start(S);
          for (int k = 0; k < S; ++k) {
            const Prior& prior = *(shared_kinds[k] == Kind::Friction ? setup_.friction : setup_.stiffness_scale);
            start[k] = std::clamp(centre[k] + sign * axis[k], prior.lower, prior.upper);
          }
          std::unique_ptr<Run> other = solveFrom(start);
          record(sign < 0 ? "start one sigma along the open direction (-)"
                          : "start one sigma along the open direction (+)",
                 start, *other);
          if (other->summary.IsSolutionUsable() && other->summary.final_cost < best->summary.final_cost) {
            best = std::move(other);
            kept = joint_starts_.size() - 1;
          }
        }
      }
    }
  }
  joint_starts_[kept].kept = true;
  // The kept run's problem points into its own blocks: the covariance and the report read them there.
  ceres::Problem& problem = best->problem;
  std::vector<double>& constants = best->shared;
  std::vector<std::vector<double>>& own = best->local;
  const ceres::Solver::Summary& summary = best->summary;
  const std::string not_converged = converged(summary) ? std::string() : summary.message;

  // Covariance of all blocks at once (the constants correlate every step).
  std::vector<std::vector<int>> fixed(n);
  std::vector<double> theta;
  for (int i = 0; i < n; ++i) {
    if (!used[i]) continue;
    layouts[i].assemble(constants.data(), own[i].data(), theta);
    for (int k : undeterminedCoordinates(*params[i], theta)) fixed[i].push_back(layouts[i].local_of[k]);
    if (!fixed[i].empty() && layouts[i].locals > 0)
      problem.SetManifold(own[i].data(), new ceres::SubsetManifold(layouts[i].locals, fixed[i]));
  }
  // Observability per step: the columns of the constants and of the step's own quantities (tangent space,
  // blocks in a fixed order), all rows. A step whose own quantities the data cannot determine is ill-posed;
  // it is held fixed for the covariance so that the other steps still get theirs.
  ceres::Problem::EvaluateOptions eo;
  std::vector<int> offset(n, -1), width(n, 0);
  int columns = 0;
  if (S > 0) eo.parameter_blocks.push_back(constants.data()), columns = S;
  for (int i = 0; i < n; ++i)
    if (used[i] && layouts[i].locals > 0) {
      eo.parameter_blocks.push_back(own[i].data());
      offset[i] = columns;
      width[i] = layouts[i].locals - static_cast<int>(fixed[i].size());
      columns += width[i];
    }
  double cost = 0.0;
  const Eigen::MatrixXd J = denseJacobian(problem, &cost, eo);
  std::vector<Observability> seen(n);
  std::vector<bool> ill(n, false);
  for (int i = 0; i < n; ++i) {
    if (!used[i]) continue;
    std::vector<int> cols;
    for (int c = 0; c < S; ++c) cols.push_back(c);
    for (int c = 0; c < width[i]; ++c) cols.push_back(offset[i] + c);
    seen[i] = observe(J, cols, best->tip_row[i], ms[i].tip_direction ? 6 : 3);  // the step's own tip rows
    ill[i] = seen[i].rank < seen[i].parameters;
    if (ill[i] && layouts[i].locals > 0) problem.SetParameterBlockConstant(own[i].data());
  }
  ceres::Covariance::Options copt;
  copt.algorithm_type = ceres::DENSE_SVD;
  copt.num_threads = 1;
  ceres::Covariance covariance(copt);
  std::vector<std::pair<const double*, const double*>> pairs;
  if (S > 0) pairs.push_back({constants.data(), constants.data()});
  for (int i = 0; i < n; ++i)
    if (used[i] && !ill[i] && layouts[i].locals > 0) {
      pairs.push_back({own[i].data(), own[i].data()});
      if (S > 0) pairs.push_back({constants.data(), own[i].data()});
    }
  const bool have_cov = covariance.Compute(pairs, &problem);
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor css = RowMajor::Zero(S, S);
  if (have_cov && S > 0) covariance.GetCovarianceBlock(constants.data(), constants.data(), css.data());

  // Each step reported at the joint estimate, with its own covariance block.
  std::optional<NavigationSolver> final_path;
  for (int i = 0; i < n; ++i) {
    if (!used[i]) continue;
    const UncertainParameters& p = *params[i];
    const Layout& lay = layouts[i];
    layouts[i].assemble(constants.data(), own[i].data(), theta);
    StepEstimate out;
    out.measured_tip = ms[i].tip;
    out.tip_sigma = ms[i].tip_sigma;
    out.measured_tip_direction = ms[i].tip_direction;
    out.tip_direction_sigma = ms[i].tip_direction_sigma;
    out.iterations = static_cast<int>(summary.iterations.size()) - 1;
    out.loads = p.apply(theta.data());
    NavigationSolver& walk = pathFor(final_path, i);
    out.solution = walk.step(out.loads);
    out.restarted = restart[i] != 0;
    if (!out.solution.converged()) {
      out.status = EstimateStatus::Failed;
      out.message = "the model fails at the joint estimate: " + out.solution.message;
      seq[i] = out;
      continue;
    }
    out.tip_residual = out.solution.tip().position - ms[i].tip;
    out.tip_direction_residual = tipDirectionResidual(out.solution, ms[i]);
    const int L = lay.locals, P = p.size();
    RowMajor cll = RowMajor::Zero(L, L), csl = RowMajor::Zero(S, L);
    if (have_cov && !ill[i] && L > 0) {
      covariance.GetCovarianceBlock(own[i].data(), own[i].data(), cll.data());
      if (S > 0) covariance.GetCovarianceBlock(constants.data(), own[i].data(), csl.data());
    }
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(P, P);
    for (int a = 0; a < P; ++a)
      for (int b = 0; b < P; ++b) {
        const int sa = lay.shared_of[a], sb = lay.shared_of[b], la = lay.local_of[a], lb = lay.local_of[b];
        if (sa >= 0 && sb >= 0) cov(a, b) = css(sa, sb);
        if (la >= 0 && lb >= 0) cov(a, b) = cll(la, lb);
        if (sa >= 0 && lb >= 0) cov(a, b) = csl(sa, lb);
        if (la >= 0 && sb >= 0) cov(a, b) = csl(sb, la);
      }
    std::vector<int> fixed_entries;
    for (int k = 0; k < P; ++k)
      if (lay.local_of[k] >= 0 && std::count(fixed[i].begin(), fixed[i].end(), lay.local_of[k])) fixed_entries.push_back(k);
    out.observability = seen[i];
    report(out, p, theta, cov, have_cov && !ill[i], fixed_entries, walk.contactSet(), walk.warmStart(),
           ill[i], not_converged);
    out.forward_solves = seq[i].forward_solves;
    out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / n;
    seq[i] = std::move(out);
  }
  return seq;
}

}  // namespace contactrod
