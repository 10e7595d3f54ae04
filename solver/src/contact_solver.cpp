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
template <int NC>
ForwardSolver::Attempt ForwardSolver::newtonContactWith(const LoadCase& lc, const ContactSet& contacts,
                                                        WarmStart& st, PassRecord* record,
                                                        std::vector<double>& gaps, bool refuse_inside,
                                                        bool escape_folds, const SensitivityRequest* request,
                                                        Sensitivity* sensitivity) const {
  const int n = static_cast<int>(contacts.nodes().size()), m = 6 + n;
  const double L = robot_.length();
  Attempt a;

  Eigen::VectorXd z(m);
  z << st.E0 / force_scale_, st.M0 / moment_scale_, Eigen::Map<const Eigen::VectorXd>(st.contact_forces.data(), n) /
                                                         force_scale_;
  CableDirections dirs = st.directions;
  ContactJacobian& jac = st.contact_jacobian;
  if (jac.G.rows() != m) jac.clear();
  // The candidate nodes that are breakpoints: the loaded ones and those with a Jacobian column.
  std::vector<char> breakpoint = loadedNodes(z, n);
  for (int c : jac.columns)
    if (c >= 6) breakpoint[c - 6] = 1;
  ShootingGrid grid = contactGrid(lc, contacts, breakpoint);
  bool polished = false;  // the grid was reduced to the loaded nodes once
  int relaxed_left = 1;   // Josephy steps that may raise the merit (below)

  // The record (the shape of the solution) lags behind F when F came from a differentiated pass (below),
  // or from a value pass that did not record: a solve that may end to first order records no shape on
  // the way (`running`), and only the last pass does when it does not end so; the others record in the
  // passes predicted to end the solve (kRecordWithin).
  bool record_behind = false;
  const bool first_order = request && request->first_order_end;
  PassRecord* const running = first_order ? nullptr : record;
  bool try_planar = true;  // valuePass: planar passes until one leaves the plane
  std::vector<double> forces(n);
  // Value pass: the smooth part F and the gaps at z; false when the pass itself fails.
  auto evaluate = [&](const Eigen::VectorXd& zz, Eigen::VectorXd& F, std::vector<double>& g, CableDirections& d,
                      PassRecord* rec) -> bool {
    const Vec3 E0 = zz.head<3>() * force_scale_, M0 = zz.segment<3>(3) * moment_scale_;
    Vec3 EL, ML;
    for (int i = 0; i < n; ++i) forces[i] = zz[6 + i] * force_scale_;
    const PassOutput pass = valuePass<NC>(lc, grid, d, E0, M0, EL, ML, rec, try_planar, &contacts, forces.data(), &g);
    if (!pass.ok) {
      a.status = pass.failure;
      a.message = pass.message;
      return false;
    }
    d = pass.directions;
    a.piece_residual = pass.piece_residual;
    record_behind = rec == nullptr;
    F.resize(m);
    for (int i = 0; i < 3; ++i) {
      F[i] = (EL[i] - lc.tip_force[i]) / force_scale_;
      F[3 + i] = (ML[i] - lc.tip_moment[i]) / moment_scale_;
    }
    for (int i = 0; i < n; ++i) F[6 + i] = g[i] / L;
    return F.allFinite();
  };
  // The sensitivity on the way (SensitivityRequest). A differentiated pass over the base unknowns, the
  // breakpoint nodes and the parameters replaces the value pass of a predicted start, or of the iterate
  // after a step that is predicted (by the contraction of the step before) to land below the way's bound
  // (kDifferentiateBelow, or kFirstOrderWayBelow for a first-order end). Its values are those of the value
  // pass; its z columns are the exact Jacobian there, so that the Newton step from it converges at once;
  // its rows give the sensitivity of the solution when the solution is on the same grid
  // (sensitivityFromRows), differing from the derivatives at the solution by O(|R|). Otherwise the caller
  // differentiates the solution.
  struct OnTheWay {
    Eigen::MatrixXd rows;
    std::vector<Eigen::MatrixXd> direction_rows;  // the pieces' directions, the same columns
    std::vector<int> columns;  // the z columns, then the parameters
    int z_columns = 0;
    std::vector<char> breakpoint;  // the grid's
    Vec3 tip = Vec3::Zero();       // the tip position at the differentiated iterate
    bool valid = false;            // the rows may stand for the solution's (adoptPending)
    bool here = false;             // differentiated at the present iterate z
  } way, pending;
  auto differentiated = [&](const Eigen::VectorXd& zz, Eigen::VectorXd& FF, std::vector<double>& g,
                            CableDirections& d) -> bool {
    const bool in_plane = NC == 1 && try_planar && planarColumns(lc, zz, {}, request->seeds);
    std::vector<int> cols = in_plane ? inPlaneBase() : kBase;
    for (int i = 0; i < n; ++i)
      if (breakpoint[i]) cols.push_back(6 + i);
    const int zc = static_cast<int>(cols.size());
    for (int p = 0; p < request->parameters; ++p) cols.push_back(m + p);
    PassValues values;
    bool planar_passes = false;
    Attempt failed;
    Eigen::MatrixXd rows;
    std::vector<Eigen::MatrixXd> direction_rows;
    if (!differentiate<NC>(lc, grid, contacts, d, zz, cols, request->seeds, rows, failed, &values, &planar_passes,
                           &direction_rows) ||
        (in_plane && !planar_passes))
      return false;  // the caller takes a value pass
    FF = std::move(values.F);
    g = std::move(values.gaps);
    d = std::move(values.directions);
    a.piece_residual = values.piece_residual;
    pending = {std::move(rows), std::move(direction_rows), std::move(cols), zc, breakpoint, values.tip, false};
    return FF.allFinite();
  };
  auto residual = [&](const Eigen::VectorXd& zz, const Eigen::VectorXd& F) {
    Eigen::VectorXd R = F;
    for (int i = 0; i < n; ++i) R[6 + i] = fischerBurmeister(zz[6 + i], F[6 + i]).phi;
    return R;
  };

  // The Josephy-Newton step over the base unknowns `base` and the held node columns: false when a base
  // column is not held, no node column is, or the pivoting gives up.
  Eigen::VectorXd step_lcp;
  std::vector<int> use, held(m, -1);
  auto josephyStep = [&](const Eigen::VectorXd& zz, const Eigen::VectorXd& FF, const ContactJacobian& J,
                         const std::vector<int>& base, Eigen::VectorXd& step) {
    std::fill(held.begin(), held.end(), -1);
    for (std::size_t c = 0; c < J.columns.size(); ++c) held[J.columns[c]] = static_cast<int>(c);
    use = base;
    for (int c : J.columns)
      if (c >= 6) use.push_back(c);
    const int k = static_cast<int>(use.size()), nb = static_cast<int>(base.size());
    if (k <= nb || std::any_of(base.begin(), base.end(), [&](int c) { return held[c] < 0; })) return false;
    Eigen::MatrixXd M(k, k);
    Eigen::VectorXd q(k), lambda(k - nb);
    for (int r = 0; r < k; ++r) {
      for (int c = 0; c < k; ++c) M(r, c) = J.G(use[r], held[use[c]]);
      q[r] = FF[use[r]];
      if (r >= nb) lambda[r - nb] = zz[use[r]];
    }
    const MixedComplementarityStep lcp = solveMixedComplementarity(M, q, lambda, nb);
    if (!lcp.solved) return false;
    step = Eigen::VectorXd::Zero(m);
    for (int c = 0; c < k; ++c) step[use[c]] = lcp.x[c];
    return true;
  };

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
  Eigen::VectorXd F;  // the smooth part at the present iterate z
  // The step dz keeps the grid: the nodes it loads are exactly the breakpoints.
  auto loadsTheBreakpoints = [&](const Eigen::VectorXd& dz) {
    for (int i = 0; i < n; ++i)
      if ((z[6 + i] + dz[6 + i] > 0.0) != (breakpoint[i] != 0)) return false;
    return true;
  };
  auto firstOrderEnd = [&](const Eigen::VectorXd& dz) {
    if (!first_order || !way.valid || !way.here || way.breakpoint != breakpoint || !loadsTheBreakpoints(dz))
      return false;
    const Eigen::VectorXd end = z + dz;
    Eigen::VectorXd dzc(way.z_columns);
    for (int c = 0; c < way.z_columns; ++c) dzc[c] = dz[way.columns[c]];
    const Eigen::VectorXd moved = way.rows.leftCols(way.z_columns) * dzc;  // of F, the tip, its tangent
    for (int i = 0; i < n; ++i)  // no force below zero, and the open nodes stay open
      if (end[6 + i] < 0.0 || (!(end[6 + i] > 0.0) && !(F[6 + i] + moved[6 + i] > 0.0))) return false;
    if (way.direction_rows.size() != dirs.size()) return false;
    for (std::size_t c = 0; c < dirs.size(); ++c)
      if (way.direction_rows[c].rows() != static_cast<Eigen::Index>(3 * dirs[c].size())) return false;
    for (std::size_t c = 0; c < dirs.size(); ++c) {
      const Eigen::VectorXd turned = way.direction_rows[c].leftCols(way.z_columns) * dzc;
      for (std::size_t g = 0; g < dirs[c].size(); ++g) dirs[c][g] += turned.segment<3>(static_cast<Eigen::Index>(3 * g));
    }
    for (int i = 0; i < n; ++i) gaps[i] += L * moved[6 + i];
    st.E0 = end.head<3>() * force_scale_;
    st.M0 = end.segment<3>(3) * moment_scale_;
    st.contact_forces.resize(n);
    for (int i = 0; i < n; ++i) st.contact_forces[i] = end[6 + i] * force_scale_;
    st.directions = dirs;
    *sensitivity = sensitivityFromRows(way.rows, way.columns, end, request->parameters, &way.direction_rows);
    a.first_order_tip = way.tip + moved.segment<3>(m);
    a.converged = true;
    a.status = SolveStatus::Converged;
    return true;
  };

  bool fresh = false;           // jac was differentiated at the present z
  bool columns_behind = false;  // F changed after the held columns were chosen (it came with them)
  // The differentiated pass at the present iterate, whose residual is `residual_norm`: its Jacobian becomes
  // the solve's, and its rows the way's when the iterate lies within the way's bound of the solution
  // (a predicted start may not: a long step of the estimate's trust region).
  const double way_below = first_order ? kFirstOrderWayBelow : kDifferentiateBelow;
  auto adoptPending = [&](double residual_norm) {
    way = std::move(pending);
    way.valid = residual_norm < way_below;
    way.here = true;
    jac.columns.assign(way.columns.begin(), way.columns.begin() + way.z_columns);
    jac.G = way.rows.topRows(m).leftCols(way.z_columns);
    fresh = true;
    columns_behind = true;  // a closed node off the breakpoints has no column yet: differentiated next
    record_behind = true;
  };
  const bool start_differentiated = request && request->predicted_start && differentiated(z, F, gaps, dirs);
  if (!start_differentiated && !evaluate(z, F, gaps, dirs, running)) return a;

  // A start without contact forces whose centreline lies inside a wall (a contact-free shape that has
  // swung through a corner's solid, or deep past a wall) is far from any contact equilibrium, and inside
  // a solid the walls push its nodes out of the nearest face, which need not agree: the solve from it
  // stalls (case 1's truth in the accuracy benchmark: 20 iterations with 43 Jacobian columns). The caller
  // then approaches the walls from their free side by load continuation.
  if (refuse_inside && std::all_of(z.data() + 6, z.data() + m, [](double x) { return x == 0.0; }))
    for (int i = 0; i < n; ++i)
      if (gaps[i] < -contacts.nodes()[i].rod_radius) {
        a.status = SolveStatus::NotConverged;
        a.message = "the start lies inside a wall";
        return a;
      }
  Eigen::VectorXd R = residual(z, F);
  if (start_differentiated) adoptPending(R.lpNorm<Eigen::Infinity>());
  double contraction = 1.0;  // |R| after the last accepted step over |R| before it
  // After the breakpoints changed: the grid anew, and (when asked) F and R at z on it.
  auto regrid = [&](bool reevaluate, PassRecord* rec) {
    grid = contactGrid(lc, contacts, breakpoint);
    if (!reevaluate) return true;
    if (!evaluate(z, F, gaps, dirs, rec)) return false;
    R = residual(z, F);
    return true;
  };
  std::vector<int> active, position(m, -1);
  for (int it = 0; it <= options_.max_iterations; ++it) {
    a.iterations = it;
    a.residual = R.lpNorm<Eigen::Infinity>();
    if (a.residual < options_.tolerance && record_behind) {  // the solution's shape, on its grid
      if (firstOrderEnd(Eigen::VectorXd::Zero(m))) return a;  // converged already, and no shape wanted
      if (!evaluate(z, F, gaps, dirs, record)) return a;
      R = residual(z, F);
      --it;
      continue;
    }
    if (a.residual < options_.tolerance && !polished) {
      // The solution is defined on the grid of its loaded nodes: drop the other breakpoints (and their
      // columns) and go on from there; the change of F is of the order of the discretisation error.
      polished = true;
      std::vector<char> loaded = loadedNodes(z, n);
      if (loaded != breakpoint) {
        breakpoint = std::move(loaded);
        keepColumns(jac, breakpoint);
        if (!regrid(true, record)) return a;  // the solution's grid: this pass is likely the last
        fresh = false;
        --it;
        continue;
      }
    }
    if (a.residual < options_.tolerance) {
      a.converged = true;
      a.status = SolveStatus::Converged;
      st.E0 = z.head<3>() * force_scale_;
      st.M0 = z.segment<3>(3) * moment_scale_;
      st.contact_forces.resize(n);
      for (int i = 0; i < n; ++i) st.contact_forces[i] = z[6 + i] * force_scale_;
      st.directions = dirs;
      // On the same grid every loaded node has a column of the way's rows: loaded nodes are breakpoints,
      // and the way differentiated every breakpoint.
      if (request && way.valid && way.breakpoint == breakpoint)
        *sensitivity = sensitivityFromRows(way.rows, way.columns, z, request->parameters, &way.direction_rows);
      return a;
    }
    // The unknowns of the linear system: base and the loaded or closed nodes. Of the base, a planar state
    // (differentiation.cpp, planarColumns) has only the in-plane unknowns: the out-of-plane equations are
    // satisfied and decoupled from the in-plane ones, so their Newton step is zero, and the Jacobian
    // passes are planar too.
    const bool in_plane = NC == 1 && try_planar && planarColumns(lc, z, {}, nullptr);
    const std::vector<int>& base = in_plane ? inPlaneBase() : kBase;
    active = base;
    for (int i = 0; i < n; ++i)
      if (z[6 + i] != 0.0 || !(F[6 + i] > 0.0)) active.push_back(6 + i);
    std::fill(position.begin(), position.end(), -1);
    for (std::size_t k = 0; k < jac.columns.size(); ++k) position[jac.columns[k]] = static_cast<int>(k);
    const bool covered = std::all_of(active.begin(), active.end(), [&](int c) { return position[c] >= 0; });
    if (!covered && (!fresh || columns_behind)) {
      // Differentiate the active columns, and keep the ones held so far (they may be needed again).
      std::vector<int> cols = active;
      for (int c : jac.columns)
        if (!in_plane || c >= 6 || std::find(base.begin(), base.end(), c) != base.end()) cols.push_back(c);
      std::sort(cols.begin(), cols.end());
      cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
      // A column's node must be a breakpoint (a force acts there): refine the grid first. F at z on the
      // new grid comes with the Jacobian: a differentiated pass computes the values of a value pass too
      // (which saves that pass), and the iterate is looked at again with it.
      bool refined = false;
      for (int c : cols)
        if (c >= 6 && !breakpoint[c - 6]) {
          breakpoint[c - 6] = 1;
          refined = true;
        }
      if (refined && !regrid(false, running)) return a;
      jac.columns = cols;
      PassValues values;
      bool planar_passes = false;
      if (!contactJacobian<NC>(lc, grid, contacts, dirs, z, jac, a, refined ? &values : nullptr, &planar_passes))
        return a;
      if (refined) {
        F = std::move(values.F);
        gaps = std::move(values.gaps);
        dirs = std::move(values.directions);
        a.piece_residual = values.piece_residual;
        R = residual(z, F);
        record_behind = true;
      }
      columns_behind = refined;
      fresh = true;
      if (in_plane && !planar_passes) {  // off the plane after all: differentiate every base column next
        try_planar = false;
        fresh = false;
      }
      --it;  // the same iterate, with its Jacobian now
      continue;
    }
    const int k = static_cast<int>(active.size());
    // Reduced generalised Jacobian: rows of the tip balance and the active nodes, chain rule through phi.
    Eigen::MatrixXd A(k, k);
    Eigen::VectorXd b(k);
    for (int r = 0; r < k; ++r) {
      const int row = active[r];
      b[r] = -R[row];
      double d_a = 0.0, d_b = 1.0;
      if (row >= 6) {
        const FischerBurmeister fb = fischerBurmeister(z[row], F[row]);
        d_a = fb.d_a;
        d_b = fb.d_b;
      }
      for (int c = 0; c < k; ++c) A(r, c) = d_b * jac.G(row, position[active[c]]);
      if (row >= 6) A(r, r) += d_a;
    }
    // Backtracking on the merit 1/2 |R|^2 along a direction of the active unknowns.
    const double merit = 0.5 * R.squaredNorm();
    Eigen::VectorXd Ft, Rt, trial;
    std::vector<double> gt;
    CableDirections dt;
    // The full step's iterate is differentiated once (the sensitivity on the way) when it is predicted
    // below the way's bound, and the present Jacobian is not exact (after an exact one the step converges).
    bool differentiate_next = request && !way.valid && !fresh && contraction * a.residual < way_below;
    bool trial_differentiated = false;
    const double landing = fresh ? kNewtonConstant * a.residual * a.residual : contraction * a.residual;
    const bool record_trial = landing < kRecordWithin * options_.tolerance;
    auto searchAlong = [&](const Eigen::VectorXd& step, int tries, double allowance = 1.0) {
      if (!step.allFinite()) return false;
      double alpha = 1.0;
      for (int ls = 0; ls < tries; ++ls, alpha *= 0.5) {
        trial = z + alpha * step;
        dt = dirs;
        trial_differentiated = differentiate_next && differentiated(trial, Ft, gt, dt);
        differentiate_next = false;
        if (!trial_differentiated && !evaluate(trial, Ft, gt, dt, record_trial ? running : nullptr)) continue;
        Rt = residual(trial, Ft);
        if (0.5 * Rt.squaredNorm() <= (1.0 - 1e-4 * alpha) * merit * allowance) return true;
      }
      return false;
    };
    auto search = [&](const Eigen::VectorXd& dz, int tries) {
      Eigen::VectorXd step = Eigen::VectorXd::Zero(m);
      for (int c = 0; c < k; ++c) step[active[c]] = dz[c];
      return searchAlong(step, tries);
    };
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
    const bool relaxed = relaxed_left > 0 && fresh;
    const bool josephy = josephyStep(z, F, jac, base, step_lcp);
    if (josephy && firstOrderEnd(step_lcp)) return a;
    // After an exact Jacobian, a first-order end's Josephy step from below kFreshReach lands within its way
    // (above): its iterate is differentiated, when the step keeps the grid (loads exactly the breakpoints),
    // so that the end follows from there.
    if (josephy && first_order && fresh && !way.valid && a.residual < kFreshReach)
      differentiate_next = loadsTheBreakpoints(step_lcp);
    bool accepted = josephy && searchAlong(step_lcp, 1, relaxed ? kRelaxedMerit : 1.0);
    if (accepted && 0.5 * Rt.squaredNorm() > merit) --relaxed_left;
    // The Newton direction is a descent direction of the merit. With a reused Jacobian only the full step
    // is tried: if it fails, the Jacobian is differentiated anew at the same iterate.
    if (!accepted) accepted = search(A.fullPivLu().solve(b), fresh ? 20 : 1);
    if (!accepted && !fresh) {
      jac.clear();
      --it;
      continue;
    }
    // Near a kink of phi (a node with lambda ~ 0 and g ~ 0) the linearisation can be poor: Levenberg-
    // Marquardt steps, (A^T A + nu D) dz = A^T b, are descent directions for any nu > 0.
    if (!accepted) {
      const Eigen::MatrixXd AtA = A.transpose() * A;
      const Eigen::VectorXd Atb = A.transpose() * b;
      const Eigen::VectorXd D = AtA.diagonal().cwiseMax(1e-12);
      for (double nu = 1e-4; nu <= 1e4 && !accepted; nu *= 10.0) {
        Eigen::MatrixXd M = AtA;
        M.diagonal() += nu * D;
        accepted = search(M.ldlt().solve(Atb), 4);
      }
    }
    FoldEscape fold = FoldEscape::NotAFold;
    if (!accepted && escape_folds) {
      Attempt escaped;
      fold = escapeFold<NC>(lc, contacts, st, record, gaps, A, active, z, dirs, escaped);
      escaped.iterations += a.iterations;
      if (fold == FoldEscape::Escaped) return escaped;
      a.iterations = escaped.iterations;
    }
    if (!accepted) {
      a.status = SolveStatus::NotConverged;
      a.message = "the contact solve stalled (line search failed at residual " + std::to_string(a.residual) + ")";
      if (fold == FoldEscape::Failed) a.message += " at a fold of the equilibrium path; restarts past it did not converge";
      // Leave the record consistent with the last accepted iterate.
      evaluate(z, F, gaps, dirs, record);
      return a;
    }
    // Good Broyden on the held columns: G += (dF - G dz) dz^T / |dz|^2 (dz is zero outside them).
    Eigen::VectorXd dzc(jac.columns.size());
    for (std::size_t c = 0; c < jac.columns.size(); ++c) dzc[c] = trial[jac.columns[c]] - z[jac.columns[c]];
    const double dz2 = dzc.squaredNorm();
    if (dz2 > 0.0 && !trial_differentiated) jac.G.noalias() += ((Ft - F) - jac.G * dzc) * (dzc.transpose() / dz2);
    // A reused Jacobian that no longer contracts well is refreshed at the next iterate: in vsnc_wall's
    // navigation step one step from an exact one contracted the residual by 0.05, where a reused one's
    // Broyden steps had contracted it by 0.04 to 0.43 over eight passes. Refreshing below 0.1 instead of
    // 0.5 saves passes: case 1's warm last step 5.91 -> 5.14 M instructions, case 2's cold one 68.7 ->
    // 36.6 M (session 16; 0.15 and 0.2 gained nothing in session 17).
    constexpr double kSlowContraction = 0.1;
    const bool slow = !trial_differentiated && Rt.lpNorm<Eigen::Infinity>() > kSlowContraction * a.residual;
    contraction = Rt.lpNorm<Eigen::Infinity>() / a.residual;
    z = trial;
    F = Ft;
    R = Rt;
    way.here = false;
    // A node the step has opened keeps a rounding-level force (|lambda| << F_s): it is set to exactly 0, so
    // that it leaves the linear system (phi(0, g) = 0 for g > 0).
    for (int i = 0; i < n; ++i)
      if (z[6 + i] != 0.0 && std::abs(z[6 + i]) < 1e-13 && F[6 + i] > 0.0) {
        z[6 + i] = 0.0;
        R[6 + i] = 0.0;
      }
    gaps = gt;
    dirs = dt;
    fresh = false;
    columns_behind = false;
    if (slow) jac.clear();
    if (trial_differentiated) adoptPending(R.lpNorm<Eigen::Infinity>());
    // Near the solution, a breakpoint node that the step has opened leaves the grid (with its column), so
    // that the iteration ends on the grid of its loaded nodes. Farther out nodes open and close as the
    // contact moves, and keep their columns as before. F is evaluated anew on the new grid only close to
    // convergence; farther out the change (of the order of the discretisation error) does not matter to
    // the next step's line search.
    if (R.lpNorm<Eigen::Infinity>() < kPruneBelow) {
      bool pruned = false;
      for (int i = 0; i < n; ++i)
        if (breakpoint[i] && z[6 + i] == 0.0 && F[6 + i] > 0.0) {
          breakpoint[i] = 0;
          pruned = true;
        }
      if (pruned) {
        keepColumns(jac, breakpoint);
        if (!regrid(R.lpNorm<Eigen::Infinity>() < kReevaluateBelow, running)) return a;
      }
    }
  }
  a.status = SolveStatus::NotConverged;
  a.message = "no convergence of the contact solve in " + std::to_string(options_.max_iterations) + " iterations";
  return a;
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
