// Contact-aware forward solves (MODEL.md §6) against beam theory and the global balance.
#include <gtest/gtest.h>

#include <cmath>

#include "contactrod/geometry/plane_constraint.hpp"
#include "contactrod/geometry/point_constraint.hpp"
#include "contactrod/solver/forward_solver.hpp"

using namespace contactrod;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// An inextensible cantilever along +z of length L and bending stiffness EI, outer radius r.
Robot cantilever(double L, double EI, double r) {
  RobotDescription d;
  SectionDescription s;
  s.kind = SectionDescription::Kind::Generic;
  s.length = L;
  s.EI_x = s.EI_y = EI;
  s.GJ = EI / 1.3;
  s.EA = s.GA = kInf;
  s.generic_outer_radius = r;
  d.sections = {s};
  return Robot::build(d);
}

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
