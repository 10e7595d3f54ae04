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

std::vector<StepEstimate> Estimator::sequence(const std::vector<StepMeasurement>& measurements,
                                              const std::function<void(const Progress&)>& progress) {
  progress_ = progress;
  struct Forget {  // the caller's callback is not kept past the call, also when it throws
    std::function<void(const Progress&)>& f;
    ~Forget() { f = nullptr; }
  } forget{progress_};
  std::vector<StepEstimate> seq;
  for (std::size_t i = 0; i < measurements.size(); ++i) {
    seq.push_back(step(measurements[i], static_cast<int>(i)));
    if (progress_) {
      Progress p;
      p.step = static_cast<int>(i);
      p.estimate = &seq.back();
      progress_(p);
    }
  }
  if (setup_.joint) seq = joint(measurements, std::move(seq));
  return seq;
}

namespace {

/// The parameter blocks of one joint problem in one buffer: the constants first, then each step's own
/// quantities in step order. Ceres' covariance orders a problem's blocks by their addresses
/// (CovarianceImpl::ComputeCovarianceSparsity, ceres/internal/covariance_impl.cc), and that order is the
/// column order of the Jacobian its dense SVD factors. Blocks allocated one by one lie where the heap puts
/// them, so the last digits of the sigmas depended on the process: the same file read another tension
/// sigma in its 15th digit with the allocator tuned otherwise (sessions 23 and 26). In one buffer their
/// order is the steps' order, whatever the heap.
class JointBlocks {
 public:
  JointBlocks(const std::vector<double>& shared, const std::vector<std::vector<double>>& local)
      : shared_size_(shared.size()) {
    values_ = shared;
    for (const std::vector<double>& own : local) {
      offset_.push_back(values_.size());
      values_.insert(values_.end(), own.begin(), own.end());
    }
  }
  double* shared() { return values_.data(); }
  std::vector<double> sharedValues() const {
    return {values_.begin(), values_.begin() + static_cast<std::ptrdiff_t>(shared_size_)};
  }
  /// Step i's own block (an empty step's pointer is never given to the problem).
  double* local(int i) { return values_.data() + offset_[static_cast<std::size_t>(i)]; }
  int steps() const { return static_cast<int>(offset_.size()); }

 private:
  std::vector<double> values_;  ///< never resized after construction: the problem points into it
  std::vector<std::size_t> offset_;
  std::size_t shared_size_;
};

/// The Gauss-Newton covariance of the sequence constants (the first block, `shared`) at the present point of
/// a joint problem: the constants' block of (J^T J)^+ over the constants and every used step's own block,
/// by SVD (a step whose own quantities the tips cannot determine leaves a null direction, which the
/// pseudo-inverse drops). Empty when the problem cannot be evaluated.
Eigen::MatrixXd sharedCovariance(ceres::Problem& problem, JointBlocks& blocks, int shared_size,
                                 const std::vector<bool>& used, const std::vector<Layout>& layouts) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks.push_back(blocks.shared());
  for (int i = 0; i < blocks.steps(); ++i)
    if (used[static_cast<std::size_t>(i)] && layouts[static_cast<std::size_t>(i)].locals > 0)
      eo.parameter_blocks.push_back(blocks.local(i));
  double cost = 0.0;
  const Eigen::MatrixXd J = denseJacobian(problem, &cost, eo);
  if (!J.allFinite() || J.cols() < shared_size) return {};
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  Eigen::VectorXd inv2 = Eigen::VectorXd::Zero(sv.size());
  for (Eigen::Index k = 0; k < sv.size(); ++k)
    if (sv[k] > 1e-10 * sv[0]) inv2[k] = 1.0 / (sv[k] * sv[k]);
  const Eigen::Index S = shared_size;
  const Eigen::MatrixXd Vs = svd.matrixV().topRows(S);
  return Vs * inv2.asDiagonal() * Vs.transpose();
}

/// Tells the caller of each iteration of a joint solve (Estimator::Progress); changes nothing of the solve.
class JointIterations : public ceres::IterationCallback {
 public:
  JointIterations(const std::function<void(const Estimator::Progress&)>& report, std::string from)
      : report_(report), from_(std::move(from)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    Estimator::Progress p;
    p.joint_start = from_;
    p.iteration = s.iteration;
    p.cost = s.cost;
    report_(p);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const std::function<void(const Estimator::Progress&)>& report_;
  std::string from_;
};

}  // namespace

/// The joint estimate of a sequence (Estimator::joint): the steps' parameter blocks and models along the
/// sequence, the joint problem solved from several starts of the constants, and every step reported at
/// the best, with the covariance of all blocks at once.
class Estimator::JointEstimate {
 public:
  JointEstimate(Estimator& estimator, const std::vector<StepMeasurement>& ms, std::vector<StepEstimate>& seq)
      : est_(estimator), ms_(ms), seq_(seq), n_(static_cast<int>(ms.size())) {
    if (est_.setup_.friction) shared_kinds_.push_back(Kind::Friction);
    if (est_.setup_.stiffness_scale) shared_kinds_.push_back(Kind::StiffnessScale);
    S_ = static_cast<int>(shared_kinds_.size());
  }

  void run() {
    prepareSteps();
    first_ = static_cast<int>(std::find(used_.begin(), used_.end(), true) - used_.begin());
    if (first_ >= n_) return;  // no step takes part: the sequential estimates stand
    std::unique_ptr<Run> best = bestRun();
    if (!best->summary.IsSolutionUsable()) return keepSequential(best->summary.message);
    const std::string not_converged = converged(best->summary) ? std::string() : best->summary.message;
    Covariance cov = uncertainty(*best);
    for (Estimator::JointStart& start : est_.joint_starts_)
      if (start.kept && cov.have)
        for (int k = 0; k < S_; ++k) start.sigma.push_back(std::sqrt(std::max(0.0, cov.constants(k, k))));
    // Each step reported at the joint estimate, with its own covariance block.
    std::optional<NavigationSolver> final_path;
    for (int i = 0; i < n_; ++i)
      if (used_[i]) reportStep(i, *best, cov, final_path, not_converged);
  }

 private:
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  /// The joint problem from one start of the constants. Each run owns its parameter blocks, which its
  /// problem points into.
  struct Run {
    Run(const std::vector<double>& shared, const std::vector<std::vector<double>>& local) : blocks(shared, local) {}
    ceres::Problem problem;
    JointBlocks blocks;
    ceres::Solver::Summary summary;
    std::vector<int> tip_row;  ///< per step, the first row of its tip residuals in the problem's order
  };
  /// The covariance of the kept run's blocks and what it took: the coordinates held (undetermined), each
  /// step's observability and whether it is ill-posed.
  struct Covariance {
    std::unique_ptr<ceres::Covariance> blocks;
    bool have = false;
    RowMajor constants;  ///< S x S
    std::vector<std::vector<int>> fixed;
    std::vector<Observability> seen;
    std::vector<bool> ill;
  };

  /// No start of the joint problem gave a usable solution (its model failed at every start): each step
  /// keeps its sequential estimate, and says so.
  void keepSequential(const std::string& why) {
    for (int i = 0; i < n_; ++i) {
      if (!used_[i]) continue;
      std::string& message = seq_[i].message;
      message += std::string(message.empty() ? "" : "; ") + "the joint estimate failed (" + why +
                 "): this is the step's sequential estimate";
    }
  }

  const Prior& priorOf(Kind kind) const {
    return *(kind == Kind::Friction ? est_.setup_.friction : est_.setup_.stiffness_scale);
  }

  /// The model along the sequence: a step whose sequential estimate came out inconsistent starts anew.
  NavigationSolver& pathFor(std::optional<NavigationSolver>& p, int i) const {
    if (!p || restart_[i]) p.emplace(est_.robot_, est_.options_, est_.walls_, est_.contact_);
    return *p;
  }

  /// Each step's quantities with the setup's own priors (not the carried posteriors: every step counts
  /// once), started from its sequential estimate, and its model there along the sequence: the candidate
  /// nodes and the warm start of its tip residual.
  void prepareSteps() {
    for (int s = 0; s < S_; ++s) shared_.push_back(priorOf(shared_kinds_[s]).mean);
    local_.resize(n_);
    sets_.resize(n_);
    // The candidate nodes of each step at its estimate, along the sequence. The contact equilibria at given
    // quantities need not be unique (a rod on a corner and a wall can also rest on the wall alone), and a
    // warm start follows the branch of the step before. A step whose sequential estimate came out
    // inconsistent was on a branch from which no estimate reached its tip: its model here starts from the
    // contact-free shape, the paper's procedure (docs/estimation.md: case 1's prior-drawn seed 18, 6.6
    // sigma from the step before, 2.5 sigma from the contact-free shape at the joint estimate), as does a
    // step that the sequential pass estimated from there already (restarted).
    restart_.assign(n_, 0);
    for (int i = 0; i < n_; ++i)
      restart_[i] = seq_[i].restarted || (seq_[i].status == EstimateStatus::Inconsistent &&
                                          seq_[i].outOfReach(est_.setup_.inconsistent_sigmas));
    std::optional<NavigationSolver> path;
    warms_.resize(n_);
    used_.assign(n_, false);
    for (int i = 0; i < n_; ++i) {
      params_.push_back(std::make_unique<UncertainParameters>(est_.setup_, est_.setup_.friction,
                                                              est_.setup_.stiffness_scale, ms_[i], i));
      layouts_.emplace_back(*params_[i], shared_kinds_);
      std::vector<double> theta = params_[i]->initial();
      for (int k = 0; k < params_[i]->size(); ++k)
        for (const EstimatedQuantity& q : seq_[i].quantities)
          if (q.name == params_[i]->entries()[k].name) theta[k] = q.value;
      local_[i].resize(layouts_[i].locals);
      for (int k = 0; k < params_[i]->size(); ++k) {
        if (layouts_[i].local_of[k] >= 0) local_[i][layouts_[i].local_of[k]] = theta[k];
        if (layouts_[i].shared_of[k] >= 0 && seq_[i].status == EstimateStatus::Converged)
          shared_[layouts_[i].shared_of[k]] = theta[k];
      }
      NavigationSolver& walk = pathFor(path, i);
      const Solution sol = walk.step(params_[i]->apply(theta.data()));
      used_[i] = sol.converged() && seq_[i].status != EstimateStatus::Failed && !seq_[i].unreachable;
      sets_[i] = walk.contactSet();
      warms_[i] = walk.warmStart();
    }
  }

  /// The joint problem solved from the start `shared_start` of the constants (the steps' own quantities
  /// from the sequential estimates), `from` there (JointStart::from).
  std::unique_ptr<Run> solveFrom(const std::vector<double>& shared_start, const std::string& from) const {
    auto out = std::make_unique<Run>(shared_start, local_);
    out->tip_row.assign(n_, -1);
    int row = 0;  // the rows in the order of the blocks added, which is the order of the Jacobian's rows
    for (int i = 0; i < n_; ++i)
      if (used_[i]) addStep(*out, i, row);
    if (S_ > 0) addConstants(*out);
    ChiSquareStall stall;
    ceres::Solver::Options options = solverOptions(est_.setup_.max_iterations, stall);
    JointIterations iterations(est_.progress_, from);
    // First: Ceres calls no callback after one that ends the solve (ChiSquareConvergence, ChiSquareStall),
    // and this one never does.
    if (est_.progress_) options.callbacks.insert(options.callbacks.begin(), &iterations);
    ceres::Solve(options, &out->problem, &out->summary);
    return out;
  }

  /// Step i's tip residual over (constants, its own block), its own priors and bounds; `row` counts the rows.
  void addStep(Run& into, int i, int& row) const {
    ceres::Problem& problem = into.problem;
    auto tip = std::make_unique<TipMeasurementCost>(est_.solver_, &sets_[i], *params_[i], ms_[i].tip,
                                                    ms_[i].tip_sigma, warms_[i]);
    if (ms_[i].tip_direction) tip->measureDirection(*ms_[i].tip_direction, ms_[i].tip_direction_sigma);
    std::vector<double*> blocks;
    if (S_ > 0) blocks.push_back(into.blocks.shared());
    if (layouts_[i].locals > 0) blocks.push_back(into.blocks.local(i));
    into.tip_row[i] = row;
    row += tip->num_residuals();
    problem.AddResidualBlock(new SequenceTipCost(std::move(tip), layouts_[i], S_), nullptr, blocks);
    if (ceres::CostFunction* prior = blockPrior(*params_[i], layouts_[i].local_of, layouts_[i].locals)) {
      row += prior->num_residuals();
      problem.AddResidualBlock(prior, nullptr, into.blocks.local(i));
    }
    for (int k = 0; k < params_[i]->size(); ++k) {
      const auto& e = params_[i]->entries()[k];
      const int j = layouts_[i].local_of[k];
      if (j < 0) continue;
      if (e.lower > -1e299) problem.SetParameterLowerBound(into.blocks.local(i), j, e.lower);
      if (e.upper < 1e299) problem.SetParameterUpperBound(into.blocks.local(i), j, e.upper);
    }
  }

  /// The constants' priors and bounds (the same in every step: the first used one's).
  void addConstants(Run& into) const {
    ceres::Problem& problem = into.problem;
    const UncertainParameters& p = *params_[first_];
    if (ceres::CostFunction* prior = blockPrior(p, layouts_[first_].shared_of, S_))
      problem.AddResidualBlock(prior, nullptr, into.blocks.shared());
    for (int k = 0; k < p.size(); ++k) {
      const int j = layouts_[first_].shared_of[k];
      if (j < 0) continue;
      const auto& e = p.entries()[k];
      problem.SetParameterLowerBound(into.blocks.shared(), j, e.lower);
      problem.SetParameterUpperBound(into.blocks.shared(), j, e.upper);
    }
  }

  void record(const char* from, const std::vector<double>& start, const Run& solved) {
    std::vector<std::string> names;
    for (Kind k : shared_kinds_) names.push_back(k == Kind::Friction ? "friction" : "stiffness_scale");
    est_.joint_starts_.push_back(
        {from, names, start, solved.blocks.sharedValues(), {}, solved.summary.final_cost,
         solved.summary.IsSolutionUsable(), false});
  }

  /// The joint problem has several local minima (the contacts of its steps switch between them, and the
  /// tips leave a direction of (friction, stiffness) to the priors; docs/estimation.md, accuracy): from the
  /// sequential estimates and from the priors' means (and with joint_search along the open direction), the
  /// solution of lower cost is kept.
  std::unique_ptr<Run> bestRun() {
    est_.joint_starts_.clear();
    std::unique_ptr<Run> best = solveFrom(shared_, "sequential estimates");
    record("sequential estimates", shared_, *best);
    std::size_t kept = 0;
    if (S_ > 0) {
      std::vector<double> prior_means(S_);
      for (int s = 0; s < S_; ++s) prior_means[s] = priorOf(shared_kinds_[s]).mean;
      if (prior_means != shared_) {
        std::unique_ptr<Run> other = solveFrom(prior_means, "priors' means");
        record("priors' means", prior_means, *other);
        if (other->summary.IsSolutionUsable() &&
            (!best->summary.IsSolutionUsable() || other->summary.final_cost < best->summary.final_cost)) {
          best = std::move(other);
          kept = 1;
        }
      }
    }
    if (est_.setup_.joint_search && S_ > 0 && best->summary.IsSolutionUsable()) searchOpenDirection(best, kept);
    est_.joint_starts_[kept].kept = best->summary.IsSolutionUsable();
    return best;
  }

  /// Along the direction the tips leave open (a softer robot with more friction: docs/estimation.md) the
  /// joint problem's minima lie close together: case 2's seeds 5 and 18 (session 19) ended 0.2-0.3 sigma
  /// from a lower one. With joint_search the solve also starts one sigma either way from the better of the
  /// first two, along the major axis of its covariance of the constants, and keeps the lowest cost of all.
  /// Off by default: the minima it finds are 0.07-0.24 lower in chi^2/2, which the data cannot tell apart,
  /// and a start there can take 20 times as long as the others (session 20).
  void searchOpenDirection(std::unique_ptr<Run>& best, std::size_t& kept) {
    const Eigen::MatrixXd css = sharedCovariance(best->problem, best->blocks, S_, used_, layouts_);
    if (!css.allFinite() || css.rows() != S_) return;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(css);
    const double major = eig.eigenvalues()[S_ - 1];
    if (!(major > 0.0)) return;
    const Eigen::VectorXd axis = std::sqrt(major) * eig.eigenvectors().col(S_ - 1);
    const std::vector<double> centre = best->blocks.sharedValues();  // both sides of the same point
    for (double sign : {-1.0, 1.0}) {
      std::vector<double> start(S_);
      for (int k = 0; k < S_; ++k) {
        const Prior& prior = priorOf(shared_kinds_[k]);
        start[k] = std::clamp(centre[k] + sign * axis[k], prior.lower, prior.upper);
      }
      const char* from =
          sign < 0 ? "start one sigma along the open direction (-)" : "start one sigma along the open direction (+)";
      std::unique_ptr<Run> other = solveFrom(start, from);
      record(from, start, *other);
      if (other->summary.IsSolutionUsable() && other->summary.final_cost < best->summary.final_cost) {
        best = std::move(other);
        kept = est_.joint_starts_.size() - 1;
      }
    }
  }

  /// The covariance of all blocks of the kept run at once (the constants correlate every step). A step's
  /// coordinates that the data cannot determine are held; a step whose own quantities the data cannot
  /// determine (its observability: the columns of the constants and of its own quantities, its tip rows)
  /// is ill-posed, and held fixed so that the other steps still get theirs.
  Covariance uncertainty(Run& kept) const {
    ceres::Problem& problem = kept.problem;
    Covariance cov;
    cov.fixed.resize(n_);
    std::vector<double> theta;
    for (int i = 0; i < n_; ++i) {
      if (!used_[i]) continue;
      layouts_[i].assemble(kept.blocks.shared(), kept.blocks.local(i), theta);
      for (int k : undeterminedCoordinates(*params_[i], theta)) cov.fixed[i].push_back(layouts_[i].local_of[k]);
      if (!cov.fixed[i].empty() && layouts_[i].locals > 0)
        problem.SetManifold(kept.blocks.local(i), new ceres::SubsetManifold(layouts_[i].locals, cov.fixed[i]));
    }
    observeSteps(kept, cov);
    ceres::Covariance::Options copt;
    copt.algorithm_type = ceres::DENSE_SVD;
    copt.num_threads = 1;
    cov.blocks = std::make_unique<ceres::Covariance>(copt);
    std::vector<std::pair<const double*, const double*>> pairs;
    const double* constants = kept.blocks.shared();
    if (S_ > 0) pairs.push_back({constants, constants});
    for (int i = 0; i < n_; ++i)
      if (used_[i] && !cov.ill[i] && layouts_[i].locals > 0) {
        pairs.push_back({kept.blocks.local(i), kept.blocks.local(i)});
        if (S_ > 0) pairs.push_back({constants, kept.blocks.local(i)});
      }
    cov.have = cov.blocks->Compute(pairs, &problem);
    cov.constants = RowMajor::Zero(S_, S_);
    if (cov.have && S_ > 0) cov.blocks->GetCovarianceBlock(constants, constants, cov.constants.data());
    return cov;
  }

  /// Observability per step (tangent space, blocks in a fixed order, all rows); an ill-posed step's block
  /// is held constant.
  void observeSteps(Run& kept, Covariance& cov) const {
    ceres::Problem& problem = kept.problem;
    ceres::Problem::EvaluateOptions eo;
    std::vector<int> offset(n_, -1), width(n_, 0);
    int columns = 0;
    if (S_ > 0) eo.parameter_blocks.push_back(kept.blocks.shared()), columns = S_;
    for (int i = 0; i < n_; ++i)
      if (used_[i] && layouts_[i].locals > 0) {
        eo.parameter_blocks.push_back(kept.blocks.local(i));
        offset[i] = columns;
        width[i] = layouts_[i].locals - static_cast<int>(cov.fixed[i].size());
        columns += width[i];
      }
    double cost = 0.0;
    const Eigen::MatrixXd J = denseJacobian(problem, &cost, eo);
    cov.seen.resize(n_);
    cov.ill.assign(n_, false);
    for (int i = 0; i < n_; ++i) {
      if (!used_[i]) continue;
      std::vector<int> cols;
      for (int c = 0; c < S_; ++c) cols.push_back(c);
      for (int c = 0; c < width[i]; ++c) cols.push_back(offset[i] + c);
      cov.seen[i] = observe(J, cols, kept.tip_row[i], ms_[i].tip_direction ? 6 : 3);  // the step's own tip rows
      cov.ill[i] = cov.seen[i].rank < cov.seen[i].parameters;
      if (cov.ill[i] && layouts_[i].locals > 0) problem.SetParameterBlockConstant(kept.blocks.local(i));
    }
  }

  /// Step i at the joint estimate: its model along the sequence, and its covariance block.
  void reportStep(int i, Run& kept, const Covariance& c, std::optional<NavigationSolver>& path,
                  const std::string& not_converged) {
    const UncertainParameters& p = *params_[i];
    const Layout& lay = layouts_[i];
    std::vector<double> theta;
    lay.assemble(kept.blocks.shared(), kept.blocks.local(i), theta);
    StepEstimate out;
    out.measured_tip = ms_[i].tip;
    out.tip_sigma = ms_[i].tip_sigma;
    out.measured_tip_direction = ms_[i].tip_direction;
    out.tip_direction_sigma = ms_[i].tip_direction_sigma;
    out.iterations = static_cast<int>(kept.summary.iterations.size()) - 1;
    out.loads = p.apply(theta.data());
    NavigationSolver& walk = pathFor(path, i);
    out.solution = walk.step(out.loads);
    out.restarted = restart_[i] != 0;
    if (!out.solution.converged()) {
      out.status = EstimateStatus::Failed;
      out.message = "the model fails at the joint estimate: " + out.solution.message;
      seq_[i] = out;
      return;
    }
    out.tip_residual = out.solution.tip().position - ms_[i].tip;
    out.tip_direction_residual = tipDirectionResidual(out.solution, ms_[i]);
    const int L = lay.locals, P = p.size();
    RowMajor cll = RowMajor::Zero(L, L), csl = RowMajor::Zero(S_, L);
    if (c.have && !c.ill[i] && L > 0) {
      c.blocks->GetCovarianceBlock(kept.blocks.local(i), kept.blocks.local(i), cll.data());
      if (S_ > 0) c.blocks->GetCovarianceBlock(kept.blocks.shared(), kept.blocks.local(i), csl.data());
    }
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(P, P);
    for (int a = 0; a < P; ++a)
      for (int b = 0; b < P; ++b) {
        const int sa = lay.shared_of[a], sb = lay.shared_of[b], la = lay.local_of[a], lb = lay.local_of[b];
        if (sa >= 0 && sb >= 0) cov(a, b) = c.constants(sa, sb);
        if (la >= 0 && lb >= 0) cov(a, b) = cll(la, lb);
        if (sa >= 0 && lb >= 0) cov(a, b) = csl(sa, lb);
        if (la >= 0 && sb >= 0) cov(a, b) = csl(sb, la);
      }
    std::vector<int> fixed_entries;
    for (int k = 0; k < P; ++k)
      if (lay.local_of[k] >= 0 && std::count(c.fixed[i].begin(), c.fixed[i].end(), lay.local_of[k]))
        fixed_entries.push_back(k);
    out.observability = c.seen[i];
    est_.report(out, p, theta, cov, c.have && !c.ill[i], fixed_entries, walk.contactSet(), walk.warmStart(), c.ill[i],
                not_converged);
    out.forward_solves = seq_[i].forward_solves;
    out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count() / n_;
    seq_[i] = std::move(out);
  }

  Estimator& est_;
  const std::vector<StepMeasurement>& ms_;
  std::vector<StepEstimate>& seq_;
  const std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
  const int n_;
  std::vector<Kind> shared_kinds_;
  int S_ = 0;
  std::vector<std::unique_ptr<UncertainParameters>> params_;
  std::vector<Layout> layouts_;
  std::vector<std::vector<double>> local_;  ///< the steps' own quantities at their sequential estimates
  std::vector<double> shared_;              ///< the constants at the sequential estimates
  std::vector<ContactSet> sets_;
  std::vector<char> restart_;
  std::vector<WarmStart> warms_;
  std::vector<bool> used_;
  int first_ = 0;  ///< the first step that takes part
};

std::vector<StepEstimate> Estimator::joint(const std::vector<StepMeasurement>& ms, std::vector<StepEstimate> seq) {
  JointEstimate(*this, ms, seq).run();
  return seq;
}

}  // namespace contactrod
