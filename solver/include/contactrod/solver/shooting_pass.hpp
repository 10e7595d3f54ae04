#pragma once
// The shooting pass itself (included by shooting.hpp). Written for ceres::Jet<double, N>: the first B
// slots carry d/d(E0, M0) (B = 6 for a Jacobian pass, 0 for a value pass), the remaining N - B = P per
// discretely routed cable carry the local piece-direction unknowns of the piece being solved: P = 2 in
// general, P = 1 in a planar pass (a robot and loads mirror-symmetric about the body x-z plane).
#include <Eigen/LU>
#include <algorithm>
#include <limits>
#include <string>

namespace contactrod {
namespace detail {

/// Everything that is integrated along s, copyable so that a cable piece can be re-integrated.
template <typename T>
struct RodState {
  Vec3T<T> p, E, M;
  QuatT<T> q;
  Mat3T<T> R;
  std::vector<CableRun<T>> runs;
  std::vector<T> span_tension;
};

/// The last accepted piece of a kind in a cable-only stretch: its tension and direction in this pass
/// and in the warm start (tensionGuess).
struct LastPiece {
  bool valid = false;
  double tension = 0.0;
  Vec3 dir = Vec3::Zero();
  double warm_tension = 0.0;
  Vec3 warm_dir = Vec3::Zero();
};
/// Per cable and kind of portion (kind and bending stiffness) the piece starts in: how much the last
/// accepted such piece moved from its warm-start direction (the predictor of solvePieces).
struct PieceChange {
  int cable = 0;
  Portion::Kind kind = Portion::Kind::Plain;
  Vec3 stiffness = Vec3::Zero();
  Vec3 change = Vec3::Zero();
  bool valid = false;
  double curvature = -1.0;  ///< largest g_(k+1) / g_k^2 of a full Newton step seen (acceptsMismatch), or -1
  LastPiece last;
};

/// A piece direction's opening at a guide in values (PassCheckpoint): the cable, the guide, its incoming
/// direction and tension.
struct OpeningValue {
  int cable = 0, guide = 0;
  Vec3 t_in = Vec3::Zero();
  double tension_in = 0.0;
};

/// The state of a differentiated pass where a unit of pieces is about to open, in values, so that a pass
/// over columns that act only farther along (contact forces at later nodes) can start there: up to that
/// point its derivative slots are exactly zero, and its values are those of the pass that took it
/// (differentiation.cpp). Taken at the last unit start before `before_s`.
struct PassCheckpoint {
  double before_s = 0.0;
  bool taken = false;
  std::size_t cursor = 0;  ///< the next grid interval
  int portion = 0;
  RodState<double> state;
  std::vector<OpeningValue> opens;
  CableDirections directions;
  PieceTensions tensions;
  double piece_residual = 0.0;
  std::vector<PieceChange> piece_change;
};

/// Small fixed-capacity matrices of the local piece problems (at most 4 cables: 8 local unknowns), so
/// that the hot loop allocates nothing.
using LocalVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 8, 1>;
using LocalMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 8, 8>;
/// d(local unknowns)/d(the B derivative slots of a pass), m x B, with room for B columns (a fixed room
/// of 6, the base unknowns only, was too small for the 8- and 16-slot passes of contact_solver.cpp).
template <int B>
using GainMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 8, (B > 0 ? B : 1)>;

/// The implicit-function correction after a local solve, x <- x - (local slots of x) * (shift, gain):
/// `shift` (m) is the Newton step of the local unknowns in values, `gain` (m x B) its derivative part.
/// Fixed-size and zero-padded to the K = N - B local slots of the Jet, so that correcting one Jet is a
/// short dot product and no loop or branch (it runs on every Jet of the state, the pending nodes and
/// guides of an accepted piece).
template <int B, int K>
struct LocalCorrection {
  Eigen::Matrix<double, K, 1> shift = Eigen::Matrix<double, K, 1>::Zero();
  Eigen::Matrix<double, K, (B > 0 ? B : 1)> gain = Eigen::Matrix<double, K, (B > 0 ? B : 1)>::Zero();
  LocalCorrection(const LocalVector& s, const GainMatrix<B>& g) {
    shift.head(s.size()) = s;
    if constexpr (B > 0) gain.topRows(g.rows()) = g;
  }
};

template <int B, int N>
void correctJet(ceres::Jet<double, N>& x, const LocalCorrection<B, N - B>& c) {
  const auto local = x.v.template tail<N - B>();
  x.a -= local.dot(c.shift);
  if constexpr (B > 0) x.v.template head<B>().noalias() -= c.gain.transpose() * local;
  x.v.template tail<N - B>().setZero();
}
template <int B, int N, int R, int C>
void correctJet(Eigen::Matrix<ceres::Jet<double, N>, R, C>& x, const LocalCorrection<B, N - B>& c) {
  for (int i = 0; i < x.size(); ++i) correctJet<B>(x.data()[i], c);
}
template <int B, int N>
void correctState(RodState<ceres::Jet<double, N>>& st, const LocalCorrection<B, N - B>& c) {
  correctJet<B>(st.p, c);
  correctJet<B>(st.E, c);
  correctJet<B>(st.M, c);
  correctJet<B>(st.q, c);
  // The correction is first order: it moves q off the unit sphere by O(|shift|^2). Project it back, so
  // that orientations stay unit quaternions to rounding (the projection leaves the first-order part).
  st.q /= st.q.norm();
  st.R = quatToRotation(st.q);
  for (auto& r : st.runs) {
    correctJet<B>(r.from, c);
    correctJet<B>(r.dir, c);
    correctJet<B>(r.frame, c);
    correctJet<B>(r.tension, c);
  }
  for (auto& t : st.span_tension) correctJet<B>(t, c);
}

/// Two unit vectors orthogonal to d and to each other: the tangent plane of the piece direction.
inline std::pair<Vec3, Vec3> tangentBasis(const Vec3& d) {
  const Vec3 helper = std::abs(d.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 e1 = d.cross(helper).normalized();
  return {e1, d.cross(e1)};
}

/// The same for a direction d in the body x-z plane: the in-plane tangent y x d first, then the plane's
/// normal y, along which a mirror-symmetric piece has no mismatch (the planar pass checks that it has none).
inline std::pair<Vec3, Vec3> planarBasis(const Vec3& d) {
  return {Vec3::UnitY().cross(d).normalized(), Vec3::UnitY()};
}

/// P local unknowns per piece: 2, the direction on the unit sphere, or 1 in a planar pass, its angle in
/// the body x-z plane (docs/model.md §5, "planar passes").
template <int B, int N, int P = 2>
class ShootingPass {
  static_assert(P == 1 || P == 2, "a piece direction has one (planar) or two local unknowns");

 public:
  using J = ceres::Jet<double, N>;
  static constexpr int kMaxPieces = (N - B) / P;

  ShootingPass(const Robot& robot, const ShootingGrid& grid, const LoadCase& lc, const CableDirections& guesses,
               PassRecord* record, double piece_tolerance, const ParameterSeeds* seeds = nullptr)
      : robot_(robot), grid_(grid), lc_(lc), record_(record), piece_tol_(piece_tolerance), seeds_(seeds) {
    out_.directions = guesses;
    out_.tensions.resize(guesses.size());
    for (std::size_t c = 0; c < guesses.size(); ++c) out_.tensions[c].assign(guesses[c].size(), 0.0);
    setUpModel();
  }

  /// The tensions of the guesses' pieces (PieceTensions, same shape), or null; one of another shape (a warm
  /// start of another robot, or none yet) is not used.
  void setGuessTensions(const PieceTensions* t) {
    guess_tensions_ = nullptr;
    if (!t || t->size() != out_.directions.size()) return;
    for (std::size_t c = 0; c < t->size(); ++c)
      if ((*t)[c].size() != out_.directions[c].size()) return;
    guess_tensions_ = t;
  }

  /// Contact forces lambda_i (N, along each wall's normal) to apply at the candidate nodes, and where to
  /// put the gaps g_i (m) the pass finds there.
  void setContacts(const ContactSet* contacts, const std::vector<J>* forces, std::vector<J>* gaps) {
    contacts_ = contacts;
    contact_forces_ = forces;
    gaps_ = gaps;
  }

  /// What the pass records at open candidate nodes (FarGaps, shooting.hpp); after setContacts.
  void setFarGaps(FarGaps far_gaps) {
    far_gaps_ = contacts_ ? far_gaps : FarGaps::Exact;
    if (far_gaps_ == FarGaps::Exact) return;
    const std::size_t walls = contacts_->walls().size();
    far_.assign(walls, FarCertificate{});
    far_exact_.resize(walls);
    for (std::size_t w = 0; w < walls; ++w) far_exact_[w] = contacts_->walls()[w]->distanceIsFreeSideDistance();
    top_speed_ = 1.0;
    far_margin_ = kFarMargin * robot_.length();
  }

  PassOutput execute(const Vec3T<J>& E0, const Vec3T<J>& M0, Vec3T<J>& E_tip, Vec3T<J>& M_tip) {
    const std::size_t nc = robot_.cables().size();
    RodState<J> st;
    st.p = lc_.base_position.cast<J>();
    st.q = lc_.base_orientation.cast<J>();
    st.R = quatToRotation(st.q);
    st.E = E0;
    st.M = M0;
    st.runs.assign(nc, CableRun<J>{});
    st.span_tension.assign(nc, J(0));
    if constexpr (B > 0) {
      out_.direction_slots.resize(nc);
      for (std::size_t c = 0; c < nc; ++c)
        out_.direction_slots[c].setZero(static_cast<Eigen::Index>(3 * out_.directions[c].size()), B);
    }
    if (record_) {
      record_->nodes.clear();
      std::size_t nodes = 1;
      for (const ShootingGrid::Interval& iv : grid_.intervals) nodes += static_cast<std::size_t>(iv.substeps);
      record_->nodes.reserve(nodes);
      record_->guides.assign(nc, {});
      for (std::size_t c = 0; c < nc; ++c) record_->guides[c].reserve(robot_.cables()[c].guides.size() + 1);
      record_->peak_strain.assign(robot_.portions().size(), 0.0);
    }
    // Every cable enters at guide 0 along the base axis with its proximal tension.
    std::vector<Opening>& opens = opens_;
    opens.clear();
    for (std::size_t c = 0; c < nc; ++c) {
      J tension(lc_.tensions[c]);
      if (seeds_ && c < seeds_->tension.size()) seed(tension, seeds_->tension[c], 1.0);
      opens.push_back({static_cast<int>(c), 0, Vec3T<J>(st.R.col(2)), tension});
    }
    std::size_t cursor = 0;
    if (resume_) resume(st, opens, cursor);
    while (ok()) {
      while (ok() && !opens.empty()) {
        if (take_) takeCheckpoints(st, opens, cursor);
        openAll(st, opens, cursor);
      }
      if (!ok() || cursor >= grid_.intervals.size()) break;
      integrateInterval(st, cursor++, nullptr, opens);
    }
    if (record_ && ok()) {
      flushNodes(pending_nodes_);
      commitGuides();
    }
    E_tip = st.E;
    M_tip = st.M;
    tip_position_ = st.p;
    // The tip's tangent t = R(q) e_z, from the quaternion (the solution's tip orientation is q's).
    const QuatT<J>& q = st.q;
    tip_axis_ = Vec3T<J>(J(2.0) * (q[1] * q[3] + q[0] * q[2]), J(2.0) * (q[2] * q[3] - q[0] * q[1]),
                         J(1.0) - J(2.0) * (q[1] * q[1] + q[2] * q[2]));
    return out_;
  }

  /// Checkpoints to take (each at the last unit start before its before_s), or null.
  void setCheckpoints(std::vector<PassCheckpoint>* take) { take_ = take; }
  /// Start at a checkpoint instead of the base (a pass without a record whose derivative slots are all
  /// zero before it), or at the base (null).
  void setResume(const PassCheckpoint* resume) { resume_ = resume; }

  /// p(L) of the last execute().
  const Vec3T<J>& tipPosition() const { return tip_position_; }
  /// The tip's tangent R(L) e_z of the last execute().
  const Vec3T<J>& tipAxis() const { return tip_axis_; }

 private:
  /// A guide reached by the shooting: the cable's incoming direction and tension there.
  struct Opening {
    int cable, guide;
    Vec3T<J> t_in;
    J tension_in;
  };
  /// A piece closing at its distal guide or anchor, seen from the unit that solves it.
  struct Closing {
    int cable;
    Vec3T<J> chord_body;  ///< chord direction in the body frame of the piece's proximal guide
  };

  bool ok() const { return out_.ok; }

  void takeCheckpoints(const RodState<J>& st, const std::vector<Opening>& opens, std::size_t cursor) {
    if (cursor >= grid_.intervals.size()) return;
    for (PassCheckpoint& cp : *take_) {
      if (!(grid_.intervals[cursor].s0 < cp.before_s)) continue;
      cp.taken = true;
      cp.cursor = cursor;
      cp.portion = current_portion_;
      stateValues(st, cp.state);
      cp.opens.resize(opens.size());
      for (std::size_t k = 0; k < opens.size(); ++k)
        cp.opens[k] = {opens[k].cable, opens[k].guide, values(opens[k].t_in), opens[k].tension_in.a};
      cp.directions = out_.directions;
      cp.tensions = out_.tensions;
      cp.piece_residual = out_.piece_residual;
      cp.piece_change = piece_change_;
    }
  }
  void resume(RodState<J>& st, std::vector<Opening>& opens, std::size_t& cursor) {
    const PassCheckpoint& cp = *resume_;
    cursor = cp.cursor;
    current_portion_ = cp.portion;
    const RodState<double>& v = cp.state;
    st.p = v.p.template cast<J>();
    st.E = v.E.template cast<J>();
    st.M = v.M.template cast<J>();
    st.q = v.q.template cast<J>();
    st.R = v.R.template cast<J>();
    st.runs.resize(v.runs.size());
    for (std::size_t c = 0; c < v.runs.size(); ++c) {
      const CableRun<double>& r = v.runs[c];
      st.runs[c] = {r.active, r.continuous, r.guide, r.from.template cast<J>(), r.dir.template cast<J>(),
                    r.frame.template cast<J>(), J(r.tension)};
    }
    st.span_tension.resize(v.span_tension.size());
    for (std::size_t c = 0; c < v.span_tension.size(); ++c) st.span_tension[c] = J(v.span_tension[c]);
    opens.clear();
    for (const OpeningValue& o : cp.opens) opens.push_back({o.cable, o.guide, o.t_in.template cast<J>(), J(o.tension_in)});
    out_.directions = cp.directions;
    out_.tensions = cp.tensions;
    out_.piece_residual = cp.piece_residual;
    piece_change_ = cp.piece_change;
  }
  /// The value parts of a state (PassCheckpoint).
  static void stateValues(const RodState<J>& st, RodState<double>& v) {
    v.p = values(st.p);
    v.E = values(st.E);
    v.M = values(st.M);
    v.q = QuatT<double>(st.q[0].a, st.q[1].a, st.q[2].a, st.q[3].a);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) v.R(i, j) = st.R(i, j).a;
    v.runs.resize(st.runs.size());
    for (std::size_t c = 0; c < st.runs.size(); ++c) {
      const CableRun<J>& r = st.runs[c];
      CableRun<double>& d = v.runs[c];
      d.active = r.active;
      d.continuous = r.continuous;
      d.guide = r.guide;
      d.from = values(r.from);
      d.dir = values(r.dir);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) d.frame(i, j) = r.frame(i, j).a;
      d.tension = r.tension.a;
    }
    v.span_tension.resize(st.span_tension.size());
    for (std::size_t c = 0; c < st.span_tension.size(); ++c) v.span_tension[c] = st.span_tension[c].a;
  }

  static void seed(J& x, int slot, double derivative) {
    if (slot >= 0 && slot < B) x.v[slot] += derivative;
  }

  /// The uncertain model quantities of this pass (MODEL.md §8) from the load case and the seeds.
  void setUpModel() {
    model_.friction.clear();
    for (const CableRoute& c : robot_.cables()) {
      J mu(lc_.friction.value_or(c.description.friction));
      if (seeds_) seed(mu, seeds_->friction, 1.0);
      model_.friction.push_back(mu);
    }
    const double kappa = lc_.stiffness_scale;
    model_.inverse_stiffness = J(1.0 / kappa);
    if (seeds_) seed(model_.inverse_stiffness, seeds_->stiffness_scale, -1.0 / (kappa * kappa));
    model_.scaled = kappa != 1.0 || (seeds_ && seeds_->stiffness_scale >= 0);
    flush_model_.friction.clear();
    for (const J& mu : model_.friction) flush_model_.friction.push_back(mu.a);
    flush_model_.inverse_stiffness = model_.inverse_stiffness.a;
    flush_model_.scaled = model_.scaled;
  }

  /// A point load (MODEL.md §3): n(s+) = n(s-) - F at p(s). Moving its point of application to s + ds
  /// leaves E = E(s-) over [s, s + ds] instead of E(s+), so with M' = -p' x E, p' = R v and q' = q u:
  ///   dM = -ds (p'(s-) x E(s-) - p'(s+) x E(s+)),   dp = ds (p'(s-) - p'(s+)),   dq = q (ds (u(s-) - u(s+))),
  /// the derivative with respect to its location. (u jumps where the centroid is offset from the axis, in
  /// a cut: m_c = m - c x n; for an inextensible rod with a centred section only dM = -ds p' x F remains.)
  void applyPointLoad(RodState<J>& st, int index, const Portion& por) {
    Vec3T<J> force = lc_.point_loads[index].force.template cast<J>();
    const ParameterSeeds::LoadLocation* moved = nullptr;
    if (seeds_) {
      for (const ParameterSeeds::LoadForce& lf : seeds_->load_force)
        if (lf.load == index)
          for (int i = 0; i < 3; ++i) seed(force[i], lf.slot, lf.dforce[i]);
      for (const ParameterSeeds::LoadLocation& ll : seeds_->load_location)
        if (ll.load == index && ll.slot >= 0) moved = &ll;
    }
    if (!moved) {
      st.E -= force;
      return;
    }
    evaluatePoint(robot_, por, lc_, model_, st.p, st.R, st.E, st.M, st.runs, st.span_tension, probe_);
    const Vec3T<J> dp_before = mulMat(st.R, probe_.v), E_before = st.E, u_before = probe_.u;
    st.E -= force;
    evaluatePoint(robot_, por, lc_, model_, st.p, st.R, st.E, st.M, st.runs, st.span_tension, probe_);
    const Vec3T<J> dp_after = mulMat(st.R, probe_.v);
    J shift(0.0);
    seed(shift, moved->slot, 1.0);
    st.M -= shift * (cross3(dp_before, E_before) - cross3(dp_after, st.E));
    st.p += shift * (dp_before - dp_after);
    st.q = quatMultiply(st.q, quatExp(Vec3T<J>(shift * (u_before - probe_.u))));
    st.R = quatToRotation(st.q);
  }
  void fail(SolveStatus why, const std::string& msg) {
    if (!out_.ok) return;
    out_.ok = false;
    out_.failure = why;
    out_.message = msg;
  }

  /// Open the pieces or spans that start at a guide. Pieces are solved together as one local problem.
  void openAll(RodState<J>& st, std::vector<Opening>& opens, std::size_t& cursor) {
    std::vector<Opening>& pieces = pieces_;
    pieces.clear();
    for (Opening& o : opens) {
      if (robot_.cables()[o.cable].opens_continuous[o.guide]) {
        openSpan(st, o);
      } else {
        pieces.push_back(o);
      }
    }
    opens.clear();
    if (pieces.empty()) return;
    if (static_cast<int>(pieces.size()) > kMaxPieces) {
      fail(SolveStatus::InvalidInput, "too many cable pieces open at one guide");
      return;
    }
    solvePieces(st, pieces, cursor, opens);
  }

  void openSpan(RodState<J>& st, const Opening& o) {
    const Portion& por = robot_.portions()[currentPortion()];
    CableRun<J>& run = st.runs[o.cable];
    run.active = true;
    run.continuous = true;
    run.guide = o.guide;
    run.tension = o.tension_in;
    st.span_tension[o.cable] = o.tension_in;
    const Vec3T<J> t_out = spanTangentWorld(st, o.cable, por);
    const J ratio = guideTensionRatio(o.t_in, t_out, model_.friction[o.cable], lc_.branch);
    if (valueOf(ratio) <= 0.0) return lockFailure(o);
    run.tension = o.tension_in * ratio;
    st.span_tension[o.cable] = run.tension;
    recordGuide(st, o, t_out, run.tension);
  }

  void lockFailure(const Opening& o) {
    fail(SolveStatus::FrictionLock,
         "friction locks cable " + std::to_string(o.cable) + " at the guide at s = " +
             std::to_string(robot_.cables()[o.cable].guides[o.guide]) + " (mu tan(dtheta/2) >= 1: no sliding state)");
  }

  /// The local problem of the pieces that start at one guide (MODEL.md §5): Newton on their body-frame
  /// directions until each chord matches, then the implicit-function correction of the whole state.
  /// `next` receives the guides reached where the pieces close (the next local problem); it must not
  /// alias `pieces`. All scratch storage is reused from pass members: nothing is allocated per piece.
  void solvePieces(RodState<J>& st, const std::vector<Opening>& pieces, std::size_t& cursor,
                   std::vector<Opening>& next) {
    const int m = static_cast<int>(pieces.size());
    RodState<J>& start = unit_start_;
    start = st;  // copy-assignment reuses the capacity of the vectors held
    const std::size_t start_cursor = cursor;
    const bool cable_only = predictDirections(st, pieces, cursor);
    next.clear();
    if (record_) flushNodes(pending_nodes_);  // what was recorded before this piece is final
    commitGuides();
    in_unit_ = true;
    if (far_gaps_ == FarGaps::Bounded) unit_far_ = far_;  // each integration of the unit starts from these
    // Backtracking: the last direction that reduced the mismatch and its Newton step.
    best_dir_ = dir_body_;
    double best_g = std::numeric_limits<double>::infinity();
    LocalVector best_shift;
    GainMatrix<B> best_gain;
    double damping = 1.0;
    double stepped_from = -1.0;  // mismatch of the iterate the last full Newton step started from, or -1
    for (int iter = 0; iter < 40; ++iter) {
      if (iter > 0) st = start;  // the first iteration starts from st itself
      cursor = start_cursor;
      LocalVector g(P * m);
      LocalMatrix Jl(P * m, P * m);
      GainMatrix<B> Gy(P * m, B);
      bool inverted = false;
      if (!integrateUnit(st, pieces, cursor, next) || !pieceMismatch(pieces, g, Jl, Gy, inverted)) {
        next.clear();  // a failed unit leaves nothing to open
        return;
      }
      LocalVector shift;
      GainMatrix<B> gain;
      solveLocal(Jl, g, Gy, shift, gain);
      if (!shift.allFinite() || !gain.allFinite()) {
        fail(SolveStatus::Diverged, "singular local cable-piece problem");
        next.clear();
        return;
      }
      const double gnorm = inverted ? std::numeric_limits<double>::infinity() : g.lpNorm<Eigen::Infinity>();
      if (stepped_from > 0.0 && std::isfinite(gnorm)) observeCurvature(change_, gnorm / (stepped_from * stepped_from));
      // Accept once the remaining step is small enough that its first-order correction is exact to
      // rounding (its error, c |g|^2, below piece_tolerance^2; see acceptsMismatch).
      if (acceptsMismatch(change_, gnorm)) {
        acceptPieces(st, pieces, LocalCorrection<B, N - B>(shift, gain), gnorm, cable_only, next);
        return;
      }
      if (std::isinf(gnorm) && std::isinf(best_g)) {
        fail(SolveStatus::Diverged, "a cable piece folded back on itself (the bend exceeds what the notch allows)");
        next.clear();
        return;
      }
      if (gnorm < best_g) {
        best_g = gnorm;
        best_dir_ = dir_body_;
        best_shift = shift;
        best_gain = gain;
        damping = 1.0;
      } else {
        damping *= 0.5;  // the full step overshot: retry a shorter step from the best point
      }
      stepped_from = damping == 1.0 ? best_g : -1.0;
      stepDirections(best_shift, best_gain, damping);
    }
    fail(SolveStatus::NotConverged, "a cable piece direction did not converge");
    next.clear();
  }

  /// The initial body-frame directions of the pieces (dir_body_), their warm-start directions (warm_dir_)
  /// and their entries of the predictor's table (change_); true when the stretch carries cable loads only
  /// (cableOnly, the tension predictor of tensionGuess). Predictor along a sequence: neighbouring pieces of
  /// one cable in portions of the same kind change their direction (relative to the warm-start guess) by
  /// nearly the same amount, so the initial guess is the warm-start direction plus the change the previous
  /// such piece needed in this pass. It only moves the start of the local Newton iteration (same acceptance
  /// test and tolerance), which saves about one re-integration for pieces whose warm guess misses the
  /// tolerance by a small factor. "Same kind" means the same portion kind and the same bending stiffness
  /// (e.g. the cuts of one section).
  // solvePieces' parts below are inlined into it (gnu::always_inline), as when they were one function: as
  // calls they cost 1.8 % more instructions in case 1's warm fifth step (callgrind).
  [[gnu::always_inline]]
  bool predictDirections(const RodState<J>& st, const std::vector<Opening>& pieces, std::size_t cursor) {
    const int m = static_cast<int>(pieces.size());
    const Portion& start_portion =
        robot_.portions()[grid_.intervals[std::min(cursor, grid_.intervals.size() - 1)].portion];
    dir_body_.resize(m);
    warm_dir_.resize(m);
    change_.resize(m);  // indices: pieceChange may grow the table
    const bool cable_only = cableOnly(st);
    for (int j = 0; j < m; ++j) {
      warm_dir_[j] = out_.directions[pieces[j].cable][pieces[j].guide].normalized();
      change_[j] = pieceChange(pieces[j].cable, start_portion);
      const PieceChange& pc = piece_change_[change_[j]];
      Vec3 guess = pc.valid ? Vec3((warm_dir_[j] + pc.change).normalized()) : warm_dir_[j];
      if (cable_only) tensionGuess(pieces[j], pc, warm_dir_[j], guess);
      if constexpr (P == 1) guess = Vec3(guess.x(), 0.0, guess.z()).normalized();  // into the bending plane
      dir_body_[j] = guess.template cast<J>();
    }
    return cable_only;
  }

  /// One integration of the unit: the pieces opened along dir_body_ with their local unknowns seeded
  /// (d_, in the tangent bases basis_), integrated from `cursor` until every piece has closed (closed_).
  /// `next` receives the guides reached there; false when the pass failed.
  [[gnu::always_inline]]
  bool integrateUnit(RodState<J>& st, const std::vector<Opening>& pieces, std::size_t& cursor,
                     std::vector<Opening>& next) {
    const int m = static_cast<int>(pieces.size());
    pending_guides_.clear();
    clearPendingNodes();
    unit_gaps_.clear();
    if (far_gaps_ == FarGaps::Bounded) far_ = unit_far_;  // not those of positions a retried integration left
    // Seed the local unknowns: d_j(alpha) = normalize(d_j + alpha_1 e1 + alpha_2 e2).
    basis_.resize(m);
    d_.resize(m);
    for (int j = 0; j < m; ++j) {
      Vec3 dv;
      for (int i = 0; i < 3; ++i) dv[i] = dir_body_[j][i].a;
      basis_[j] = pieceBasis(dv);
      Vec3T<J> w = dir_body_[j] + J(0.0, B + P * j) * basis_[j].first.cast<J>();
      if constexpr (P == 2) w += J(0.0, B + 2 * j + 1) * basis_[j].second.cast<J>();
      d_[j] = w / w.norm();
      if (!openPiece(st, pieces[j], mulMat(st.R, d_[j]))) return false;
    }
    closed_.clear();
    while (ok() && static_cast<int>(closed_.size()) < m) {
      if (cursor >= grid_.intervals.size()) {
        fail(SolveStatus::InvalidInput, "a cable piece runs past the tip");
        return false;
      }
      integrateInterval(st, cursor++, &closed_, reached_);
      next.clear();
      for (const Opening& o : reached_) {
        if (robot_.cables()[o.cable].opens_continuous[o.guide]) {
          openSpan(st, o);  // spans open at once; pieces wait for the next local problem
        } else {
          next.push_back(o);
        }
      }
      if (!next.empty() && static_cast<int>(closed_.size()) < m) {
        fail(SolveStatus::InvalidInput, "cables routed through discrete guides must share the guide positions (cable " +
                                            std::to_string(next.front().cable) + ")");
        return false;
      }
    }
    return ok();
  }

  /// The residual g = chord - d(alpha) of the closed pieces in the tangent plane of d(0), its local
  /// Jacobian Jl and its derivatives Gy in the pass's B slots. It also vanishes for a chord opposite to d:
  /// such an inverted piece (an overshooting iterate) is flagged, to be treated like a failed step. False
  /// when a planar pass's piece left its plane.
  [[gnu::always_inline]]
  bool pieceMismatch(const std::vector<Opening>& pieces, LocalVector& g, LocalMatrix& Jl, GainMatrix<B>& Gy,
                     bool& inverted) {
    const int m = static_cast<int>(pieces.size());
    for (const Closing& c : closed_) {
      const int j = pieceIndex(pieces, c.cable);
      inverted = inverted || c.chord_body.dot(d_[j]).a < 0.5;
      const Vec3T<J> diff = c.chord_body - d_[j];
      for (int k = 0; k < P; ++k) {
        const J gk = diff.dot((k == 0 ? basis_[j].first : basis_[j].second).template cast<J>());
        g[P * j + k] = gk.a;
        Jl.row(P * j + k) = gk.v.segment(B, P * m).transpose();
        if constexpr (B > 0) Gy.row(P * j + k) = gk.v.template head<B>().transpose();
      }
      if constexpr (P == 1) {
        // The mismatch normal to the bending plane is not an unknown here: it must vanish (to the
        // rounding of a mirror-symmetric problem), or the caller repeats the pass with P = 2.
        if (!(std::abs(diff.dot(basis_[j].second.template cast<J>()).a) <= piece_tol_ * piece_tol_)) {
          fail(SolveStatus::InvalidInput, "a cable piece left the bending plane of a planar pass");
          out_.off_plane = true;
          return false;
        }
      }
    }
    return true;
  }

  /// An accepted unit: its first-order correction `corr` applied to the state, the pieces' directions
  /// (into the pass's output and the predictor's table), the guides reached (`next`) and everything
  /// recorded on the way, which is final from here.
  [[gnu::always_inline]]
  void acceptPieces(RodState<J>& st, const std::vector<Opening>& pieces, const LocalCorrection<B, N - B>& corr,
                    double gnorm, bool cable_only, std::vector<Opening>& next) {
    out_.piece_residual = std::max(out_.piece_residual, gnorm);
    correctState<B>(st, corr);
    for (int j = 0; j < static_cast<int>(pieces.size()); ++j) {
      Vec3T<J> dj = d_[j];
      correctJet<B>(dj, corr);
      const Opening& o = pieces[j];
      for (int i = 0; i < 3; ++i) out_.directions[o.cable][o.guide][i] = dj[i].a;
      if constexpr (B > 0)
        for (int i = 0; i < 3; ++i)
          out_.direction_slots[o.cable].row(3 * o.guide + i) = dj[i].v.template head<B>().transpose();
      out_.tensions[o.cable][o.guide] = o.tension_in.a;
      PieceChange& pc = piece_change_[change_[j]];
      pc.change = out_.directions[o.cable][o.guide] - warm_dir_[j];
      pc.valid = true;
      pc.last = {};
      const double warm_tension = guess_tensions_ ? (*guess_tensions_)[o.cable][o.guide] : 0.0;
      if (cable_only && warm_tension > 0.0)
        pc.last = {true, o.tension_in.a, out_.directions[o.cable][o.guide], warm_tension, warm_dir_[j]};
    }
    for (Opening& o : next) {
      correctJet<B>(o.t_in, corr);
      correctJet<B>(o.tension_in, corr);
    }
    for (PendingNode& pn : pending_nodes_) correctNode(pn, corr);
    for (int node : unit_gaps_) correctJet<B>((*gaps_)[node], corr);
    unit_gaps_.clear();
    for (auto& pg : pending_guides_) correctGuide(pg.second, corr);
    in_unit_ = false;
    commitGuides();
    if (record_) flushNodes(pending_nodes_);
  }

  /// The (damped) Newton step on the directions from the best point best_dir_ into dir_body_, carrying
  /// the step's derivatives in the B slots (the implicit function of the local problem).
  [[gnu::always_inline]]
  void stepDirections(const LocalVector& shift, const GainMatrix<B>& gain, double damping) {
    const int m = static_cast<int>(best_dir_.size());
    best_basis_.resize(m);
    for (int j = 0; j < m; ++j) best_basis_[j] = pieceBasis(values(best_dir_[j]));
    for (int j = 0; j < m; ++j) {
      Vec3T<J> w = best_dir_[j];
      for (int i = 0; i < 3; ++i) {
        J step(0.0);
        const Vec3& e1 = best_basis_[j].first;
        const Vec3& e2 = best_basis_[j].second;
        step.a = damping * shift[P * j] * e1[i];
        if constexpr (B > 0) step.v.template head<B>() = damping * gain.row(P * j).transpose() * e1[i];
        if constexpr (P == 2) {
          step.a += damping * shift[2 * j + 1] * e2[i];
          if constexpr (B > 0) step.v.template head<B>() += damping * gain.row(2 * j + 1).transpose() * e2[i];
        }
        w[i] -= step;
      }
      dir_body_[j] = w / w.norm();
    }
  }

  /// shift = Jl^-1 g and gain = Jl^-1 Gy. One piece (2 x 2, the common case) in closed form; a singular
  /// Jl gives non-finite results, which the caller rejects.
  static void solveLocal(const LocalMatrix& Jl, const LocalVector& g, const GainMatrix<B>& Gy, LocalVector& shift,
                         GainMatrix<B>& gain) {
    if (Jl.rows() == 1) {  // one planar piece
      shift = g / Jl(0, 0);
      gain = Gy / Jl(0, 0);
      return;
    }
    if (Jl.rows() == 2) {
      const double det = Jl(0, 0) * Jl(1, 1) - Jl(0, 1) * Jl(1, 0);
      Eigen::Matrix2d inv;
      inv << Jl(1, 1), -Jl(0, 1), -Jl(1, 0), Jl(0, 0);
      inv /= det;
      shift = inv * g;
      gain = inv * Gy;
      return;
    }
    const Eigen::PartialPivLU<LocalMatrix> lu(Jl);
    shift = lu.solve(g);
    gain = lu.solve(Gy);
  }

  static std::pair<Vec3, Vec3> pieceBasis(const Vec3& d) {
    if constexpr (P == 1) return planarBasis(d);
    return tangentBasis(d);
  }

  static int pieceIndex(const std::vector<Opening>& pieces, int cable) {
    for (int j = 0; j < static_cast<int>(pieces.size()); ++j)
      if (pieces[j].cable == cable) return j;
    return -1;
  }

  bool openPiece(RodState<J>& st, const Opening& o, const Vec3T<J>& t_out) {
    CableRun<J>& run = st.runs[o.cable];
    const J ratio = guideTensionRatio(o.t_in, t_out, model_.friction[o.cable], lc_.branch);
    if (valueOf(ratio) <= 0.0) {
      lockFailure(o);
      return false;
    }
    run.active = true;
    run.continuous = false;
    run.guide = o.guide;
    run.from = st.p + mulMat<J>(st.R, robot_.cables()[o.cable].offset.template cast<J>());
    run.dir = t_out;
    run.tension = o.tension_in * ratio;
    run.frame = st.R;
    recordGuide(st, o, t_out, run.tension);
    return true;
  }

  /// Integrate one grid interval and process the events at its end. `opens` receives the guides reached
  /// there (to be opened by the caller); pieces that close there are appended to `closed`.
  void integrateInterval(RodState<J>& st, std::size_t index, std::vector<Closing>* closed,
                         std::vector<Opening>& opens) {
    opens.clear();
    const ShootingGrid::Interval& iv = grid_.intervals[index];
    current_portion_ = iv.portion;
    const Portion& por = robot_.portions()[iv.portion];
    const double h = (iv.s1 - iv.s0) / iv.substeps;
    for (int k = 0; k < iv.substeps && ok(); ++k) {
      const bool planar = planarState(st, por);
      if (planar) {
        evaluatePlanar(por, st.p, st.R(0, 0), st.R(0, 2), st.R(2, 0), st.R(2, 2), st.E, st.M[1], st.runs,
                       st.span_tension, stage_[0]);
      } else {
        evaluatePoint(robot_, por, lc_, model_, st.p, st.R, st.E, st.M, st.runs, st.span_tension, stage_[0]);
      }
      // An interval starts where the one before ended, whose end node is the one kept (flushNodes): of
      // the start node only the strains count, for the peak strain of this interval's portion.
      recordNode(st, iv.s0 + k * h, iv.portion, stage_[0], k == 0 && index > 0);
      if (planar) {
        stepPlanar(st, por, h);
      } else {
        step(st, por, h);
      }
      if (far_gaps_ == FarGaps::Bounded) observeSpeed();
      for (const ShootingGrid::InnerNode& in : grid_.innerNodes(iv))
        if (in.substep == k && ok()) innerGap(in, h);
    }
    if (!ok()) return;
    for (std::size_t c = 0; c < st.runs.size(); ++c)
      if (st.runs[c].active && st.runs[c].continuous) st.runs[c].tension = st.span_tension[c];
    recordEndNode(st, iv.s1, iv.portion);  // the node at the end of the interval, still on this portion
    for (const ShootingGrid::Event& ev : grid_.eventsAtEnd(iv)) {
      if (ev.type == ShootingGrid::Event::Type::Contact) {
        applyContact(st, ev.index);
        continue;
      }
      if (ev.type == ShootingGrid::Event::Type::PointLoad) {
        applyPointLoad(st, ev.index, por);
        continue;
      }
      const int c = ev.cable;
      Vec3T<J> t_in;
      J tension_in;
      closeRun(st, c, por, t_in, tension_in, closed);
      if (ev.type == ShootingGrid::Event::Type::Anchor) {
        st.runs[c].active = false;
        recordAnchor(st, c, t_in, tension_in);
      } else {
        opens.push_back({c, ev.index, t_in, tension_in});
      }
    }
  }

  /// A candidate contact node (MODEL.md §6): the wall pushes with lambda along its normal through p(s)
  /// (frictionless: no moment about p), and the gap g = d(p) - r_rod is recorded. The gap's derivative is
  /// the normal times dp (the wall's normal is the gradient of its signed distance).
  void applyContact(RodState<J>& st, int index) {
    const ContactNode& node = contacts_->nodes()[index];
    const WallConstraint& wall = *contacts_->walls()[node.wall];
    const Vec3 p = values(st.p);
    Vec3T<J> dp = st.p;
    for (int i = 0; i < 3; ++i) dp[i].a = 0.0;
    const SurfaceQuery q = recordGap(index, st.p);
    const J& lambda = (*contact_forces_)[index];
    if (lambda.a == 0.0) {  // an unloaded node: lambda dn = 0, only d(lambda) n remains
      st.E -= lambda * q.normal.cast<J>();
      return;
    }
    // The force turns with the normal as the node moves (strongly near a corner: dn/dp = (I - n n^T)/|p - x|).
    // Its derivative, by central differences of the wall's normal, keeps the Newton iteration exact.
    const double h = 1e-7 * std::max(robot_.length(), 1e-3);
    Mat3 dn;
    for (int k = 0; k < 3; ++k)
      dn.col(k) = (wall.query(p + h * Vec3::Unit(k)).normal - wall.query(p - h * Vec3::Unit(k)).normal) / (2.0 * h);
    const Vec3T<J> normal = q.normal.cast<J>() + dn.cast<J>() * dp;
    st.E -= lambda * normal;
  }

  /// The gap g = d(p) - r_rod of candidate node `index` at the point p of the rod (with p's derivatives:
  /// the wall's normal is the gradient of its signed distance), stored for the caller.
  SurfaceQuery recordGap(int index, const Vec3T<J>& p) {
    const ContactNode& node = contacts_->nodes()[index];
    const SurfaceQuery q = contacts_->walls()[node.wall]->query(values(p));
    J gap(q.distance - node.rod_radius);
    for (int i = 0; i < 3; ++i) {
      J dpi = p[i];
      dpi.a = 0.0;
      gap += q.normal[i] * dpi;
    }
    (*gaps_)[index] = gap;
    if (in_unit_) unit_gaps_.push_back(index);
    if (far_gaps_ == FarGaps::Bounded) certify(node, q, values(p));
    return q;
  }

  /// A node's distance as the certificate of its wall's farther nodes (FarGaps::Bounded), kept when it
  /// bounds them better than the wall's certificate so far (the Lipschitz bound works in both directions of
  /// s). An exact distance is its own distance to the free side; for another wall that distance less its
  /// slack (WallConstraint::freeSideSlack), asked only where it may spare a node.
  void certify(const ContactNode& node, const SurfaceQuery& q, const Vec3& p) {
    double clearance = q.distance;
    if (!far_exact_[node.wall]) {
      if (!(q.distance - node.rod_radius > far_margin_)) return;
      const WallConstraint& wall = *contacts_->walls()[node.wall];
      const std::optional<double> side = wall.freeSideDistance(p);
      if (!side) return;
      clearance = *side - wall.freeSideSlack();
    }
    FarCertificate& c = far_[node.wall];
    if (clearance > c.clearance - kChordPerArc * top_speed_ * std::abs(node.s - c.s)) c = {node.s, clearance};
  }

  /// The lower bound of an open node's gap that its wall's certificate gives, or -inf. Between them the
  /// centreline is no longer than the arc times its largest speed |p'| = |v| on the pass so far (every step
  /// up to the node's), with kChordPerArc for what the stages' samples may miss.
  double farBound(const ContactNode& node) const {
    const FarCertificate& c = far_[node.wall];
    return c.clearance - kChordPerArc * top_speed_ * std::abs(node.s - c.s) - node.rod_radius;
  }

  /// The largest centreline speed |p'| = |v| at the stages of the step just taken (FarGaps::Bounded): about
  /// 1 + 1e-4 on a tube, more on a soft generic section. Never below 1.
  void observeSpeed() {
    double top = top_speed_ * top_speed_;
    for (const Vec3T<J>& d : step_dp_) top = std::max(top, values(d).squaredNorm());
    top_speed_ = std::sqrt(top);
  }

  /// An open candidate node inside an integration step: its position from the continuous extension of
  /// the RK4 step just taken (third order, no extra evaluation; Hairer, Norsett & Wanner, Solving ODEs I,
  /// §II.6): p(s0 + theta h) = p0 + h (b1 k1 + b2 (k2 + k3) + b4 k4), which is the step's own update at
  /// theta = 1. Such a node carries no force: a force needs a breakpoint (ShootingGrid::build).
  void innerGap(const ShootingGrid::InnerNode& in, double h) {
    const J& lambda = (*contact_forces_)[in.node];
    if (lambda.a != 0.0 || !lambda.v.isZero())
      return fail(SolveStatus::InvalidInput, "a force at a candidate node that is not a breakpoint of the grid");
    if (far_gaps_ == FarGaps::Bounded) {
      const double bound = farBound(contacts_->nodes()[in.node]);
      if (bound > far_margin_) {
        (*gaps_)[in.node] = J(bound);
        return;
      }
    }
    const double t = in.theta, t2 = t * t, t3 = t2 * t;
    const double b1 = t - 1.5 * t2 + t3 * (2.0 / 3.0), b2 = t2 - t3 * (2.0 / 3.0), b4 = t3 * (2.0 / 3.0) - 0.5 * t2;
    Vec3T<J> p = step_p0_;
    for (int i = 0; i < 3; ++i)
      p[i] += (h * b1) * step_dp_[0][i] + (h * b2) * (step_dp_[1][i] + step_dp_[2][i]) + (h * b4) * step_dp_[3][i];
    recordGap(in.node, p);
  }

  /// End the current piece or span of cable c at the present point: its incoming direction and tension.
  void closeRun(const RodState<J>& st, int c, const Portion& por, Vec3T<J>& t_in, J& tension_in,
                std::vector<Closing>* closed) {
    const CableRun<J>& run = st.runs[c];
    if (run.continuous) {
      t_in = spanTangentWorld(st, c, por);
      tension_in = st.span_tension[c];
      return;
    }
    const Vec3T<J> x = st.p + mulMat<J>(st.R, robot_.cables()[c].offset.template cast<J>());
    const Vec3T<J> chord = x - run.from;
    t_in = run.dir;
    tension_in = run.tension;
    if (closed) closed->push_back({c, mulMatT<J>(run.frame, chord / chord.norm())});
  }

  Vec3T<J> spanTangentWorld(const RodState<J>& st, int c, const Portion& por) {
    std::vector<CableRun<J>>& probe = scratch_runs_;
    probe = st.runs;
    probe[c].active = true;
    probe[c].continuous = true;
    evaluatePoint(robot_, por, lc_, model_, st.p, st.R, st.E, st.M, probe, st.span_tension, probe_);
    return mulMat(st.R, probe_.tangent_body[c]);
  }

  /// One RKMK4 step of length h (see shooting.hpp).
  void step(RodState<J>& st, const Portion& por, double h) {
    const std::size_t nc = st.runs.size();
    Vec3T<J>* dp = step_dp_;  // kept with the start point for the dense output of innerGap
    step_p0_ = st.p;
    Vec3T<J> dM[4], kk[4];
    std::vector<J>* dT = scratch_dT_;
    // Tensions change along continuously routed spans only (inside cable pieces they are constant).
    bool spans = false;
    for (const CableRun<J>& r : st.runs) spans = spans || (r.active && r.continuous);
    // M' = -p' x E vanishes where no external force acts distally (E = 0 with no derivative: a pure cable
    // load), and M stays constant over the step.
    const bool loaded = !(isExactZero(st.E[0]) && isExactZero(st.E[1]) && isExactZero(st.E[2]));
    dp[0] = mulMat(st.R, stage_[0].v);
    if (loaded) dM[0] = -cross3(dp[0], st.E);
    if (spans) dT[0] = stage_[0].dtension;
    kk[0] = stage_[0].u;
    const double a[3] = {0.5, 0.5, 1.0};
    for (int j = 1; j < 4; ++j) {
      const Vec3T<J> omega = J(a[j - 1] * h) * kk[j - 1];
      const QuatT<J> qj = quatMultiply(st.q, quatExp(omega));
      const Mat3T<J> Rj = quatToRotation(qj);
      const Vec3T<J> pj = st.p + J(a[j - 1] * h) * dp[j - 1];
      const Vec3T<J> Mj = loaded ? Vec3T<J>(st.M + J(a[j - 1] * h) * dM[j - 1]) : st.M;
      std::vector<J>& tj = scratch_tension_;
      if (spans) {
        tj = st.span_tension;
        for (std::size_t c = 0; c < nc; ++c) tj[c] += J(a[j - 1] * h) * dT[j - 1][c];
      }
      evaluatePoint(robot_, por, lc_, model_, pj, Rj, st.E, Mj, st.runs, spans ? tj : st.span_tension, stage_[j]);
      dp[j] = mulMat(Rj, stage_[j].v);
      if (loaded) dM[j] = -cross3(dp[j], st.E);
      if (spans) dT[j] = stage_[j].dtension;
      kk[j] = dexpInvRight(omega, stage_[j].u);
    }
    for (const auto& sj : stage_)
      if (!sj.ok) return fail(SolveStatus::Diverged, "the continuous cable tangent did not converge");
    const J w(h / 6.0);
    const Vec3T<J> Omega = w * (kk[0] + J(2) * kk[1] + J(2) * kk[2] + kk[3]);
    st.p += w * (dp[0] + J(2) * dp[1] + J(2) * dp[2] + dp[3]);
    if (loaded) st.M += w * (dM[0] + J(2) * dM[1] + J(2) * dM[2] + dM[3]);
    if (spans)
      for (std::size_t c = 0; c < nc; ++c)
        st.span_tension[c] += w * (dT[0][c] + J(2) * dT[1][c] + J(2) * dT[2][c] + dT[3][c]);
    st.q = quatMultiply(st.q, quatExp(Omega));
    st.R = quatToRotation(st.q);
    if (!std::isfinite(st.p.squaredNorm().a) || !std::isfinite(st.M.squaredNorm().a))
      fail(SolveStatus::Diverged, "the shape left the finite numbers");
  }

  /// A state in the body x-z plane to the bit: every out-of-plane component (value and derivatives) of the
  /// position, the wrench and the orientation exactly zero, its cable pieces in the plane and its
  /// continuously routed spans at offsets in it, on a portion whose law keeps the plane. Bending is then
  /// about body y alone, the rotations of a step commute, and the step below computes only the in-plane
  /// components (docs/model.md §7, planar steps).
  bool planarState(const RodState<J>& st, const Portion& por) const {
    if (!por.law.keepsPlane()) return false;
    if (!(isExactZero(st.p[1]) && isExactZero(st.E[1]) && isExactZero(st.M[0]) && isExactZero(st.M[2]) &&
          isExactZero(st.q[1]) && isExactZero(st.q[3])))
      return false;
    for (std::size_t c = 0; c < st.runs.size(); ++c) {
      const CableRun<J>& r = st.runs[c];
      if (!r.active) continue;
      if (r.continuous ? robot_.cables()[c].offset.y() != 0.0 : !(isExactZero(r.dir[1]) && isExactZero(r.from[1])))
        return false;
    }
    return true;
  }

  /// In-plane components: (x, z) of a vector in the body x-z plane and y of one normal to it, e.g. the
  /// wrench (n_x, n_z; m_y) or the strains (v_x, v_z; u_y).
  struct InPlane {
    J x, z, y;
  };

  /// evaluatePoint of a planar state, at the point p with the rotation R = [r00 0 r02; 0 1 0; r20 0 r22],
  /// the moment (0, my, 0) and the span tensions `tension`. The operations on the in-plane components are
  /// evaluatePoint's, in its order (the tangents' fixed point and the capstan law of continuous spans
  /// included); the terms it adds that are exactly zero are skipped, so the values are the same to the bit.
  void evaluatePlanar(const Portion& por, const Vec3T<J>& p, const J& r00, const J& r02, const J& r20, const J& r22,
                      const Vec3T<J>& E, const J& My, const std::vector<CableRun<J>>& runs,
                      const std::vector<J>& tension, StageOut<J>& out) const {
    out.ok = true;
    J nx = E[0], nz = E[2], my = My;
    bool any_span = false;
    for (const CableRun<J>& r : runs) {
      any_span = any_span || (r.active && r.continuous);
      if (r.active && !r.continuous) {
        const J fx = r.tension * r.dir[0], fz = r.tension * r.dir[2];
        nx -= fx;
        nz -= fz;
        my -= (r.from[2] - p[2]) * fx - (r.from[0] - p[0]) * fz;  // (r.from - p) x f, its y component
      }
    }
    const InPlane wrench{r00 * nx + r20 * nz, r02 * nx + r22 * nz, my};  // R^T n, R^T m
    InPlane body = wrench, strains;
    if (any_span) {
      planarSpans(por, runs, tension, wrench, body, strains, out);
    } else {
      planarLaw(por, body, strains);
    }
    out.v = Vec3T<J>(strains.x, J(0), strains.z);
    out.u = Vec3T<J>(J(0), strains.y, J(0));
    out.n_body = Vec3T<J>(body.x, J(0), body.z);
    out.m_body = Vec3T<J>(J(0), body.y, J(0));
  }

  /// The constitutive law of a planar wrench (stiffness-scaled as evaluatePoint's): strains (v_x, v_z; u_y).
  void planarLaw(const Portion& por, const InPlane& wrench, InPlane& strains) const {
    if (model_.scaled) {
      const J& k = model_.inverse_stiffness;
      por.law.planarStrains(J(wrench.x * k), J(wrench.z * k), J(wrench.y * k), lc_.branch, strains.x, strains.z,
                            strains.y);
    } else {
      por.law.planarStrains(wrench.x, wrench.z, wrench.y, lc_.branch, strains.x, strains.z, strains.y);
    }
  }

  /// The continuous spans of evaluatePlanar: the fixed point of their body tangents t = w/|w|,
  /// w = v + u x r (r = (r_x, 0, 0) at most: offsets in the plane), which sets the body wrench `body`
  /// (`wrench` less the spans' pull) and its `strains`, and the capstan rate of each span.
  void planarSpans(const Portion& por, const std::vector<CableRun<J>>& runs, const std::vector<J>& tension,
                   const InPlane& wrench, InPlane& body, InPlane& strains, StageOut<J>& out) const {
    const std::size_t nc = runs.size();
    out.resetSpans(nc);
    bool derivatives = model_.scaled && hasDerivative(model_.inverse_stiffness);
    derivatives = derivatives || hasDerivative(wrench.x) || hasDerivative(wrench.z) || hasDerivative(wrench.y);
    for (std::size_t c = 0; c < nc; ++c)
      derivatives = derivatives || (runs[c].active && runs[c].continuous && hasDerivative(tension[c]));
    for (int it = 0; it < 80; ++it) {
      body = wrench;
      for (std::size_t c = 0; c < nc; ++c)
        if (runs[c].active && runs[c].continuous) {
          const Vec3T<J> r = robot_.cables()[c].offset.template cast<J>();
          const J fx = tension[c] * out.tangent_body[c][0], fz = tension[c] * out.tangent_body[c][2];
          body.x -= fx;
          body.z -= fz;
          body.y -= r[2] * fx - r[0] * fz;  // r x f, its y component
        }
      planarLaw(por, body, strains);
      double change = 0.0;
      for (std::size_t c = 0; c < nc; ++c)
        if (runs[c].active && runs[c].continuous) {
          const Vec3T<J> r = robot_.cables()[c].offset.template cast<J>();
          const J wx = strains.x, wz = strains.z - strains.y * r[0];  // v + u x r
          using std::sqrt;
          const J norm = sqrt(J(wx * wx + wz * wz));
          const J tx = wx / norm, tz = wz / norm;
          const double ex = valueOf(tx) - valueOf(out.tangent_body[c][0]);
          const double ez = valueOf(tz) - valueOf(out.tangent_body[c][2]);
          double d = ex * ex + ez * ez;
          if (!(d == d)) d = 1.0;  // NaN: not converged
          change = std::max(change, d);
          out.tangent_body[c] = Vec3T<J>(tx, J(0), tz);
        }
      if (change < 1e-30 && (it > 0 || !derivatives)) break;
      if (it == 79) out.ok = false;
    }
    // Capstan law along a span (evaluatePoint): |u x t| = |u_y| |t|, (u_y t_z, 0, -u_y t_x).
    for (std::size_t c = 0; c < nc; ++c)
      if (runs[c].active && runs[c].continuous) {
        const J& mu = model_.friction[c];
        if (isExactZero(mu)) continue;
        const J a = strains.y * out.tangent_body[c][2], b = strains.y * out.tangent_body[c][0];
        const J t2 = a * a + b * b;
        using std::sqrt;
        const J rate = valueOf(t2) < 1e-300 ? J(0) : sqrt(t2);
        out.dtension[c] = (lc_.branch == Branch::Loading ? -mu : mu) * tension[c] * rate;
      }
  }

  /// step() of a planar state (planarState): the same RKMK4 step on the in-plane components only. The
  /// orientation is q = (w, 0, y, 0), a stage's exp(Omega) turns about y alone, and dexp^-1 of a rotation
  /// about the axis it turns about is the identity; the operations on what is not zero are step()'s.
  void stepPlanar(RodState<J>& st, const Portion& por, double h) {
    const std::size_t nc = st.runs.size();
    Vec3T<J>* dp = step_dp_;
    step_p0_ = st.p;
    std::vector<J>* dT = scratch_dT_;
    bool spans = false;
    for (const CableRun<J>& r : st.runs) spans = spans || (r.active && r.continuous);
    const bool loaded = !(isExactZero(st.E[0]) && isExactZero(st.E[1]) && isExactZero(st.E[2]));
    auto planarDp = [](const J& r00, const J& r02, const J& r20, const J& r22, const StageOut<J>& so) {
      return Vec3T<J>(r00 * so.v[0] + r02 * so.v[2], J(0), r20 * so.v[0] + r22 * so.v[2]);  // R v
    };
    auto momentRate = [&](const Vec3T<J>& d) { return J(-(d[2] * st.E[0] - d[0] * st.E[2])); };  // -(p' x E)_y
    // The half-angle quaternion (w, 0, y, 0) of q ⊗ exp((0, omega, 0)).
    auto turn = [](const J& w, const J& y, const J& omega, J& w_out, J& y_out) {
      J ew, half_sinc;
      halfAngleCosSinc(J(omega * omega), ew, half_sinc);
      const J ey = half_sinc * omega;
      w_out = w * ew - y * ey;
      y_out = w * ey + y * ew;
    };
    J dM[4], kk[4];
    dp[0] = planarDp(st.R(0, 0), st.R(0, 2), st.R(2, 0), st.R(2, 2), stage_[0]);
    if (loaded) dM[0] = momentRate(dp[0]);
    if (spans) dT[0] = stage_[0].dtension;
    kk[0] = stage_[0].u[1];
    const double a[3] = {0.5, 0.5, 1.0};
    for (int j = 1; j < 4; ++j) {
      const J ah(a[j - 1] * h);
      const J omega = ah * kk[j - 1];
      J qw, qy;
      turn(st.q[0], st.q[2], omega, qw, qy);
      const J yy = qy * qy, wy = qw * qy;
      const J r00 = J(1) - J(2) * yy, r02 = J(2) * wy, r20 = J(2) * (J(0) - wy);  // quatToRotation
      const Vec3T<J> pj(st.p[0] + ah * dp[j - 1][0], st.p[1], st.p[2] + ah * dp[j - 1][2]);
      const J Mj = loaded ? J(st.M[1] + ah * dM[j - 1]) : st.M[1];
      std::vector<J>& tj = scratch_tension_;
      if (spans) {
        tj = st.span_tension;
        for (std::size_t c = 0; c < nc; ++c) tj[c] += ah * dT[j - 1][c];
      }
      evaluatePlanar(por, pj, r00, r02, r20, r00, st.E, Mj, st.runs, spans ? tj : st.span_tension, stage_[j]);
      dp[j] = planarDp(r00, r02, r20, r00, stage_[j]);
      if (loaded) dM[j] = momentRate(dp[j]);
      if (spans) dT[j] = stage_[j].dtension;
      kk[j] = stage_[j].u[1];
    }
    for (const auto& sj : stage_)
      if (!sj.ok) return fail(SolveStatus::Diverged, "the continuous cable tangent did not converge");
    const J w(h / 6.0);
    const J Omega = w * (kk[0] + J(2) * kk[1] + J(2) * kk[2] + kk[3]);
    for (int i : {0, 2}) st.p[i] += w * (dp[0][i] + J(2) * dp[1][i] + J(2) * dp[2][i] + dp[3][i]);
    if (loaded) st.M[1] += w * (dM[0] + J(2) * dM[1] + J(2) * dM[2] + dM[3]);
    if (spans)
      for (std::size_t c = 0; c < nc; ++c)
        st.span_tension[c] += w * (dT[0][c] + J(2) * dT[1][c] + J(2) * dT[2][c] + dT[3][c]);
    J qw, qy;
    turn(st.q[0], st.q[2], Omega, qw, qy);
    st.q = QuatT<J>(qw, J(0), qy, J(0));
    st.R = quatToRotation(st.q);
    if (!std::isfinite(st.p.squaredNorm().a) || !std::isfinite(st.M.squaredNorm().a))
      fail(SolveStatus::Diverged, "the shape left the finite numbers");
  }

  int currentPortion() const { return current_portion_; }

  /// A node recorded inside a piece keeps its Jets until the piece is accepted, so that the piece's
  /// final first-order correction reaches the stored values too. The wrench is kept in the body frame.
  /// The node at the end of an interval is `deferred`: only its state is kept, and its strains and wrench
  /// are evaluated once, in plain doubles, when it is flushed (most piece integrations are retried, and
  /// this evaluation would otherwise be one in five of a pass, carried with all of its Jet slots).
  struct PendingNode {
    double s = 0.0;
    int portion = 0;
    Vec3T<J> p, n_body, m_body, v, u;
    QuatT<J> q;
    int deferred = -1;  ///< index into deferred_states_, or -1
    bool strains_only = false;  ///< a node that coincides with the one before: only v, u are kept
  };
  struct PendingGuide {
    GuideState value;  ///< s and flags
    Vec3T<J> point, t_in, t_out;
    J tension_in, tension_out;
  };

  /// What evaluateDeferred reads of a node's state: no rotation matrix (it follows from q) and no piece
  /// frames, so that keeping and correcting the node costs less than a whole RodState.
  struct DeferredRun {
    bool active = false, continuous = false;
    Vec3T<J> from, dir;
    J tension, span_tension;
  };
  struct DeferredState {
    Vec3T<J> p, E, M;
    QuatT<J> q;
    std::vector<DeferredRun> runs;
  };
  static void correctDeferred(DeferredState& d, const LocalCorrection<B, N - B>& c) {
    correctJet<B>(d.p, c);
    correctJet<B>(d.E, c);
    correctJet<B>(d.M, c);
    correctJet<B>(d.q, c);
    d.q /= d.q.norm();  // as in correctState
    for (DeferredRun& r : d.runs) {
      correctJet<B>(r.from, c);
      correctJet<B>(r.dir, c);
      correctJet<B>(r.tension, c);
      correctJet<B>(r.span_tension, c);
    }
  }
  void correctNode(PendingNode& n, const LocalCorrection<B, N - B>& c) {
    if (n.deferred >= 0) return correctDeferred(deferred_states_[n.deferred], c);
    if (n.strains_only) {
      correctJet<B>(n.v, c);
      correctJet<B>(n.u, c);
      return;
    }
    for (Vec3T<J>* x : {&n.p, &n.n_body, &n.m_body, &n.v, &n.u}) correctJet<B>(*x, c);
    correctJet<B>(n.q, c);
    n.q /= n.q.norm();  // as in correctState
  }
  void correctGuide(PendingGuide& g, const LocalCorrection<B, N - B>& c) {
    for (Vec3T<J>* x : {&g.point, &g.t_in, &g.t_out}) correctJet<B>(*x, c);
    correctJet<B>(g.tension_in, c);
    correctJet<B>(g.tension_out, c);
  }

  void recordNode(const RodState<J>& st, double s, int portion, const StageOut<J>& so, bool strains_only) {
    if (!record_) return;
    if (strains_only) {
      PendingNode pn;
      pn.s = s;
      pn.portion = portion;
      pn.v = so.v;
      pn.u = so.u;
      pn.strains_only = true;
      pending_nodes_.push_back(pn);
      return;
    }
    pending_nodes_.push_back({s, portion, st.p, so.n_body, so.m_body, so.v, so.u, st.q, -1, false});
  }
  /// The node at the end of an interval (evaluated when flushed, see PendingNode).
  void recordEndNode(const RodState<J>& st, double s, int portion) {
    if (!record_) return;
    if (deferred_used_ == deferred_states_.size()) deferred_states_.emplace_back();
    DeferredState& d = deferred_states_[deferred_used_];
    d.p = st.p;
    d.E = st.E;
    d.M = st.M;
    d.q = st.q;
    d.runs.resize(st.runs.size());  // reuses the capacity held
    for (std::size_t c = 0; c < st.runs.size(); ++c) {
      const CableRun<J>& r = st.runs[c];
      d.runs[c] = {r.active, r.continuous, r.from, r.dir, r.tension, st.span_tension[c]};
    }
    PendingNode pn;
    pn.s = s;
    pn.portion = portion;
    pn.deferred = static_cast<int>(deferred_used_++);
    pending_nodes_.push_back(pn);
  }
  void clearPendingNodes() {
    pending_nodes_.clear();
    deferred_used_ = 0;
  }

  static Vec3 values(const Vec3T<J>& x) { return Vec3(x[0].a, x[1].a, x[2].a); }

  /// Strains and wrench of a deferred node from its state, in doubles (the same law as the pass).
  void evaluateDeferred(const PendingNode& pn, RodNode& n) {
    const DeferredState& st = deferred_states_[pn.deferred];
    const Vec3 p = values(st.p);
    Quat q;
    for (int i = 0; i < 4; ++i) q[i] = st.q[i].a;
    const Mat3 R = quatToRotation(q);
    flush_runs_.resize(st.runs.size());
    flush_span_.resize(st.runs.size());
    for (std::size_t c = 0; c < st.runs.size(); ++c) {
      const DeferredRun& r = st.runs[c];
      CableRun<double>& d = flush_runs_[c];
      d.active = r.active;
      d.continuous = r.continuous;
      d.from = values(r.from);
      d.dir = values(r.dir);
      d.tension = r.tension.a;
      flush_span_[c] = r.span_tension.a;
    }
    evaluatePoint(robot_, robot_.portions()[pn.portion], lc_, flush_model_, p, R, values(st.E), values(st.M),
                  flush_runs_, flush_span_, flush_out_);
    n.position = p;
    n.quaternion = q;
    n.force = R * flush_out_.n_body;
    n.moment = R * flush_out_.m_body;
    n.v = flush_out_.v;
    n.u = flush_out_.u;
  }

  void flushNodes(std::vector<PendingNode>& nodes) {
    for (const PendingNode& pn : nodes) {
      if (pn.strains_only) {
        portionStrainPeak(robot_.portions()[pn.portion], values(pn.v), values(pn.u), record_->peak_strain[pn.portion]);
        continue;
      }
      RodNode n;
      n.s = pn.s;
      n.portion = pn.portion;
      if (pn.deferred >= 0) {
        evaluateDeferred(pn, n);
      } else {
        for (int i = 0; i < 4; ++i) n.quaternion[i] = pn.q[i].a;
        const Mat3 R = quatToRotation(n.quaternion);
        n.position = values(pn.p);
        n.force = R * values(pn.n_body);
        n.moment = R * values(pn.m_body);
        n.v = values(pn.v);
        n.u = values(pn.u);
      }
      portionStrainPeak(robot_.portions()[n.portion], n.v, n.u, record_->peak_strain[n.portion]);
      // An interval's end node and the next interval's start node coincide: keep the proximal one.
      if (record_->nodes.empty() || n.s > record_->nodes.back().s + 1e-15) record_->nodes.push_back(n);
    }
    nodes.clear();
    deferred_used_ = 0;
  }

  void recordGuide(const RodState<J>& st, const Opening& o, const Vec3T<J>& t_out, const J& tension_out) {
    if (!record_) return;
    PendingGuide g;
    g.value.s = robot_.cables()[o.cable].guides[o.guide];
    g.value.continuous_after = robot_.cables()[o.cable].opens_continuous[o.guide];
    g.point = st.p + st.R * robot_.cables()[o.cable].offset.template cast<J>();
    g.t_in = o.t_in;
    g.t_out = t_out;
    g.tension_in = o.tension_in;
    g.tension_out = tension_out;
    pending_guides_.push_back({o.cable, g});
    if (!in_unit_) commitGuides();
  }

  void recordAnchor(const RodState<J>& st, int c, const Vec3T<J>& t_in, const J& tension_in) {
    if (!record_) return;
    PendingGuide g;
    g.value.s = robot_.cables()[c].anchor_s;
    g.value.anchor = true;
    g.point = st.p + st.R * robot_.cables()[c].offset.template cast<J>();
    g.t_in = g.t_out = t_in;
    g.tension_in = tension_in;
    g.tension_out = J(0);
    pending_guides_.push_back({c, g});
    if (!in_unit_) commitGuides();
  }

  // Guides recorded while a piece is being solved are kept only from its accepted iteration.
  void commitGuides() {
    if (!record_) return;
    for (auto& [c, pg] : pending_guides_) {
      GuideState g = pg.value;
      g.point = values(pg.point);
      g.t_in = values(pg.t_in);
      g.t_out = values(pg.t_out);
      g.tension_in = pg.tension_in.a;
      g.tension_out = pg.tension_out.a;
      g.normal_force = g.anchor ? g.tension_in : guideNormalForce(g.tension_in, g.tension_out, g.t_in, g.t_out);
      record_->guides[c].push_back(g);
    }
    pending_guides_.clear();
  }

  const Robot& robot_;
  const ShootingGrid& grid_;
  const LoadCase& lc_;
  PassRecord* record_;
  double piece_tol_;
  const ParameterSeeds* seeds_;
  std::vector<PassCheckpoint>* take_ = nullptr;
  const PassCheckpoint* resume_ = nullptr;
  PassModel<J> model_;
  Vec3T<J> tip_position_, tip_axis_;
  PassOutput out_;
  int current_portion_ = 0;
  bool in_unit_ = false;
  const ContactSet* contacts_ = nullptr;
  const std::vector<J>* contact_forces_ = nullptr;
  std::vector<J>* gaps_ = nullptr;
  std::vector<int> unit_gaps_;  ///< gaps recorded inside the piece being solved
  /// FarGaps::Bounded: the centreline between two nodes is no longer than kChordPerArc times the arc times
  /// the largest speed |v| the pass has seen (top_speed_; kChordPerArc for what the stage samples miss), and
  /// a node is left with its bound only when that exceeds kFarMargin L, which also covers the first-order
  /// correction of an accepted piece (accepted only where that correction is exact to rounding, so a small
  /// move of the state) and the dense output's error (2.6e-8 m), both orders smaller.
  static constexpr double kChordPerArc = 1.01, kFarMargin = 1e-2;
  double top_speed_ = 1.0;
  /// Of one wall: at arc length s a node whose distance to the free side (less the wall's slack) is
  /// `clearance`, or none yet (-inf).
  struct FarCertificate {
    double s = 0.0;
    double clearance = -std::numeric_limits<double>::infinity();
  };
  FarGaps far_gaps_ = FarGaps::Exact;
  double far_margin_ = 0.0;
  std::vector<FarCertificate> far_, unit_far_;  ///< per wall: on the way, and where the piece being solved began
  std::vector<char> far_exact_;                 ///< per wall: its distance is its free side's (its own certificate)
  StageOut<J> stage_[4];
  StageOut<J> probe_;
  Vec3T<J> step_p0_, step_dp_[4];  ///< start point and stage slopes p' of the last RK4 step
  // Scratch storage reused by every step (no allocation in the integration loop).
  std::vector<J> scratch_dT_[4];
  std::vector<J> scratch_tension_;
  std::vector<CableRun<J>> scratch_runs_;
  std::vector<PendingNode> pending_nodes_;
  std::vector<DeferredState> deferred_states_;  ///< states of the deferred nodes (pool, see PendingNode)
  std::size_t deferred_used_ = 0;
  PassModel<double> flush_model_;  ///< the values of model_
  std::vector<CableRun<double>> flush_runs_;
  std::vector<double> flush_span_;
  StageOut<double> flush_out_;
  // Scratch storage of openAll/solvePieces/execute, reused by every piece (a unit never nests: pieces
  // that open where a unit ends are returned to the caller, not solved inside it).
  std::vector<Opening> opens_, pieces_, reached_;
  std::vector<Closing> closed_;
  RodState<J> unit_start_;
  std::vector<Vec3T<J>> dir_body_, best_dir_, d_;
  std::vector<Vec3> warm_dir_;
  std::vector<std::size_t> change_;
  std::vector<std::pair<Vec3, Vec3>> basis_, best_basis_;
  std::vector<std::pair<int, PendingGuide>> pending_guides_;
  std::vector<PieceChange> piece_change_;  // a handful of entries: linear search
  const PieceTensions* guess_tensions_ = nullptr;

  /// E = M = 0 exactly, values and derivatives: the external loads distal to this point (their resultant
  /// and moment, shooting.hpp) vanish, as everywhere along a rod loaded by its cables alone.
  static bool cableOnly(const RodState<J>& st) {
    for (int i = 0; i < 3; ++i)
      if (!isExactZero(st.E[i]) || !isExactZero(st.M[i])) return false;
    return true;
  }

  /// Predictor where cables alone load the rod. With E = M = 0 the internal wrench of a piece is its own
  /// cable's pull (shooting.hpp), so the piece's local problem involves only the tension arriving at its
  /// guide (and, through the previous piece, the incoming cable): the pieces of one kind share one smooth
  /// direction-tension curve d(T). Three points of that curve lie near the piece's tension: the last such
  /// piece of this pass, and that piece and this one in the warm start (a sequence step apart). The
  /// quadratic through them replaces the guess when its nodes are distinct and its weights moderate
  /// (docs/model.md §5, "Guesses"); it only moves the start of the local iteration.
  void tensionGuess(const Opening& o, const PieceChange& pc, const Vec3& warm, Vec3& guess) const {
    if (!guess_tensions_ || !pc.last.valid) return;
    const double x0 = pc.last.warm_tension, x1 = pc.last.tension, x2 = (*guess_tensions_)[o.cable][o.guide];
    const double x = o.tension_in.a;
    const double d01 = x0 - x1, d02 = x0 - x2, d12 = x1 - x2, tiny = 1e-9 * std::abs(x);
    if (!(x2 > 0.0) || std::abs(d01) <= tiny || std::abs(d02) <= tiny || std::abs(d12) <= tiny) return;
    const double w0 = (x - x1) * (x - x2) / (d01 * d02), w1 = -(x - x0) * (x - x2) / (d01 * d12),
                 w2 = (x - x0) * (x - x1) / (d02 * d12);
    if (std::abs(w0) + std::abs(w1) + std::abs(w2) > kMaxGuessWeight) return;
    const Vec3 d = w0 * pc.last.warm_dir + w1 * pc.last.dir + w2 * warm;
    if (d.norm() > 0.5) guess = d.normalized();
  }
  static constexpr double kMaxGuessWeight = 50.0;

  /// Acceptance of a local piece solution (docs/model.md §5, pieces between guides). Newton's method on
  /// the piece directions converges quadratically, g_(k+1) = c g_k^2, and the first-order correction that
  /// accepts an iterate with mismatch g leaves the same c g^2 in its direction. g < piece_tol is always
  /// accepted (the rule before this one); in a value pass also c g^2 < piece_tol^2 (1e-10 rad by
  /// default), with c twice the largest ratio g_(k+1) / g_k^2 seen on pieces of the same kind in this
  /// pass, at least kMinCurvature, and 1 before any is seen. Nearly linear pieces (an uncut link, a closed
  /// notch) are thus accepted after one integration at mismatches of up to 1e-3 or 1e-4. Derivative passes
  /// (B > 0) keep g < piece_tol: their derivative slots are first order in g.
  static constexpr double kMinCurvature = 1e-4;
  bool acceptsMismatch(const std::vector<std::size_t>& change, double g) const {
    if (!(g < std::numeric_limits<double>::infinity())) return false;
    if (B > 0 || g < piece_tol_) return g < piece_tol_;
    double c = kMinCurvature;
    for (std::size_t k : change) {
      const double seen = piece_change_[k].curvature;
      c = std::max(c, seen < 0.0 ? 1.0 : 2.0 * seen);
    }
    return c * g * g < piece_tol_ * piece_tol_;
  }
  void observeCurvature(const std::vector<std::size_t>& change, double c) {
    for (std::size_t k : change) piece_change_[k].curvature = std::max(piece_change_[k].curvature, c);
  }
  std::size_t pieceChange(int cable, const Portion& por) {
    for (std::size_t i = 0; i < piece_change_.size(); ++i) {
      const PieceChange& pc = piece_change_[i];
      if (pc.cable == cable && pc.kind == por.kind && pc.stiffness == por.law.bending_stiffness) return i;
    }
    PieceChange pc;
    pc.cable = cable;
    pc.kind = por.kind;
    pc.stiffness = por.law.bending_stiffness;
    piece_change_.push_back(pc);
    return piece_change_.size() - 1;
  }
};

}  // namespace detail

/// One shooting pass with Jet<double, N> scalars whose first B slots are d/d(E0, M0). Returns the tip values E(L), M(L) for the unknowns
/// (E0, M0); `record` receives nodes, guides and strains. `piece_tolerance` is the local chord mismatch
/// below which a piece is accepted with its first-order correction.
template <int B, int N, int P = 2>
PassOutput shoot(const Robot& robot, const ShootingGrid& grid, const LoadCase& lc, const CableDirections& guesses,
                 const Vec3T<ceres::Jet<double, N>>& E0, const Vec3T<ceres::Jet<double, N>>& M0,
                 Vec3T<ceres::Jet<double, N>>& E_tip, Vec3T<ceres::Jet<double, N>>& M_tip, PassRecord* record,
                 double piece_tolerance, const PieceTensions* guess_tensions = nullptr) {
  detail::ShootingPass<B, N, P> pass(robot, grid, lc, guesses, record, piece_tolerance);
  pass.setGuessTensions(guess_tensions);
  return pass.execute(E0, M0, E_tip, M_tip);
}

/// The same pass with contact forces at the candidate nodes of `contacts`; `gaps` receives their gaps, or
/// with FarGaps::Bounded bounds of those of far open nodes.
/// With `seeds`, uncertain model quantities carry derivatives in their slots; `tip_position` receives p(L),
/// `tip_axis` the tip's tangent R(L) e_z.
template <int B, int N, int P = 2>
PassOutput shootWithContacts(const Robot& robot, const ShootingGrid& grid, const LoadCase& lc,
                             const CableDirections& guesses, const ContactSet& contacts,
                             const std::vector<ceres::Jet<double, N>>& forces,
                             std::vector<ceres::Jet<double, N>>& gaps, const Vec3T<ceres::Jet<double, N>>& E0,
                             const Vec3T<ceres::Jet<double, N>>& M0, Vec3T<ceres::Jet<double, N>>& E_tip,
                             Vec3T<ceres::Jet<double, N>>& M_tip, PassRecord* record, double piece_tolerance,
                             const ParameterSeeds* seeds = nullptr,
                             Vec3T<ceres::Jet<double, N>>* tip_position = nullptr,
                             std::vector<detail::PassCheckpoint>* take = nullptr,
                             const detail::PassCheckpoint* resume = nullptr,
                             Vec3T<ceres::Jet<double, N>>* tip_axis = nullptr,
                             FarGaps far_gaps = FarGaps::Exact) {
  detail::ShootingPass<B, N, P> pass(robot, grid, lc, guesses, record, piece_tolerance, seeds);
  gaps.assign(contacts.nodes().size(), ceres::Jet<double, N>(0.0));
  pass.setContacts(&contacts, &forces, &gaps);
  pass.setFarGaps(far_gaps);
  pass.setCheckpoints(take);
  pass.setResume(resume);
  PassOutput out = pass.execute(E0, M0, E_tip, M_tip);
  if (tip_position) *tip_position = pass.tipPosition();
  if (tip_axis) *tip_axis = pass.tipAxis();
  return out;
}

}  // namespace contactrod
