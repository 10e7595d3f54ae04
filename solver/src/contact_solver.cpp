// The contact solve (MODEL.md §6): semismooth Newton on the tip balance and the Fischer-Burmeister
// complementarity of every candidate node, with the shooting pass of shooting.hpp as its function; each
// iteration first tries a Josephy-Newton step (the linearisation with exact complementarity, docs/model.md §6).
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "contactrod/solver/forward_solver.hpp"
#include "contactrod/solver/linear_complementarity.hpp"

namespace contactrod {
namespace {

/// phi(a, b) = a + b - sqrt(a^2 + b^2) vanishes exactly when a >= 0, b >= 0 and a b = 0: exact
/// complementarity, no smoothing. At (0, 0) an element of the generalised Jacobian is used.
struct FischerBurmeister {
  double phi, d_a, d_b;
};
FischerBurmeister fischerBurmeister(double a, double b) {
  // An unloaded node (a = 0, most of them): hypot(0, b) = |b| exactly, so the same values without the call.
  if (a == 0.0 && std::abs(b) >= 1e-300) return {b - std::abs(b), 1.0, 1.0 - b / std::abs(b)};
  const double r = std::hypot(a, b);
  if (r < 1e-300) return {0.0, 1.0 - M_SQRT1_2, 1.0 - M_SQRT1_2};
  return {a + b - r, 1.0 - a / r, 1.0 - b / r};
}

/// Keep the base columns and those of breakpoint nodes (the others cannot be seeded on the grid).
void keepColumns(ContactJacobian& jac, const std::vector<char>& breakpoint) {
  std::vector<int> columns;
  std::vector<Eigen::Index> keep;
  for (std::size_t k = 0; k < jac.columns.size(); ++k) {
    const int c = jac.columns[k];
    if (c < 6 || breakpoint[c - 6]) {
      columns.push_back(c);
      keep.push_back(static_cast<Eigen::Index>(k));
    }
  }
  if (keep.size() == jac.columns.size()) return;
  Eigen::MatrixXd G(jac.G.rows(), static_cast<Eigen::Index>(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k) G.col(static_cast<Eigen::Index>(k)) = jac.G.col(keep[k]);
  jac.columns = std::move(columns);
  jac.G = std::move(G);
}

}  // namespace

ForwardSolver::Attempt ForwardSolver::newtonContact(const LoadCase& lc, const ContactSet& contacts, WarmStart& st,
                                                    PassRecord* record, std::vector<double>& gaps,
                                                    bool refuse_inside, bool escape_folds,
                                                    const SensitivityRequest* request, Sensitivity* sensitivity) const {
  const int n = jetCables();
  if (!sensitivity) request = nullptr;
  if (n <= 1) return newtonContactWith<1>(lc, contacts, st, record, gaps, refuse_inside, escape_folds, request, sensitivity);
  if (n == 2) return newtonContactWith<2>(lc, contacts, st, record, gaps, refuse_inside, escape_folds, request, sensitivity);
  return newtonContactWith<4>(lc, contacts, st, record, gaps, refuse_inside, escape_folds, request, sensitivity);
}

// A stall of the contact solve: no step lowers the merit 1/2 |R|^2, with an exact Jacobian. Where the
// equilibrium branch that a warm start follows ends at a fold (a snap-through), the iterate sits at a
// non-zero local minimum of the merit, and the reduced Jacobian there is nearly singular, its null
// direction the tangent of the branch at the fold (docs/estimation.md, case 1's seed 17 in session 10:
// singular values 1.45 to 7e-7, the residual nearly orthogonal to every descent direction). No method that
// only descends the merit leaves it. The equilibrium past the snap is sought by contact solves restarted
// along the null direction, at growing distances of either sign; one is accepted only when it converges,
// so with exact complementarity, and the status stays "not converged" when none does.
constexpr double kFoldConditioning = 1e-5;  // sigma_min / sigma_max of a fold's reduced Jacobian
constexpr double kFoldRestarts[] = {0.2, -0.2, 0.4, -0.4, 0.8, -0.8, 1.6, -1.6};  // scaled units of z

template <int NC>
ForwardSolver::FoldEscape ForwardSolver::escapeFold(const LoadCase& lc, const ContactSet& contacts, WarmStart& st,
                                                    PassRecord* record, std::vector<double>& gaps,
                                                    const Eigen::MatrixXd& A, const std::vector<int>& active,
                                                    const Eigen::VectorXd& z, const CableDirections& dirs,
                                                    Attempt& out) const {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd& sigma = svd.singularValues();
  if (!(sigma[sigma.size() - 1] < kFoldConditioning * sigma[0])) return FoldEscape::NotAFold;
  const Eigen::VectorXd v = svd.matrixV().col(A.cols() - 1);
  const int n = static_cast<int>(contacts.nodes().size());
  int spent = 0;
  for (double t : kFoldRestarts) {
    Eigen::VectorXd zt = z;
    for (std::size_t c = 0; c < active.size(); ++c) zt[active[c]] += t * v[static_cast<Eigen::Index>(c)];
    WarmStart restart = st;
    restart.E0 = zt.head<3>() * force_scale_;
    restart.M0 = zt.segment<3>(3) * moment_scale_;
    restart.contact_forces.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i)
      restart.contact_forces[static_cast<std::size_t>(i)] = std::max(0.0, zt[6 + i]) * force_scale_;
    restart.directions = dirs;
    restart.contact_jacobian.clear();
    out = newtonContactWith<NC>(lc, contacts, restart, record, gaps, false, false, nullptr, nullptr);
    spent += out.iterations;
    if (out.converged) {
      out.iterations = spent;
      st = std::move(restart);
      return FoldEscape::Escaped;
    }
  }
  out.iterations = spent;
  return FoldEscape::Failed;
}

// The contact Newton iteration's constants (newtonContactWith, docs/model.md §6), measured on the case 1
// and vsnc_wall scenes: the merit increase allowed to one Josephy step per solve (a factor 2 on |R|), the
// residual below which opened nodes leave the grid, and below which F is evaluated anew when they do.
constexpr double kRelaxedMerit = 4.0;
const std::vector<int> kBase = {0, 1, 2, 3, 4, 5};  // the base unknowns z_0 .. z_5 (E0, M0 scaled)
constexpr double kPruneBelow = 1e-3;
constexpr double kReevaluateBelow = 1e-6;
// The sensitivity on the way (SensitivityRequest) is differentiated at an iterate predicted below this
// residual: its derivatives then differ from those at the solution by about as much, relatively.
constexpr double kDifferentiateBelow = 1e-6;
// A solve that may end to first order (SensitivityRequest::first_order_end: the model at an estimate's
// initial guess, whose tip and derivatives are only Ceres's first evaluation) takes its way below 1e-4:
// derivatives within about 1e-4 relative, an end within C |R|^2 (firstOrderEnd below). It
// differentiates the full step after an exact Jacobian from below kFreshReach, where Newton's step lands
// within C |R|^2 (case 1's estimation step: 0.0151 -> 2.26e-5), instead of a value pass there and the
// differentiated pass at the next iterate (session 17: the warm estimation step 6.49 -> 6.18 M instructions).
constexpr double kFirstOrderWayBelow = 1e-4;
constexpr double kFreshReach = 0.02;
// A value pass records the shape (the solution's, if the solve ends there) only when its step is predicted
// to land within kRecordWithin times the tolerance: by the contraction of the step before, or after an
// exact Jacobian by Newton's C |R|^2 (C = 0.1 to 6 measured on vsnc_wall and case 1: kNewtonConstant). A
// pass that ends the solve without a record is followed by a recording pass at the same iterate
// (record_behind), which the margin of 100 keeps rare: none in the simulated scenes and case 1's and case
// 2's estimation (session 17). vsnc_wall's warm last step records in two of its six value passes.
constexpr double kRecordWithin = 100.0;
constexpr double kNewtonConstant = 10.0;

std::vector<char> ForwardSolver::loadedNodes(const Eigen::VectorXd& z, int nodes) {
  std::vector<char> loaded(static_cast<std::size_t>(nodes), 0);
  for (int i = 0; i < nodes; ++i) loaded[static_cast<std::size_t>(i)] = z[6 + i] != 0.0;
  return loaded;
}

ShootingGrid ForwardSolver::contactGrid(const LoadCase& lc, const ContactSet& contacts,
                                        const std::vector<char>& breakpoints) const {
  return ShootingGrid::build(robot_, lc, options_.max_step, contacts.empty() ? nullptr : &contacts, &breakpoints);
}

// Unknowns z = (E0/F_s, M0/M_s, lambda/F_s); residuals R = (F_tip, phi(lambda_i/F_s, g_i/L)) with the
// smooth part F = (scaled tip balance, g/L).
//
// Semismooth Newton. Three facts keep it cheap:
// - A node without force and with an open gap has phi = 0 and the Jacobian row e_i, so its Newton step is
//   exactly 0: the linear system only has the base unknowns and the loaded or closed nodes (a handful).
// - dF/dz changes little from one iteration, or one step of a sequence, to the next: it is reused and
//   corrected by Broyden's rank-one update (good Broyden on the reduced columns), and differentiated anew
//   (Jet passes) only when a node without a column closes, or when the reused one stops contracting.
// - Only the nodes that may carry a force (loaded, or holding a Jacobian column) are breakpoints of the
//   integration grid; the gaps of the others come from the dense output of their integration step
//   (ShootingGrid::InnerNode), so a pass costs about as much as a contact-free one however many candidate
//   nodes there are. F(z) depends on the grid, which therefore changes only where a node gets a column,
//   where a node opens near the solution, and once at convergence: the solution is the one on the grid
//   whose contact breakpoints are its loaded nodes (the grid ForwardSolver::sensitivity differentiates).
//
// One solve is one ContactNewton: its state is the iterate and what the iteration keeps between
// iterations (the Jacobian, the grid, the sensitivity on the way); each member function is one part of an
// iteration.
template <int NC>
class ForwardSolver::ContactNewton {
 public:
  ContactNewton(const ForwardSolver& solver, const LoadCase& lc, const ContactSet& contacts, WarmStart& st,
                PassRecord* record, std::vector<double>& gaps, bool refuse_inside, bool escape_folds,
                const SensitivityRequest* request, Sensitivity* sensitivity)
      : fs_(solver),
        lc_(lc),
        contacts_(contacts),
        st_(st),
        record_(record),
        gaps_(gaps),
        refuse_inside_(refuse_inside),
        escape_folds_(escape_folds),
        request_(request),
        sensitivity_(sensitivity),
        n_(static_cast<int>(contacts.nodes().size())),
        m_(6 + n_),
        L_(solver.robot_.length()),
        z_(m_),
        dirs_(st.directions),
        jac_(st.contact_jacobian),
        first_order_(request && request->first_order_end),
        // A solve that may end to first order records no shape on the way (`running`), and only the last
        // pass does when it does not end so (record_behind_ below).
        running_(first_order_ ? nullptr : record),
        // The gaps of a first-order end are those of its last pass moved to first order: all exact then.
        far_gaps_(first_order_ ? FarGaps::Exact : FarGaps::Bounded),
        forces_(static_cast<std::size_t>(n_)),
        held_(static_cast<std::size_t>(m_), -1),
        way_below_(first_order_ ? kFirstOrderWayBelow : kDifferentiateBelow),
        position_(static_cast<std::size_t>(m_), -1) {
    z_ << st.E0 / fs_.force_scale_, st.M0 / fs_.moment_scale_,
        Eigen::Map<const Eigen::VectorXd>(st.contact_forces.data(), n_) / fs_.force_scale_;
    if (jac_.G.rows() != m_) jac_.clear();
    // The candidate nodes that are breakpoints: the loaded ones and those with a Jacobian column.
    breakpoint_ = loadedNodes(z_, n_);
    for (int c : jac_.columns)
      if (c >= 6) breakpoint_[c - 6] = 1;
    grid_ = fs_.contactGrid(lc_, contacts_, breakpoint_);
  }

  Attempt run() {
    if (!start()) return a_;
    const bool budgeted = trialBudget() > 0;
    const int budget = budgeted ? std::min(trialBudget(), fs_.options_.max_iterations) : fs_.options_.max_iterations;
    for (int it = 0; it <= budget; ++it) {
      a_.iterations = it;
      a_.residual = R_.lpNorm<Eigen::Infinity>();
      // The last iterate of a budgeted solve is only tested: a step from it could not be tested.
      if (budgeted && it == budget && a_.residual >= fs_.options_.tolerance) break;
      Next next = a_.residual < fs_.options_.tolerance ? atTolerance() : differentiateActive();
      if (next == Next::Iterate) next = newtonStep();
      if (next == Next::Return) return a_;
      if (next == Next::Repeat) --it;  // the same iterate again (its record, grid or Jacobian is new)
    }
    a_.status = SolveStatus::NotConverged;
    a_.message = "no convergence of the contact solve in " + std::to_string(budget) + " iterations";
    return a_;
  }

 private:
  /// The iteration budget its request gives the solve (SensitivityRequest::warm_iterations; 0: none).
  int trialBudget() const { return request_ ? request_->warm_iterations : 0; }

  /// What the iteration does after a part of it: the next part (or iterate), the same iterate again, or end.
  enum class Next { Iterate, Repeat, Return };

  /// The sensitivity on the way (SensitivityRequest). A differentiated pass over the base unknowns, the
  /// breakpoint nodes and the parameters replaces the value pass of a predicted start, or of the iterate
  /// after a step that is predicted (by the contraction of the step before) to land below the way's bound
  /// (kDifferentiateBelow, or kFirstOrderWayBelow for a first-order end). Its values are those of the value
  /// pass; its z columns are the exact Jacobian there, so that the Newton step from it converges at once;
  /// its rows give the sensitivity of the solution when the solution is on the same grid
  /// (sensitivityFromRows), differing from the derivatives at the solution by O(|R|). Otherwise the caller
  /// differentiates the solution.
  struct OnTheWay {
    Eigen::MatrixXd rows;
    std::vector<Eigen::MatrixXd> direction_rows;  // the pieces' directions, the same columns
    std::vector<int> columns;  // the z columns, then the parameters
    int z_columns = 0;
    std::vector<char> breakpoint;  // the grid's
    Vec3 tip = Vec3::Zero();       // the tip position at the differentiated iterate
    bool valid = false;            // the rows may stand for the solution's (adoptPending)
    bool here = false;             // differentiated at the present iterate z
  };
  /// A trial iterate of the line search and what a pass found there.
  struct Trial {
    Eigen::VectorXd z, F, R;
    std::vector<double> gaps;
    CableDirections dirs;
    bool differentiated = false;  // by the sensitivity on the way's pass
  };

  /// The first evaluation, at the warm start (differentiated when it is a predicted start); false when
  /// the solve ends there. It records no shape: a warm start is rarely the solution, and a pass that does
  /// not record leaves far open nodes with their bounds (FarGaps). A start within the tolerance is
  /// recorded by atTolerance (record_behind_): one pass more there, against about 0.14 M instructions fewer
  /// in case 1's warm fifth step (5.12 -> 4.98 M, session 28).
  bool start() {
    const bool differentiated_start = request_ && request_->predicted_start && differentiated(z_, F_, gaps_, dirs_);
    if (!differentiated_start && !evaluate(z_, F_, gaps_, dirs_, nullptr)) return false;
    // A start without contact forces whose centreline lies inside a wall (a contact-free shape that has
    // swung through a corner's solid, or deep past a wall) is far from any contact equilibrium, and inside
    // a solid the walls push its nodes out of the nearest face, which need not agree: the solve from it
    // stalls (case 1's truth in the accuracy benchmark: 20 iterations with 43 Jacobian columns). The caller
    // then approaches the walls from their free side by load continuation.
    if (std::all_of(z_.data() + 6, z_.data() + m_, [](double x) { return x == 0.0; })) {
      for (int i = 0; i < n_; ++i) {
        const double depth = -(gaps_[i] + contacts_.nodes()[i].rod_radius);
        if (depth > a_.start_depth) a_.start_depth = depth, a_.start_node = i;
      }
      if (refuse_inside_ && a_.start_depth > 0.0) {
        a_.status = SolveStatus::NotConverged;
        a_.message = "the start lies inside a wall";
        return false;
      }
    }
    R_ = residual(z_, F_);
    if (differentiated_start) adoptPending(R_.lpNorm<Eigen::Infinity>());
    return true;
  }

  /// Value pass: the smooth part F and the gaps at z; false when the pass itself fails.
  bool evaluate(const Eigen::VectorXd& zz, Eigen::VectorXd& F, std::vector<double>& g, CableDirections& d,
                PassRecord* rec) {
    const Vec3 E0 = zz.head<3>() * fs_.force_scale_, M0 = zz.segment<3>(3) * fs_.moment_scale_;
    Vec3 EL, ML;
    for (int i = 0; i < n_; ++i) forces_[i] = zz[6 + i] * fs_.force_scale_;
    // A pass that records gives the solution's gaps; the others need only bounds of far open nodes (FarGaps).
    const PassOutput pass = fs_.valuePass<NC>(lc_, grid_, d, E0, M0, EL, ML, rec, try_planar_, &contacts_,
                                              forces_.data(), &g, nullptr, rec ? FarGaps::Exact : far_gaps_);
    if (!pass.ok) {
      a_.status = pass.failure;
      a_.message = pass.message;
      return false;
    }
    d = pass.directions;
    a_.piece_residual = pass.piece_residual;
    record_behind_ = rec == nullptr;
    F.resize(m_);
    for (int i = 0; i < 3; ++i) {
      F[i] = (EL[i] - lc_.tip_force[i]) / fs_.force_scale_;
      F[3 + i] = (ML[i] - lc_.tip_moment[i]) / fs_.moment_scale_;
    }
    for (int i = 0; i < n_; ++i) F[6 + i] = g[i] / L_;
    return F.allFinite();
  }

  /// The differentiated pass of the sensitivity on the way at zz (OnTheWay), into `pending_`; false when
  /// the caller takes a value pass instead.
  bool differentiated(const Eigen::VectorXd& zz, Eigen::VectorXd& FF, std::vector<double>& g, CableDirections& d) {
    const bool in_plane = NC == 1 && try_planar_ && fs_.planarColumns(lc_, zz, {}, request_->seeds);
    std::vector<int> cols = in_plane ? inPlaneBase() : kBase;
    for (int i = 0; i < n_; ++i)
      if (breakpoint_[i]) cols.push_back(6 + i);
    const int zc = static_cast<int>(cols.size());
    for (int p = 0; p < request_->parameters; ++p) cols.push_back(m_ + p);
    PassValues values;
    bool planar_passes = false;
    Attempt failed;
    Eigen::MatrixXd rows;
    std::vector<Eigen::MatrixXd> direction_rows;
    if (!fs_.differentiate<NC>(lc_, grid_, contacts_, d, zz, cols, request_->seeds, rows, failed, &values,
                               &planar_passes, &direction_rows, far_gaps_) ||
        (in_plane && !planar_passes))
      return false;
    FF = std::move(values.F);
    g = std::move(values.gaps);
    d = std::move(values.directions);
    a_.piece_residual = values.piece_residual;
    pending_ = {std::move(rows), std::move(direction_rows), std::move(cols), zc, breakpoint_, values.tip, false};
    return FF.allFinite();
  }

  Eigen::VectorXd residual(const Eigen::VectorXd& zz, const Eigen::VectorXd& F) const {
    Eigen::VectorXd R = F;
    for (int i = 0; i < n_; ++i) R[6 + i] = fischerBurmeister(zz[6 + i], F[6 + i]).phi;
    return R;
  }

  /// The differentiated pass at the present iterate, whose residual is `residual_norm`: its Jacobian
  /// becomes the solve's, and its rows the way's when the iterate lies within the way's bound of the
  /// solution (a predicted start may not: a long step of the estimate's trust region).
  void adoptPending(double residual_norm) {
    way_ = std::move(pending_);
    way_.valid = residual_norm < way_below_;
    way_.here = true;
    jac_.columns.assign(way_.columns.begin(), way_.columns.begin() + way_.z_columns);
    jac_.G = way_.rows.topRows(m_).leftCols(way_.z_columns);
    fresh_ = true;
    columns_behind_ = true;  // a closed node off the breakpoints has no column yet: differentiated next
    record_behind_ = true;
  }

  /// After the breakpoints changed: the grid anew, and (when asked) F and R at z on it.
  bool regrid(bool reevaluate, PassRecord* rec) {
    grid_ = fs_.contactGrid(lc_, contacts_, breakpoint_);
    if (!reevaluate) return true;
    if (!evaluate(z_, F_, gaps_, dirs_, rec)) return false;
    R_ = residual(z_, F_);
    return true;
  }

  /// An iterate within the tolerance. The record (the shape of the solution) lags behind F when F came
  /// from a differentiated pass, or from a value pass that did not record (kRecordWithin): it is taken
  /// at the same iterate. The solution is defined on the grid of its loaded nodes: the other breakpoints
  /// (and their columns) are dropped once, and the iteration goes on from there; the change of F is of
  /// the order of the discretisation error.
  Next atTolerance() {
    if (record_behind_) {  // the solution's shape, on its grid
      if (firstOrderEnd(Eigen::VectorXd::Zero(m_))) return Next::Return;  // converged already, no shape wanted
      if (!evaluate(z_, F_, gaps_, dirs_, record_)) return Next::Return;
      R_ = residual(z_, F_);
      return Next::Repeat;
    }
    if (!polished_) {
      polished_ = true;
      std::vector<char> loaded = loadedNodes(z_, n_);
      if (loaded != breakpoint_) {
        breakpoint_ = std::move(loaded);
        keepColumns(jac_, breakpoint_);
        if (!regrid(true, record_)) return Next::Return;  // the solution's grid: this pass is likely the last
        fresh_ = false;
        return Next::Repeat;
      }
    }
    a_.converged = true;
    a_.status = SolveStatus::Converged;
    storeState(z_);
    // On the same grid every loaded node has a column of the way's rows: loaded nodes are breakpoints,
    // and the way differentiated every breakpoint.
    if (request_ && way_.valid && way_.breakpoint == breakpoint_)
      *sensitivity_ = fs_.sensitivityFromRows(way_.rows, way_.columns, z_, request_->parameters, &way_.direction_rows);
    return Next::Return;
  }

  /// The solve's state at z (scaled) into the warm start.
  void storeState(const Eigen::VectorXd& z) {
    st_.E0 = z.head<3>() * fs_.force_scale_;
    st_.M0 = z.segment<3>(3) * fs_.moment_scale_;
    st_.contact_forces.resize(n_);
    for (int i = 0; i < n_; ++i) st_.contact_forces[i] = z[6 + i] * fs_.force_scale_;
    st_.directions = dirs_;
  }

  /// The unknowns of the linear system: base and the loaded or closed nodes. Of the base, a planar state
  /// (differentiation.cpp, planarColumns) has only the in-plane unknowns: the out-of-plane equations are
  /// satisfied and decoupled from the in-plane ones, so their Newton step is zero, and the Jacobian
  /// passes are planar too. When the Jacobian lacks a column of them, it is differentiated (Repeat).
  Next differentiateActive() {
    in_plane_ = NC == 1 && try_planar_ && fs_.planarColumns(lc_, z_, {}, nullptr);
    base_ = in_plane_ ? &inPlaneBase() : &kBase;
    active_ = *base_;
    for (int i = 0; i < n_; ++i)
      if (z_[6 + i] != 0.0 || !(F_[6 + i] > 0.0)) active_.push_back(6 + i);
    std::fill(position_.begin(), position_.end(), -1);
    for (std::size_t k = 0; k < jac_.columns.size(); ++k) position_[jac_.columns[k]] = static_cast<int>(k);
    const bool covered = std::all_of(active_.begin(), active_.end(), [&](int c) { return position_[c] >= 0; });
    if (covered || (fresh_ && !columns_behind_)) return Next::Iterate;
    return refreshJacobian() ? Next::Repeat : Next::Return;
  }

  /// Differentiate the active columns, and keep the ones held so far (they may be needed again).
  bool refreshJacobian() {
    std::vector<int> cols = active_;
    for (int c : jac_.columns)
      if (!in_plane_ || c >= 6 || std::find(base_->begin(), base_->end(), c) != base_->end()) cols.push_back(c);
    std::sort(cols.begin(), cols.end());
    cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
    // A column's node must be a breakpoint (a force acts there): refine the grid first. F at z on the
    // new grid comes with the Jacobian: a differentiated pass computes the values of a value pass too
    // (which saves that pass), and the iterate is looked at again with it.
    bool refined = false;
    for (int c : cols)
      if (c >= 6 && !breakpoint_[c - 6]) {
        breakpoint_[c - 6] = 1;
        refined = true;
      }
    if (refined && !regrid(false, running_)) return false;
    jac_.columns = cols;
    PassValues values;
    bool planar_passes = false;
    if (!fs_.contactJacobian<NC>(lc_, grid_, contacts_, dirs_, z_, jac_, a_, refined ? &values : nullptr,
                                 &planar_passes, far_gaps_))
      return false;
    if (refined) {
      F_ = std::move(values.F);
      gaps_ = std::move(values.gaps);
      dirs_ = std::move(values.directions);
      a_.piece_residual = values.piece_residual;
      R_ = residual(z_, F_);
      record_behind_ = true;
    }
    columns_behind_ = refined;
    fresh_ = true;
    if (in_plane_ && !planar_passes) {  // off the plane after all: differentiate every base column next
      try_planar_ = false;
      fresh_ = false;
    }
    return true;
  }

  /// Reduced generalised Jacobian A and right-hand side b: rows of the tip balance and the active nodes,
  /// chain rule through phi.
  void reduceSystem() {
    const int k = static_cast<int>(active_.size());
    A_.resize(k, k);
    b_.resize(k);
    for (int r = 0; r < k; ++r) {
      const int row = active_[r];
      b_[r] = -R_[row];
      double d_a = 0.0, d_b = 1.0;
      if (row >= 6) {
        const FischerBurmeister fb = fischerBurmeister(z_[row], F_[row]);
        d_a = fb.d_a;
        d_b = fb.d_b;
      }
      for (int c = 0; c < k; ++c) A_(r, c) = d_b * jac_.G(row, position_[active_[c]]);
      if (row >= 6) A_(r, r) += d_a;
    }
  }

  /// One iteration's step: the Josephy-Newton step, else a backtracking Newton step, else Levenberg-
  /// Marquardt steps, else a fold's escape; the accepted trial becomes the iterate.
  Next newtonStep() {
    reduceSystem();
    merit_ = 0.5 * R_.squaredNorm();
    // The full step's iterate is differentiated once (the sensitivity on the way) when it is predicted
    // below the way's bound, and the present Jacobian is not exact (after an exact one the step converges).
    differentiate_next_ = request_ && !way_.valid && !fresh_ && contraction_ * a_.residual < way_below_;
    trial_.differentiated = false;
    const double landing = fresh_ ? kNewtonConstant * a_.residual * a_.residual : contraction_ * a_.residual;
    record_trial_ = landing < kRecordWithin * fs_.options_.tolerance;
    // First the Josephy-Newton step: the same linearisation with the complementarity of every held node
    // solved exactly (linear_complementarity.hpp). Where a contact moves to a neighbouring node, it opens the
    // loaded node (lambda = 0 exactly) and loads its neighbour in one step; the Fischer-Burmeister
    // linearisation instead pins the gap of the node that should open at 0 and, with backtracking, lets its
    // force decay geometrically (about 25 iterations of a navigation step, docs/estimation.md). Only the
    // full step is tried: a damped one would lose that exactness. Once per solve, with an exact Jacobian, the
    // step may raise the merit up to kRelaxedMerit times: a contact that appears with a large force (case
    // 1's fourth step: the tip meets the wall) is reached by one such step, which the monotone test refused
    // for nine damped Fischer-Burmeister iterations (docs/model.md §6). Once only, so that the trial solves
    // of an estimation cannot wander.
    const bool relaxed = relaxed_left_ > 0 && fresh_;
    const bool josephy = josephyStep(step_lcp_);
    if (josephy && firstOrderEnd(step_lcp_)) return Next::Return;
    // After an exact Jacobian, a first-order end's Josephy step from below kFreshReach lands within its way
    // (firstOrderEnd): its iterate is differentiated, when the step keeps the grid (loads exactly the
    // breakpoints), so that the end follows from there.
    if (josephy && first_order_ && fresh_ && !way_.valid && a_.residual < kFreshReach)
      differentiate_next_ = loadsTheBreakpoints(step_lcp_);
    bool accepted = josephy && searchAlong(step_lcp_, 1, relaxed ? kRelaxedMerit : 1.0);
    if (accepted && 0.5 * trial_.R.squaredNorm() > merit_) --relaxed_left_;
    // The Newton direction is a descent direction of the merit. With a reused Jacobian only the full step
    // is tried: if it fails, the Jacobian is differentiated anew at the same iterate.
    if (!accepted) accepted = search(A_.fullPivLu().solve(b_), fresh_ ? 20 : 1);
    if (!accepted && !fresh_) {
      jac_.clear();
      return Next::Repeat;
    }
    if (!accepted) accepted = levenbergMarquardt();
    if (!accepted) return stalled();
    acceptTrial();
    return pruneOpened() ? Next::Iterate : Next::Return;
  }

  /// The Josephy-Newton step over the base unknowns and the held node columns: false when a base column
  /// is not held, no node column is, or the pivoting gives up.
  bool josephyStep(Eigen::VectorXd& step) {
    std::fill(held_.begin(), held_.end(), -1);
    for (std::size_t c = 0; c < jac_.columns.size(); ++c) held_[jac_.columns[c]] = static_cast<int>(c);
    use_ = *base_;
    for (int c : jac_.columns)
      if (c >= 6) use_.push_back(c);
    const int k = static_cast<int>(use_.size()), nb = static_cast<int>(base_->size());
    if (k <= nb || std::any_of(base_->begin(), base_->end(), [&](int c) { return held_[c] < 0; })) return false;
    Eigen::MatrixXd M(k, k);
    Eigen::VectorXd q(k), lambda(k - nb);
    for (int r = 0; r < k; ++r) {
      for (int c = 0; c < k; ++c) M(r, c) = jac_.G(use_[r], held_[use_[c]]);
      q[r] = F_[use_[r]];
      if (r >= nb) lambda[r - nb] = z_[use_[r]];
    }
    const MixedComplementarityStep lcp = solveMixedComplementarity(M, q, lambda, nb);
    if (!lcp.solved) return false;
    step = Eigen::VectorXd::Zero(m_);
    for (int c = 0; c < k; ++c) step[use_[c]] = lcp.x[c];
    return true;
  }

  /// Backtracking on the merit 1/2 |R|^2 along `step` (all unknowns): true with the accepted trial in trial_.
  bool searchAlong(const Eigen::VectorXd& step, int tries, double allowance = 1.0) {
    if (!step.allFinite()) return false;
    double alpha = 1.0;
    for (int ls = 0; ls < tries; ++ls, alpha *= 0.5) {
      trial_.z = z_ + alpha * step;
      trial_.dirs = dirs_;
      trial_.differentiated = differentiate_next_ && differentiated(trial_.z, trial_.F, trial_.gaps, trial_.dirs);
      differentiate_next_ = false;
      if (!trial_.differentiated &&
          !evaluate(trial_.z, trial_.F, trial_.gaps, trial_.dirs, record_trial_ ? running_ : nullptr))
        continue;
      trial_.R = residual(trial_.z, trial_.F);
      if (0.5 * trial_.R.squaredNorm() <= (1.0 - 1e-4 * alpha) * merit_ * allowance) return true;
    }
    return false;
  }
  /// The same along a direction dz of the active unknowns.
  bool search(const Eigen::VectorXd& dz, int tries) {
    Eigen::VectorXd step = Eigen::VectorXd::Zero(m_);
    for (int c = 0; c < static_cast<int>(active_.size()); ++c) step[active_[c]] = dz[c];
    return searchAlong(step, tries);
  }

  /// Near a kink of phi (a node with lambda ~ 0 and g ~ 0) the linearisation can be poor: Levenberg-
  /// Marquardt steps, (A^T A + nu D) dz = A^T b, are descent directions for any nu > 0.
  bool levenbergMarquardt() {
    const Eigen::MatrixXd AtA = A_.transpose() * A_;
    const Eigen::VectorXd Atb = A_.transpose() * b_;
    const Eigen::VectorXd D = AtA.diagonal().cwiseMax(1e-12);
    for (double nu = 1e-4; nu <= 1e4; nu *= 10.0) {
      Eigen::MatrixXd M = AtA;
      M.diagonal() += nu * D;
      if (search(M.ldlt().solve(Atb), 4)) return true;
    }
    return false;
  }

  /// No step lowers the merit: past a fold when the solve may escape one (escapeFold), else a stall.
  Next stalled() {
    FoldEscape fold = FoldEscape::NotAFold;
    if (escape_folds_ && trialBudget() == 0) {
      Attempt escaped;
      fold = fs_.escapeFold<NC>(lc_, contacts_, st_, record_, gaps_, A_, active_, z_, dirs_, escaped);
      escaped.iterations += a_.iterations;
      if (fold == FoldEscape::Escaped) {
        a_ = std::move(escaped);
        return Next::Return;
      }
      a_.iterations = escaped.iterations;
    }
    a_.status = SolveStatus::NotConverged;
    a_.message = "the contact solve stalled (line search failed at residual " + std::to_string(a_.residual) + ")";
    if (fold == FoldEscape::Failed) a_.message += " at a fold of the equilibrium path; restarts past it did not converge";
    // Leave the record consistent with the last accepted iterate.
    evaluate(z_, F_, gaps_, dirs_, record_);
    return Next::Return;
  }

  /// The accepted trial becomes the iterate, with a Broyden update of the held columns.
  void acceptTrial() {
    // Good Broyden on the held columns: G += (dF - G dz) dz^T / |dz|^2 (dz is zero outside them).
    Eigen::VectorXd dzc(jac_.columns.size());
    for (std::size_t c = 0; c < jac_.columns.size(); ++c) dzc[c] = trial_.z[jac_.columns[c]] - z_[jac_.columns[c]];
    const double dz2 = dzc.squaredNorm();
    if (dz2 > 0.0 && !trial_.differentiated)
      jac_.G.noalias() += ((trial_.F - F_) - jac_.G * dzc) * (dzc.transpose() / dz2);
    // A reused Jacobian that no longer contracts well is refreshed at the next iterate: in vsnc_wall's
    // navigation step one step from an exact one contracted the residual by 0.05, where a reused one's
    // Broyden steps had contracted it by 0.04 to 0.43 over eight passes. Refreshing below 0.1 instead of
    // 0.5 saves passes: case 1's warm last step 5.91 -> 5.14 M instructions, case 2's cold one 68.7 ->
    // 36.6 M (session 16; 0.15 and 0.2 gained nothing in session 17).
    constexpr double kSlowContraction = 0.1;
    const double reached = trial_.R.template lpNorm<Eigen::Infinity>();
    const bool slow = !trial_.differentiated && reached > kSlowContraction * a_.residual;
    contraction_ = reached / a_.residual;
    z_ = trial_.z;
    F_ = trial_.F;
    R_ = trial_.R;
    way_.here = false;
    // A node the step has opened keeps a rounding-level force (|lambda| << F_s): it is set to exactly 0, so
    // that it leaves the linear system (phi(0, g) = 0 for g > 0).
    for (int i = 0; i < n_; ++i)
      if (z_[6 + i] != 0.0 && std::abs(z_[6 + i]) < 1e-13 && F_[6 + i] > 0.0) {
        z_[6 + i] = 0.0;
        R_[6 + i] = 0.0;
      }
    gaps_ = trial_.gaps;
    dirs_ = trial_.dirs;
    fresh_ = false;
    columns_behind_ = false;
    if (slow) jac_.clear();
    if (trial_.differentiated) adoptPending(R_.lpNorm<Eigen::Infinity>());
  }

  /// Near the solution, a breakpoint node that the step has opened leaves the grid (with its column), so
  /// that the iteration ends on the grid of its loaded nodes. Farther out nodes open and close as the
  /// contact moves, and keep their columns as before. F is evaluated anew on the new grid only close to
  /// convergence; farther out the change (of the order of the discretisation error) does not matter to
  /// the next step's line search. False when that evaluation fails.
  bool pruneOpened() {
    const double r = R_.lpNorm<Eigen::Infinity>();
    if (!(r < kPruneBelow)) return true;
    bool pruned = false;
    for (int i = 0; i < n_; ++i)
      if (breakpoint_[i] && z_[6 + i] == 0.0 && F_[6 + i] > 0.0) {
        breakpoint_[i] = 0;
        pruned = true;
      }
    if (!pruned) return true;
    keepColumns(jac_, breakpoint_);
    return regrid(r < kReevaluateBelow, running_);
  }

  // A first-order end (SensitivityRequest::first_order_end). At an iterate whose differentiated pass is the
  // way's (the exact Jacobian on the present grid, |R| < kFirstOrderWayBelow), the Josephy step dz solves
  // the linearisation with exact complementarity, so z + dz lies within C |R|^2 of the solution (Newton's
  // quadratic convergence). Measured by a value pass at z + dz in case 1's estimation (estimate_driver,
  // session 17): 2.26e-5 -> 9.9e-11, 6.1e-6 -> 2.0e-10, 1.9e-6 -> 8.2e-12, and 1e-10 or less from the
  // others (|R| in scaled units; 1e-10 is 3e-12 m at the tip). It is taken
  // without the value pass that would confirm it when the grid stays the solution's: the nodes it loads
  // are the breakpoints, and every other node stays open in the linearisation. The tip, the gaps and the
  // pieces' directions move by the way's rows times dz. The state is Ceres's starting point only; every
  // reported solution is a full solve to the tolerance.

  /// The step dz keeps the grid: the nodes it loads are exactly the breakpoints.
  bool loadsTheBreakpoints(const Eigen::VectorXd& dz) const {
    for (int i = 0; i < n_; ++i)
      if ((z_[6 + i] + dz[6 + i] > 0.0) != (breakpoint_[i] != 0)) return false;
    return true;
  }
  bool firstOrderEnd(const Eigen::VectorXd& dz) {
    if (!first_order_ || !way_.valid || !way_.here || way_.breakpoint != breakpoint_ || !loadsTheBreakpoints(dz))
      return false;
    const Eigen::VectorXd end = z_ + dz;
    Eigen::VectorXd dzc(way_.z_columns);
    for (int c = 0; c < way_.z_columns; ++c) dzc[c] = dz[way_.columns[c]];
    const Eigen::VectorXd moved = way_.rows.leftCols(way_.z_columns) * dzc;  // of F, the tip, its tangent
    for (int i = 0; i < n_; ++i)  // no force below zero, and the open nodes stay open
      if (end[6 + i] < 0.0 || (!(end[6 + i] > 0.0) && !(F_[6 + i] + moved[6 + i] > 0.0))) return false;
    if (way_.direction_rows.size() != dirs_.size()) return false;
    for (std::size_t c = 0; c < dirs_.size(); ++c)
      if (way_.direction_rows[c].rows() != static_cast<Eigen::Index>(3 * dirs_[c].size())) return false;
    for (std::size_t c = 0; c < dirs_.size(); ++c) {
      const Eigen::VectorXd turned = way_.direction_rows[c].leftCols(way_.z_columns) * dzc;
      for (std::size_t g = 0; g < dirs_[c].size(); ++g)
        dirs_[c][g] += turned.segment<3>(static_cast<Eigen::Index>(3 * g));
    }
    for (int i = 0; i < n_; ++i) gaps_[i] += L_ * moved[6 + i];
    storeState(end);
    *sensitivity_ = fs_.sensitivityFromRows(way_.rows, way_.columns, end, request_->parameters, &way_.direction_rows);
    a_.first_order_tip = way_.tip + moved.segment<3>(m_);
    a_.converged = true;
    a_.status = SolveStatus::Converged;
    return true;
  }

  const ForwardSolver& fs_;
  const LoadCase& lc_;
  const ContactSet& contacts_;
  WarmStart& st_;
  PassRecord* const record_;
  std::vector<double>& gaps_;
  const bool refuse_inside_, escape_folds_;
  const SensitivityRequest* const request_;
  Sensitivity* const sensitivity_;
  const int n_, m_;
  const double L_;
  Attempt a_;
  Eigen::VectorXd z_;  ///< the iterate
  CableDirections dirs_;
  ContactJacobian& jac_;  ///< the warm start's, carried along the sequence
  std::vector<char> breakpoint_;  ///< the candidate nodes that are breakpoints of grid_
  ShootingGrid grid_;
  bool polished_ = false;  ///< the grid was reduced to the loaded nodes once
  int relaxed_left_ = 1;   ///< Josephy steps that may raise the merit (newtonStep)
  bool record_behind_ = false;  ///< the record lags behind F (atTolerance)
  const bool first_order_;
  PassRecord* const running_;
  const FarGaps far_gaps_;  ///< of the passes that do not record (FarGaps, shooting.hpp)
  bool try_planar_ = true;  ///< valuePass: planar passes until one leaves the plane
  std::vector<double> forces_;
  OnTheWay way_, pending_;
  Eigen::VectorXd step_lcp_;
  std::vector<int> use_, held_;
  Eigen::VectorXd F_, R_;  ///< the smooth part and the residual at z_
  bool fresh_ = false;           ///< jac_ was differentiated at the present z
  bool columns_behind_ = false;  ///< F changed after the held columns were chosen (it came with them)
  const double way_below_;
  double contraction_ = 1.0;  ///< |R| after the last accepted step over |R| before it
  // The present iteration's linear system and trials.
  bool in_plane_ = false;
  const std::vector<int>* base_ = &kBase;
  std::vector<int> active_, position_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
  double merit_ = 0.0;
  bool differentiate_next_ = false, record_trial_ = false;
  Trial trial_;
};

template <int NC>
ForwardSolver::Attempt ForwardSolver::newtonContactWith(const LoadCase& lc, const ContactSet& contacts,
                                                        WarmStart& st, PassRecord* record,
                                                        std::vector<double>& gaps, bool refuse_inside,
                                                        bool escape_folds, const SensitivityRequest* request,
                                                        Sensitivity* sensitivity) const {
  return ContactNewton<NC>(*this, lc, contacts, st, record, gaps, refuse_inside, escape_folds, request, sensitivity)
      .run();
}

void ForwardSolver::fillContacts(const ContactSet& contacts, const WarmStart& st, const std::vector<double>& gaps,
                                 Solution& sol) const {
  sol.contact_force = st.contact_forces;
  sol.contact_gap = gaps;
  sol.contacts.assign(contacts.walls().size(), {});
  for (std::size_t w = 0; w < contacts.walls().size(); ++w) {
    sol.contacts[w].id = contacts.walls()[w]->id();
    sol.contacts[w].min_gap = std::numeric_limits<double>::infinity();
  }
  std::vector<double> weight(contacts.walls().size(), 0.0);
  for (std::size_t i = 0; i < contacts.nodes().size(); ++i) {
    const ContactNode& node = contacts.nodes()[i];
    WallContact& c = sol.contacts[node.wall];
    c.min_gap = std::min(c.min_gap, gaps[i]);
    const double lambda = st.contact_forces[i];
    if (lambda <= 1e-9 * force_scale_) continue;  // complementarity leaves only rounding on open nodes
    Vec3 p = Vec3::Zero();
    for (const RodNode& rn : sol.nodes)
      if (std::abs(rn.s - node.s) < 1e-12) p = rn.position;
    c.force += lambda * contacts.walls()[node.wall]->query(p).normal;
    weight[node.wall] += lambda;
    c.location += lambda * node.s;
    c.extent_min = c.active_nodes == 0 ? node.s : std::min(c.extent_min, node.s);
    c.extent_max = c.active_nodes == 0 ? node.s : std::max(c.extent_max, node.s);
    ++c.active_nodes;
  }
  for (std::size_t w = 0; w < sol.contacts.size(); ++w) {
    WallContact& c = sol.contacts[w];
    c.magnitude = c.force.norm();
    if (weight[w] > 0.0) c.location /= weight[w];
  }
}


}  // namespace contactrod
