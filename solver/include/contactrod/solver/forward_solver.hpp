#pragma once
// Forward problem (MODEL.md §7): the equilibrium of the rod for one load case, in free space or against
// wall constraints (MODEL.md §6, contact_solver.cpp), by shooting (shooting.hpp) with a Newton iteration
// on the six base unknowns (and the contact forces), automatic derivatives (ceres::Jet), residuals
// scaled by EI/L^2 (forces) and EI/L (moments), warm starts along a sequence and load continuation from
// a straight start when the direct iteration fails.
#include <optional>

#include "contactrod/model/robot.hpp"
#include "contactrod/solver/load_case.hpp"
#include "contactrod/solver/shooting.hpp"
#include "contactrod/solver/solution.hpp"

namespace contactrod {

struct ForwardOptions {
  double max_step = 0.0;             ///< integration step of the softest portion, m; 0 = L/48
  double tolerance = 1e-11;          ///< max-norm of the scaled tip residual
  /// Local chord mismatch of a cable piece accepted with a first-order correction, which leaves
  /// O(mismatch^2) = O(1e-10) rad in its direction (docs/model.md §5: tip changes below 1e-12 m).
  double piece_tolerance = 1e-5;
  int max_iterations = 40;           ///< per Newton solve (per continuation stage)
  double max_scaled_step = 2.0;      ///< trust bound on a Newton step in scaled units
  int max_continuation_stages = 64;
};

/// Jacobian of the smooth part of the contact residual, F = (scaled tip balance, g/L), with respect to the
/// scaled unknowns z = (E0/F_s, M0/M_s, lambda/F_s), for the columns it holds (the base unknowns and the
/// nodes that were loaded or closed). A sequence reuses it, with Broyden updates, instead of differentiating
/// the shooting pass anew at every Newton iteration (contact_solver.cpp).
struct ContactJacobian {
  std::vector<int> columns;  ///< indices into z, increasing
  Eigen::MatrixXd G;         ///< (6 + nodes) x columns.size()
  void clear() {
    columns.clear();
    G.resize(0, 0);
  }
};

/// The base unknowns, cable-piece directions and contact forces a solve starts from; a converged solve
/// leaves its own.
struct WarmStart {
  Vec3 E0 = Vec3::Zero(), M0 = Vec3::Zero();
  CableDirections directions;
  PieceTensions piece_tensions;        ///< of the directions' pieces (empty: none known)
  std::vector<double> contact_forces;  ///< lambda per candidate node, N (empty: start without contact)
  ContactJacobian contact_jacobian;    ///< for the same candidate nodes as contact_forces
  bool valid = false;
};

/// How a converged solution moves with uncertain model quantities theta (MODEL.md §8), from the implicit-
/// function theorem on its equilibrium: the tip balance and, at every loaded node, the contact g = 0
/// (complementarity is exact, so an unloaded node keeps lambda = 0 and a loaded one stays closed under a
/// small change; a node at lambda = g = 0 is counted as open). One-sided derivatives at such kinks.
struct Sensitivity {
  bool ok = false;
  std::string message;
  Eigen::MatrixXd tip_position;   ///< 3 x P: d p(L) / d theta_k
  Eigen::MatrixXd tip_axis;       ///< 3 x P: d t(L) / d theta_k, t = R(L) e_z the tip's tangent
  Eigen::MatrixXd contact_force;  ///< nodes x P: d lambda_i / d theta_k, N per unit of theta_k
  Eigen::MatrixXd base;           ///< 6 x P: d(E0, M0) / d theta_k (N, N m), the base unknowns of the solve
  /// Per cable, 3 rows per entry of the solution's CableDirections (body-frame piece directions) x P, so
  /// that a predicted start has its pieces' directions too (TipMeasurementCost::predict); empty if unknown.
  std::vector<Eigen::MatrixXd> directions;
};

/// The change S v of the cable pieces' `directions` for a change v of theta (Sensitivity::directions): per
/// cable, 3 entries per direction; empty for a cable (or all) whose rows do not match `directions`.
std::vector<Eigen::VectorXd> directionChange(const Sensitivity& s, const Eigen::VectorXd& v,
                                             const CableDirections& directions);

/// A solve that will be differentiated (an estimate's trial, MODEL.md §8): the quantities to differentiate
/// with respect to. The contact solve then differentiates its last iterate before convergence instead of
/// only evaluating it (contact_solver.cpp, "the sensitivity on the way"), which also makes its last Newton
/// step exact.
struct SensitivityRequest {
  const ParameterSeeds* seeds = nullptr;
  int parameters = 0;
  /// The start is the first-order prediction of this solution (TipMeasurementCost::predict): differentiate
  /// it at once.
  bool predicted_start = false;
  /// The solve may end at the Newton step from a differentiated iterate close to the solution, without
  /// evaluating it (Solution::first_order, contact_solver.cpp "a first-order end"): its state lies within
  /// C |R|^2 of the solution (2e-10 scaled at most, measured), but it has no shape, and its value passes
  /// record none either. For a solve whose shape nobody looks at: the model at an estimate's initial guess,
  /// of which Ceres needs the tip and its derivatives only.
  bool first_order_end = false;
  /// A warm contact solve that fails falls back to load continuation from the unloaded straight rod
  /// (AfterWarmSolve). An estimate's trial solve asks for None: it continues in the parameters first, and
  /// if that fails asks for the load continuation Only, without the warm solve that failed already
  /// (TipMeasurementCost::continueTo).
  enum class LoadContinuation { AfterWarmSolve, None, Only };
  LoadContinuation load_continuation = LoadContinuation::AfterWarmSolve;
  /// When > 0, the iteration budget of the contact solve this request starts (the warm one), in place of
  /// ForwardOptions::max_iterations, and no restarts past a fold: for a trial that has a better way on when it
  /// fails, an estimate's trial solve from the last equilibrium, which then continues in the parameters
  /// (TipMeasurementCost::continueTo). A warm Newton solve that converges does so within a few iterations;
  /// one that has not after the budget is stagnating outside its basin, at several milliseconds an iteration
  /// (docs/estimation.md, Speed). It acts only on a solve given a Sensitivity to fill, as the contact solve
  /// drops a request without one (ForwardSolver::newtonContact).
  int warm_iterations = 0;
};

class ForwardSolver {
 public:
  explicit ForwardSolver(const Robot& robot, ForwardOptions options = {});

  /// Solve one load case. With a valid warm start it starts there, else from the straight rod; on success
  /// the warm start is replaced by this solution.
  Solution solve(const LoadCase& loads, WarmStart& warm) const { return solve(loads, warm, nullptr); }
  /// With contacts (MODEL.md §6): exact complementarity at the candidate nodes of `contacts`, by a
  /// semismooth Newton method on the Fischer-Burmeister function. A cold solve first finds the
  /// contact-free shape and starts the contact solve from it (the paper's procedure).
  Solution solve(const LoadCase& loads, WarmStart& warm, const ContactSet* contacts) const {
    return solve(loads, warm, contacts, nullptr, nullptr);
  }
  /// The same solve, with the sensitivity of its solution to `request`'s quantities in `sensitivity` when
  /// the contact solve differentiated it on the way (at an iterate within 1e-6, scaled, of the solution,
  /// with the loaded nodes and the grid of the solution); else `sensitivity->ok` is false.
  Solution solve(const LoadCase& loads, WarmStart& warm, const ContactSet* contacts,
                 const SensitivityRequest* request, Sensitivity* sensitivity) const;
  Solution solve(const LoadCase& loads) const {
    WarmStart cold;
    return solve(loads, cold);
  }

  /// Derivatives of the solution `solved` (the warm start a converged solve of `loads` left) with respect
  /// to `parameters` quantities seeded by `seeds` (slot k = theta_k). Costs (6 + loaded nodes + P) / 8
  /// differentiated passes.
  Sensitivity sensitivity(const LoadCase& loads, const WarmStart& solved, const ContactSet* contacts,
                          const ParameterSeeds& seeds, int parameters) const;

  const Robot& robot() const { return robot_; }
  double forceScale() const { return force_scale_; }
  double momentScale() const { return moment_scale_; }

 private:
  struct Attempt {
    bool converged = false;
    SolveStatus status = SolveStatus::NotConverged;
    std::string message;
    int iterations = 0;
    double residual = 0.0, piece_residual = 0.0;
    std::optional<Vec3> first_order_tip;  ///< a first-order end (SensitivityRequest): the tip it predicts
    /// A contact solve started without contact forces: how deep its start's centreline lies past a wall
    /// (m, > 0 only inside one: a gap below minus the rod's radius) and the candidate node deepest there.
    double start_depth = 0.0;
    int start_node = -1;
  };
  Attempt newton(const LoadCase& loads, const ShootingGrid& grid, WarmStart& state, PassRecord* record) const;
  template <int NC>
  Attempt newtonWith(const LoadCase& loads, const ShootingGrid& grid, WarmStart& state, PassRecord* record) const;
  template <int NC>
  std::optional<Eigen::Matrix<double, 6, 6>> jacobian(const LoadCase& loads, const ShootingGrid& grid,
                                                      const WarmStart& state,
                                                      const Eigen::Matrix<double, 6, 1>& y) const;
  int jetCables() const;
  /// The robot is mirror-symmetric about its body x-z plane (every cable offset and section centroid in
  /// it, no rest curvature out of it): a planar value pass may then solve it (shooting_pass.hpp, P = 1).
  bool mirrorSymmetric() const;
  /// ... and so are the loads and the base unknowns (E0, M0) of a pass: forces in the base's x-z plane,
  /// moments along its normal, which keeps the whole shape in the plane.
  bool planar(const LoadCase& loads, const Vec3& E0, const Vec3& M0) const;
  /// A value pass (Jets of the local cable-piece slots only) at (E0, M0), with the contact forces `forces`
  /// (N) at the nodes of `contacts` when given, their gaps into `gaps`. Planar (one local slot per piece)
  /// while `try_planar` and planar() hold; a planar pass whose pieces leave the plane is repeated with the
  /// general pass and clears `try_planar` (for the rest of a solve). Without contacts, `warm_tensions`, the
  /// tensions of the pieces of `directions`, sharpen the pass's guesses where cables alone load the rod
  /// (the contact solve's passes start from the directions of the pass before, already close). Returns the
  /// tip values E(L), M(L). `far_gaps`: what `gaps` holds of far open nodes (FarGaps, shooting.hpp).
  template <int NC>
  PassOutput valuePass(const LoadCase& loads, const ShootingGrid& grid, const CableDirections& directions,
                       const Vec3& E0, const Vec3& M0, Vec3& E_tip, Vec3& M_tip, PassRecord* record,
                       bool& try_planar, const ContactSet* contacts = nullptr, const double* forces = nullptr,
                       std::vector<double>* gaps = nullptr, const PieceTensions* warm_tensions = nullptr,
                       FarGaps far_gaps = FarGaps::Exact) const;
  /// Flags of the candidate nodes with a force in z = (E0/F_s, M0/M_s, lambda/F_s).
  static std::vector<char> loadedNodes(const Eigen::VectorXd& z, int nodes);
  /// The grid of a contact solve whose flagged nodes are breakpoints (contact_solver.cpp, "dense gaps");
  /// without candidate nodes, the contact-free grid.
  ShootingGrid contactGrid(const LoadCase& loads, const ContactSet& contacts,
                           const std::vector<char>& breakpoints) const;
  /// The contact solve on its own grids (contact_solver.cpp). With `refuse_inside`, a start without contact
  /// forces whose centreline lies inside a wall is refused at once (status NotConverged). With
  /// `escape_folds`, a stall at a fold of the equilibrium path restarts past the fold (escapeFold).
  /// With a `request`, the sensitivity on the way into `sensitivity` (see solve()).
  Attempt newtonContact(const LoadCase& loads, const ContactSet& contacts, WarmStart& state, PassRecord* record,
                        std::vector<double>& gaps, bool refuse_inside = false, bool escape_folds = false,
                        const SensitivityRequest* request = nullptr, Sensitivity* sensitivity = nullptr) const;
  /// The values a differentiated pass computes besides its derivatives: those a value pass at z gives.
  struct PassValues {
    Eigen::VectorXd F;  ///< (scaled tip balance, g_i / L)
    std::vector<double> gaps;
    CableDirections directions;
    double piece_residual = 0.0;
    Vec3 tip = Vec3::Zero();  ///< the tip position, m
  };
  /// Rows (scaled tip balance 6, gap_i / L per candidate node, tip position 3 in m, tip tangent 3) differentiated with
  /// respect to `columns`: indices < 6 + nodes are the scaled unknowns z, the others theta_(index - 6 - nodes).
  /// By planar passes where planarColumns() allows (`planar_passes` tells whether they ran: a state whose
  /// contact forces leave the plane is found by them and differentiated by the general ones). With
  /// FarGaps::Bounded the rows of far open nodes are zero and their values bounds (FarGaps, shooting.hpp).
  template <int NC>
  bool differentiate(const LoadCase& loads, const ShootingGrid& grid, const ContactSet& contacts,
                     const CableDirections& directions, const Eigen::VectorXd& z, const std::vector<int>& columns,
                     const ParameterSeeds* seeds, Eigen::MatrixXd& rows, Attempt& attempt,
                     PassValues* values = nullptr, bool* planar_passes = nullptr,
                     std::vector<Eigen::MatrixXd>* direction_rows = nullptr,
                     FarGaps far_gaps = FarGaps::Exact) const;
  /// One differentiated pass for columns[c0 .. c0 + K) (fewer at the end), with P local slots per cable
  /// piece (P = 1: planar); `off_plane` tells a planar pass that failed because a piece left the plane.
  template <int NC, int K, int P>
  bool differentiateChunk(const LoadCase& loads, const ShootingGrid& grid, const ContactSet& contacts,
                          const CableDirections& directions, const Eigen::VectorXd& z,
                          const std::vector<int>& columns, int c0, const ParameterSeeds* seeds,
                          Eigen::MatrixXd& rows, Attempt& attempt, PassValues* values, bool& off_plane,
                          std::vector<Eigen::MatrixXd>* direction_rows,
                          std::vector<detail::PassCheckpoint>* take = nullptr,
                          const detail::PassCheckpoint* resume = nullptr, FarGaps far_gaps = FarGaps::Exact) const;
  /// The derivatives of a planar state at z with respect to `columns` may come from a planar pass: the base
  /// plane's normal is the world y axis, no column is an out-of-plane unknown (z_1, z_3, z_5), every seeded
  /// load force is in the plane, and planar() holds (differentiation.cpp).
  bool planarColumns(const LoadCase& loads, const Eigen::VectorXd& z, const std::vector<int>& columns,
                     const ParameterSeeds* seeds) const;
  /// The in-plane base unknowns z_0, z_2, z_4 of a planar state whose plane normal is the world y axis.
  static const std::vector<int>& inPlaneBase();
  /// The implicit-function derivatives from differentiated `rows` at a state z: `columns` are z columns (the
  /// base unknowns of the pass, and nodes) followed by the `parameters` theta columns; the unknowns and
  /// equations are the base columns and those of the nodes loaded in z.
  /// With `direction_rows` (differentiate's, the same columns), the directions' sensitivity as well.
  Sensitivity sensitivityFromRows(const Eigen::MatrixXd& rows, const std::vector<int>& columns,
                                  const Eigen::VectorXd& z, int parameters,
                                  const std::vector<Eigen::MatrixXd>* direction_rows = nullptr) const;
  template <int NC>
  Sensitivity sensitivityWith(const LoadCase& loads, const WarmStart& solved, const ContactSet& contacts,
                              const ParameterSeeds& seeds, int parameters) const;
  template <int NC>
  bool contactJacobian(const LoadCase& loads, const ShootingGrid& grid, const ContactSet& contacts,
                       const CableDirections& directions, const Eigen::VectorXd& z, ContactJacobian& jac,
                       Attempt& attempt, PassValues* values = nullptr, bool* planar_passes = nullptr,
                       FarGaps far_gaps = FarGaps::Exact) const;
  /// One contact solve's semismooth Newton iteration (contact_solver.cpp).
  template <int NC>
  class ContactNewton;
  template <int NC>
  Attempt newtonContactWith(const LoadCase& loads, const ContactSet& contacts, WarmStart& state,
                            PassRecord* record, std::vector<double>& gaps, bool refuse_inside,
                            bool escape_folds, const SensitivityRequest* request, Sensitivity* sensitivity) const;
  enum class FoldEscape { NotAFold, Escaped, Failed };
  /// A contact solve stalled at z with the exact reduced Jacobian A over the unknowns `active`: when A is
  /// nearly singular (a fold), contact solves restarted from z + t v along its null direction v; Escaped
  /// with `out` and `state` of the first that converges, Failed (with the restarts' iterations in `out`).
  template <int NC>
  FoldEscape escapeFold(const LoadCase& loads, const ContactSet& contacts, WarmStart& state, PassRecord* record,
                  std::vector<double>& gaps, const Eigen::MatrixXd& A, const std::vector<int>& active,
                  const Eigen::VectorXd& z, const CableDirections& directions, Attempt& out) const;
  void fillContacts(const ContactSet& contacts, const WarmStart& state, const std::vector<double>& gaps,
                    Solution& sol) const;
  /// Parts of solve(): a base past a wall (the message, or empty), the contact equilibrium from `state`,
  /// and the base reaction of the solution.
  std::string infeasibleBase(const LoadCase& loads, const ContactSet& contacts) const;
  Attempt contactEquilibrium(const LoadCase& loads, const ContactSet& contacts, bool warm_contacts, WarmStart& state,
                             PassRecord& record, std::vector<double>& gaps, Solution& sol,
                             const SensitivityRequest* request, Sensitivity* sensitivity) const;
  static std::string insideStart(const ContactSet& contacts, const Attempt& failed);
  void baseReaction(const LoadCase& loads, const WarmStart& state, Solution& sol) const;
  WarmStart straightStart(const LoadCase& loads) const;
  Attempt freeSpace(const LoadCase& loads, const ShootingGrid& grid, WarmStart& state, PassRecord& record,
                    Solution& sol) const;
  template <class Solve>
  Attempt continueLoads(const LoadCase& loads, WarmStart& state, Solution& sol, Solve solve) const;

  /// The contact-free grid of load cases without point loads (the grid depends on nothing else of a load
  /// case), built once: a warm free-space solve is a single pass, and building its grid cost 4.6 % of it.
  const ShootingGrid& freeGrid(const LoadCase& loads, ShootingGrid& scratch) const;

  const Robot& robot_;
  ForwardOptions options_;
  double force_scale_ = 1.0, moment_scale_ = 1.0;
  ShootingGrid unloaded_grid_;
  bool mirror_symmetric_ = false;
};

}  // namespace contactrod
