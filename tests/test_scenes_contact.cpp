// Contact at large deflection against an independent reference, and the paper's case scenes
// (scenes/case1_point_plane.yaml, case2_curved_plane.yaml, exp1_point_loads.yaml; docs/scenes.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "contactrod/geometry/constraints.hpp"
#include "contactrod/geometry/point_constraint.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/forward_solver.hpp"
#include "contactrod/solver/navigation_solver.hpp"
#include "balance.hpp"
#include "rods.hpp"

using namespace contactrod;

namespace {

// ---------------------------------------------------------------------------------------------------------
// Independent reference: the planar inextensible elastica with two dead forces, a tip force P and a force
// F_c at s_c, integrated here with its own classical RK4 on (theta, theta', x, z) and solved by its own
// shooting. It shares nothing with the code under test (no quaternions, no Cosserat state, no contact
// code): the internal force of dead loads is known in closed form (P distal of s_c, P + F_c proximal), so
// EI theta'' = -(cos(theta) n_x - sin(theta) n_z), theta(0) = 0, theta'(L) = 0, with theta the angle of the
// tangent from +z toward +x. theta(s) is smooth on either side of s_c, which is a grid point.
// ---------------------------------------------------------------------------------------------------------
struct ElasticaShape {
  std::vector<double> s, theta, kappa, x, z;  ///< kappa = theta'
};

struct PlanarLoads {
  double L, EI;
  Vec3 P;        ///< tip force (x, z used)
  double s_c;    ///< where F_c acts (a multiple of L / steps)
  Vec3 F_c;      ///< force at s_c (x, z used)
};

ElasticaShape integrateElastica(const PlanarLoads& d, double kappa0, int steps) {
  const double h = d.L / steps;
  ElasticaShape out;
  double th = 0.0, k = kappa0, x = 0.0, z = 0.0;
  auto rhs = [&](double s_mid, double t, double kk, double& dt, double& dk, double& dx, double& dz) {
    const Vec3 n = s_mid < d.s_c ? Vec3(d.P + d.F_c) : d.P;
    dt = kk;
    dk = -(std::cos(t) * n.x() - std::sin(t) * n.z()) / d.EI;
    dx = std::sin(t);
    dz = std::cos(t);
  };
  out.s.push_back(0.0);
  out.theta.push_back(th);
  out.kappa.push_back(k);
  out.x.push_back(x);
  out.z.push_back(z);
  for (int i = 0; i < steps; ++i) {
    const double s0 = i * h, sm = s0 + 0.5 * h;  // the force jump sits on a grid point: sm picks the side
    double t1, k1, x1, z1, t2, k2, x2, z2, t3, k3, x3, z3, t4, k4, x4, z4;
    rhs(sm, th, k, t1, k1, x1, z1);
    rhs(sm, th + 0.5 * h * t1, k + 0.5 * h * k1, t2, k2, x2, z2);
    rhs(sm, th + 0.5 * h * t2, k + 0.5 * h * k2, t3, k3, x3, z3);
    rhs(sm, th + h * t3, k + h * k3, t4, k4, x4, z4);
    th += h / 6 * (t1 + 2 * t2 + 2 * t3 + t4);
    k += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    x += h / 6 * (x1 + 2 * x2 + 2 * x3 + x4);
    z += h / 6 * (z1 + 2 * z2 + 2 * z3 + z4);
    out.s.push_back(s0 + h);
    out.theta.push_back(th);
    out.kappa.push_back(k);
    out.x.push_back(x);
    out.z.push_back(z);
  }
  return out;
}

/// Secant iteration for f(x) = 0 from x0, x1 (f of order one), to rounding.
double secant(const std::function<double(double)>& f, double x0, double x1) {
  double f0 = f(x0), f1 = f(x1);
  for (int it = 0; it < 60 && std::abs(f1) > 1e-14 && f1 != f0 && x1 != x0; ++it) {
    const double x2 = x1 - f1 * (x1 - x0) / (f1 - f0);
    x0 = x1;
    f0 = f1;
    x1 = x2;
    f1 = f(x1);
  }
  return x1;
}

/// theta'(L) = 0 by shooting on theta'(0): load continuation in 16 equal stages from the unloaded rod, a
/// secant iteration per stage started from the stage before (a single secant from the small-deflection
/// guess can jump to another branch of the elastica at these loads).
ElasticaShape solveElastica(const PlanarLoads& d, int steps) {
  double k0 = 0.0;
  constexpr int kStages = 16;
  for (int stage = 1; stage <= kStages; ++stage) {
    PlanarLoads ds = d;
    ds.P *= static_cast<double>(stage) / kStages;
    ds.F_c *= static_cast<double>(stage) / kStages;
    auto tipCurvature = [&](double k) { return integrateElastica(ds, k, steps).kappa.back() * d.L; };
    const double step_guess = (d.P.x() * d.L + d.F_c.x() * d.s_c) / d.EI / kStages;
    k0 = secant(tipCurvature, k0, k0 + step_guess);
  }
  return integrateElastica(d, k0, steps);
}

/// The frictionless contact of a corner: F_c = R (-cos theta_c, 0, sin theta_c), normal to the tangent at
/// s_c and pushing toward -x of it. theta_c = theta(s_c) is found by an outer secant iteration.
struct CornerReference {
  ElasticaShape shape;
  Vec3 F_c, corner, tip;
  double min_gap = 0.0;      ///< smallest |p(s) - corner| - r over the whole shape
  double touch_s = 0.0;      ///< where it is smallest
};

CornerReference cornerReference(double L, double EI, double r, const Vec3& P, double s_c, double R, int steps) {
  const int i_c = static_cast<int>(std::lround(s_c / L * steps));
  auto loads = [&](double theta_c) {
    return PlanarLoads{L, EI, P, s_c, R * Vec3(-std::cos(theta_c), 0.0, std::sin(theta_c))};
  };
  auto mismatch = [&](double theta_c) { return solveElastica(loads(theta_c), steps).theta[i_c] - theta_c; };
  const double th0 = solveElastica(loads(0.0), steps).theta[i_c];
  const double theta_c = secant(mismatch, th0, th0 + 1e-3);
  CornerReference ref;
  const PlanarLoads d = loads(theta_c);
  ref.shape = solveElastica(d, steps);
  ref.F_c = d.F_c;
  const Vec3 p_c(ref.shape.x[i_c], 0.0, ref.shape.z[i_c]);
  ref.corner = p_c - r * d.F_c.normalized();  // the wall's normal (p - corner)/|p - corner| is along F_c
  ref.tip = Vec3(ref.shape.x.back(), 0.0, ref.shape.z.back());
  ref.min_gap = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < ref.shape.s.size(); ++i) {
    const double g = (Vec3(ref.shape.x[i], 0.0, ref.shape.z[i]) - ref.corner).norm() - r;
    if (g < ref.min_gap) {
      ref.min_gap = g;
      ref.touch_s = ref.shape.s[i];
    }
  }
  return ref;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// (a) A cantilever pressed against a corner at large deflection.
// ---------------------------------------------------------------------------------------------------------
// Reference: chosen to be independent of the code under test (see the header of this file): instead of a
// refinement sequence of our own solver (which would only show that it converges to *something*), the
// exact continuous solution is constructed backwards. Pick the contact force magnitude R and its arc
// length s_c, solve the planar elastica with the tip force P and the corner force normal to the tangent at
// s_c (a frictionless corner pushes along the normal of the rod), and place the corner at distance r from
// p(s_c) along that force. By construction this shape satisfies every condition of the contact problem
// (g(s_c) = 0, g > 0 elsewhere, which the reference checks, lambda = R >= 0, tip balance), so the solver
// given P and this corner must return it. Tolerances: the tip within 1e-4 L (MODEL.md §7, the cantilever
// elastica); the same relative size, 1e-4, for the force magnitude, and 1e-4 L for its location.
TEST(LargeDeflectionContact, CantileverAgainstACornerMatchesTheElasticaWithAPointForce) {
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Vec3 P(5.0 * EI / (L * L), 0.0, 0.0);  // PL^2/EI = 5: the tip ends 0.63 L to the side
  const double s_c = 0.05, R = 0.3;           // the corner takes 0.3 N at mid-span
  const CornerReference ref = cornerReference(L, EI, r, P, s_c, R, 4000);
  // The reference touches the corner at s_c and nowhere else comes closer.
  ASSERT_GT(ref.min_gap, -1e-12 * L);
  ASSERT_NEAR(ref.touch_s, s_c, 1e-12);
  ASSERT_GT(std::abs(ref.shape.theta.back()), 0.5) << "large deflection";

  const Robot robot = inextensibleRod(L, EI, r);
  // Candidate nodes every r/2 over [40, 60] mm: s_c = 50 mm is a node.
  const PointConstraint corner("corner", ref.corner, ArcLengthRegion{s_c - 0.01, s_c + 0.01});
  const ContactSet contacts(robot, {&corner}, 0.25e-3);
  // The rod is pressed on quasi-statically: P grows in ten steps, each warm-started from the one before.
  // (A corner is a point: its distance is unsigned, so a cold solve from the contact-free shape, which has
  // swung past the corner, would find that shape feasible on the far side.)
  LoadCase lc;
  WarmStart warm;
  const ForwardSolver solver(robot);
  Solution sol;
  constexpr int kSteps = 50;
  for (int k = 1; k <= kSteps; ++k) {
    lc.tip_force = P * (static_cast<double>(k) / kSteps);
    sol = solver.solve(lc, warm, &contacts);
    ASSERT_TRUE(sol.converged()) << k << ": " << sol.message;
  }
  ASSERT_EQ(sol.contacts.size(), 1u);
  const WallContact& c = sol.contacts[0];
  std::printf("  tip error %.3e L, force error %.3e, location error %.3e L, direction error %.3e, nodes %d\n",
              (sol.tip().position - ref.tip).norm() / L, std::abs(c.magnitude - R) / R,
              std::abs(c.location - s_c) / L, (c.force.normalized() - ref.F_c.normalized()).norm(), c.active_nodes);
  EXPECT_LT((sol.tip().position - ref.tip).norm(), 1e-4 * L);
  EXPECT_NEAR(c.magnitude / R, 1.0, 1e-4);
  EXPECT_NEAR(c.location, s_c, 1e-4 * L);
  EXPECT_LT((c.force.normalized() - ref.F_c.normalized()).norm(), 1e-4);
  for (std::size_t i = 0; i < sol.contact_gap.size(); ++i) {
    EXPECT_GT(sol.contact_gap[i], -1e-6);
    EXPECT_LT(sol.contact_force[i] * std::abs(sol.contact_gap[i]) / (solver.forceScale() * L), 1e-9);
  }
}

// The same corner between two candidate nodes: the discrete contact (forces only at nodes) converges to the
// continuous reference as the node spacing h shrinks. Two nodes share the load; the force-weighted mean
// arc length stands for the contact point. Between the nodes the centreline comes closer to the corner
// than at the nodes, by about h^2 / (8 r), so the error is second order in h; with h >= 2 r the rod can
// slip past the corner between two nodes altogether (at h = 1 mm = 2 r it does: no contact at all).
TEST(LargeDeflectionContact, CornerBetweenCandidateNodesConvergesToTheElasticaAsTheSpacingShrinks) {
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Vec3 P(5.0 * EI / (L * L), 0.0, 0.0);
  const double s_c = 0.05, R = 0.3;
  const CornerReference ref = cornerReference(L, EI, r, P, s_c, R, 4000);
  const Robot robot = inextensibleRod(L, EI, r);
  const ForwardSolver solver(robot);
  std::vector<double> tip_error, force_error, location_error, magnitude;
  std::vector<Vec3> tip;
  for (double h : {0.5e-3, 0.25e-3, 0.125e-3}) {
    // Nodes every h over [s_c - 10 mm - h/2, s_c + 10 mm + h/2]: s_c is midway between two of them.
    const PointConstraint corner("corner", ref.corner, ArcLengthRegion{s_c - 0.01 - h / 2, s_c + 0.01 + h / 2});
    const ContactSet contacts(robot, {&corner}, h);
    // Each spacing is loaded from straight, as above; the finest in 200 steps (in 50 its rod swings past
    // the corner within one load step). Starting a fine spacing from the solution of a coarser one does not
    // help: the old forces sit on other nodes, and the solve starts from the contact-free shape.
    LoadCase lc;
    Solution sol;
    WarmStart warm;
    const int steps = h < 0.2e-3 ? 200 : 50;
    for (int k = 1; k <= steps; ++k) {
      lc.tip_force = P * (static_cast<double>(k) / steps);
      sol = solver.solve(lc, warm, &contacts);
      ASSERT_TRUE(sol.converged()) << h << ", " << k << ": " << sol.message;
    }
    const WallContact& c = sol.contacts[0];
    tip.push_back(sol.tip().position);
    magnitude.push_back(c.magnitude);
    tip_error.push_back((sol.tip().position - ref.tip).norm() / L);
    force_error.push_back(std::abs(c.magnitude - R) / R);
    location_error.push_back(std::abs(c.location - s_c) / L);
    std::printf("  h = %.3g mm: tip error %.3e L, force error %.3e, location error %.3e L, nodes %d\n", h * 1e3,
                tip_error.back(), force_error.back(), location_error.back(), c.active_nodes);
    for (std::size_t i = 0; i < sol.contact_gap.size(); ++i) EXPECT_GT(sol.contact_gap[i], -1e-6);
  }
  for (std::size_t k = 1; k < tip_error.size(); ++k) {  // second order: halving h divides the errors by ~4
    EXPECT_LT(tip_error[k], tip_error[k - 1] / 3) << k;
    EXPECT_LT(force_error[k], force_error[k - 1] / 2.5) << k;
  }
  // The h^2 (Richardson) limit of the two finest spacings is the reference: within 1e-4 L (MODEL.md §7)
  // for the tip and 1e-3 for the force. (The finest spacing alone, r/4, is at 1.3e-4 L.)
  const Vec3 tip_limit = (4.0 * tip[2] - tip[1]) / 3.0;
  const double force_limit = (4.0 * magnitude[2] - magnitude[1]) / 3.0;
  std::printf("  h^2 limit: tip error %.3e L, force error %.3e\n", (tip_limit - ref.tip).norm() / L,
              std::abs(force_limit - R) / R);
  EXPECT_LT((tip_limit - ref.tip).norm(), 1e-4 * L);
  EXPECT_NEAR(force_limit / R, 1.0, 1e-3);
}

// ---------------------------------------------------------------------------------------------------------
// (b) The paper's case scenes, run as `contactrod simulate` runs them (NavigationSolver, warm start).
// ---------------------------------------------------------------------------------------------------------
namespace {

/// A scene file with its robot, walls and load cases.
struct LoadedScene {
  Scene scene;
  std::unique_ptr<Robot> robot;
  std::vector<std::unique_ptr<WallConstraint>> walls;
  std::vector<LoadCase> loads;
  std::vector<const WallConstraint*> wallList() const {
    std::vector<const WallConstraint*> list;
    for (const auto& w : walls) list.push_back(w.get());
    return list;
  }
};

void loadInto(LoadedScene& into, const std::string& file) {
  into.scene = loadScene(std::string(CONTACTROD_SOURCE_DIR "/scenes/") + file);
  into.robot = std::make_unique<Robot>(Robot::build(into.scene.robot));
  into.walls = makeConstraints(into.scene.environment);
  into.loads = loadCases(into.scene);
}

/// The worst values of the checks below over the steps seen so far.
struct EquilibriumChecks {
  std::vector<std::string> failures;
  double worst_gap = 0.0, worst_complementarity = 0.0, worst_force_balance = 0.0, worst_moment_balance = 0.0;
};

/// Checks a converged contact solution `sol` of `lc` on the candidate nodes `set`: no candidate node more
/// than 1 um inside a wall, lambda_i >= 0 and complementarity lambda_i |g_i| / (F_s L) < 1e-9 (F_s = EI_ref
/// / L^2, the solver's force scale), and the global balance of forces and moments about the base (base
/// reaction, every cable load on the tube, tip and point loads, every wall's node forces) to 1e-9 of the
/// largest term. Violations are appended to `out.failures`, prefixed with `at`.
void checkEquilibrium(const Solution& sol, const LoadCase& lc, const ContactSet& set, double force_scale, double L,
                      const std::string& at, EquilibriumChecks& out) {
  LoadBalance balance = balanceOfLoads(sol, lc);
  for (double s : balance.missing_nodes) out.failures.push_back(at + "no node at s = " + std::to_string(s));
  if (sol.contact_force.size() != set.nodes().size()) {
    out.failures.push_back(at + "contact forces do not match the candidate nodes");
    return;
  }
  for (std::size_t i = 0; i < set.nodes().size(); ++i) {
    const double lambda = sol.contact_force[i], gap = sol.contact_gap[i];
    out.worst_gap = std::min(out.worst_gap, gap);
    out.worst_complementarity = std::max(out.worst_complementarity, lambda * std::abs(gap) / (force_scale * L));
    if (gap < -1e-6) out.failures.push_back(at + "penetration " + std::to_string(gap) + " m");
    // lambda >= 0 to the scaled tolerance of the complementarity (phi(lambda/F_s, g/L) < 1e-11 leaves
    // rounding-sized negative values on open nodes).
    if (lambda < -1e-9 * force_scale) out.failures.push_back(at + "negative contact force " + std::to_string(lambda));
    if (lambda * std::abs(gap) / (force_scale * L) > 1e-9)
      out.failures.push_back(at + "complementarity " + std::to_string(lambda * std::abs(gap) / (force_scale * L)));
    if (lambda > 0.0) {
      const std::optional<Vec3> p = nodePosition(sol, set.nodes()[i].s);
      if (!p) {
        out.failures.push_back(at + "no node at s = " + std::to_string(set.nodes()[i].s));
        continue;
      }
      balance.add(lambda * set.walls()[set.nodes()[i].wall]->query(*p).normal, *p);
    }
  }
  const double force = balance.forceResidual(), moment = balance.momentResidual();
  out.worst_force_balance = std::max(out.worst_force_balance, force);
  out.worst_moment_balance = std::max(out.worst_moment_balance, moment);
  if (force > 1e-9) out.failures.push_back(at + "force balance " + std::to_string(force));
  if (moment > 1e-9) out.failures.push_back(at + "moment balance " + std::to_string(moment));
}

/// A scene run with the worst values and the violations (per step) of the checks every scene must pass.
struct SceneRun : LoadedScene, EquilibriumChecks {
  std::vector<Solution> steps;
  double force_scale = 0.0;
};

/// Runs a scene and checks every converged step with checkEquilibrium.
SceneRun runScene(const std::string& file) {
  SceneRun run;
  loadInto(run, file);
  const double L = run.robot->length();
  ForwardOptions options;
  options.max_step = run.scene.solver.max_step;
  options.tolerance = run.scene.solver.tolerance;
  ContactOptions contact;
  contact.spacing = run.scene.solver.contact_spacing;
  NavigationSolver nav(*run.robot, options, run.wallList(), contact);
  run.force_scale = ForwardSolver(*run.robot, options).forceScale();
  for (std::size_t k = 0; k < run.loads.size(); ++k) {
    const LoadCase& lc = run.loads[k];
    run.steps.push_back(nav.step(lc));
    const Solution& sol = run.steps.back();
    const std::string at = file + " step " + std::to_string(k + 1) + ": ";
    if (!sol.converged()) {
      run.failures.push_back(at + "not converged: " + sol.message);
      continue;
    }
    checkEquilibrium(sol, lc, nav.contactSet(), run.force_scale, L, at, run);
  }
  std::printf("  %s: min gap %.3g m, complementarity %.3g, balance force %.3g moment %.3g\n", file.c_str(),
              run.worst_gap, run.worst_complementarity, run.worst_force_balance, run.worst_moment_balance);
  return run;
}

double force(const Solution& sol, const std::string& id) {
  for (const WallContact& c : sol.contacts)
    if (c.id == id) return c.magnitude;
  ADD_FAILURE() << "no wall " << id;
  return 0.0;
}

double bendDegrees(const SceneRun& run, std::size_t k) { return tipBendAngle(run.steps[k], run.loads[k]) * 180.0 / M_PI; }

}  // namespace

TEST(CaseScenes, Case1PointFirstThenPointAndPlaneAsThePointForceFalls) {
  const SceneRun run = runScene("case1_point_plane.yaml");
  ASSERT_EQ(run.steps.size(), 7u);
  for (const std::string& f : run.failures) ADD_FAILURE() << f;
  if (!run.failures.empty()) return;
  std::vector<double> point, plane;
  for (const Solution& sol : run.steps) {
    point.push_back(force(sol, "corner"));
    plane.push_back(force(sol, "wall"));
  }
  // The point first, alone: from the first step, the plane not yet touched.
  EXPECT_GT(point[0], 0.0);
  EXPECT_EQ(plane[0], 0.0);
  std::size_t both = 0;  // the first step with both
  while (both < plane.size() && plane[both] == 0.0) {
    EXPECT_GT(point[both], 0.0) << "step " << both + 1;
    if (both > 0) {
      EXPECT_GT(point[both], point[both - 1]) << "step " << both + 1 << ": the point force rises";
    }
    ++both;
  }
  ASSERT_GE(both, 2u) << "the point alone for at least two steps";
  ASSERT_LT(both, plane.size()) << "the plane is touched";
  EXPECT_LE(both, plane.size() - 3) << "point and plane together for at least three steps";
  // Then both, the point force falling as the plane force rises.
  for (std::size_t k = both; k < plane.size(); ++k) {
    EXPECT_GT(point[k], 0.0) << "step " << k + 1;
    EXPECT_GT(plane[k], 0.0) << "step " << k + 1;
    EXPECT_LT(point[k], point[k - 1]) << "step " << k + 1;
    if (k > both) {
      EXPECT_GT(plane[k], plane[k - 1]) << "step " << k + 1;
    }
  }
  // Forces of the paper's order (its peaks: 301 mN at the point, 246 mN on the plane).
  const double peak_point = *std::max_element(point.begin(), point.end());
  const double peak_plane = *std::max_element(plane.begin(), plane.end());
  EXPECT_GE(peak_point, 0.1);
  EXPECT_LE(peak_point, 0.3);
  EXPECT_GE(peak_plane, 0.1);
  EXPECT_LE(peak_plane, 0.3);
  // About 150 degrees at the end (the paper: "around 150 degrees").
  EXPECT_NEAR(bendDegrees(run, 6), 150.0, 5.0);
}

TEST(CaseScenes, Case1AtTheSyntheticTruthsParametersStaysOutOfTheSeptum) {
  // The accuracy benchmark's truth for case 1 (friction 0.05, stiffness x 0.9: docs/estimation.md) bends
  // further than the nominal robot, and its contact-free first step swings through the corner. With a bare
  // point the contact solve then ended on the far side: the centreline 0.9 mm below and right of the
  // corner, through the septum, the corner pushing it down. The scene's corner has the septum as its solid
  // (point_constraint.hpp), so that shape is a penetration and the step ends on the lumen side.
  LoadedScene scene;
  loadInto(scene, "case1_point_plane.yaml");
  const auto* corner = dynamic_cast<const PointConstraint*>(scene.walls[0].get());
  ASSERT_NE(corner, nullptr);
  ASSERT_TRUE(corner->solid().has_value());
  const PointConstraint bare("corner", corner->corner(), corner->region());
  LoadCase lc = scene.loads[0];
  lc.friction = 0.05;
  lc.stiffness_scale = 0.9;
  ForwardOptions options;
  options.max_step = scene.scene.solver.max_step;
  ContactOptions contact;
  contact.spacing = scene.scene.solver.contact_spacing;
  const double r = scene.robot->outerRadiusAt(scene.robot->length());
  // The least clearance of the centreline to the septum (the solid cone), over every node of the shape.
  auto clearance = [&](const Solution& sol) {
    double least = std::numeric_limits<double>::infinity();
    for (const RodNode& n : sol.nodes) least = std::min(least, corner->distance(n.position) - r);
    return least;
  };
  NavigationSolver with_solid(*scene.robot, options, scene.wallList(), contact);
  const Solution physical = with_solid.step(lc);
  ASSERT_TRUE(physical.converged()) << physical.message;
  EXPECT_GT(force(physical, "corner"), 0.1);
  EXPECT_GE(clearance(physical), -1e-6);
  // The contact-free start lies inside the septum: the solve goes to load continuation at once, whose
  // failed last stage is retried with half its own increment (forward_solver.cpp). Before both, the
  // stalled solve from inside and three identical retries of that stage took 98 iterations.
  EXPECT_LE(physical.iterations, 50);
  NavigationSolver with_point(*scene.robot, options, {&bare, scene.walls[1].get()}, contact);
  const Solution through = with_point.step(lc);
  ASSERT_TRUE(through.converged()) << through.message;
  EXPECT_GT(force(through, "corner"), 0.1);
  EXPECT_LT(clearance(through), -0.5e-3);  // the rod's axis inside the septum
  std::printf("  clearance to the septum: %.3g m with its solid (%d iterations), %.3g m with a bare point\n",
              clearance(physical), physical.iterations, clearance(through));
}

TEST(CaseScenes, Case1WallBranchEndingAtAFoldRestartsPastIt) {
  // Case 1's last step at the parameters an estimate of the accuracy benchmark reached (seed 17 of the
  // 10 %-stiff truth, docs/estimation.md): warm-started from the step before, which rests on the wall with
  // the tip node alone. That branch ends at a fold: a force at the tip node alone is a fixed tip force
  // (the wall's normal is constant), and along it the tip comes no closer to the wall than 53 um, with the
  // largest force 0.3285 N, before the shape snaps. The solve stalled at |R| = 5e-5 (scaled); it now
  // restarts along the fold's null direction and must reach the equilibrium past the snap.
  LoadedScene scene;
  loadInto(scene, "case1_point_plane.yaml");
  ForwardOptions options;
  options.max_step = scene.scene.solver.max_step;
  options.tolerance = scene.scene.solver.tolerance;
  const ForwardSolver solver(*scene.robot, options);
  const ContactSet contacts(*scene.robot, scene.wallList(), scene.scene.solver.contact_spacing);
  LoadCase last = scene.loads[6];
  last.tensions = {4.2};
  last.friction = 0.20337583702954123;
  last.stiffness_scale = 0.98964128413143759;
  LoadCase before = last;
  before.tensions = {4.1870011308121411};
  before.base_position = scene.loads[5].base_position;
  WarmStart warm;
  const Solution on_branch = solver.solve(before, warm, &contacts);
  ASSERT_TRUE(on_branch.converged()) << on_branch.message;
  EXPECT_EQ(force(on_branch, "corner"), 0.0);
  ASSERT_GT(on_branch.contact_force.back(), 0.25);  // the tip node alone on the wall
  const Solution past = solver.solve(last, warm, &contacts);
  ASSERT_TRUE(past.converged()) << past.message;
  // More force on the tip than the first branch can carry: the equilibrium is on the branch past the fold.
  EXPECT_GT(past.contact_force.back(), 0.3285);
  EquilibriumChecks checks;
  checkEquilibrium(past, last, contacts, solver.forceScale(), scene.robot->length(), "past the fold: ", checks);
  for (const std::string& f : checks.failures) ADD_FAILURE() << f;
  std::printf("  past the fold: tip node %.4f N on the wall, corner %.4f N, %d iterations\n",
              past.contact_force.back(), force(past, "corner"), past.iterations);
}

TEST(CaseScenes, Case1ContactsMoveBetweenNeighbouringNodesInFewIterations) {
  // In case 1's tension steps the corner contact moves from one candidate node to its neighbour (0.08 mm).
  // The Josephy-Newton step of the contact solve (model.md §6) opens the loaded node and loads the next in
  // one iteration; the Fischer-Burmeister step alone took 16, 25 and 36 iterations in the first three steps
  // (the force of the node that should open decays geometrically). Iterations are deterministic.
  const SceneRun run = runScene("case1_point_plane.yaml");
  ASSERT_EQ(run.steps.size(), 7u);
  for (std::size_t k = 0; k < run.steps.size(); ++k) {
    EXPECT_TRUE(run.steps[k].converged()) << "step " << k + 1;
    EXPECT_LE(run.steps[k].iterations, 12) << "step " << k + 1;
  }
}

TEST(CaseScenes, Case2CurvedSurfaceThenCurvedSurfaceAndPlane) {
  const SceneRun run = runScene("case2_curved_plane.yaml");
  ASSERT_EQ(run.steps.size(), 7u);
  for (const std::string& f : run.failures) ADD_FAILURE() << f;
  if (!run.failures.empty()) return;
  ASSERT_EQ(run.walls.size(), 2u);
  EXPECT_EQ(run.walls[0]->kind(), "quadric");
  EXPECT_EQ(run.walls[1]->kind(), "plane");
  std::vector<double> curved, plane;
  for (const Solution& sol : run.steps) {
    curved.push_back(force(sol, "septum"));
    plane.push_back(force(sol, "wall"));
  }
  EXPECT_GT(curved[0], 0.0);
  EXPECT_EQ(plane[0], 0.0);
  int together = 0;
  for (std::size_t k = 0; k < curved.size(); ++k) together += curved[k] > 0.0 && plane[k] > 0.0;
  EXPECT_GE(together, 2) << "curved surface and plane act together";
  EXPECT_GT(curved.back(), 0.0);
  EXPECT_GT(plane.back(), 0.0);
  const double peak_curved = *std::max_element(curved.begin(), curved.end());
  EXPECT_GE(peak_curved, 0.1);
  EXPECT_LE(peak_curved, 0.3);
  EXPECT_GE(*std::max_element(plane.begin(), plane.end()), 0.1);
  EXPECT_LE(*std::max_element(plane.begin(), plane.end()), 0.3);
  EXPECT_NEAR(bendDegrees(run, 6), 150.0, 5.0);
}

TEST(CaseScenes, Exp1HangingPointLoadsConvergeAndBalance) {
  const SceneRun run = runScene("exp1_point_loads.yaml");
  for (const std::string& f : run.failures) ADD_FAILURE() << f;
  ASSERT_EQ(run.steps.size(), 5u);
  EXPECT_TRUE(run.scene.environment.empty());
  const std::vector<std::size_t> expected = {0, 1, 1, 2, 3};  // none, load 1, load 2, loads 3+4, loads 5+6+7
  for (std::size_t k = 0; k < run.steps.size(); ++k) {
    EXPECT_TRUE(run.steps[k].converged()) << k;
    EXPECT_EQ(run.loads[k].point_loads.size(), expected[k]) << k;
    for (const PointLoad& pl : run.loads[k].point_loads) {
      EXPECT_GE(pl.force.norm(), 0.09);  // 10 to 25 g
      EXPECT_LE(pl.force.norm(), 0.3);
    }
    if (k > 0) {  // every load set moves the tip (against the bend: the tip moves toward -x)
      EXPECT_LT(run.steps[k].tip().position.x(), run.steps[0].tip().position.x() - 1e-4) << k;
    }
  }
}

// ---------------------------------------------------------------------------------------------------------
// The contact grid (docs/model.md §6, "dense gaps"): only loaded candidate nodes are breakpoints of the
// integration; the gaps of the open ones come from the dense output of their RK4 step.
// ---------------------------------------------------------------------------------------------------------
namespace {

/// A scene with its walls' candidate nodes on their given regions.
struct WallScene : LoadedScene {
  std::unique_ptr<ContactSet> contacts;
};

WallScene loadWallScene(const std::string& file) {
  WallScene w;
  loadInto(w, file);
  w.contacts = std::make_unique<ContactSet>(*w.robot, w.wallList(), w.scene.solver.contact_spacing);
  return w;
}

/// The last step of a scene, warm-started from the step before it (as `simulate` reaches it).
Solution solveLastStep(const WallScene& w, double max_step) {
  ForwardOptions options;
  options.max_step = max_step;
  const ForwardSolver solver(*w.robot, options);
  WarmStart warm;
  solver.solve(w.loads[w.loads.size() - 2], warm, w.contacts.get());
  return solver.solve(w.loads.back(), warm, w.contacts.get());
}

}  // namespace

TEST(ContactGrid, OpenNodeGapsFromTheDenseOutputMatchGapsAtBreakpoints) {
  // vsnc_wall's 100 candidate nodes on the free shape at 4.4 N, without force: once all of them as
  // breakpoints, once none, on the default grid. What differs is the error of the third-order dense output
  // (measured: 2.6e-8 m here, 4.5e-9 m at L/400, 1.8e-10 m at L/800), far below the 1 um that MODEL.md §6
  // allows for penetration. A wrong position within the step would be off by up to a step's length.
  const WallScene w = loadWallScene("vsnc_wall.yaml");
  const LoadCase& lc = w.loads.back();
  ForwardOptions options;
  options.max_step = w.robot->length() / 48.0;
  const ForwardSolver solver(*w.robot, options);
  WarmStart free;
  ASSERT_TRUE(solver.solve(lc, free).converged());
  const int n = static_cast<int>(w.contacts->nodes().size());
  ASSERT_GT(n, 50);
  using V = ceres::Jet<double, 2>;
  auto gapsOn = [&](const ShootingGrid& grid) {
    std::vector<V> forces(n, V(0.0)), gaps;
    Vec3T<V> E0 = free.E0.cast<V>(), M0 = free.M0.cast<V>(), EL, ML;
    const PassOutput pass = shootWithContacts<0, 2>(*w.robot, grid, lc, free.directions, *w.contacts, forces, gaps,
                                                   E0, M0, EL, ML, nullptr, options.piece_tolerance);
    EXPECT_TRUE(pass.ok) << pass.message;
    std::vector<double> g;
    for (const V& x : gaps) g.push_back(x.a);
    return g;
  };
  const std::vector<char> none(n, 0);
  const ShootingGrid all = ShootingGrid::build(*w.robot, lc, options.max_step, w.contacts.get());
  const ShootingGrid dense = ShootingGrid::build(*w.robot, lc, options.max_step, w.contacts.get(), &none);
  std::size_t inner = 0, events = 0;
  for (const ShootingGrid::Interval& iv : dense.intervals) {
    inner += dense.innerNodes(iv).size();
    for (const ShootingGrid::Event& e : dense.eventsAtEnd(iv)) events += e.type == ShootingGrid::Event::Type::Contact;
  }
  EXPECT_EQ(inner, static_cast<std::size_t>(n));
  EXPECT_EQ(events, 0u);
  EXPECT_LT(dense.intervals.size(), all.intervals.size());
  const std::vector<double> g_all = gapsOn(all), g_dense = gapsOn(dense);
  double worst = 0.0, spread = 0.0;
  for (int i = 0; i < n; ++i) {
    worst = std::max(worst, std::abs(g_all[i] - g_dense[i]));
    spread = std::max(spread, std::abs(g_all[i] - g_all[0]));
  }
  std::printf("  dense-output gaps: largest difference %.2e m over gaps spanning %.2e m\n", worst, spread);
  EXPECT_GT(spread, 1e-3);  // the nodes are really at different places
  EXPECT_LT(worst, 1e-7);
}

TEST(ContactGrid, FarOpenNodesKeepLowerBoundsOfTheirGaps) {
  // FarGaps::Bounded (shooting.hpp): the contact solve's passes that do not record leave an open node that an
  // earlier node of the pass certifies far (its gap above 1 % of L) with that certificate's lower bound and no
  // derivatives. On case 1 (corner and wall) at its fifth step's loads, the free shape, no forces, the dense
  // grid: a value pass and a pass differentiated in the six base unknowns, once Exact and once Bounded. Every
  // node is either the exact pass's to the bit, or a bound below its gap and above the margin; and most nodes
  // are bounds (else the passes would cost what they did).
  const WallScene w = loadWallScene("case1_point_plane.yaml");
  const LoadCase& lc = w.loads[4];
  const ForwardSolver solver(*w.robot);
  WarmStart free;
  ASSERT_TRUE(solver.solve(lc, free).converged());
  const int n = static_cast<int>(w.contacts->nodes().size());
  const double L = w.robot->length();
  const std::vector<char> none(n, 0);
  const ShootingGrid dense = ShootingGrid::build(*w.robot, lc, L / 48.0, w.contacts.get(), &none);
  auto check = [&](auto slots) {
    constexpr int B = decltype(slots)::value, N = B + 2;  // two local slots per cable piece
    using V = ceres::Jet<double, N>;
    auto pass = [&](FarGaps far) {
      std::vector<V> forces(n, V(0.0)), gaps;
      Vec3T<V> E0 = free.E0.cast<V>(), M0 = free.M0.cast<V>(), EL, ML;
      if constexpr (B == 6)
        for (int i = 0; i < 3; ++i) {
          E0[i].v[i] = 1.0;
          M0[i].v[3 + i] = 1.0;
        }
      const PassOutput out = shootWithContacts<B, N>(*w.robot, dense, lc, free.directions, *w.contacts, forces, gaps,
                                                     E0, M0, EL, ML, nullptr, ForwardOptions{}.piece_tolerance, nullptr, nullptr,
                                                     nullptr, nullptr, nullptr, far);
      EXPECT_TRUE(out.ok) << out.message;
      return gaps;
    };
    const std::vector<V> exact = pass(FarGaps::Exact), bounded = pass(FarGaps::Bounded);
    int bounds = 0, same = 0, near_or_past = 0;
    for (int i = 0; i < n; ++i) {
      near_or_past += exact[i].a < 1e-2 * L;
      if (bounded[i].a == exact[i].a && bounded[i].v == exact[i].v) {
        ++same;
        continue;
      }
      ++bounds;
      EXPECT_LT(bounded[i].a, exact[i].a) << "node " << i;
      EXPECT_GT(bounded[i].a, 1e-2 * L) << "node " << i;
      EXPECT_TRUE(bounded[i].v.isZero()) << "node " << i;
    }
    std::printf("  B = %d: %d of %d open nodes left with bounds (%d exact, %d within 1 %% of L or past a wall)\n", B,
                bounds, n, same, near_or_past);
    EXPECT_GT(near_or_past, 0);
    EXPECT_GT(bounds, n / 2);
  };
  check(std::integral_constant<int, 0>{});  // a value pass
  check(std::integral_constant<int, 6>{});  // differentiated in the base unknowns
}

TEST(ContactGrid, TheSolutionsGapsAreExactNotBounds) {
  // The passes that record (the solution's shape) are Exact: every reported gap is the one an Exact pass at
  // the solution gives (on its grid: the loaded nodes are the breakpoints), to the rounding of the pieces'
  // first-order corrections. A bound would lie below the gap by at least 1 % of the arc to its certificate
  // (8e-7 m at the 0.08 mm between nodes).
  const WallScene w = loadWallScene("case1_point_plane.yaml");
  const ForwardSolver solver(*w.robot);
  WarmStart warm;
  ASSERT_TRUE(solver.solve(w.loads[w.loads.size() - 2], warm, w.contacts.get()).converged());
  const Solution sol = solver.solve(w.loads.back(), warm, w.contacts.get());
  ASSERT_TRUE(sol.converged()) << sol.message;
  const int n = static_cast<int>(w.contacts->nodes().size());
  ASSERT_EQ(static_cast<int>(sol.contact_gap.size()), n);
  ASSERT_EQ(static_cast<int>(warm.contact_forces.size()), n);
  std::vector<char> loaded(n, 0);
  using V = ceres::Jet<double, 2>;
  std::vector<V> forces(n, V(0.0)), gaps;
  for (int i = 0; i < n; ++i) {
    loaded[i] = warm.contact_forces[i] != 0.0;
    forces[i] = V(warm.contact_forces[i]);
  }
  const LoadCase& lc = w.loads.back();
  const ShootingGrid grid = ShootingGrid::build(*w.robot, lc, w.robot->length() / 48.0, w.contacts.get(), &loaded);
  Vec3T<V> E0 = warm.E0.cast<V>(), M0 = warm.M0.cast<V>(), EL, ML;
  const PassOutput out = shootWithContacts<0, 2>(*w.robot, grid, lc, warm.directions, *w.contacts, forces, gaps, E0,
                                                 M0, EL, ML, nullptr, ForwardOptions{}.piece_tolerance);
  ASSERT_TRUE(out.ok) << out.message;
  std::vector<V> bounds;
  const PassOutput bounded = shootWithContacts<0, 2>(*w.robot, grid, lc, warm.directions, *w.contacts, forces, bounds,
                                                     E0, M0, EL, ML, nullptr, ForwardOptions{}.piece_tolerance, nullptr,
                                                     nullptr, nullptr, nullptr, nullptr, FarGaps::Bounded);
  ASSERT_TRUE(bounded.ok) << bounded.message;
  int far = 0;
  double worst = 0.0, worst_bounded = 0.0;
  for (int i = 0; i < n; ++i) {
    worst = std::max(worst, std::abs(gaps[i].a - sol.contact_gap[i]));
    worst_bounded = std::max(worst_bounded, std::abs(bounds[i].a - sol.contact_gap[i]));
    far += gaps[i].a > 1e-2 * w.robot->length();
  }
  std::printf("  reported gaps against an exact pass at the solution: largest difference %.2e m (%d of %d far; "
              "against a bounded pass %.2e m)\n", worst, far, n, worst_bounded);
  EXPECT_GT(far, n / 2);
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(worst_bounded, 1e-7);  // what the check would see of a bound
}

TEST(ContactGrid, APassResumedAtACheckpointHasTheFullPassesDerivatives) {
  // The Jacobian passes over contact-node columns alone start at the last unit of cable pieces before their
  // first node (PassCheckpoint, differentiation.cpp): before it their derivative slots are exactly zero.
  // At case 1's fifth step (corner and wall pushing), eight node columns from s = 0.8 L on: the pass
  // resumed at a checkpoint that another pass (seeded with the base unknowns) took must give the values and
  // derivatives of the pass from the base, and it must start well past the base for the test to mean
  // anything. A checkpoint taken past a node's force would lose that node's column.
  const WallScene w = loadWallScene("case1_point_plane.yaml");
  const LoadCase& lc = w.loads[4];
  const ForwardOptions options;
  const ForwardSolver solver(*w.robot, options);
  WarmStart st;
  ASSERT_TRUE(solver.solve(lc, st, w.contacts.get()).converged());
  const double L = w.robot->length();
  const int n = static_cast<int>(w.contacts->nodes().size());
  std::vector<int> columns;  // the first eight nodes past 0.8 L, by s
  for (int i : w.contacts->sOrder())
    if (w.contacts->nodes()[i].s > 0.8 * L && columns.size() < 8) columns.push_back(i);
  ASSERT_EQ(columns.size(), 8u);
  const ShootingGrid grid = ShootingGrid::build(*w.robot, lc, L / 48.0, w.contacts.get());
  using V = ceres::Jet<double, 10>;  // 8 column slots and 2 local slots of the one cable's pieces
  struct Out {
    std::vector<V> gaps;
    Vec3T<V> EL, ML, PL;
  };
  auto pass = [&](bool seed_nodes, std::vector<detail::PassCheckpoint>* take, const detail::PassCheckpoint* resume) {
    std::vector<V> forces(n);
    for (int i = 0; i < n; ++i) forces[i] = V(st.contact_forces[i]);
    Vec3T<V> E0 = st.E0.cast<V>(), M0 = st.M0.cast<V>();
    for (int k = 0; k < 8; ++k) {
      if (seed_nodes) forces[columns[k]].v[k] = 1.0;
      else if (k < 3) E0[k].v[k] = 1.0;
      else if (k < 6) M0[k - 3].v[k] = 1.0;
    }
    Out o;
    const PassOutput po = shootWithContacts<8, 10>(*w.robot, grid, lc, st.directions, *w.contacts, forces, o.gaps,
                                                   E0, M0, o.EL, o.ML, nullptr, options.piece_tolerance, nullptr,
                                                   &o.PL, take, resume);
    EXPECT_TRUE(po.ok) << po.message;
    return o;
  };
  std::vector<detail::PassCheckpoint> checkpoints(1);
  checkpoints[0].before_s = w.contacts->nodes()[columns[0]].s;
  pass(false, &checkpoints, nullptr);
  ASSERT_TRUE(checkpoints[0].taken);
  EXPECT_GT(grid.intervals[checkpoints[0].cursor].s0, 0.7 * L);
  EXPECT_LT(grid.intervals[checkpoints[0].cursor].s0, checkpoints[0].before_s);
  const Out full = pass(true, nullptr, nullptr), resumed = pass(true, nullptr, &checkpoints[0]);
  double largest = 0.0, worst = 0.0;
  auto compare = [&](const V& a, const V& b) {
    EXPECT_EQ(a.a, b.a);
    for (int k = 0; k < 8; ++k) {
      largest = std::max(largest, std::abs(a.v[k]));
      worst = std::max(worst, std::abs(a.v[k] - b.v[k]));
    }
  };
  for (int i = 0; i < 3; ++i) {
    compare(full.EL[i], resumed.EL[i]);
    compare(full.ML[i], resumed.ML[i]);
    compare(full.PL[i], resumed.PL[i]);
  }
  for (int i : columns) compare(full.gaps[i], resumed.gaps[i]);
  std::printf("  resumed at s = %.3f L: largest derivative %.3e, largest difference %.1e\n",
              grid.intervals[checkpoints[0].cursor].s0 / L, largest, worst);
  EXPECT_GT(largest, 1e-6);
  EXPECT_LE(worst, 1e-12 * largest);
}

TEST(ContactGrid, ContactScenesOnTheDefaultGridAreCloseToAFineGrid) {
  // The default grid against one 32 times finer (in every portion's step), at the last step of the two
  // contact scenes of the reference robot: tip within 0.1 um, wall forces within 1e-4 relative. Without
  // the finer steps of the cut portions under contact (shooting.cpp) the vsnc_wall tip is 5.5 um off.
  for (const std::string file : {"vsnc_wall.yaml", "case1_point_plane.yaml"}) {
    const WallScene w = loadWallScene(file);
    const double L = w.robot->length();
    const Solution coarse = solveLastStep(w, 0.0), fine = solveLastStep(w, L / 48.0 / 32.0);
    ASSERT_TRUE(coarse.converged() && fine.converged()) << file;
    const double tip = (coarse.tip().position - fine.tip().position).norm();
    std::printf("  %s: tip %.2e m from the fine grid", file.c_str(), tip);
    EXPECT_LT(tip, 1e-7) << file;
    ASSERT_EQ(coarse.contacts.size(), fine.contacts.size());
    for (std::size_t c = 0; c < coarse.contacts.size(); ++c) {
      const double f = fine.contacts[c].magnitude, d = std::abs(coarse.contacts[c].magnitude - f);
      std::printf(", %s %.4f N (%.1e)", coarse.contacts[c].id.c_str(), coarse.contacts[c].magnitude, d);
      EXPECT_LE(d, 1e-4 * std::max(f, 1e-3)) << file << " " << coarse.contacts[c].id;
    }
    std::printf("\n");
  }
}
