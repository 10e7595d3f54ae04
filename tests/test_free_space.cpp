// Free-space forward model against the references of MODEL.md §7 and the consistency checks of issue 2.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "contactrod/solver/forward_solver.hpp"
#include "balance.hpp"
#include "rods.hpp"

using namespace contactrod;

namespace {

MaterialDescription linearMaterial(double E, double nu = 0.3) {
  MaterialDescription m;
  m.kind = MaterialDescription::Kind::Linear;
  m.youngs_modulus = E;
  m.poisson_ratio = nu;
  return m;
}

MaterialDescription niti() {
  MaterialDescription m;
  m.kind = MaterialDescription::Kind::Superelastic;
  m.loading = {{0, 0}, {0.0125, 500e6}, {0.06, 580e6}, {0.09, 900e6}};
  m.unloading = {{0, 0}, {0.005, 200e6}, {0.055, 250e6}, {0.09, 900e6}};
  return m;
}

SectionDescription tube(double length, double od, double id, bool inextensible = false) {
  SectionDescription s;
  s.kind = SectionDescription::Kind::Tube;
  s.length = length;
  s.outer_diameter = od;
  s.inner_diameter = id;
  s.inextensible = inextensible;
  return s;
}

SectionDescription notched(double depth) {
  SectionDescription s;
  s.kind = SectionDescription::Kind::Notched;
  s.outer_diameter = 1.8e-3;
  s.inner_diameter = 1.4e-3;
  s.notch_count = 4;
  s.notch_depth = depth;
  s.notch_height = 0.6e-3;
  s.notch_spacing = 0.49e-3;
  return s;
}

CableDescription cable(double x, CableRouting routing, double mu = 0.0, double spacing = 0.0) {
  CableDescription c;
  c.offset = Eigen::Vector2d(x, 0.0);
  c.routing = routing;
  c.friction = mu;
  c.guide_spacing = spacing;
  return c;
}

/// The VSNC robot of MODEL.md §9 (the numbers of scenes/vsnc.yaml).
RobotDescription vsnc(const MaterialDescription& m, double mu) {
  RobotDescription d;
  d.material = m;
  d.sections = {tube(13e-3, 1.8e-3, 1.4e-3), notched(1.50e-3), notched(1.55e-3), notched(1.60e-3)};
  d.cables = {cable(0.7e-3, CableRouting::NotchEdges, mu)};
  return d;
}

LoadCase tension(double T, Branch branch = Branch::Loading) {
  LoadCase lc;
  lc.tensions = {T};
  lc.branch = branch;
  return lc;
}

double bendAngle(const Solution& sol) {
  const Vec3 tangent = sol.tip().tangent();
  return std::acos(std::clamp(tangent.z(), -1.0, 1.0));
}

// Elastica of a cantilever under a dead tip load P normal to its axis (Bisshopp & Drucker 1945), through
// the complete and incomplete elliptic integrals: alpha = sqrt(P L^2/EI) = K(k) - F(phi1, k),
// k^2 = (1 + sin theta0)/2, sin phi1 = 1/(k sqrt 2); along-axis tip coordinate a/L = sqrt(2 sin theta0)/alpha,
// deflection b/L = 1 - 2 (E(k) - E(phi1, k))/alpha.
struct ElasticaTip {
  double along, deflection;
};
ElasticaTip elastica(double alpha) {
  auto gap = [&](double th0) {
    const double k = std::sqrt((1.0 + std::sin(th0)) / 2.0);
    const double phi1 = std::asin(1.0 / (k * std::sqrt(2.0)));
    return std::comp_ellint_1(k) - std::ellint_1(k, phi1) - alpha;
  };
  double lo = 1e-12, hi = M_PI / 2 - 1e-12;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (gap(mid) < 0.0 ? lo : hi) = mid;
  }
  const double th0 = 0.5 * (lo + hi);
  const double k = std::sqrt((1.0 + std::sin(th0)) / 2.0);
  const double phi1 = std::asin(1.0 / (k * std::sqrt(2.0)));
  return {std::sqrt(2.0 * std::sin(th0)) / alpha, 1.0 - 2.0 * (std::comp_ellint_2(k) - std::ellint_2(k, phi1)) / alpha};
}

}  // namespace

TEST(PureCableMoment, CircularArcWithCurvatureTrOverEI) {
  // A continuously routed, frictionless cable anchored at the tip loads every section with the moment T r
  // and the axial force T: a circular arc, kappa = T r/EI per reference length, axial strain T/EA.
  for (bool inextensible : {true, false}) {
    const double L = 0.1, ro = 1e-3, r = 0.8e-3, E = 50e9;
    RobotDescription d;
    d.material = linearMaterial(E);
    d.sections = {tube(L, 2 * ro, 0.0, inextensible)};
    d.cables = {cable(r, CableRouting::Continuous)};
    const Robot robot = Robot::build(d);
    const double EI = E * M_PI / 4 * std::pow(ro, 4), EA = E * M_PI * ro * ro;
    // Orientation is exact on an arc (constant strain, exponential map); position integrates with the
    // RK4 quadrature, whose O(h^4) error the fine step keeps below the tolerance.
    ForwardOptions fine;
    fine.max_step = L / 400;
    for (double theta : {0.5, 2.0, 3.5}) {  // up to 200 degrees
      const double T = theta * EI / (r * L);
      const Solution sol = ForwardSolver(robot, fine).solve(tension(T));
      ASSERT_TRUE(sol.converged()) << sol.message;
      const double eps = inextensible ? 0.0 : T / EA;
      const double k = (theta / L) / (1.0 - eps);  // physical curvature of the arc
      const Vec3 expected((1.0 - std::cos(theta)) / k, 0.0, std::sin(theta) / k);
      EXPECT_LT((sol.tip().position - expected).norm(), 1e-9 * L) << "theta " << theta;
      EXPECT_NEAR(bendAngle(sol), std::min(theta, 2 * M_PI - theta), 1e-9);
      for (const RodNode& n : sol.nodes) EXPECT_NEAR(n.u.y(), theta / L, 1e-9 * theta / L);
    }
  }
}

class Elastica : public ::testing::TestWithParam<double> {};

TEST_P(Elastica, TipWithin1e4LOfBisshoppDrucker) {
  const double load = GetParam();  // P L^2 / EI
  const double L = 0.4, EI = 2.0e-3;
  const Robot robot = inextensibleRod(L, EI);
  LoadCase lc;
  lc.tip_force = Vec3(load * EI / (L * L), 0.0, 0.0);
  const Solution sol = ForwardSolver(robot).solve(lc);  // from the straight rod
  ASSERT_TRUE(sol.converged()) << sol.message;
  const ElasticaTip ref = elastica(std::sqrt(load));
  EXPECT_LT(std::hypot(sol.tip().position.x() / L - ref.deflection, sol.tip().position.z() / L - ref.along), 1e-4);
  EXPECT_NEAR(sol.tip().position.y(), 0.0, 1e-12);
}
INSTANTIATE_TEST_SUITE_P(BisshoppDrucker, Elastica, ::testing::Values(0.5, 1.0, 2.0, 5.0, 10.0));

TEST(Elastica, ClosedFormReferenceHasTheSmallLoadLimit) {
  // Guards the reference itself: b/L -> (PL^2/EI)/3 and a/L -> 1 - (PL^2/EI)^2/15 as the load vanishes.
  const double a2 = 1e-3;
  const ElasticaTip ref = elastica(std::sqrt(a2));
  EXPECT_NEAR(ref.deflection, a2 / 3.0, 1e-8);
  EXPECT_NEAR(1.0 - ref.along, a2 * a2 / 15.0, 1e-9);
}

namespace {
/// A stiff precurved arc of total angle Theta with a cable on its inside, guides every L/N.
RobotDescription capstanArc(double Theta, int guides, double mu) {
  const double L = 0.05;
  RobotDescription d;
  d.material = linearMaterial(1e16);  // rigid enough that the cable does not change the arc
  SectionDescription s = tube(L, 2e-3, 0.0, true);
  s.rest_curvature = Vec3(0.0, Theta / L, 0.0);
  d.sections = {s};
  d.cables = {cable(0.5e-3, CableRouting::GuideSpacing, mu, L / guides)};
  return d;
}
}  // namespace

TEST(Capstan, DenseGuidesOnAnArcGiveExpMinusMuTheta) {
  const double Theta = M_PI / 2, mu = 0.2;
  double previous_error = 1.0;
  for (int N : {25, 50, 100, 200, 400}) {
    const Robot robot = Robot::build(capstanArc(Theta, N, mu));
    for (Branch b : {Branch::Loading, Branch::Unloading}) {
      const Solution sol = ForwardSolver(robot).solve(tension(1.0, b));
      ASSERT_TRUE(sol.converged()) << sol.message;
      const double ratio = sol.guides[0].back().tension_in / 1.0;
      const double expected = std::exp((b == Branch::Loading ? -1.0 : 1.0) * mu * Theta);
      const double error = std::abs(ratio / expected - 1.0);
      // The polygon of guides turns the cable by (N - 1/2) dtheta with friction: error ~ mu Theta / (2N).
      EXPECT_LT(error, mu * Theta / N) << N;
      if (b == Branch::Loading) {
        EXPECT_LT(error, previous_error);
        previous_error = error;
      }
    }
  }
  EXPECT_LT(previous_error, 1e-3);
}

TEST(CableRouting, FrictionlessDenseGuidesConvergeToTheContinuousTendon) {
  const double L = 0.1, r = 0.8e-3;
  RobotDescription d;
  d.material = linearMaterial(50e9);
  d.sections = {tube(L, 2e-3, 0.0)};
  d.cables = {cable(r, CableRouting::Continuous)};
  LoadCase lc = tension(4.0);
  lc.tip_force = Vec3(0.0, 0.05, 0.0);  // out of the cable plane, so that the shape is not an arc
  const Solution reference = ForwardSolver(Robot::build(d)).solve(lc);
  ASSERT_TRUE(reference.converged()) << reference.message;
  double previous = 1.0;
  for (int N : {8, 16, 32, 64, 128}) {
    d.cables = {cable(r, CableRouting::GuideSpacing, 0.0, L / N)};
    const Solution sol = ForwardSolver(Robot::build(d)).solve(lc);
    ASSERT_TRUE(sol.converged()) << sol.message;
    const double diff = (sol.tip().position - reference.tip().position).norm();
    EXPECT_LT(diff, 0.6 * previous) << N;  // converges (second order: a factor ~4 per halving)
    previous = diff;
  }
  EXPECT_LT(previous, 1e-4 * L);
}

TEST(Hysteresis, LoadingAndUnloadingDifferWithFrictionOrSuperelasticity) {
  auto tips = [](const RobotDescription& d) {
    const Robot robot = Robot::build(d);
    const ForwardSolver solver(robot);
    const Solution up = solver.solve(tension(5.0, Branch::Loading));
    const Solution down = solver.solve(tension(5.0, Branch::Unloading));
    EXPECT_TRUE(up.converged() && down.converged());
    return (up.tip().position - down.tip().position).norm();
  };
  EXPECT_GT(tips(vsnc(linearMaterial(40e9), 0.15)), 1e-4);  // friction alone
  EXPECT_GT(tips(vsnc(niti(), 0.0)), 1e-4);                 // material alone
  EXPECT_EQ(tips(vsnc(linearMaterial(40e9), 0.0)), 0.0);    // neither: identical
}

TEST(GlobalBalance, BaseReactionBalancesEveryCableAndExternalLoad) {
  RobotDescription d = vsnc(niti(), 0.15);
  CableDescription side = cable(0.0, CableRouting::NotchEdges, 0.1);  // a second cable, out of the bending plane
  side.offset = Eigen::Vector2d(0.0, 0.65e-3);
  side.anchor_s = 0.02;
  d.cables.push_back(side);
  const Robot robot = Robot::build(d);
  LoadCase lc;
  lc.tensions = {3.0, 0.5};
  lc.tip_force = Vec3(0.05, -0.02, 0.01);
  lc.tip_moment = Vec3(1e-4, 0.0, -2e-5);
  lc.point_loads = {{0.009, Vec3(0.0, 0.03, -0.05)}, {0.02, Vec3(-0.04, 0.0, 0.0)}};
  lc.base_position = Vec3(0.01, -0.02, 0.005);
  lc.base_orientation = quatFromAxisAngle(Vec3(1, 2, 0.5), 0.7);
  const Solution sol = ForwardSolver(robot).solve(lc);
  ASSERT_TRUE(sol.converged()) << sol.message;
  const LoadBalance balance = balanceOfLoads(sol, lc);
  EXPECT_TRUE(balance.missing_nodes.empty());
  EXPECT_LT(balance.forceResidual(), 1e-9);
  EXPECT_LT(balance.momentResidual(), 1e-9);
}

TEST(Quaternions, StayUnitAlongTheRodWithoutRenormalisation) {
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  LoadCase lc = tension(9.0);
  lc.tip_force = Vec3(0.0, 0.1, 0.0);
  const Solution sol = ForwardSolver(robot).solve(lc);
  ASSERT_TRUE(sol.converged()) << sol.message;
  for (const RodNode& n : sol.nodes) EXPECT_NEAR(n.quaternion.norm(), 1.0, 1e-12);
}

TEST(Quaternions, ExponentialSeriesHasTheDerivativesOfTheClosedForm) {
  // quatExp's series branch (|Omega| < 0.6) sums in doubles and gives a Jet its derivative by the chain
  // rule: value and Jacobian against the closed form (cos(th/2), sin(th/2) Omega/th) in Jets.
  using J = ceres::Jet<double, 3>;
  for (const Vec3& w : {Vec3(0.3, -0.2, 0.4), Vec3(1e-4, 2e-4, -3e-4), Vec3(0.0, 0.59, 0.0)}) {
    Vec3T<J> omega;
    for (int i = 0; i < 3; ++i) omega[i] = J(w[i], i);
    const QuatT<J> q = quatExp(omega);
    const J th = sqrt(omega.squaredNorm());
    QuatT<J> ref;
    ref[0] = cos(th / 2.0);
    ref.tail<3>() = (sin(th / 2.0) / th) * omega;
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(q[i].a, ref[i].a, 1e-15);
      EXPECT_LT((q[i].v - ref[i].v).lpNorm<Eigen::Infinity>(), 1e-14) << i;
    }
  }
}

TEST(VsncRobot, SuperelasticNotchesBendPast150DegreesFromStraight) {
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  const Solution sol = ForwardSolver(robot).solve(tension(4.4));
  ASSERT_TRUE(sol.converged()) << sol.message;
  EXPECT_GT(bendAngle(sol) * 180 / M_PI, 150.0);
  double peak = 0.0;
  for (double e : sol.peak_strain) peak = std::max(peak, e);
  EXPECT_LT(peak, 0.08);  // inside the recoverable range of NiTi (MODEL.md §9)
}

TEST(VsncRobot, DefaultGridErrorIsThatOfOneStepPerCutNearClosure) {
  // The free-space grid's accuracy on the reference robot, against a 32x finer grid (converged to 1e-8 m):
  // far from notch closure the default grid (L/48: one step per cut portion in sections A and B) is exact
  // to 1.7e-9 m at 2 N; at the last step of the vsnc ramp, with sections A and B near closure (the law is only C1
  // there), it is 3.45 um off (1.3e-4 L) and two steps per cut (max_step 0.3 mm) bring it to 0.29 um
  // (docs/model.md §7). Bounds: the measured errors with a margin of 1.5.
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  const double L = robot.length();
  ForwardOptions fine, halved;
  fine.max_step = L / 48.0 / 32.0;
  halved.max_step = 0.3e-3;
  auto tipError = [&](double T, const ForwardOptions& options) {
    const Solution a = ForwardSolver(robot, options).solve(tension(T));
    const Solution ref = ForwardSolver(robot, fine).solve(tension(T));
    EXPECT_TRUE(a.converged() && ref.converged());
    return (a.tip().position - ref.tip().position).norm();
  };
  const double low = tipError(2.0, ForwardOptions{}), high = tipError(4.4, ForwardOptions{});
  const double refined = tipError(4.4, halved);
  std::printf("  default grid: %.2e m at 2 N, %.2e m at 4.4 N; max_step 0.3 mm: %.2e m at 4.4 N\n", low, high,
              refined);
  EXPECT_LT(low, 1.5 * 1.72e-9);
  EXPECT_LT(high, 1.5 * 3.45e-6);
  EXPECT_LT(refined, 1.5 * 0.29e-6);
}

TEST(VsncRobot, NotchesCloseInsteadOfFoldingThrough) {
  // Far past the working range every notch is shut: each cut portion stops near its closing angle
  // h / (r_o - x_c) instead of folding through (docs/model.md, notch closure).
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  const Solution sol = ForwardSolver(robot).solve(tension(15.0));
  ASSERT_TRUE(sol.converged()) << sol.message;
  for (std::size_t i = 0; i < robot.portions().size(); ++i) {
    const Portion& p = robot.portions()[i];
    if (p.kind != Portion::Kind::NotchCut) continue;
    double bend = 0.0;
    int n = 0;
    for (const RodNode& node : sol.nodes)
      if (node.portion == static_cast<int>(i)) {
        bend += node.u.y();
        ++n;
      }
    const double closing = p.length / (p.geometry.outer_radius - p.geometry.centroid.x());
    EXPECT_GT(bend / n * p.length, 0.97 * closing) << i;
    EXPECT_LT(bend / n * p.length, 1.06 * closing) << i;
  }
}

TEST(CableRouting, DiscreteCablesMustShareTheirGuides) {
  RobotDescription d = vsnc(niti(), 0.15);
  d.cables.push_back(cable(-0.5e-3, CableRouting::GuideSpacing, 0.1, 1e-3));
  try {
    Robot::build(d);
    ADD_FAILURE() << "accepted two cables with different guides";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("share the guide positions"), std::string::npos) << e.what();
  }
}

TEST(RobotBuild, SizesThatOverflowTheBendingTableAreTheScenesError) {
  // A finite but absurd size (1e300 m: every fibre's moment overflows) passes each field's own check; the
  // tabulated law cannot be built, and that is a bad input naming the section, not an internal error.
  RobotDescription d = vsnc(niti(), 0.15);
  d.sections[1].name = "A";
  d.sections[1].outer_diameter = 1e300;
  try {
    Robot::build(d);
    ADD_FAILURE() << "accepted a section of 1e300 m";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("section 'A'"), std::string::npos) << what;
    EXPECT_NE(what.find("cannot be tabulated"), std::string::npos) << what;
  }
  EXPECT_NO_THROW(Robot::build(vsnc(niti(), 0.15)));
}

TEST(WarmStart, SequenceSolvesAgreeWithColdSolves) {
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  const ForwardSolver solver(robot);
  WarmStart warm;
  for (double T : {2.0, 4.0, 6.0, 8.0, 10.0}) {
    const Solution w = solver.solve(tension(T), warm);
    const Solution c = solver.solve(tension(T));
    ASSERT_TRUE(w.converged() && c.converged());
    EXPECT_LT((w.tip().position - c.tip().position).norm(), 1e-10);
  }
}

TEST(WarmStart, CarriesTheTensionArrivingAtEachPiece) {
  // The predictor of the next step (shooting_pass.hpp, tensionGuess) reads the tension each piece started
  // with: it must be the tension the recorded guide receives, and 0 where no piece starts (continuous
  // spans, the anchor). The warm-started steps themselves are checked by the tests around this one.
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  WarmStart warm;
  const Solution sol = ForwardSolver(robot).solve(tension(4.2), warm);
  ASSERT_TRUE(sol.converged()) << sol.message;
  ASSERT_EQ(warm.piece_tensions.size(), robot.cables().size());
  const CableRoute& route = robot.cables()[0];
  ASSERT_EQ(warm.piece_tensions[0].size(), route.guides.size());
  int pieces = 0;
  for (std::size_t g = 0; g < route.guides.size(); ++g) {
    const GuideState& gs = sol.guides[0][g];
    if (route.opens_continuous[g]) {
      EXPECT_EQ(warm.piece_tensions[0][g], 0.0) << g;
    } else {
      EXPECT_NEAR(warm.piece_tensions[0][g], gs.tension_in, 1e-12) << g;
      ++pieces;
    }
  }
  EXPECT_GE(pieces, 24);  // at least the guides at both edges of the 12 notches
}

TEST(PieceAcceptance, MeasuredContractionKeepsTheShapeOfConvergedPieces) {
  // Pieces are accepted where the remainder of their first-order correction, c g^2 with c measured on
  // pieces of the same kind, is below piece_tolerance^2 (docs/model.md §5). Against pieces solved to
  // 1e-10 (where no remainder is left to estimate): every node of the warm-started step along the vsnc
  // ramp within 1e-12 m (about the 2.4e-13 m between a warm and a cold solve of the same step), and some
  // piece really accepted above the tolerance (else this checks nothing).
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  ForwardOptions tight;
  tight.piece_tolerance = 1e-10;
  const ForwardSolver solver(robot), reference(robot, tight);
  WarmStart warm, warm_ref;
  double loosest = 0.0;
  for (double T : {3.8, 4.0, 4.2, 4.4}) {
    const Solution s = solver.solve(tension(T), warm);
    const Solution r = reference.solve(tension(T), warm_ref);
    ASSERT_TRUE(s.converged() && r.converged());
    ASSERT_EQ(s.nodes.size(), r.nodes.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < s.nodes.size(); ++i)
      worst = std::max(worst, (s.nodes[i].position - r.nodes[i].position).norm());
    EXPECT_LT(worst, 1e-12) << T;
    loosest = std::max(loosest, s.cable_consistency);
    std::printf("  T = %.1f N: largest node difference %.1e m, largest accepted mismatch %.1e\n", T, worst,
                s.cable_consistency);
  }
  EXPECT_GT(loosest, ForwardOptions{}.piece_tolerance);
}

/// One value pass at a converged state with P local unknowns per piece (shooting_pass.hpp): P = 2 the
/// general pass, P = 1 the planar one. Returns the recorded node positions.
template <int P>
std::vector<Vec3> valuePassNodes(const Robot& robot, const LoadCase& lc, const WarmStart& at, PassOutput& out) {
  using J = ceres::Jet<double, P>;
  const ShootingGrid grid = ShootingGrid::build(robot, lc, robot.length() / 48.0);
  Vec3T<J> E0 = at.E0.cast<J>(), M0 = at.M0.cast<J>(), EL, ML;
  PassRecord record;
  out = shoot<0, P, P>(robot, grid, lc, at.directions, E0, M0, EL, ML, &record, ForwardOptions{}.piece_tolerance);
  std::vector<Vec3> nodes;
  for (const RodNode& n : record.nodes) nodes.push_back(n.position);
  return nodes;
}

TEST(PlanarPass, AgreesWithTheGeneralPassOnAMirrorSymmetricRobot) {
  // The vsnc robot bends in its body x-z plane: a planar pass (one local unknown per piece, its angle in
  // that plane) must reproduce the general pass (two per piece) to rounding, node by node, from the same
  // warm start of a loaded step whose pieces need re-integration.
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  const ForwardSolver solver(robot);
  WarmStart warm;
  ASSERT_TRUE(solver.solve(tension(4.0), warm).converged());
  const LoadCase next = tension(4.4);
  PassOutput general, planar;
  const std::vector<Vec3> a = valuePassNodes<2>(robot, next, warm, general);
  const std::vector<Vec3> b = valuePassNodes<1>(robot, next, warm, planar);
  ASSERT_TRUE(general.ok && planar.ok) << planar.message;
  ASSERT_EQ(a.size(), b.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  EXPECT_LT(worst, 1e-15);
  EXPECT_GT((a.back() - robot.length() * Vec3::UnitZ()).norm(), 1e-3);  // really bent
}

TEST(PlanarPass, RefusesAPieceThatLeavesTheBendingPlane) {
  // A cable off the x-z plane (45 degrees round the axis) bends the tube out of it: the planar pass must
  // stop at the first piece (off_plane), and the forward solver then solves it with the general pass.
  RobotDescription d = vsnc(niti(), 0.15);
  d.cables[0].offset = Eigen::Vector2d(0.5e-3, 0.5e-3);
  const Robot robot = Robot::build(d);
  const ForwardSolver solver(robot);
  WarmStart warm;
  const Solution sol = solver.solve(tension(2.0), warm);
  ASSERT_TRUE(sol.converged()) << sol.message;
  EXPECT_GT(std::abs(sol.tip().position.y()), 1e-5);
  PassOutput planar;
  valuePassNodes<1>(robot, tension(2.0), warm, planar);
  EXPECT_FALSE(planar.ok);
  EXPECT_TRUE(planar.off_plane);
}

TEST(PlanarPass, ARotatedBaseRotatesTheWholeShape) {
  // The bending plane is the base's x-z plane: with the base turned and tilted (and moved), every node is
  // the turned node of the unrotated solve, and an out-of-plane tip force (which the planar pass may not
  // take) still converges.
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  const ForwardSolver solver(robot);
  const Solution upright = solver.solve(tension(3.0));
  LoadCase turned = tension(3.0);
  turned.base_orientation = quatFromAxisAngle(Vec3(0.3, -0.5, 1.0), 0.7);
  turned.base_position = Vec3(0.01, -0.02, 0.03);
  const Solution rotated = solver.solve(turned);
  ASSERT_TRUE(upright.converged() && rotated.converged());
  ASSERT_EQ(upright.nodes.size(), rotated.nodes.size());
  const Mat3 R = quatToRotation(turned.base_orientation);
  double worst = 0.0;
  for (std::size_t i = 0; i < upright.nodes.size(); ++i)
    worst = std::max(worst, (turned.base_position + R * upright.nodes[i].position - rotated.nodes[i].position).norm());
  EXPECT_LT(worst, 1e-12);
  LoadCase pushed = tension(3.0);
  pushed.tip_force = Vec3(0.0, 0.02, 0.0);
  const Solution off = solver.solve(pushed);
  ASSERT_TRUE(off.converged()) << off.message;
  EXPECT_GT(std::abs(off.tip().position.y()), 1e-5);
}

TEST(PlanarStep, AgreesWithTheGeneralStepUnderATipForceAndAPointLoad) {
  // An upright base keeps the state in the body x-z plane to the bit, so the shooting pass takes its
  // planar steps (shooting_pass.hpp, stepPlanar: in-plane components only); a turned and tilted base
  // does not, and takes the general RKMK4 step. With every load turned with the base, each node must be
  // the turned node of the upright solve. The loads make M vary along the rod (the moment rate of the
  // step) and bend the notched sections, with their offset centroids, onto the superelastic plateau.
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  const ForwardSolver solver(robot);
  LoadCase upright = tension(3.0);
  upright.tip_force = Vec3(0.05, 0.0, -0.02);
  upright.point_loads = {{0.6 * robot.length(), Vec3(-0.1, 0.0, 0.03)}};
  LoadCase turned = upright;
  turned.base_orientation = quatFromAxisAngle(Vec3(0.3, -0.5, 1.0), 0.7);
  turned.base_position = Vec3(0.01, -0.02, 0.03);
  const Mat3 R = quatToRotation(turned.base_orientation);
  turned.tip_force = R * upright.tip_force;
  turned.point_loads[0].force = R * upright.point_loads[0].force;
  const Solution a = solver.solve(upright), b = solver.solve(turned);
  ASSERT_TRUE(a.converged() && b.converged()) << a.message << b.message;
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.nodes.size(); ++i)
    worst = std::max(worst, (turned.base_position + R * a.nodes[i].position - b.nodes[i].position).norm());
  EXPECT_LT(worst, 1e-12);
  EXPECT_EQ(a.tip().position.y(), 0.0);  // the upright shape stays in its plane exactly
  EXPECT_GT(std::abs(a.tip().position.x()), 1e-3);  // really bent
}

TEST(Status, WrongInputIsAStatusNotAResult) {
  const Robot robot = Robot::build(vsnc(niti(), 0.15));
  LoadCase lc;
  lc.tensions = {1.0, 2.0};
  const Solution sol = ForwardSolver(robot).solve(lc);
  EXPECT_EQ(sol.status, SolveStatus::InvalidInput);
  EXPECT_TRUE(sol.nodes.empty());
  LoadCase nan = tension(std::nan(""));
  EXPECT_EQ(ForwardSolver(robot).solve(nan).status, SolveStatus::InvalidInput);
}
