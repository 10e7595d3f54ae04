// Differentiated shooting passes (docs/model.md §5, §7): the Jacobian columns of the contact solve and of
// an estimate's sensitivities, from passes whose Jet slots carry d/d(column) beside the local cable-piece
// slots. Automatic derivatives of the same pass as the values, exact to rounding.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <type_traits>

#include "contactrod/solver/forward_solver.hpp"

namespace contactrod {
namespace {

/// The seeds of the parameters this pass differentiates, in their slots of the pass (-1: not this pass).
ParameterSeeds remapSeeds(const ParameterSeeds& seeds, const std::vector<int>& parameter_slot) {
  auto slotOf = [&](int k) { return k >= 0 && k < static_cast<int>(parameter_slot.size()) ? parameter_slot[k] : -1; };
  ParameterSeeds out;
  for (int k : seeds.tension) out.tension.push_back(slotOf(k));
  out.friction = slotOf(seeds.friction);
  out.stiffness_scale = slotOf(seeds.stiffness_scale);
  for (ParameterSeeds::LoadForce lf : seeds.load_force) {
    lf.slot = slotOf(lf.slot);
    if (lf.slot >= 0) out.load_force.push_back(lf);
  }
  for (ParameterSeeds::LoadLocation ll : seeds.load_location) {
    ll.slot = slotOf(ll.slot);
    if (ll.slot >= 0) out.load_location.push_back(ll);
  }
  return out;
}

}  // namespace

// Differentiated passes of kJacobianChunk columns (Jets with that many slots beside the cable-piece slots):
// a column of z seeds its unknown, a parameter column the model quantity (ParameterSeeds, slot remapped).
// Eight, not six: the usual contact Jacobian holds the six base unknowns and one or two loaded or closed
// nodes, which then takes one pass instead of two; a pass with eight slots costs about 1.2 of one with six
// (docs/development-log.md, Part A). For a single-cable robot, 9 to 16 columns (an estimate's sensitivity: base, loaded
// nodes and the uncertain quantities; a contact spread over several nodes) take one pass, which costs
// less than two of eight: of twelve slots for 9 to 12 columns (an estimate's sensitivity with one or two
// loaded nodes and three quantities), of sixteen for 13 to 16 (a Jet operation costs about its slot count;
// the estimation step took 12 % fewer instructions with the pass of twelve, session 10).
constexpr int kJacobianChunk = 8;
constexpr int kMidJacobianChunk = 12;
constexpr int kWideJacobianChunk = 16;
// A planar pass (one local slot per piece, planarColumns) has three base columns fewer: a contact Jacobian
// takes six slots (the three in-plane base unknowns and up to three nodes), an estimate's sensitivity nine
// (and its three quantities).
constexpr int kPlanarJacobianChunk = 6;
constexpr int kPlanarMidJacobianChunk = 9;

// The mirror symmetry of a planar state (ForwardSolver::planar) about the base's x-z plane: a perturbation
// in the plane keeps the shape in it, to first order. The derivatives with respect to in-plane unknowns and
// quantities therefore come from a planar pass (one local slot per cable piece, as a planar value pass),
// and those of the in-plane equations with respect to the out-of-plane unknowns vanish. Here the plane's
// normal must be the world's y axis, so that the in-plane unknowns are z_0, z_2, z_4 (E0_x, E0_z, M0_y)
// and the out-of-plane ones z_1, z_3, z_5, none of which may be a column; every seeded load force must lie
// in the plane. (Contact normals out of the plane show as a piece off the plane: the pass then fails with
// off_plane, and differentiate repeats it with the general pass.)
bool ForwardSolver::planarColumns(const LoadCase& lc, const Eigen::VectorXd& z, const std::vector<int>& columns,
                                  const ParameterSeeds* seeds) const {
  const Vec3 normal = quatToRotation(lc.base_orientation).col(1);
  constexpr double kRound = 1e-14;
  if (!(std::abs(std::abs(normal.y()) - 1.0) <= kRound)) return false;
  for (int c : columns)
    if (c == 1 || c == 3 || c == 5) return false;
  if (seeds)
    for (const ParameterSeeds::LoadForce& lf : seeds->load_force)
      if (!(std::abs(lf.dforce.y()) <= kRound * lf.dforce.norm())) return false;
  return planar(lc, z.head<3>() * force_scale_, z.segment<3>(3) * moment_scale_);
}

const std::vector<int>& ForwardSolver::inPlaneBase() {
  static const std::vector<int> base = {0, 2, 4};
  return base;
}

namespace {

/// The order of a wide Jacobian's passes (ForwardSolver::differentiate): the columns that act from the
/// base (base unknowns, parameters) first, in the caller's order, then the contact nodes by increasing s.
/// A pass whose columns are all nodes farther along than a unit start of the first pass starts there
/// (PassCheckpoint), since its derivative slots are exactly zero before its first node. A cold contact
/// solve's Jacobian has dozens of node columns, often far along the rod (case 1's fifth step: 44 nodes at
/// s > 0.74 L). Up to 16 columns (one pass of a single-cable robot) keep the caller's order.
class PassColumns {
 public:
  PassColumns(const std::vector<int>& columns, const ContactSet& contacts, Eigen::MatrixXd& rows, int row_count)
      : caller_(columns), rows_(rows), sorted_(static_cast<int>(columns.size()) > kWideJacobianChunk) {
    const int mc = static_cast<int>(columns.size());
    if (!sorted_) {
      rows.resize(row_count, mc);
      return;
    }
    const int m = 6 + static_cast<int>(contacts.nodes().size());
    auto isNode = [&](int c) { return c >= 6 && c < m; };
    order_.resize(static_cast<std::size_t>(mc));
    std::iota(order_.begin(), order_.end(), 0);
    std::stable_sort(order_.begin(), order_.end(), [&](int x, int y) {
      const int cx = columns[x], cy = columns[y];
      if (isNode(cx) != isNode(cy)) return !isNode(cx);
      return isNode(cx) && contacts.nodes()[cx - 6].s < contacts.nodes()[cy - 6].s;
    });
    sorted_columns_.resize(static_cast<std::size_t>(mc));
    for (int k = 0; k < mc; ++k) sorted_columns_[k] = columns[order_[k]];
    sorted_rows_.resize(row_count, mc);
  }

  /// The columns in the passes' order, and the rows the passes fill.
  const std::vector<int>& columns() const { return sorted_ ? sorted_columns_ : caller_; }
  Eigen::MatrixXd& rows() { return sorted_ ? sorted_rows_ : rows_; }

  /// The rows (and the directions' rows) in the caller's column order.
  void unsort(std::vector<Eigen::MatrixXd>* direction_rows) {
    if (!sorted_) return;
    const int mc = static_cast<int>(order_.size());
    rows_.resize(sorted_rows_.rows(), mc);
    for (int k = 0; k < mc; ++k) rows_.col(order_[k]) = sorted_rows_.col(k);
    if (direction_rows)
      for (Eigen::MatrixXd& d : *direction_rows) {
        const Eigen::MatrixXd s = d;
        for (int k = 0; k < mc; ++k) d.col(order_[k]) = s.col(k);
      }
  }

 private:
  const std::vector<int>& caller_;
  Eigen::MatrixXd& rows_;
  bool sorted_;
  std::vector<int> order_, sorted_columns_;
  Eigen::MatrixXd sorted_rows_;
};

/// The slot counts of a Jacobian's passes: of `mid` slots for more than `small` columns left, of `wide`
/// for more than `mid`, else of `small`.
struct ChunkWidths {
  int small, mid, wide;
  int operator()(int left) const { return left > mid ? wide : left > small ? mid : small; }
};

/// One checkpoint per pass over `columns`: a pass of node columns alone may start at the last unit start
/// before its first node; one with a base or parameter column starts at the base (never taken).
std::vector<detail::PassCheckpoint> passCheckpoints(const std::vector<int>& columns, const ContactSet& contacts,
                                                    ChunkWidths width) {
  const int mc = static_cast<int>(columns.size()), m = 6 + static_cast<int>(contacts.nodes().size());
  auto isNode = [&](int c) { return c >= 6 && c < m; };
  std::vector<detail::PassCheckpoint> checkpoints;
  for (int c0 = 0; c0 < mc; c0 += width(mc - c0)) {
    detail::PassCheckpoint& cp = checkpoints.emplace_back();
    cp.before_s = -1.0;
    if (std::all_of(columns.begin() + c0, columns.begin() + std::min(mc, c0 + width(mc - c0)), isNode))
      cp.before_s = contacts.nodes()[columns[c0] - 6].s;
  }
  return checkpoints;
}

}  // namespace

template <int NC>
bool ForwardSolver::differentiate(const LoadCase& lc, const ShootingGrid& grid, const ContactSet& contacts,
                                  const CableDirections& dirs, const Eigen::VectorXd& z,
                                  const std::vector<int>& columns, const ParameterSeeds* seeds,
                                  Eigen::MatrixXd& rows, Attempt& a, PassValues* values, bool* planar_passes,
                                  std::vector<Eigen::MatrixXd>* direction_rows, FarGaps far_gaps) const {
  const int mc = static_cast<int>(columns.size());
  PassColumns ordered(columns, contacts, rows, 6 + static_cast<int>(contacts.nodes().size()) + 6);
  const std::vector<int>& cols = ordered.columns();
  if (direction_rows) direction_rows->clear();
  bool off_plane = false;
  if (planar_passes) *planar_passes = false;
  std::vector<detail::PassCheckpoint> checkpoints;
  // One differentiated pass of K slots (P local slots per piece) over cols [c0, c0 + K); the first pass
  // takes the checkpoints of the others.
  auto pass = [&](auto slots, auto pieces, int c0, std::size_t chunk) {
    constexpr int K = decltype(slots)::value, P = decltype(pieces)::value;
    const detail::PassCheckpoint* resume = chunk > 0 && checkpoints[chunk].taken ? &checkpoints[chunk] : nullptr;
    return differentiateChunk<NC, K, P>(lc, grid, contacts, dirs, z, cols, c0, seeds, ordered.rows(), a,
                                        c0 == 0 ? values : nullptr, off_plane, direction_rows,
                                        chunk == 0 && checkpoints.size() > 1 ? &checkpoints : nullptr, resume,
                                        far_gaps);
  };
  // Every column in passes of P local slots per piece, of the widths small < mid < wide.
  auto chunks = [&](auto pieces, auto small, auto mid, auto wide) {
    const ChunkWidths width{decltype(small)::value, decltype(mid)::value, decltype(wide)::value};
    checkpoints = passCheckpoints(cols, contacts, width);
    std::size_t chunk = 0;
    for (int c0 = 0; c0 < mc; c0 += width(mc - c0), ++chunk) {
      const int slots = width(mc - c0);
      const bool ok = slots == width.wide  ? pass(wide, pieces, c0, chunk)
                      : slots == width.mid ? pass(mid, pieces, c0, chunk)
                                           : pass(small, pieces, c0, chunk);
      if (!ok) return false;
    }
    ordered.unsort(direction_rows);
    return true;
  };
  using Planar = std::integral_constant<int, 1>;
  using General = std::integral_constant<int, 2>;
  using Eight = std::integral_constant<int, kJacobianChunk>;
  using Twelve = std::integral_constant<int, kMidJacobianChunk>;
  using Wide = std::integral_constant<int, kWideJacobianChunk>;
  if constexpr (NC == 1) {
    if (planarColumns(lc, z, columns, seeds)) {
      const bool ok = chunks(Planar{}, std::integral_constant<int, kPlanarJacobianChunk>{},
                             std::integral_constant<int, kPlanarMidJacobianChunk>{}, Wide{});
      if (ok && planar_passes) *planar_passes = true;
      if (ok || !off_plane) return ok;
      a = Attempt{};  // the state is not planar after all: the general passes below
    }
    return chunks(General{}, Eight{}, Twelve{}, Wide{});
  } else {
    return chunks(General{}, Eight{}, Eight{}, Eight{});
  }
}

namespace {

/// What one differentiated pass gives at its tip (E(L), M(L), the tip position and tangent) and at the
/// candidate nodes (gaps), with the pass's own output, to be copied into the caller's rows.
template <class J>
struct ChunkPass {
  const Vec3T<J>&EL, &ML, &PL, &AL;
  const std::vector<J>& gaps;  ///< of every candidate node
  const PassOutput& pass;

  /// Slots 0 .. `count` into rows' columns c0 .. c0 + count: (scaled tip balance 6, g_i / L, tip position
  /// 3, tip tangent 3).
  void intoRows(Eigen::MatrixXd& rows, int c0, int count, double force_scale, double moment_scale, double L) const {
    const int n = static_cast<int>(gaps.size()), m = 6 + n;
    for (int k = 0; k < count; ++k) {
      for (int i = 0; i < 3; ++i) {
        rows(i, c0 + k) = EL[i].v[k] / force_scale;
        rows(3 + i, c0 + k) = ML[i].v[k] / moment_scale;
        rows(m + i, c0 + k) = PL[i].v[k];
        rows(m + 3 + i, c0 + k) = AL[i].v[k];
      }
      for (int i = 0; i < n; ++i) rows(6 + i, c0 + k) = gaps[i].v[k] / L;
    }
  }
  /// The pieces' directions, per cable, over the same columns (of `columns` in all).
  void intoDirectionRows(std::vector<Eigen::MatrixXd>& direction_rows, int c0, int count, int columns) const {
    if (direction_rows.size() != pass.direction_slots.size()) {
      direction_rows.resize(pass.direction_slots.size());
      for (std::size_t c = 0; c < pass.direction_slots.size(); ++c)
        direction_rows[c].setZero(pass.direction_slots[c].rows(), columns);
    }
    for (std::size_t c = 0; c < pass.direction_slots.size(); ++c)
      for (int k = 0; k < count; ++k) direction_rows[c].col(c0 + k) = pass.direction_slots[c].col(k);
  }
  /// The values a value pass at the same state would give.
  template <class PassValues>  // ForwardSolver::PassValues
  void intoValues(PassValues& values, const LoadCase& lc, double force_scale, double moment_scale, double L) const {
    const int n = static_cast<int>(gaps.size()), m = 6 + n;
    values.F.resize(m);
    values.gaps.resize(n);
    for (int i = 0; i < 3; ++i) {
      values.F[i] = (EL[i].a - lc.tip_force[i]) / force_scale;
      values.F[3 + i] = (ML[i].a - lc.tip_moment[i]) / moment_scale;
    }
    for (int i = 0; i < n; ++i) {
      values.gaps[i] = gaps[i].a;
      values.F[6 + i] = gaps[i].a / L;
    }
    values.directions = pass.directions;
    values.piece_residual = pass.piece_residual;
    for (int i = 0; i < 3; ++i) values.tip[i] = PL[i].a;
  }
};

}  // namespace

template <int NC, int K, int P>
bool ForwardSolver::differentiateChunk(const LoadCase& lc, const ShootingGrid& grid, const ContactSet& contacts,
                                       const CableDirections& dirs, const Eigen::VectorXd& z,
                                       const std::vector<int>& columns, int c0, const ParameterSeeds* seeds,
                                       Eigen::MatrixXd& rows, Attempt& a, PassValues* values, bool& off_plane,
                                       std::vector<Eigen::MatrixXd>* direction_rows,
                                       std::vector<detail::PassCheckpoint>* take,
                                       const detail::PassCheckpoint* resume, FarGaps far_gaps) const {
  using J = ceres::Jet<double, K + P * NC>;
  const int n = static_cast<int>(contacts.nodes().size()), m = 6 + n;
  const int mc = static_cast<int>(columns.size());
  const double L = robot_.length();
  std::vector<int> slot(m, -1);
  std::vector<int> parameter_slot;  // theta index -> slot in this pass
  for (int k = 0; k < K && c0 + k < mc; ++k) {
    const int col = columns[c0 + k];
    if (col < m) {
      slot[col] = k;
    } else {
      parameter_slot.resize(std::max<std::size_t>(parameter_slot.size(), col - m + 1), -1);
      parameter_slot[col - m] = k;
    }
  }
  ParameterSeeds chunk;
  if (seeds) chunk = remapSeeds(*seeds, parameter_slot);
  auto seed = [&](int index, double scale) {
    J x(z[index] * scale);
    if (slot[index] >= 0) x.v[slot[index]] = scale;
    return x;
  };
  Vec3T<J> E0, M0, EL, ML, PL, AL;
  std::vector<J> forces(n), gj;
  for (int i = 0; i < 3; ++i) {
    E0[i] = seed(i, force_scale_);
    M0[i] = seed(3 + i, moment_scale_);
  }
  for (int i = 0; i < n; ++i) forces[i] = seed(6 + i, force_scale_);
  const PassOutput pass = shootWithContacts<K, K + P * NC, P>(robot_, grid, lc, dirs, contacts, forces, gj, E0, M0,
                                                              EL, ML, nullptr, options_.piece_tolerance,
                                                              seeds ? &chunk : nullptr, &PL, take, resume, &AL,
                                                              far_gaps);
  if (!pass.ok) {
    a.status = pass.failure;
    a.message = pass.message;
    off_plane = pass.off_plane;
    return false;
  }
  const ChunkPass<J> out{EL, ML, PL, AL, gj, pass};  // the pass sized gj to the n candidate nodes
  out.intoRows(rows, c0, std::min(K, mc - c0), force_scale_, moment_scale_, L);
  if (direction_rows) out.intoDirectionRows(*direction_rows, c0, std::min(K, mc - c0), mc);
  if (values) out.intoValues(*values, lc, force_scale_, moment_scale_, L);
  return true;
}

// The Jacobian columns jac.columns of F = (scaled tip balance, g/L) with respect to z.
template <int NC>
bool ForwardSolver::contactJacobian(const LoadCase& lc, const ShootingGrid& grid, const ContactSet& contacts,
                                    const CableDirections& dirs, const Eigen::VectorXd& z, ContactJacobian& jac,
                                    Attempt& a, PassValues* values, bool* planar_passes, FarGaps far_gaps) const {
  Eigen::MatrixXd rows;
  if (!differentiate<NC>(lc, grid, contacts, dirs, z, jac.columns, nullptr, rows, a, values, planar_passes, nullptr,
                         far_gaps))
    return false;
  jac.G = rows.topRows(rows.rows() - 6);  // F only, without the tip's position and tangent rows
  return true;
}

// The contact solve (contact_solver.cpp) and the sensitivity (sensitivity.cpp) differentiate through these.
#define CONTACTROD_DIFFERENTIATION(NC)                                                                          \
  template bool ForwardSolver::differentiate<NC>(const LoadCase&, const ShootingGrid&, const ContactSet&,       \
                                                 const CableDirections&, const Eigen::VectorXd&,                \
                                                 const std::vector<int>&, const ParameterSeeds*, Eigen::MatrixXd&, \
                                                 Attempt&, PassValues*, bool*, std::vector<Eigen::MatrixXd>*,      \
                                                 FarGaps) const;                                                  \
  template bool ForwardSolver::contactJacobian<NC>(const LoadCase&, const ShootingGrid&, const ContactSet&,     \
                                                   const CableDirections&, const Eigen::VectorXd&, ContactJacobian&, \
                                                   Attempt&, PassValues*, bool*, FarGaps) const;
CONTACTROD_DIFFERENTIATION(1)
CONTACTROD_DIFFERENTIATION(2)
CONTACTROD_DIFFERENTIATION(4)
#undef CONTACTROD_DIFFERENTIATION

}  // namespace contactrod
