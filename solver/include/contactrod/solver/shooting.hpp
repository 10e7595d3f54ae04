#pragma once
// Single shooting through the quasi-static Cosserat rod (MODEL.md §3) from base to tip.
//
// Unknowns at the base: E0, the resultant of all external (non-cable) forces on the rod, and M0, their
// moment about p(0). Between loads E is constant and M obeys M' = -p' x E (the balance m' + p' x n = 0 of
// the external part). The cable is an internal load: cutting the rod and the cable at s, the cable piece
// crossing the cut pulls the distal part with -T t, so the internal wrench is
//     n(s) = E - sum_c T_c t_c,      m(s) = M - sum_c (x_c - p(s)) x T_c t_c,
// with x_c any point of the crossing cable piece (MODEL.md §5 guide loads F_k = T+ t+ - T- t- telescope
// into this). For a piece between two guides, x_c is its proximal guide and t_c its direction; for a
// continuously routed span (Rucker-Webster), x_c = p + R r and t_c is the cable tangent R(v + u x r)/|.|,
// found by a local fixed point because the strains depend on it.
//
// The direction of a piece between guides depends on the next guide position, which lies ahead of the
// shooting. Each piece is therefore a small local problem: its direction d in the body frame of its
// proximal guide is found by Newton's method on chord(d) - d = 0, re-integrating the piece. The local
// unknowns ride in extra derivative slots of the Jet (6 base unknowns + 2 per discretely routed cable, 1
// in the planar value passes of a mirror-symmetric problem, shooting_pass.hpp),
// so the local Jacobian comes for free and the implicit-function correction keeps the derivatives of
// the tip residual exact: dd/dy = -J_local^-1 dg/dy. Cables routed through discrete guides therefore
// share the guide positions (the guides are features of the tube: notch edges or spacer disks).
// Orientation is advanced with the fourth-order Runge-Kutta-Munthe-Kaas method, q <- q ⊗ exp(Omega):
// unit quaternions by construction. Position, M and continuous-span tensions use the matching RK4 stages.
#include <vector>

#include "contactrod/model/cable_friction.hpp"
#include "contactrod/model/quaternion.hpp"
#include "contactrod/model/robot.hpp"
#include "contactrod/solver/contact.hpp"
#include "contactrod/solver/load_case.hpp"
#include "contactrod/solver/solution.hpp"

namespace contactrod {

/// The integration grid of one robot and load layout: integration intervals between breakpoints
/// (portion boundaries, guides, anchors, point loads) and the events at each breakpoint.
struct ShootingGrid {
  struct Event {
    enum class Type { Guide, Anchor, PointLoad, Contact } type;
    int cable = -1;  ///< Guide/Anchor
    int index = -1;  ///< guide index in the cable route, point-load index or contact-node index
  };
  /// A candidate contact node that is not a breakpoint: its gap is read off the dense output of the
  /// integration step it falls in, at s = s0 + (substep + theta) h. It carries no force.
  struct InnerNode {
    int node = -1;
    int substep = 0;
    double theta = 1.0;  ///< in [0, 1]
  };
  /// The events or inner nodes of one interval: a range of the grid's flat arrays (one allocation for
  /// all of them, not two per interval: a contact solve builds several grids).
  template <typename T>
  struct Slice {
    const T* first = nullptr;
    const T* last = nullptr;
    const T* begin() const { return first; }
    const T* end() const { return last; }
    std::size_t size() const { return static_cast<std::size_t>(last - first); }
  };
  struct Interval {
    double s0 = 0.0, s1 = 0.0;
    int portion = 0;
    int substeps = 1;
    int events_begin = 0, events_end = 0;  ///< its events at s1, in `events`
    int inner_begin = 0, inner_end = 0;    ///< its inner nodes by increasing s, in `inner_nodes`
  };
  std::vector<Interval> intervals;
  std::vector<Event> events;           ///< interval by interval
  std::vector<InnerNode> inner_nodes;  ///< interval by interval, by increasing s

  Slice<Event> eventsAtEnd(const Interval& iv) const {
    return {events.data() + iv.events_begin, events.data() + iv.events_end};
  }
  Slice<InnerNode> innerNodes(const Interval& iv) const {
    return {inner_nodes.data() + iv.inner_begin, inner_nodes.data() + iv.inner_end};
  }

  /// max_step is the integration step of the softest portion (m); stiffer portions take longer steps in
  /// proportion to their bending stiffness, at most L/8. A candidate node of `contacts` is a breakpoint
  /// (a Contact event, where a force may act) when `breakpoints` is null or flags it; the others are
  /// InnerNodes, so that open candidates do not refine the grid (docs/model.md §6, "dense gaps").
  static ShootingGrid build(const Robot& robot, const LoadCase& loads, double max_step,
                            const ContactSet* contacts = nullptr, const std::vector<char>* breakpoints = nullptr);
};

/// Warm-start guesses of the cable piece directions: dirs[cable][guide] is the direction of the piece that
/// starts at that guide, in the body frame of that guide (unused where the guide opens a continuous span).
using CableDirections = std::vector<std::vector<Vec3>>;
CableDirections straightCableDirections(const Robot& robot);
/// The tension arriving at the guide where each solved piece starts, tensions[cable][guide] (N; 0 where no
/// piece was solved): with the directions, the data of the next pass's predictor (shooting_pass.hpp,
/// tensionGuess).
using PieceTensions = std::vector<std::vector<double>>;

/// What a recording pass stores besides the tip values.
struct PassRecord {
  std::vector<RodNode> nodes;
  std::vector<std::vector<GuideState>> guides;
  std::vector<double> peak_strain;
};

struct PassOutput {
  bool ok = true;
  SolveStatus failure = SolveStatus::Converged;
  std::string message;
  CableDirections directions;  ///< the converged piece directions of this pass (body frames)
  PieceTensions tensions;      ///< the tensions arriving at their guides (shape of directions)
  double piece_residual = 0.0;  ///< largest local chord mismatch before its final correction
  bool off_plane = false;       ///< a planar pass (P = 1) met a piece that left the bending plane
  /// Of a differentiated pass (B > 0 slots): per cable, d(direction)/d(slot) of each accepted piece,
  /// three rows per entry of `directions` (zero where no piece opened), B columns. Empty in a value pass.
  std::vector<Eigen::MatrixXd> direction_slots;
};

/// What a contact pass records at its open candidate nodes (MODEL.md §6, dense gaps).
/// - Exact: every node's gap g = d(p) - r_rod with its derivatives.
/// - Bounded: a node without force inside an integration step whose wall a node before it on the same pass
///   certifies to be far keeps that certificate's lower bound of its gap (above ShootingPass's far margin,
///   no derivatives) instead: the wall's distance to the free side is 1-Lipschitz (freeSideDistance) and the
///   centreline between them no longer than the arc times the largest speed |v| of the pass (times 1.01), so
///   g(s_j) >= d_i - 1.01 v_max |s_j - s_i| - slack - r_j. The contact solve needs no more of such a node:
///   phi(0, g) = 0 and its Newton row is e_i for every g > 0. Its passes that record (the solution's shape and
///   gaps), first-order ends and ForwardSolver::sensitivity stay Exact; the sensitivity on the way reads the
///   rows of loaded nodes only, which are breakpoints and exact.
enum class FarGaps { Exact, Bounded };

/// Derivative slots of the uncertain model quantities (MODEL.md §8) in a Jacobian pass: each seeded
/// quantity keeps its value from the load case and gets d/d(theta_k) = 1 (or dF/dtheta for a load) in
/// Jet slot `slot` (< B). Unseeded quantities are constants of the pass.
struct ParameterSeeds {
  /// A point load whose force depends on theta_k: dF/dtheta_k = dforce (e.g. its direction for a magnitude).
  struct LoadForce {
    int load = 0, slot = -1;
    Vec3 dforce = Vec3::Zero();
  };
  /// A point load whose arc length is theta_k (the grid keeps the load at the value in the load case).
  struct LoadLocation {
    int load = 0, slot = -1;
  };
  std::vector<int> tension;  ///< per cable: slot of its proximal tension, or -1 (empty: none)
  int friction = -1;         ///< slot of the friction coefficient of every cable (LoadCase::friction)
  int stiffness_scale = -1;  ///< slot of LoadCase::stiffness_scale
  std::vector<LoadForce> load_force;
  std::vector<LoadLocation> load_location;
};

namespace detail {

/// The uncertain model quantities as scalars of one pass: friction coefficient per cable and the inverse
/// stiffness scale, which divides the internal wrench before the constitutive law (scaling every
/// stiffness and every stress-strain curve by kappa maps (n, m) to the strains of (n, m)/kappa).
template <typename T>
struct PassModel {
  std::vector<T> friction;
  T inverse_stiffness = T(1);
  bool scaled = false;  ///< kappa != 1 or differentiated
};

template <typename T>
struct CableRun {
  bool active = false;
  bool continuous = false;
  int guide = 0;  ///< index of the guide the current piece or span started at
  Vec3T<T> from;  ///< proximal guide point of the current piece
  Vec3T<T> dir;   ///< world direction of the current piece
  Mat3T<T> frame; ///< body frame at the proximal guide of the current piece
  T tension;      ///< tension of the current piece / at the current point of a span
};

template <typename T>
struct StageOut {
  Vec3T<T> v, u, n_body, m_body;  ///< strains and the internal wrench in the body frame
  // Set only where a continuously routed span is active (evaluatePoint), and read only there.
  std::vector<T> dtension;                   ///< d tension / ds of continuous spans
  std::vector<Vec3T<T>> tangent_body;        ///< continuous-span cable tangents
  bool ok = true;

  /// The spans' tangents along the body axis and their tension rates zero, for `cables` cables (sized
  /// once, then reset in place): the start of the spans' fixed point.
  void resetSpans(std::size_t cables) {
    tangent_body.resize(cables);
    dtension.resize(cables);
    for (std::size_t c = 0; c < cables; ++c) {
      tangent_body[c] = Vec3T<T>(T(0), T(0), T(1));
      dtension[c] = T(0);
    }
  }
};

/// The constitutive law of the (stiffness-scaled) body wrench (nb, mb): the strains into out.v, out.u.
template <typename T>
void sectionStrains(const Portion& portion, const LoadCase& lc, const PassModel<T>& model, const Vec3T<T>& nb,
                    const Vec3T<T>& mb, StageOut<T>& out) {
  if (model.scaled) {
    portion.law.strains(Vec3T<T>(nb * model.inverse_stiffness), Vec3T<T>(mb * model.inverse_stiffness), lc.branch,
                        out.v, out.u);
  } else {
    portion.law.strains(nb, mb, lc.branch, out.v, out.u);
  }
}

/// The continuously routed spans at a point whose body wrench without them is (nb0, mb0): the local fixed
/// point of their body tangents t = w/|w|, w = v + u x r, which sets the body wrench out.n_body, out.m_body
/// and the strains out.v, out.u. It contracts by about T r^2/EI. Derivatives converge with the same
/// contraction as values, one iterate behind: with none in the inputs or the stiffness scale (a value pass
/// before its first cable piece opens) the first iterate that stopped changing is final.
template <typename T>
void spanTangents(const Robot& robot, const Portion& portion, const LoadCase& lc, const PassModel<T>& model,
                  const std::vector<CableRun<T>>& runs, const std::vector<T>& span_tension, const Vec3T<T>& nb0,
                  const Vec3T<T>& mb0, StageOut<T>& out) {
  const std::size_t nc = runs.size();
  Vec3T<T> nb = nb0, mb = mb0;
  bool derivatives = model.scaled && hasDerivative(model.inverse_stiffness);
  for (int i = 0; i < 3; ++i) derivatives = derivatives || hasDerivative(nb0[i]) || hasDerivative(mb0[i]);
  for (std::size_t c = 0; c < nc; ++c)
    derivatives = derivatives || (runs[c].active && runs[c].continuous && hasDerivative(span_tension[c]));
  for (int it = 0; it < 80; ++it) {
    nb = nb0;
    mb = mb0;
    for (std::size_t c = 0; c < nc; ++c)
      if (runs[c].active && runs[c].continuous) {
        const Vec3T<T> r = robot.cables()[c].offset.template cast<T>();
        const Vec3T<T> f = span_tension[c] * out.tangent_body[c];
        nb -= f;
        mb -= cross3(r, f);
      }
    sectionStrains(portion, lc, model, nb, mb, out);
    double change = 0.0;
    for (std::size_t c = 0; c < nc; ++c)
      if (runs[c].active && runs[c].continuous) {
        const Vec3T<T> r = robot.cables()[c].offset.template cast<T>();
        const Vec3T<T> w = out.v + cross3(out.u, r);
        const Vec3T<T> t = w / w.norm();
        double d = valueOf((t - out.tangent_body[c]).squaredNorm());
        if (!(d == d)) d = 1.0;  // NaN: not converged
        change = std::max(change, d);
        out.tangent_body[c] = t;
      }
    if (change < 1e-30 && (it > 0 || !derivatives)) break;
    if (it == 79) out.ok = false;
  }
  out.n_body = nb;
  out.m_body = mb;
}

/// Capstan law along a span: dT/ds = -/+ mu T |dt/ds|, with the cable turning rate |u x t| of the frame
/// (the variation of t in the body frame is neglected; it vanishes on arcs of constant curvature).
template <typename T>
void spanTensionRates(const LoadCase& lc, const PassModel<T>& model, const std::vector<CableRun<T>>& runs,
                      const std::vector<T>& span_tension, StageOut<T>& out) {
  for (std::size_t c = 0; c < runs.size(); ++c)
    if (runs[c].active && runs[c].continuous) {
      const T& mu = model.friction[c];
      if (isExactZero(mu)) continue;
      const Vec3T<T> turn = cross3(out.u, out.tangent_body[c]);
      const T t2 = turn.squaredNorm();
      using std::sqrt;
      const T rate = valueOf(t2) < 1e-300 ? T(0) : sqrt(t2);
      out.dtension[c] = (lc.branch == Branch::Loading ? -mu : mu) * span_tension[c] * rate;
    }
}

/// Strains and internal wrench at one point (MODEL.md §3 constitutive law plus the cable term above).
template <typename T>
void evaluatePoint(const Robot& robot, const Portion& portion, const LoadCase& lc, const PassModel<T>& model,
                   const Vec3T<T>& p, const Mat3T<T>& R, const Vec3T<T>& E, const Vec3T<T>& M,
                   const std::vector<CableRun<T>>& runs, const std::vector<T>& span_tension, StageOut<T>& out) {
  out.ok = true;
  // The wrench less the pull of the straight cable pieces that span this point, in the body frame.
  Vec3T<T> n = E, m = M;
  for (const CableRun<T>& r : runs)
    if (r.active && !r.continuous) {
      const Vec3T<T> f = r.tension * r.dir;
      n -= f;
      m -= cross3<T>(r.from - p, f);
    }
  const Vec3T<T> nb0 = mulMatT(R, n), mb0 = mulMatT(R, m);
  bool any_span = false;
  for (const CableRun<T>& r : runs) any_span = any_span || (r.active && r.continuous);
  if (!any_span) {
    // No continuously routed span here (e.g. inside a cable piece): the law at once. tangent_body and
    // dtension are then not read (StageOut).
    sectionStrains(portion, lc, model, nb0, mb0, out);
    out.n_body = nb0;
    out.m_body = mb0;
    return;
  }
  out.resetSpans(runs.size());
  spanTangents(robot, portion, lc, model, runs, span_tension, nb0, mb0, out);
  spanTensionRates(lc, model, runs, span_tension, out);
}

template <typename T>
Vec3T<T> dexpInvRight(const Vec3T<T>& omega, const Vec3T<T>& u) {
  // For q' = q ⊗ u with q = q0 ⊗ exp(Omega): Omega' = u + 1/2 Omega x u + 1/12 Omega x (Omega x u) + O(|Omega|^4).
  const Vec3T<T> ou = cross3(omega, u);
  return u + T(0.5) * ou + cross3(omega, ou) / T(12);
}

/// Largest |axial strain| over the material of a portion: (v + u x r)_z - 1 = v_z - 1 + u_x y - u_y x at
/// the fibre r = (x, y), a linear field over the section (peakLinearStrain, exact on its boundary).
inline void portionStrainPeak(const Portion& portion, const Vec3& v, const Vec3& u, double& peak) {
  peak = std::max(peak, peakLinearStrain(portion.geometry, v.z() - 1.0, Eigen::Vector2d(-u.y(), u.x())));
}

}  // namespace detail

}  // namespace contactrod

#include "contactrod/solver/shooting_pass.hpp"
