// Contact-aware forward solves (MODEL.md §6) against beam theory and the global balance.
#include <gtest/gtest.h>

#include <cmath>

#include "contactrod/geometry/plane_constraint.hpp"
#include "contactrod/geometry/point_constraint.hpp"
#include "contactrod/solver/forward_solver.hpp"
#include "rods.hpp"

using namespace contactrod;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// An inextensible cantilever along +z of length L and bending stiffness EI, outer radius r.
Robot cantilever(double L, double EI, double r) { return inextensibleRod(L, EI, r); }

}  // namespace

TEST(PointContact, ProppedCantileverMatchesSmallDeflectionBeamTheory) {
  // A tip force P pushes the cantilever toward +x; a corner at height a stops it at deflection delta.
  // Beam theory: deflection at a from P is P a^2 (3L - a)/(6EI), from the reaction R it is R a^3/(3EI),
  // so R = (P a^2 (3L - a)/(6EI) - delta) 3EI / a^3. Deflections are 1e-4 L: geometric nonlinearity
  // changes R by O(1e-8).
  const double L = 0.1, EI = 1e-3, r = 0.5e-3, a = 0.06;
  const Robot robot = cantilever(L, EI, r);
  const double P = 1e-4 * L * 3.0 * EI / (L * L * L);  // free tip deflection 1e-4 L
  const double delta = 0.5 * P * a * a * (3 * L - a) / (6 * EI);  // the corner stops half the free deflection
  const PointConstraint corner("corner", Vec3(delta + r, 0.0, a), ArcLengthRegion{a - 0.01, a + 0.01});
  const ContactSet contacts(robot, {&corner}, 0.0005);
  LoadCase lc;
  lc.tip_force = Vec3(P, 0.0, 0.0);
  WarmStart warm;
  const Solution sol = ForwardSolver(robot).solve(lc, warm, &contacts);
  ASSERT_TRUE(sol.converged()) << sol.message;
  const double R = (P * a * a * (3 * L - a) / (6 * EI) - delta) * 3 * EI / (a * a * a);
  ASSERT_EQ(sol.contacts.size(), 1u);
  EXPECT_NEAR(sol.contacts[0].magnitude / R, 1.0, 1e-3);
  EXPECT_NEAR(sol.contacts[0].location, a, 1e-3 * L);
  for (std::size_t i = 0; i < sol.contact_gap.size(); ++i) {
    EXPECT_GT(sol.contact_gap[i], -1e-6 * 1e-3);              // penetration below 1 nm here (spec: < 1 um)
    EXPECT_LT(sol.contact_force[i] * sol.contact_gap[i] / (R * L), 1e-9);  // complementarity
  }
}

TEST(PointContact, GlobalBalanceIncludesTheWall) {
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Robot robot = cantilever(L, EI, r);
  const PlaneConstraint wall("wall", Vec3(3e-3 + r, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0), ArcLengthRegion{0.03, L});
  const ContactSet contacts(robot, {&wall}, 0.002);
  LoadCase lc;
  lc.tip_force = Vec3(0.05, 0.01, 0.0);  // would bend the tip 5 mm: the wall at 3 mm stops it
  WarmStart warm;
  const Solution sol = ForwardSolver(robot).solve(lc, warm, &contacts);
  ASSERT_TRUE(sol.converged()) << sol.message;
  EXPECT_GT(sol.contacts[0].magnitude, 0.0);
  Vec3 F = sol.base_force + lc.tip_force + sol.contacts[0].force;
  EXPECT_LT(F.norm(), 1e-9 * lc.tip_force.norm());
  double min_gap = kInf;
  for (double g : sol.contact_gap) min_gap = std::min(min_gap, g);
  EXPECT_GT(min_gap, -1e-6);
}

#include "contactrod/geometry/cylinder_constraint.hpp"
#include "contactrod/solver/navigation_solver.hpp"

TEST(ContactSequence, ContactComesAndGoesAlongASequence) {
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Robot robot = cantilever(L, EI, r);
  const PlaneConstraint wall("wall", Vec3(3.5e-3, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0));
  NavigationSolver nav(robot, {}, {&wall});
  std::vector<double> forces;
  for (double P : {0.005, 0.05, 0.08, 0.001}) {
    LoadCase lc;
    lc.tip_force = Vec3(P, 0.0, 0.0);
    const Solution sol = nav.step(lc);
    ASSERT_TRUE(sol.converged()) << sol.message;
    ASSERT_EQ(sol.contacts.size(), 1u);
    EXPECT_GT(sol.contacts[0].min_gap, -1e-6);  // never more than 1 um into the wall
    forces.push_back(sol.contacts[0].magnitude);
  }
  EXPECT_EQ(forces[0], 0.0);   // off: the free tip deflection PL^3/3EI = 1.7 mm does not reach the 3 mm gap
  EXPECT_GT(forces[1], 0.0);   // on
  EXPECT_GT(forces[2], forces[1]);
  EXPECT_EQ(forces[3], 0.0);   // off again
}

TEST(ContactRegion, NoForceOutsideTheCandidateRegion) {
  // The wall would stop the tip, but it may only act on s in [0, 0.02]: the rod passes through it.
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Robot robot = cantilever(L, EI, r);
  const PlaneConstraint wall("wall", Vec3(3.5e-3, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0), ArcLengthRegion{0.0, 0.02});
  const ContactSet contacts(robot, {&wall});
  LoadCase lc;
  lc.tip_force = Vec3(0.05, 0.0, 0.0);
  WarmStart warm;
  const Solution sol = ForwardSolver(robot).solve(lc, warm, &contacts);
  ASSERT_TRUE(sol.converged()) << sol.message;
  EXPECT_EQ(sol.contacts[0].magnitude, 0.0);
  EXPECT_GT(sol.tip().position.x(), 3.5e-3);  // the tip is past the wall, which is not its business
}

TEST(ContactCylinder, RobotInsideAVesselStaysInside) {
  // A tip force pushes the rod against the wall of a straight vessel around it: the force balances.
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Robot robot = cantilever(L, EI, r);
  const CylinderConstraint vessel("vessel", Vec3(0.0, 0.0, 0.0), Vec3(0.0, 0.0, 1.0), 2.5e-3, RobotSide::Inside);
  NavigationSolver nav(robot, {}, {&vessel});
  LoadCase lc;
  lc.tip_force = Vec3(0.02, 0.02, 0.0);
  const Solution sol = nav.step(lc);
  ASSERT_TRUE(sol.converged()) << sol.message;
  EXPECT_GT(sol.contacts[0].magnitude, 0.0);
  EXPECT_GT(sol.contacts[0].min_gap, -1e-6);
  EXPECT_LT(std::hypot(sol.tip().position.x(), sol.tip().position.y()), 2.5e-3 - r + 1e-6);
  const Vec3 F = sol.base_force + lc.tip_force + sol.contacts[0].force;
  EXPECT_LT(F.norm(), 1e-9 * lc.tip_force.norm());
}

TEST(ContactStatus, ABasePastTheWallIsAClearError) {
  const Robot robot = cantilever(0.1, 1e-3, 0.5e-3);
  const PlaneConstraint wall("wall", Vec3(-1e-3, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0));  // free side x < -1 mm
  const ContactSet contacts(robot, {&wall});
  WarmStart warm;
  const Solution sol = ForwardSolver(robot).solve(LoadCase{}, warm, &contacts);
  EXPECT_EQ(sol.status, SolveStatus::InvalidInput);
  EXPECT_NE(sol.message.find("wall"), std::string::npos);
  EXPECT_TRUE(sol.nodes.empty());
}

// A wall that acts only from s0 on, whose free side lies farther from the base than s0: no shape brings
// its region out of it (the rod's points at s >= s0 are within s of the base, and the plane's distance is
// 1-Lipschitz). The solve refuses the start at once; it searched for 28 s before (fuzz audit F12). A wall
// as deep but within reach of its region is solved as before.
TEST(ContactStatus, ARegionThatCannotReachTheFreeSideIsAClearError) {
  const Robot robot = cantilever(0.1, 1e-3, 0.5e-3);
  const PlaneConstraint far("wall", Vec3(-0.05, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0), ArcLengthRegion{0.03, 0.1});
  const ContactSet contacts(robot, {&far});
  WarmStart warm;
  const Solution sol = ForwardSolver(robot).solve(LoadCase{}, warm, &contacts);
  EXPECT_EQ(sol.status, SolveStatus::InvalidInput);
  EXPECT_NE(sol.message.find("wall 'wall' lies farther from the robot base than its first candidate node"),
            std::string::npos)
      << sol.message;
  // Within reach (the free side 20 mm from the base, the region from 30 mm on) the start is not refused:
  // the solve takes it up (whether it then finds the equilibrium is not this test's business).
  const PlaneConstraint near("wall", Vec3(-0.02, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0), ArcLengthRegion{0.03, 0.1});
  const ContactSet reachable(robot, {&near});
  WarmStart again;
  EXPECT_NE(ForwardSolver(robot).solve(LoadCase{}, again, &reachable).status, SolveStatus::InvalidInput);
}

#include "contactrod/geometry/sphere_constraint.hpp"

TEST(ContactSphere, RobotInsideASphericalLumen) {
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Robot robot = cantilever(L, EI, r);
  const SphereConstraint sac("sac", Vec3(0.0, 0.0, 0.05), 0.052, RobotSide::Inside);
  NavigationSolver nav(robot, {}, {&sac});
  LoadCase lc;
  lc.tip_force = Vec3(0.0, 0.12, 0.0);  // the free tip would swing past the lumen wall
  const Solution sol = nav.step(lc);
  ASSERT_TRUE(sol.converged()) << sol.message;
  EXPECT_GT(sol.contacts[0].magnitude, 0.0);
  EXPECT_GT(sol.contacts[0].min_gap, -1e-6);
  EXPECT_LT((sol.tip().position - Vec3(0.0, 0.0, 0.05)).norm(), 0.052 - r + 1e-6);
  const Vec3 F = sol.base_force + lc.tip_force + sol.contacts[0].force;
  EXPECT_LT(F.norm(), 1e-9 * lc.tip_force.norm());
}

TEST(ContactRefinement, WallForceConvergesAsCandidateNodesGetDenser) {
  const double L = 0.1, EI = 1e-3, r = 0.5e-3;
  const Robot robot = cantilever(L, EI, r);
  const PlaneConstraint wall("wall", Vec3(3e-3 + r, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0), ArcLengthRegion{0.03, L});
  LoadCase lc;
  lc.tip_force = Vec3(0.05, 0.0, 0.0);
  std::vector<double> force;
  for (double h : {0.01, 0.005, 0.0025, 0.00125}) {
    const ContactSet contacts(robot, {&wall}, h);
    WarmStart warm;
    const Solution sol = ForwardSolver(robot).solve(lc, warm, &contacts);
    ASSERT_TRUE(sol.converged()) << sol.message;
    force.push_back(sol.contacts[0].magnitude);
  }
  // Differences between successive refinements shrink, and the finest two agree to 1e-3.
  for (std::size_t k = 2; k < force.size(); ++k)
    EXPECT_LE(std::abs(force[k] - force[k - 1]), std::abs(force[k - 1] - force[k - 2]) + 1e-12);
  EXPECT_LT(std::abs(force[3] - force[2]) / force[3], 1e-3);
}

#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"

namespace {

/// The reference robot pushed (base at z = -6 mm) and pulled (2.5 N, then 3.8 N) against a corner and a
/// roof through z = 14.2 mm with the given normal: the last step's solution, which must converge. Checks
/// exact complementarity at both walls and the global force balance with the cable (which pulls the base
/// along z with T) and both walls.
Solution cornerAndRoof(const Vec3& roof_normal) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  const PointConstraint corner("corner", Vec3(1.3e-3, 0.0, 9.8e-3), ArcLengthRegion{0.013, robot.length()});
  const PlaneConstraint roof("roof", Vec3(0.0, 0.0, 14.2e-3), roof_normal, ArcLengthRegion{0.015, robot.length()});
  NavigationSolver nav(robot, {}, {&corner, &roof});
  Solution sol;
  LoadCase lc;
  lc.base_position = Vec3(0.0, 0.0, -6e-3);
  for (double T : {2.5, 3.8}) {
    lc.tensions = {T};
    sol = nav.step(lc);
    EXPECT_TRUE(sol.converged()) << T << ": " << sol.message;
  }
  const double tension = lc.tensions[0];
  EXPECT_EQ(sol.contacts.size(), 2u);
  if (sol.contacts.size() != 2u) return sol;
  for (const WallContact& c : sol.contacts) EXPECT_GT(c.min_gap, -1e-6) << c.id;
  const Vec3 F = sol.base_force - tension * Vec3::UnitZ() + sol.contacts[0].force + sol.contacts[1].force;
  EXPECT_LT(F.norm(), 1e-9 * tension);
  return sol;
}

}  // namespace

TEST(ContactVsnc, CornerAndRoofActTogetherOnTheNotchedRobot) {
  // The reference robot bends around a sharp corner while its distal part presses on a flat roof: two
  // interacting walls, forces of the paper's order (0.1-0.3 N), exact complementarity at both.
  const Solution sol = cornerAndRoof(Vec3(0.0, 0.0, -1.0));
  ASSERT_TRUE(sol.converged() && sol.contacts.size() == 2u);
  for (const WallContact& c : sol.contacts) {
    EXPECT_GT(c.magnitude, 0.03) << c.id;
    EXPECT_LT(c.magnitude, 0.5) << c.id;
  }
}

TEST(ContactVsnc, ARoofTiltedOutOfTheBendingPlaneTurnsTheShapeOutOfIt) {
  // The same with the roof turned by 0.3 rad about the x axis: its line in the bending plane (y = 0)
  // stays, its normal leaves the plane, and the shape with it. The contact solve's value passes start
  // planar (one local slot per cable piece, shooting_pass.hpp) and must notice the pieces leaving the
  // plane and go on with the general pass: the solve converges out of the plane, with exact
  // complementarity and the balance.
  const Solution sol = cornerAndRoof(quatToRotation(quatFromAxisAngle(Vec3::UnitX(), 0.3)) * Vec3(0.0, 0.0, -1.0));
  ASSERT_TRUE(sol.converged() && sol.contacts.size() == 2u);
  EXPECT_GT(sol.contacts[1].magnitude, 0.03);
  EXPECT_GT(std::abs(sol.tip().position.y()), 1e-5);
}

namespace contactrod {
namespace {

// When the candidate nodes change between steps (automatic regions), the contact forces move to the
// nearest new node of their wall. Restarting them from zero made the solve start from the contact-free
// shape, which had swung past the corner of case 1 (a point's distance has no sign), and end on another
// equilibrium (a 177 degree curl instead of 136 degrees at 4.2 N).
TEST(ContactNavigation, AutomaticRegionsFollowTheSameEquilibriumAsGivenRegions) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/case1_point_plane.yaml");
  const Robot robot = Robot::build(scene.robot);
  auto run = [&](bool with_regions) {
    std::vector<ConstraintDescription> env = scene.environment;
    if (!with_regions)
      for (ConstraintDescription& d : env) d.region.reset();
    const auto walls = makeConstraints(env);
    std::vector<const WallConstraint*> list;
    for (const auto& w : walls) list.push_back(w.get());
    ContactOptions options;
    options.spacing = scene.solver.contact_spacing;
    NavigationSolver nav(robot, {}, list, options);
    std::vector<Solution> out;
    for (const LoadCase& lc : loadCases(scene)) out.push_back(nav.step(lc));
    return out;
  };
  const std::vector<Solution> given = run(true), automatic = run(false);
  const std::vector<LoadCase> cases = loadCases(scene);
  ASSERT_EQ(given.size(), automatic.size());
  for (std::size_t i = 0; i < given.size(); ++i) {
    ASSERT_TRUE(given[i].converged() && automatic[i].converged()) << "step " << i;
    // The same equilibrium up to where the candidate nodes sit (0.08 mm apart in both runs).
    EXPECT_NEAR(tipBendAngle(automatic[i], cases[i]), tipBendAngle(given[i], cases[i]), 1.0 * M_PI / 180.0)
        << "step " << i;
    for (std::size_t w = 0; w < given[i].contacts.size(); ++w)
      EXPECT_NEAR(automatic[i].contacts[w].magnitude, given[i].contacts[w].magnitude,
                  0.05 * given[i].contacts[w].magnitude + 2e-3)
          << "step " << i << " wall " << given[i].contacts[w].id;
  }
}

}  // namespace
}  // namespace contactrod
