// Analytic wall constraints (geometry/): signed distances, their gradients, nearest points, validation, factory.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "contactrod/geometry/constraints.hpp"

using namespace contactrod;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

constexpr double kFdStep = 1e-6;
constexpr double kFdTolerance = 1e-6;

/// Central finite-difference gradient of the signed distance.
Vector3d finiteDifferenceGradient(const WallConstraint& wall, const Vector3d& p, double h = kFdStep) {
  Vector3d g;
  for (int i = 0; i < 3; ++i) {
    Vector3d plus = p, minus = p;
    plus[i] += h;
    minus[i] -= h;
    g[i] = (wall.distance(plus) - wall.distance(minus)) / (2.0 * h);
  }
  return g;
}

/// query().normal equals the finite-difference gradient of query().distance (relative tolerance).
void expectNormalIsGradient(const WallConstraint& wall, const Vector3d& p) {
  const Vector3d n = wall.query(p).normal;
  const Vector3d fd = finiteDifferenceGradient(wall, p);
  EXPECT_LE((n - fd).norm(), kFdTolerance * std::max(1.0, n.norm()))
      << wall.id() << " at p = " << p.transpose() << ": normal " << n.transpose() << ", FD " << fd.transpose();
}

Vector3d randomPoint(std::mt19937& rng, double half_width, const Vector3d& centre = Vector3d::Zero()) {
  std::uniform_real_distribution<double> u(-half_width, half_width);
  return centre + Vector3d(u(rng), u(rng), u(rng));
}

/// Runs `f`, expects std::invalid_argument whose message contains every one of `parts`.
void expectInvalid(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one mentioning '" << parts.front() << "'";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    for (const auto& part : parts) EXPECT_NE(message.find(part), std::string::npos) << "message: " << message;
  }
}

bool allFinite(const SurfaceQuery& q) {
  return std::isfinite(q.distance) && q.normal.allFinite() && q.closest.allFinite();
}

// Elliptic cylinder used by several quadric tests: semi-axes 3 (x) and 2 (y), axis z through the origin.
QuadricConstraint ellipse32(QuadricDistance mode) {
  return QuadricConstraint::ellipticCylinder("ellipse", Vector3d::Zero(), Vector3d::UnitZ(), 3.0, 2.0,
                                             Vector3d::UnitX(), mode);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// Common interface
// ---------------------------------------------------------------------------------------------------------------

TEST(WallConstraint, RegionSelectsArcLengths) {
  const PointConstraint everywhere("a", Vector3d::Zero());
  EXPECT_FALSE(everywhere.region().has_value());
  EXPECT_TRUE(everywhere.actsOn(-1.0));
  EXPECT_TRUE(everywhere.actsOn(1e3));
  const PointConstraint local("b", Vector3d::Zero(), ArcLengthRegion{0.01, 0.02});
  ASSERT_TRUE(local.region().has_value());
  EXPECT_EQ(local.region()->first, 0.01);
  EXPECT_EQ(local.region()->second, 0.02);
  EXPECT_TRUE(local.actsOn(0.01));
  EXPECT_TRUE(local.actsOn(0.015));
  EXPECT_TRUE(local.actsOn(0.02));
  EXPECT_FALSE(local.actsOn(0.0099));
  EXPECT_FALSE(local.actsOn(0.0201));
}

TEST(WallConstraint, RejectsBadRegionsNamingTheId) {
  expectInvalid([] { PlaneConstraint("floor", Vector3d::Zero(), Vector3d::UnitZ(), ArcLengthRegion{0.2, 0.1}); },
                {"'floor'", "region"});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  expectInvalid([&] { PlaneConstraint("floor", Vector3d::Zero(), Vector3d::UnitZ(), ArcLengthRegion{nan, 0.1}); },
                {"'floor'", "region.s_min"});
  expectInvalid([] {
    PlaneConstraint("floor", Vector3d::Zero(), Vector3d::UnitZ(),
                    ArcLengthRegion{0.0, std::numeric_limits<double>::infinity()});
  },
                {"'floor'", "region.s_max"});
}

TEST(WallConstraint, RobotSideNames) {
  EXPECT_STREQ(toString(RobotSide::Inside), "inside");
  EXPECT_STREQ(toString(RobotSide::Outside), "outside");
}

TEST(WallConstraint, GapIsDistanceMinusRodRadiusAndCloneCopies) {
  const SphereConstraint sac("sac", Vector3d(0.0, 0.0, 0.01), 4e-3, RobotSide::Inside);
  const Vector3d p(1e-3, 0.0, 0.01);
  EXPECT_NEAR(sac.gap(p, 0.9e-3), 3e-3 - 0.9e-3, 1e-18);
  const std::unique_ptr<WallConstraint> copy = sac.clone();
  EXPECT_EQ(copy->id(), "sac");
  EXPECT_EQ(copy->kind(), "sphere");
  EXPECT_EQ(copy->distance(p), sac.distance(p));
  EXPECT_TRUE(copy->isExactDistance());
}

// ---------------------------------------------------------------------------------------------------------------
// Point
// ---------------------------------------------------------------------------------------------------------------

TEST(PointConstraint, HandComputedDistanceNormalAndClosest) {
  const PointConstraint corner("carina", Vector3d(1.0, 2.0, 3.0));
  EXPECT_EQ(corner.kind(), "point");
  const SurfaceQuery q = corner.query(Vector3d(4.0, 6.0, 3.0));  // 3-4-5 triangle
  EXPECT_NEAR(q.distance, 5.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(0.6, 0.8, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_EQ(q.closest, Vector3d(1.0, 2.0, 3.0));
  const SurfaceQuery below = corner.query(Vector3d(1.0, 2.0, 1.0));
  EXPECT_NEAR(below.distance, 2.0, 1e-15);
  EXPECT_NEAR((below.normal - Vector3d(0.0, 0.0, -1.0)).norm(), 0.0, 1e-15);
}

TEST(PointConstraint, AtTheCornerGivesZeroDistanceAndAUnitNormal) {
  const PointConstraint corner("c", Vector3d(0.1, -0.2, 0.3));
  const SurfaceQuery q = corner.query(Vector3d(0.1, -0.2, 0.3));
  ASSERT_TRUE(allFinite(q));
  EXPECT_EQ(q.distance, 0.0);
  EXPECT_NEAR(q.normal.norm(), 1.0, 1e-15);
}

TEST(PointConstraint, NormalIsTheUnitGradientEverywhere) {
  const PointConstraint corner("c", Vector3d(0.3, -0.1, 0.2));
  std::mt19937 rng(11);
  for (int k = 0; k < 200; ++k) {
    const Vector3d p = randomPoint(rng, 2.0);
    if ((p - corner.corner()).norm() < 0.05) continue;
    const SurfaceQuery q = corner.query(p);
    EXPECT_NEAR(q.normal.norm(), 1.0, 1e-14);
    EXPECT_GE(q.distance, 0.0);
    expectNormalIsGradient(corner, p);
    EXPECT_NEAR((p - q.distance * q.normal - q.closest).norm(), 0.0, 1e-14);
  }
}

TEST(PointConstraint, RejectsNonFinitePosition) {
  expectInvalid([] { PointConstraint("ostium", Vector3d(0.0, std::nan(""), 0.0)); }, {"'ostium'", "position"});
}

namespace {

/// The signed distance to the solid cone (apex x, unit axis a, half-angle alpha) found without the meridian
/// reduction of point_constraint.cpp: for every generator g(phi) = cos alpha a + sin alpha (cos phi b1 +
/// sin phi b2) the nearest point is x + max(0, g.(p - x)) g; the nearest generator is found by a scan over phi
/// refined by zooming around the best one, and the sign by the angle test.
double bruteForceConeDistance(const Vector3d& x, const Vector3d& a, double alpha, const Vector3d& p) {
  const Vector3d b1 = a.unitOrthogonal(), b2 = a.cross(b1), r = p - x;
  auto along = [&](double phi) {
    const Vector3d g = std::cos(alpha) * a + std::sin(alpha) * (std::cos(phi) * b1 + std::sin(phi) * b2);
    return (r - std::max(0.0, g.dot(r)) * g).norm();
  };
  double best = std::numeric_limits<double>::infinity(), best_phi = 0.0, span = 2.0 * M_PI;
  for (int j = 0; j < 3600; ++j) {
    const double phi = span * j / 3600.0, d = along(phi);
    if (d < best) best = d, best_phi = phi;
  }
  span = 4.0 * M_PI / 3600.0;
  for (int zoom = 0; zoom < 30; ++zoom, span *= 0.2) {
    const double centre = best_phi;
    for (int j = 0; j <= 60; ++j) {
      const double phi = centre + span * (j / 60.0 - 0.5), d = along(phi);
      if (d < best) best = d, best_phi = phi;
    }
  }
  const double angle = std::acos(std::clamp(a.dot(r.normalized()), -1.0, 1.0));
  return angle < alpha ? -best : best;
}

}  // namespace

TEST(PointConstraint, SolidConeHandComputedValues) {
  // Apex at the origin, solid below it (axis -z), half-angle 45 degrees.
  const PointConstraint tip("septum", Vector3d::Zero(), {}, CornerSolid{Vector3d(0.0, 0.0, -3.0), M_PI / 4});
  ASSERT_TRUE(tip.solid().has_value());
  EXPECT_NEAR((tip.solid()->axis - Vector3d(0.0, 0.0, -1.0)).norm(), 0.0, 1e-15);  // normalised
  const double h = std::sqrt(0.5);
  // Above the apex: the apex is nearest, as for a bare point.
  SurfaceQuery q = tip.query(Vector3d(0.0, 0.0, 1.0));
  EXPECT_NEAR(q.distance, 1.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d::UnitZ()).norm(), 0.0, 1e-15);
  EXPECT_EQ(q.closest, Vector3d::Zero());
  // Level with the apex, beside it: the generator is nearest, at 2 cos 45.
  q = tip.query(Vector3d(2.0, 0.0, 0.0));
  EXPECT_NEAR(q.distance, 2.0 * h, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(h, 0.0, h)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((q.closest - Vector3d(1.0, 0.0, -1.0)).norm(), 0.0, 1e-15);
  // On the surface, and inside on the axis (depth 1: sin 45 from the surface).
  EXPECT_NEAR(tip.distance(Vector3d(0.0, 1.0, -1.0)), 0.0, 1e-15);
  q = tip.query(Vector3d(0.0, 0.0, -1.0));
  EXPECT_NEAR(q.distance, -h, 1e-15);
  EXPECT_NEAR(q.normal.norm(), 1.0, 1e-15);
  EXPECT_NEAR(q.normal.z(), h, 1e-15);
  // A bare point at the same place would see the inside point 1 away on the free side.
  EXPECT_NEAR(PointConstraint("bare", Vector3d::Zero()).distance(Vector3d(0.0, 0.0, -1.0)), 1.0, 1e-15);
}

TEST(PointConstraint, SolidConeMatchesABruteForceDistanceWithItsGradient) {
  const Vector3d apex(0.3, -0.1, 0.2), axis = Vector3d(0.2, -0.3, -1.0).normalized();
  const double alpha = 0.35;
  const PointConstraint tip("septum", apex, {}, CornerSolid{axis, alpha});
  std::mt19937 rng(5);
  int inside = 0, beside = 0, above = 0;
  for (int k = 0; k < 200; ++k) {
    const Vector3d p = randomPoint(rng, 2.0, apex);
    const Vector3d r = p - apex;
    const double t = axis.dot(r), rho = (r - t * axis).norm();
    if (r.norm() < 0.05 || rho < 1e-3) continue;  // the apex and the axis: d is not differentiable there
    const SurfaceQuery q = tip.query(p);
    EXPECT_NEAR(q.distance, bruteForceConeDistance(apex, axis, alpha, p), 1e-9) << "p = " << p.transpose();
    EXPECT_NEAR(q.normal.norm(), 1.0, 1e-14);
    expectNormalIsGradient(tip, p);
    EXPECT_NEAR((p - q.distance * q.normal - q.closest).norm(), 0.0, 1e-14);
    EXPECT_NEAR(tip.distance(q.closest), 0.0, 1e-14);  // the nearest point lies on the surface
    (q.distance < 0.0 ? inside : (q.closest == apex ? above : beside))++;
  }
  EXPECT_GT(inside, 3);  // every branch was exercised
  EXPECT_GT(beside, 10);
  EXPECT_GT(above, 10);
}

TEST(PointConstraint, SolidConeDistanceIsContinuousWhereTheApexStopsBeingNearest) {
  // Across the boundary f.(t, rho) = 0 between the apex branch and the generator branch.
  const PointConstraint tip("septum", Vector3d::Zero(), {}, CornerSolid{-Vector3d::UnitZ(), 0.3});
  const double c = std::cos(0.3), s = std::sin(0.3);
  const Vector3d boundary(c, 0.0, s);  // t = -s, rho = c: f.(t, rho) = 0
  const Vector3d offset(s, 0.0, -c);   // along f: from the apex side into the generator side
  for (double eps : {1e-6, 1e-9}) {
    const SurfaceQuery a = tip.query(boundary - eps * offset), b = tip.query(boundary + eps * offset);
    EXPECT_EQ(a.closest, Vector3d::Zero());
    EXPECT_NE(b.closest, Vector3d::Zero());
    EXPECT_NEAR(a.distance, b.distance, 1e-12);
    EXPECT_NEAR((a.normal - b.normal).norm(), 0.0, 3.0 * eps);
  }
}

TEST(PointConstraint, RejectsABadSolid) {
  expectInvalid([] { PointConstraint("c", Vector3d::Zero(), {}, CornerSolid{Vector3d::Zero(), 0.2}); },
                {"'c'", "solid_axis"});
  for (double bad : {0.0, -0.1, M_PI / 2, 2.0, std::nan("")})
    expectInvalid([&] { PointConstraint("c", Vector3d::Zero(), {}, CornerSolid{Vector3d::UnitZ(), bad}); },
                  {"'c'", "solid_half_angle"});
}

// ---------------------------------------------------------------------------------------------------------------
// Plane
// ---------------------------------------------------------------------------------------------------------------

TEST(PlaneConstraint, HandComputedOnBothSides) {
  const PlaneConstraint floor("floor", Vector3d(0.0, 0.0, 1.0), Vector3d(0.0, 0.0, 2.0));  // normal normalised
  EXPECT_EQ(floor.kind(), "plane");
  EXPECT_EQ(floor.normal(), Vector3d::UnitZ());
  const SurfaceQuery above = floor.query(Vector3d(5.0, -3.0, 4.0));
  EXPECT_NEAR(above.distance, 3.0, 1e-15);
  EXPECT_EQ(above.normal, Vector3d::UnitZ());
  EXPECT_NEAR((above.closest - Vector3d(5.0, -3.0, 1.0)).norm(), 0.0, 1e-15);
  const SurfaceQuery past = floor.query(Vector3d(0.0, 7.0, -1.0));
  EXPECT_NEAR(past.distance, -2.0, 1e-15);
  EXPECT_NEAR((past.closest - Vector3d(0.0, 7.0, 1.0)).norm(), 0.0, 1e-15);

  const PlaneConstraint tilted("tilted", Vector3d(1.0, 0.0, 0.0), Vector3d(1.0, 1.0, 0.0));
  const SurfaceQuery t = tilted.query(Vector3d(2.0, 1.0, 9.0));  // m.(p - a) = (1 + 1)/sqrt 2
  EXPECT_NEAR(t.distance, std::sqrt(2.0), 1e-15);
  EXPECT_NEAR((t.normal - Vector3d(1.0, 1.0, 0.0) / std::sqrt(2.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((t.closest - Vector3d(1.0, 0.0, 9.0)).norm(), 0.0, 1e-15);
}

TEST(PlaneConstraint, GradientAndClosestPointOnTheSurface) {
  const PlaneConstraint wall("w", Vector3d(0.2, -0.4, 0.1), Vector3d(-1.0, 2.0, 0.5));
  std::mt19937 rng(12);
  for (int k = 0; k < 200; ++k) {
    const Vector3d p = randomPoint(rng, 3.0);
    const SurfaceQuery q = wall.query(p);
    EXPECT_NEAR(q.normal.norm(), 1.0, 1e-15);
    expectNormalIsGradient(wall, p);
    EXPECT_NEAR(wall.distance(q.closest), 0.0, 1e-12);
    EXPECT_NEAR((p - q.closest).norm(), std::abs(q.distance), 1e-12);
  }
}

TEST(PlaneConstraint, RejectsZeroOrNonFiniteNormal) {
  expectInvalid([] { PlaneConstraint("floor", Vector3d::Zero(), Vector3d::Zero()); }, {"'floor'", "'normal'"});
  expectInvalid([] { PlaneConstraint("floor", Vector3d::Zero(), Vector3d(1.0, std::nan(""), 0.0)); },
                {"'floor'", "'normal'"});
  expectInvalid([] { PlaneConstraint("floor", Vector3d(std::nan(""), 0.0, 0.0), Vector3d::UnitZ()); },
                {"'floor'", "'point'"});
}

TEST(PlaneConstraint, ANormalOfAnyFiniteLengthIsItsDirection) {
  // The squares of (-1e200, -1e200, 0) overflow: its norm was inf and the normal came out zero (the plane then
  // read as a wall the base lay past). Scaled first, any finite non-zero length gives the same wall.
  const PlaneConstraint unit("w", Vector3d(1.0, 0.0, 0.0), Vector3d(-1.0, -1.0, 0.0));
  for (double scale : {1e200, 1e-200}) {
    const PlaneConstraint scaled("w", Vector3d(1.0, 0.0, 0.0), scale * Vector3d(-1.0, -1.0, 0.0));
    const Vector3d p(0.3, -0.2, 5.0);
    EXPECT_NEAR(scaled.distance(p), unit.distance(p), 1e-15) << scale;
    EXPECT_NEAR((scaled.query(p).normal - unit.query(p).normal).norm(), 0.0, 1e-15) << scale;
  }
}

// ---------------------------------------------------------------------------------------------------------------
// Sphere
// ---------------------------------------------------------------------------------------------------------------

TEST(SphereConstraint, HandComputedInsideAndOutside) {
  const SphereConstraint sac("sac", Vector3d(1.0, 0.0, 0.0), 2.0, RobotSide::Inside);
  const SphereConstraint ball("ball", Vector3d(1.0, 0.0, 0.0), 2.0, RobotSide::Outside);
  EXPECT_EQ(sac.kind(), "sphere");
  // Inside the sphere, 0.5 from the centre.
  SurfaceQuery q = sac.query(Vector3d(1.5, 0.0, 0.0));
  EXPECT_NEAR(q.distance, 1.5, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(-1.0, 0.0, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((q.closest - Vector3d(3.0, 0.0, 0.0)).norm(), 0.0, 1e-15);
  q = ball.query(Vector3d(1.5, 0.0, 0.0));  // inside the obstacle: past the wall
  EXPECT_NEAR(q.distance, -1.5, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(1.0, 0.0, 0.0)).norm(), 0.0, 1e-15);
  // Outside the sphere at (1, 0, 3): 3 from the centre.
  q = sac.query(Vector3d(1.0, 0.0, 3.0));
  EXPECT_NEAR(q.distance, -1.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(0.0, 0.0, -1.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((q.closest - Vector3d(1.0, 0.0, 2.0)).norm(), 0.0, 1e-15);
  q = ball.query(Vector3d(1.0, 0.0, 3.0));
  EXPECT_NEAR(q.distance, 1.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(0.0, 0.0, 1.0)).norm(), 0.0, 1e-15);
  // A general point: |(2, 2, 1)| = 3.
  q = sac.query(Vector3d(3.0, 2.0, 1.0));
  EXPECT_NEAR(q.distance, -1.0, 1e-15);
  EXPECT_NEAR((q.normal + Vector3d(2.0, 2.0, 1.0) / 3.0).norm(), 0.0, 1e-15);
}

TEST(SphereConstraint, InsideIsMinusOutsideAndBothAreExact) {
  const Vector3d c(0.02, -0.01, 0.05);
  const double R = 3e-3;
  const SphereConstraint in("in", c, R, RobotSide::Inside), out("out", c, R, RobotSide::Outside);
  std::mt19937 rng(13);
  for (int k = 0; k < 200; ++k) {
    const Vector3d p = randomPoint(rng, 2.0 * R, c);  // SI scale here; the finite differences below at unit scale
    if ((p - c).norm() < 0.05 * R) continue;
    const SurfaceQuery qi = in.query(p), qo = out.query(p);
    EXPECT_NEAR(qi.distance, -qo.distance, 1e-18);
    EXPECT_NEAR((qi.normal + qo.normal).norm(), 0.0, 1e-15);
    EXPECT_NEAR((qi.closest - qo.closest).norm(), 0.0, 1e-18);
    EXPECT_NEAR(qi.normal.norm(), 1.0, 1e-14);
    EXPECT_NEAR(in.distance(qi.closest), 0.0, 1e-12);
    EXPECT_NEAR(out.distance(qo.closest), 0.0, 1e-12);
    EXPECT_NEAR((p - qi.distance * qi.normal - qi.closest).norm(), 0.0, 1e-15);
  }
  const SphereConstraint unit_in("u", Vector3d(0.3, 0.1, -0.2), 1.5, RobotSide::Inside);
  const SphereConstraint unit_out("v", Vector3d(0.3, 0.1, -0.2), 1.5, RobotSide::Outside);
  for (int k = 0; k < 200; ++k) {
    const Vector3d p = randomPoint(rng, 3.0);
    if ((p - unit_in.centre()).norm() < 0.1) continue;
    expectNormalIsGradient(unit_in, p);
    expectNormalIsGradient(unit_out, p);
  }
}

TEST(SphereConstraint, AtTheCentreNoNaN) {
  const SphereConstraint sac("sac", Vector3d(1.0, 2.0, 3.0), 0.5, RobotSide::Inside);
  const SurfaceQuery q = sac.query(Vector3d(1.0, 2.0, 3.0));
  ASSERT_TRUE(allFinite(q));
  EXPECT_EQ(q.distance, 0.5);
  EXPECT_NEAR(q.normal.norm(), 1.0, 1e-15);
  EXPECT_NEAR(sac.distance(q.closest), 0.0, 1e-15);
  const SphereConstraint ball("ball", Vector3d(1.0, 2.0, 3.0), 0.5, RobotSide::Outside);
  EXPECT_EQ(ball.query(Vector3d(1.0, 2.0, 3.0)).distance, -0.5);
}

TEST(SphereConstraint, RejectsBadRadiusAndCentre) {
  expectInvalid([] { SphereConstraint("sac", Vector3d::Zero(), -1e-3, RobotSide::Inside); }, {"'sac'", "'radius'"});
  expectInvalid([] { SphereConstraint("sac", Vector3d::Zero(), 0.0, RobotSide::Inside); }, {"'sac'", "'radius'"});
  expectInvalid([] { SphereConstraint("sac", Vector3d::Zero(), std::nan(""), RobotSide::Outside); },
                {"'sac'", "'radius'"});
  expectInvalid(
      [] { SphereConstraint("sac", Vector3d(0.0, 0.0, std::numeric_limits<double>::infinity()), 1.0,
                            RobotSide::Inside); },
      {"'sac'", "'centre'"});
}

// ---------------------------------------------------------------------------------------------------------------
// Cylinder
// ---------------------------------------------------------------------------------------------------------------

TEST(CylinderConstraint, HandComputedInsideAndOutside) {
  const CylinderConstraint vessel("vessel", Vector3d::Zero(), Vector3d(0.0, 0.0, 3.0), 2.0, RobotSide::Inside);
  const CylinderConstraint strut("strut", Vector3d::Zero(), Vector3d(0.0, 0.0, 3.0), 2.0, RobotSide::Outside);
  EXPECT_EQ(vessel.kind(), "cylinder");
  EXPECT_EQ(vessel.axisDirection(), Vector3d::UnitZ());
  SurfaceQuery q = vessel.query(Vector3d(1.0, 0.0, 5.0));
  EXPECT_NEAR(q.distance, 1.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(-1.0, 0.0, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((q.closest - Vector3d(2.0, 0.0, 5.0)).norm(), 0.0, 1e-15);
  q = strut.query(Vector3d(1.0, 0.0, 5.0));
  EXPECT_NEAR(q.distance, -1.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(1.0, 0.0, 0.0)).norm(), 0.0, 1e-15);
  q = vessel.query(Vector3d(0.0, 3.0, -7.0));  // past the wall
  EXPECT_NEAR(q.distance, -1.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(0.0, -1.0, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((q.closest - Vector3d(0.0, 2.0, -7.0)).norm(), 0.0, 1e-15);
  q = strut.query(Vector3d(0.0, 3.0, -7.0));
  EXPECT_NEAR(q.distance, 1.0, 1e-15);

  // Tilted axis through (1, 0, 0) along (1, 1, 0)/sqrt 2: p - a = (1, -1, 4) is normal to the axis, rho = sqrt 18.
  const CylinderConstraint tilted("tilted", Vector3d(1.0, 0.0, 0.0), Vector3d(1.0, 1.0, 0.0), 1.0,
                                  RobotSide::Inside);
  const Vector3d p(2.0, -1.0, 4.0);
  q = tilted.query(p);
  EXPECT_NEAR(q.distance, 1.0 - std::sqrt(18.0), 1e-14);
  EXPECT_NEAR((q.normal + Vector3d(1.0, -1.0, 4.0) / std::sqrt(18.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((q.closest - (Vector3d(1.0, 0.0, 0.0) + Vector3d(1.0, -1.0, 4.0) / std::sqrt(18.0))).norm(), 0.0,
              1e-15);
  // Moving along the axis changes nothing.
  const SurfaceQuery shifted = tilted.query(p + 5.0 * Vector3d(1.0, 1.0, 0.0));
  EXPECT_NEAR(shifted.distance, q.distance, 1e-14);
}

TEST(CylinderConstraint, InsideIsMinusOutsideExactAndDifferentiable) {
  const Vector3d a(0.3, -0.2, 0.1), e = Vector3d(1.0, 2.0, 2.0) / 3.0;
  const CylinderConstraint in("in", a, e, 1.2, RobotSide::Inside), out("out", a, e, 1.2, RobotSide::Outside);
  std::mt19937 rng(14);
  for (int k = 0; k < 300; ++k) {
    const Vector3d p = randomPoint(rng, 3.0);
    const Vector3d radial = (p - a) - (p - a).dot(e) * e;
    if (radial.norm() < 0.1) continue;
    const SurfaceQuery qi = in.query(p), qo = out.query(p);
    EXPECT_NEAR(qi.distance, -qo.distance, 1e-15);
    EXPECT_NEAR((qi.normal + qo.normal).norm(), 0.0, 1e-15);
    EXPECT_NEAR(qi.normal.norm(), 1.0, 1e-14);
    EXPECT_NEAR(qi.normal.dot(e), 0.0, 1e-14);  // radial
    EXPECT_NEAR(in.distance(qi.closest), 0.0, 1e-12);
    EXPECT_NEAR((qi.closest - qo.closest).norm(), 0.0, 1e-15);
    EXPECT_NEAR((p - qi.distance * qi.normal - qi.closest).norm(), 0.0, 1e-14);
    expectNormalIsGradient(in, p);
    expectNormalIsGradient(out, p);
  }
}

TEST(CylinderConstraint, OnTheAxisNoNaN) {
  const Vector3d a(0.01, 0.02, 0.03), e = Vector3d(0.0, 1.0, 1.0).normalized();
  const CylinderConstraint vessel("v", a, e, 2e-3, RobotSide::Inside);
  const SurfaceQuery q = vessel.query(a + 0.05 * e);
  ASSERT_TRUE(allFinite(q));
  EXPECT_NEAR(q.distance, 2e-3, 1e-16);
  EXPECT_NEAR(q.normal.norm(), 1.0, 1e-15);
  EXPECT_NEAR(q.normal.dot(e), 0.0, 1e-15);
  EXPECT_NEAR(vessel.distance(q.closest), 0.0, 1e-15);
}

TEST(CylinderConstraint, RejectsBadParameters) {
  expectInvalid([] { CylinderConstraint("ica", Vector3d::Zero(), Vector3d::Zero(), 1.0, RobotSide::Inside); },
                {"'ica'", "'axis_direction'"});
  expectInvalid([] { CylinderConstraint("ica", Vector3d::Zero(), Vector3d::UnitX(), -2.0, RobotSide::Inside); },
                {"'ica'", "'radius'"});
  expectInvalid(
      [] { CylinderConstraint("ica", Vector3d(std::nan(""), 0, 0), Vector3d::UnitX(), 1.0, RobotSide::Inside); },
      {"'ica'", "'axis_point'"});
}

// ---------------------------------------------------------------------------------------------------------------
// Quadric
// ---------------------------------------------------------------------------------------------------------------

TEST(QuadricConstraint, EllipticCylinderHandComputed) {
  const QuadricConstraint first = ellipse32(QuadricDistance::FirstOrder);
  const QuadricConstraint exact = ellipse32(QuadricDistance::Exact);
  EXPECT_EQ(first.kind(), "quadric");
  EXPECT_FALSE(first.isExactDistance());
  EXPECT_TRUE(exact.isExactDistance());
  EXPECT_EQ(first.freeSide(), -1);

  // p = (4, 0, 0), past the wall at the end of the major axis. Along the x axis the first-order estimate is
  // d(x) = -(x^2 - 9)/(2x) with d'(x) = -1/2 - 9/(2 x^2); the exact distance is 3 - x.
  SurfaceQuery q = first.query(Vector3d(4.0, 0.0, 0.0));
  EXPECT_NEAR(q.distance, -7.0 / 8.0, 1e-15);
  EXPECT_NEAR((q.normal - Vector3d(-0.5 - 9.0 / 32.0, 0.0, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((q.closest - Vector3d(3.0, 0.0, 0.0)).norm(), 0.0, 1e-14);
  q = exact.query(Vector3d(4.0, 0.0, 0.0));
  EXPECT_NEAR(q.distance, -1.0, 1e-14);
  EXPECT_NEAR((q.normal - Vector3d(-1.0, 0.0, 0.0)).norm(), 0.0, 1e-14);

  // p = (0, 1, 0): 1 from the end of the minor axis; first order gives F/|grad F| = (3/4)/(1/2) = 1.5.
  EXPECT_NEAR(first.distance(Vector3d(0.0, 1.0, 0.0)), 1.5, 1e-15);
  q = exact.query(Vector3d(0.0, 1.0, 0.0));
  EXPECT_NEAR(q.distance, 1.0, 1e-14);
  EXPECT_NEAR((q.closest - Vector3d(0.0, 2.0, 0.0)).norm(), 0.0, 1e-14);

  // p = (1, 0, 5) lies on the medial segment |x| <= (a^2 - b^2)/a = 5/3: two nearest points
  // x = a^2 p_x/(a^2 - b^2) = 9/5, y = +-b sqrt(1 - x^2/a^2) = +-8/5, distance sqrt(3.2). First order: 4.
  EXPECT_NEAR(first.distance(Vector3d(1.0, 0.0, 5.0)), 4.0, 1e-15);
  q = exact.query(Vector3d(1.0, 0.0, 5.0));
  EXPECT_NEAR(q.distance, std::sqrt(3.2), 1e-14);
  EXPECT_NEAR(q.closest.x(), 1.8, 1e-14);
  EXPECT_NEAR(std::abs(q.closest.y()), 1.6, 1e-14);
  EXPECT_NEAR(q.closest.z(), 5.0, 1e-14);
  EXPECT_NEAR(q.normal.norm(), 1.0, 1e-14);

  // On the major axis beyond the medial segment the nearest point is the vertex: (2.5, 0, 1) -> (3, 0, 1).
  q = exact.query(Vector3d(2.5, 0.0, 1.0));
  EXPECT_NEAR(q.distance, 0.5, 1e-14);
  EXPECT_NEAR((q.closest - Vector3d(3.0, 0.0, 1.0)).norm(), 0.0, 1e-14);
  EXPECT_NEAR((q.normal - Vector3d(-1.0, 0.0, 0.0)).norm(), 0.0, 1e-14);
  q = exact.query(Vector3d(-2.0, 0.0, 0.0));
  EXPECT_NEAR(q.distance, 1.0, 1e-14);
  EXPECT_NEAR((q.closest - Vector3d(-3.0, 0.0, 0.0)).norm(), 0.0, 1e-14);
  // The end of the medial segment (the centre of curvature of the vertex, x = 5/3) is where the two cases meet.
  EXPECT_NEAR(exact.distance(Vector3d(5.0 / 3.0, 0.0, 0.0)), 4.0 / 3.0, 1e-7);

  // On the axis grad F = 0: the first-order estimate is unbounded (+inf on the free side, zero normal);
  // the exact distance is the minor semi-axis.
  q = first.query(Vector3d(0.0, 0.0, -2.0));
  EXPECT_EQ(q.distance, std::numeric_limits<double>::infinity());
  EXPECT_EQ(q.normal, Vector3d::Zero());
  EXPECT_NEAR(std::abs(q.closest.y()), 2.0, 1e-14);
  q = exact.query(Vector3d(0.0, 0.0, -2.0));
  ASSERT_TRUE(allFinite(q));
  EXPECT_NEAR(q.distance, 2.0, 1e-14);
  EXPECT_NEAR((q.closest - Vector3d(0.0, q.closest.y(), -2.0)).norm(), 0.0, 1e-14);
}

TEST(QuadricConstraint, FirstOrderNormalIsTheExactGradientOfTheEstimate) {
  std::mt19937 rng(21);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vector3d(1.0, -2.0, 0.5).normalized()).toRotationMatrix();
  std::vector<QuadricConstraint> walls;
  // Rotated, shifted ellipsoid (semi-axes 1.5, 1, 0.8), robot inside.
  const Matrix3d Ae = R * Vector3d(1.0 / 2.25, 1.0, 1.0 / 0.64).asDiagonal() * R.transpose();
  walls.emplace_back("ellipsoid", Vector3d(0.2, -0.1, 0.3), Ae, Vector3d::Zero(), -1.0, -1);
  // Hyperboloid of one sheet x^2 + y^2 - z^2 = 1 (a flaring vessel), robot inside.
  walls.emplace_back("hyperboloid", Vector3d(1.0, 1.0, -1.0).asDiagonal(), Vector3d::Zero(), -1.0, -1);
  // Paraboloid z = x^2 + 0.5 y^2 (a vessel end cap), robot above.
  walls.emplace_back("paraboloid", Vector3d(1.0, 0.5, 0.0).asDiagonal(), Vector3d(0.0, 0.0, -1.0), 0.0, -1);
  // Cone x^2 + y^2 = (0.5 z)^2 about (0, 0, -3) (a tapering vessel), robot inside.
  walls.emplace_back("cone", Vector3d(0.0, 0.0, -3.0), Vector3d(1.0, 1.0, -0.25).asDiagonal(), Vector3d::Zero(),
                     0.0, -1);
  // A general indefinite quadric from a random (non-symmetric) matrix.
  Matrix3d Ar;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 9; ++i) Ar(i / 3, i % 3) = u(rng);
  walls.emplace_back("general", Ar, Vector3d(0.3, -0.2, 0.5), -0.4, 1);
  walls.push_back(QuadricConstraint::ellipticCylinder("elliptic", Vector3d(0.1, 0.2, 0.3), Vector3d(1.0, 1.0, 1.0),
                                                      1.4, 0.9, Vector3d::UnitX()));
  for (const QuadricConstraint& wall : walls) {
    int checked = 0;
    for (int k = 0; k < 2000 && checked < 150; ++k) {
      const Vector3d p = randomPoint(rng, 2.0);
      if (wall.implicitGradient(p).norm() < 0.5) continue;  // the estimate blows up where grad F -> 0
      expectNormalIsGradient(wall, p);
      ++checked;
    }
    EXPECT_EQ(checked, 150) << wall.id();
  }
}

TEST(QuadricConstraint, ExactNormalIsTheGradientAtRandomPoints) {
  // Away from the medial set (a set of measure zero) the exact distance is differentiable with gradient = normal.
  std::vector<QuadricConstraint> walls;
  walls.emplace_back("ellipsoid", Vector3d(1.0 / 2.25, 1.0, 1.0 / 0.64).asDiagonal(), Vector3d::Zero(), -1.0, -1,
                     QuadricDistance::Exact);
  walls.emplace_back("two_sheets", Vector3d(1.0, -1.0, -1.0).asDiagonal(), Vector3d::Zero(), -1.0, 1,
                     QuadricDistance::Exact);
  walls.emplace_back("saddle", Vector3d(1.0, -1.0, 0.0).asDiagonal(), Vector3d(0.0, 0.0, -1.0), 0.0, -1,
                     QuadricDistance::Exact);
  walls.emplace_back("cone", Vector3d(1.0, 1.0, -0.25).asDiagonal(), Vector3d::Zero(), 0.0, -1,
                     QuadricDistance::Exact);
  std::mt19937 rng(25);
  for (const QuadricConstraint& wall : walls) {
    for (int k = 0; k < 300; ++k) {
      const Vector3d p = randomPoint(rng, 2.0);
      const SurfaceQuery q = wall.query(p);
      EXPECT_NEAR(q.normal.norm(), 1.0, 1e-13);
      EXPECT_EQ(wall.distance(p), q.distance);
      expectNormalIsGradient(wall, p);
    }
  }
}

TEST(QuadricConstraint, FirstOrderDistanceShortcutMatchesTheQuery) {
  const QuadricConstraint wall = ellipse32(QuadricDistance::FirstOrder);
  std::mt19937 rng(26);
  for (int k = 0; k < 100; ++k) {
    const Vector3d p = randomPoint(rng, 4.0);
    EXPECT_DOUBLE_EQ(wall.distance(p), wall.query(p).distance);
    EXPECT_DOUBLE_EQ(wall.gap(p, 0.5), wall.query(p).distance - 0.5);
  }
}

TEST(QuadricConstraint, EqualSemiAxesAgreeWithTheCylinderOnTheSurfaceAndFollowTheClosedFormOffIt) {
  // SI scale: a 2 mm vessel lumen with a tilted axis.
  const double R = 2e-3;
  const Vector3d a(0.05, -0.02, 0.1), e = Vector3d(1.0, 2.0, 2.0) / 3.0;
  const Vector3d u = e.unitOrthogonal(), v = e.cross(u);
  const CylinderConstraint cylinder("cyl", a, e, R, RobotSide::Inside);
  const QuadricConstraint first = QuadricConstraint::ellipticCylinder("q1", a, e, R, R, u);
  const QuadricConstraint exact =
      QuadricConstraint::ellipticCylinder("q2", a, e, R, R, u, QuadricDistance::Exact);
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI), along(-0.05, 0.05), fraction(0.02, 2.0);
  for (int k = 0; k < 200; ++k) {
    const double theta = angle(rng), t = along(rng);
    const Vector3d radial = std::cos(theta) * u + std::sin(theta) * v;
    // On the surface: both distances vanish and the normals coincide (|grad d| = 1 there).
    const Vector3d s = a + t * e + R * radial;
    const SurfaceQuery qc = cylinder.query(s), q1 = first.query(s), q2 = exact.query(s);
    EXPECT_NEAR(q1.distance, 0.0, 1e-15);
    EXPECT_NEAR(q2.distance, 0.0, 1e-15);
    EXPECT_NEAR((q1.normal - qc.normal).norm(), 0.0, 1e-9);
    EXPECT_NEAR((q2.normal - qc.normal).norm(), 0.0, 1e-9);
    EXPECT_NEAR((q1.closest - s).norm(), 0.0, 1e-15);

    // On a line through the axis, at radius rho: F = rho^2/R^2 - 1, |grad F| = 2 rho/R^2, so the estimate is
    // (R^2 - rho^2)/(2 rho) = d_exact (1 + d_exact/(2 rho)) - NOT exact off the surface; its gradient is
    // -(R^2 + rho^2)/(2 rho^2) along the radial direction. The exact mode reproduces the cylinder.
    const double rho = fraction(rng) * R;
    const Vector3d p = a + t * e + rho * radial;
    const SurfaceQuery pc = cylinder.query(p), p1 = first.query(p), p2 = exact.query(p);
    EXPECT_NEAR(pc.distance, R - rho, 1e-15);
    EXPECT_NEAR(p1.distance, (R * R - rho * rho) / (2.0 * rho), 1e-12 * R * R / rho);
    EXPECT_NEAR(p1.distance - pc.distance, pc.distance * pc.distance / (2.0 * rho), 1e-12 * R * R / rho);
    EXPECT_NEAR((p1.normal + (R * R + rho * rho) / (2.0 * rho * rho) * radial).norm(), 0.0,
                1e-12 * R * R / (rho * rho));
    EXPECT_NEAR(p2.distance, pc.distance, 1e-15);
    EXPECT_NEAR((p2.normal - pc.normal).norm(), 0.0, 1e-12);
    EXPECT_NEAR((p1.closest - pc.closest).norm(), 0.0, 1e-15);
    EXPECT_NEAR((p2.closest - pc.closest).norm(), 0.0, 1e-15);
  }
  // Half way to the axis the estimate is 1.5 times the true distance.
  const Vector3d half = a + 0.5 * R * u;
  EXPECT_NEAR(first.distance(half), 0.75 * R, 1e-15);
  EXPECT_NEAR(cylinder.distance(half), 0.5 * R, 1e-15);
  // On the axis: exact mode gives R, like the cylinder.
  const SurfaceQuery on_axis = exact.query(a + 0.01 * e);
  ASSERT_TRUE(allFinite(on_axis));
  EXPECT_NEAR(on_axis.distance, R, 1e-15);
  EXPECT_NEAR(cylinder.distance(on_axis.closest), 0.0, 1e-15);
}

TEST(QuadricConstraint, LinearQuadricReproducesThePlaneEverywhere) {
  const Vector3d point(0.2, 0.4, -0.1), m = Vector3d(1.0, -2.0, 2.0) / 3.0;
  const PlaneConstraint plane("plane", point, m);
  const Vector3d b = 3.0 * m;  // any scale
  for (QuadricDistance mode : {QuadricDistance::FirstOrder, QuadricDistance::Exact}) {
    const QuadricConstraint quadric("flat", Matrix3d::Zero(), b, -b.dot(point), 1, mode);
    std::mt19937 rng(23);
    for (int k = 0; k < 100; ++k) {
      const Vector3d p = randomPoint(rng, 2.0);
      const SurfaceQuery qp = plane.query(p), qq = quadric.query(p);
      EXPECT_NEAR(qq.distance, qp.distance, 1e-14);
      EXPECT_NEAR((qq.normal - qp.normal).norm(), 0.0, 1e-14);
      EXPECT_NEAR((qq.closest - qp.closest).norm(), 0.0, 1e-14);
      expectNormalIsGradient(quadric, p);
    }
  }
}

TEST(QuadricConstraint, IsotropicQuadricReproducesTheSphereOnItsSurface) {
  const Vector3d c(0.3, -0.2, 0.1);
  const double R = 1.3, k = 2.5;  // F = k (|x - c|^2 - R^2), written about the world origin
  const Matrix3d A = k * Matrix3d::Identity();
  const Vector3d b = -2.0 * k * c;
  const double c0 = k * (c.squaredNorm() - R * R);
  const SphereConstraint sphere("s", c, R, RobotSide::Inside);
  const QuadricConstraint first("q1", A, b, c0, -1);
  const QuadricConstraint exact("q2", A, b, c0, -1, QuadricDistance::Exact);
  std::mt19937 rng(24);
  for (int n = 0; n < 200; ++n) {
    const Vector3d dir = randomPoint(rng, 1.0).normalized();
    const Vector3d s = c + R * dir;
    EXPECT_NEAR(first.distance(s), 0.0, 1e-15);
    EXPECT_NEAR((first.query(s).normal - sphere.query(s).normal).norm(), 0.0, 1e-12);
    // Off the surface: first order gives (R^2 - r^2)/(2 r); exact mode is the sphere.
    const double r = std::uniform_real_distribution<double>(0.05, 2.5)(rng);
    const Vector3d p = c + r * dir;
    EXPECT_NEAR(first.distance(p), (R * R - r * r) / (2.0 * r), 1e-12 * R * R / r);
    const SurfaceQuery qs = sphere.query(p), qe = exact.query(p);
    EXPECT_NEAR(qe.distance, qs.distance, 1e-14);
    EXPECT_NEAR((qe.normal - qs.normal).norm(), 0.0, 1e-13);
    EXPECT_NEAR((qe.closest - qs.closest).norm(), 0.0, 1e-14);
    EXPECT_NEAR((first.query(p).closest - qs.closest).norm(), 0.0, 1e-14);
  }
  // At the centre: exact mode still gives R.
  EXPECT_NEAR(exact.distance(c), R, 1e-14);
}

namespace {

struct SurfaceSample {
  Vector3d point;
  Vector3d normal;  // unit, into the free side
};

/// Checks, at points p = x_s + t n_s within the reach of the surface: the nearest point is x_s, the exact distance
/// is t with the exact gradient, and the first-order estimate is exact on the surface and second-order accurate.
void checkNearSurface(const QuadricConstraint& first, const QuadricConstraint& exact,
                      const std::vector<SurfaceSample>& samples, double max_offset) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> offset(-max_offset, max_offset);
  for (const SurfaceSample& s : samples) {
    const SurfaceQuery on = first.query(s.point);
    EXPECT_NEAR(on.distance, 0.0, 1e-14) << first.id();
    EXPECT_NEAR((on.normal - s.normal).norm(), 0.0, 1e-12) << first.id();
    const double t = offset(rng);
    const Vector3d p = s.point + t * s.normal;
    const SurfaceQuery qe = exact.query(p), q1 = first.query(p);
    EXPECT_NEAR((qe.closest - s.point).norm(), 0.0, 1e-12) << exact.id() << " at " << p.transpose();
    EXPECT_NEAR((q1.closest - s.point).norm(), 0.0, 1e-12) << first.id();
    EXPECT_NEAR(qe.distance, t, 1e-12) << exact.id();
    EXPECT_NEAR((qe.normal - s.normal).norm(), 0.0, 1e-12) << exact.id();
    EXPECT_NEAR(exact.implicitValue(qe.closest), 0.0, 1e-13) << exact.id();
    expectNormalIsGradient(exact, p);
    expectNormalIsGradient(first, p);
    // First order: error O(t^2), and |grad d| - 1 = O(t).
    const double e1 = first.distance(s.point + 1e-2 * s.normal) - 1e-2;
    const double e2 = first.distance(s.point + 5e-3 * s.normal) - 5e-3;
    EXPECT_LE(std::abs(e2), 0.3 * std::abs(e1) + 1e-15) << first.id();
    EXPECT_LE(std::abs(e1), 10.0 * 1e-4) << first.id();
    EXPECT_LE(std::abs(first.query(s.point + 1e-3 * s.normal).normal.norm() - 1.0), 1e-2) << first.id();
  }
}

}  // namespace

TEST(QuadricConstraint, EllipsoidNearestPointsExactDistanceAndFirstOrderAccuracy) {
  const Matrix3d R = Eigen::AngleAxisd(0.4, Vector3d(0.2, 1.0, -0.3).normalized()).toRotationMatrix();
  const Vector3d semi(1.5, 1.0, 0.8), centre(0.2, -0.1, 0.3);
  const Matrix3d A = R * semi.cwiseInverse().cwiseAbs2().asDiagonal() * R.transpose();
  const QuadricConstraint first("e1", centre, A, Vector3d::Zero(), -1.0, -1);
  const QuadricConstraint exact("e2", centre, A, Vector3d::Zero(), -1.0, -1, QuadricDistance::Exact);
  std::vector<SurfaceSample> samples;
  std::mt19937 rng(32);
  std::uniform_real_distribution<double> th(0.0, 2.0 * M_PI), ph(0.0, M_PI);
  for (int k = 0; k < 100; ++k) {
    const double theta = th(rng), phi = ph(rng);
    const Vector3d local(semi.x() * std::cos(theta) * std::sin(phi), semi.y() * std::sin(theta) * std::sin(phi),
                         semi.z() * std::cos(phi));
    const Vector3d x = centre + R * local;
    samples.push_back({x, -first.implicitGradient(x).normalized()});
  }
  // Smallest radius of curvature 0.8^2/1.5 = 0.43: inward offsets up to 0.2 stay within the reach.
  checkNearSurface(first, exact, samples, 0.2);
}

TEST(QuadricConstraint, HyperboloidNearestPointsExactDistanceAndFirstOrderAccuracy) {
  // x^2 + y^2 - z^2 = 1, robot inside (F < 0): a vessel segment flaring both ways from a waist of radius 1.
  const Matrix3d A = Vector3d(1.0, 1.0, -1.0).asDiagonal();
  const QuadricConstraint first("h1", A, Vector3d::Zero(), -1.0, -1);
  const QuadricConstraint exact("h2", A, Vector3d::Zero(), -1.0, -1, QuadricDistance::Exact);
  std::vector<SurfaceSample> samples;
  std::mt19937 rng(33);
  std::uniform_real_distribution<double> th(0.0, 2.0 * M_PI), height(-1.0, 1.0);
  for (int k = 0; k < 100; ++k) {
    const double theta = th(rng), z = height(rng), r = std::sqrt(1.0 + z * z);
    const Vector3d x(r * std::cos(theta), r * std::sin(theta), z);
    samples.push_back({x, -first.implicitGradient(x).normalized()});
  }
  checkNearSurface(first, exact, samples, 0.2);
}

TEST(QuadricConstraint, ParaboloidNearestPointsExactDistanceAndFirstOrderAccuracy) {
  // z = x^2 + y^2 written as F = x^2 + y^2 - z, robot above (F < 0). Radius of curvature 0.5 at the vertex.
  const QuadricConstraint first("p1", Vector3d(1.0, 1.0, 0.0).asDiagonal(), Vector3d(0.0, 0.0, -1.0), 0.0, -1);
  const QuadricConstraint exact("p2", Vector3d(1.0, 1.0, 0.0).asDiagonal(), Vector3d(0.0, 0.0, -1.0), 0.0, -1,
                                QuadricDistance::Exact);
  std::vector<SurfaceSample> samples;
  std::mt19937 rng(34);
  std::uniform_real_distribution<double> xy(-1.0, 1.0);
  for (int k = 0; k < 100; ++k) {
    const double x = xy(rng), y = xy(rng);
    const Vector3d s(x, y, x * x + y * y);
    samples.push_back({s, -first.implicitGradient(s).normalized()});
  }
  checkNearSurface(first, exact, samples, 0.2);
}

TEST(QuadricConstraint, NearestPointIsTheGlobalMinimiserFarFromTheSurface) {
  // Compare with a dense parametric sampling of the surface at arbitrary points (including the medial set).
  const Vector3d semi(1.5, 1.0, 0.8);
  const QuadricConstraint ellipsoid("e", semi.cwiseInverse().cwiseAbs2().asDiagonal(), Vector3d::Zero(), -1.0, -1,
                                    QuadricDistance::Exact);
  const QuadricConstraint hyperboloid("h", Vector3d(1.0, 1.0, -1.0).asDiagonal(), Vector3d::Zero(), -1.0, -1,
                                      QuadricDistance::Exact);
  std::vector<Vector3d> ellipsoid_cloud, hyperboloid_cloud;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const double theta = 2.0 * M_PI * i / n, phi = M_PI * j / n;
      ellipsoid_cloud.emplace_back(semi.x() * std::cos(theta) * std::sin(phi),
                                   semi.y() * std::sin(theta) * std::sin(phi), semi.z() * std::cos(phi));
      const double z = -4.0 + 8.0 * j / n, r = std::sqrt(1.0 + z * z);
      hyperboloid_cloud.emplace_back(r * std::cos(theta), r * std::sin(theta), z);
    }
  }
  const auto nearest = [](const std::vector<Vector3d>& cloud, const Vector3d& p) {
    double best = std::numeric_limits<double>::infinity();
    for (const Vector3d& x : cloud) best = std::min(best, (x - p).norm());
    return best;
  };
  std::mt19937 rng(35);
  for (int k = 0; k < 30; ++k) {
    for (const auto* wall : {&ellipsoid, &hyperboloid}) {
      const Vector3d p = randomPoint(rng, 1.8);
      const SurfaceQuery q = wall->query(p);
      ASSERT_TRUE(allFinite(q));
      const Vector3d g = wall->implicitGradient(q.closest);
      EXPECT_NEAR(wall->implicitValue(q.closest), 0.0, 1e-13 * std::max(1.0, g.norm()));
      EXPECT_NEAR(g.normalized().cross(p - q.closest).norm(), 0.0, 1e-12);  // orthogonal foot point
      EXPECT_NEAR(q.normal.norm(), 1.0, 1e-13);
      const double sampled = nearest(wall == &ellipsoid ? ellipsoid_cloud : hyperboloid_cloud, p);
      EXPECT_LE(std::abs(q.distance), sampled + 1e-12) << wall->id() << " at " << p.transpose();
      EXPECT_GE(std::abs(q.distance), sampled - 2e-2) << wall->id() << " at " << p.transpose();
      EXPECT_EQ(q.distance > 0.0, wall->implicitValue(p) < 0.0);  // free side inside
    }
  }
}

TEST(QuadricConstraint, NonSymmetricMatrixIsSymmetrised) {
  Matrix3d A;
  A << 1.0, 2.0, 0.0,  //
      0.0, 1.5, -1.0,  //
      0.4, 0.0, -0.5;
  const Matrix3d S = 0.5 * (A + A.transpose());
  const QuadricConstraint raw("raw", A, Vector3d(0.1, 0.0, -0.3), -0.2, 1);
  const QuadricConstraint sym("sym", S, Vector3d(0.1, 0.0, -0.3), -0.2, 1);
  EXPECT_EQ(raw.A(), S);
  const Vector3d p(0.3, -0.7, 0.9);
  EXPECT_NEAR(raw.implicitValue(p), p.dot(A * p) + 0.1 * p.x() - 0.3 * p.z() - 0.2, 1e-15);
  EXPECT_EQ(raw.distance(p), sym.distance(p));
  EXPECT_EQ(raw.query(p).normal, sym.query(p).normal);
}

TEST(QuadricConstraint, AcceptsSlabsConesAndParaboloids) {
  // Two parallel planes x = +-1 (a channel), a double cone, a paraboloid, a hyperbolic paraboloid.
  EXPECT_NO_THROW(QuadricConstraint("slab", Vector3d(1.0, 0.0, 0.0).asDiagonal(), Vector3d::Zero(), -1.0, -1));
  EXPECT_NO_THROW(QuadricConstraint("cone", Vector3d(1.0, 1.0, -1.0).asDiagonal(), Vector3d::Zero(), 0.0, -1));
  EXPECT_NO_THROW(QuadricConstraint("cap", Vector3d(1.0, 1.0, 0.0).asDiagonal(), Vector3d::UnitZ(), 0.0, 1));
  EXPECT_NO_THROW(QuadricConstraint("saddle", Vector3d(1.0, -1.0, 0.0).asDiagonal(), Vector3d::UnitZ(), 0.0, 1));
  // The slab x^2 < 1: the exact mode gives the distance to the nearer plane (first order gives (1 - x^2)/(2|x|)).
  const QuadricConstraint slab("slab", Vector3d(1.0, 0.0, 0.0).asDiagonal(), Vector3d::Zero(), -1.0, -1,
                               QuadricDistance::Exact);
  EXPECT_NEAR(slab.distance(Vector3d(0.25, 3.0, -2.0)), 0.75, 1e-15);
  EXPECT_NEAR(slab.distance(Vector3d(-1.5, 3.0, -2.0)), -0.5, 1e-15);
}

TEST(QuadricConstraint, RejectsBadParameters) {
  const Matrix3d I = Matrix3d::Identity();
  const Vector3d z = Vector3d::Zero();
  Matrix3d nan_matrix = I;
  nan_matrix(1, 2) = std::nan("");
  expectInvalid([&] { QuadricConstraint("q", nan_matrix, z, -1.0, -1); }, {"'q'", "'A'"});
  expectInvalid([&] { QuadricConstraint("q", I, Vector3d(0.0, std::numeric_limits<double>::infinity(), 0.0), -1.0,
                                        -1); },
                {"'q'", "'b'"});
  expectInvalid([&] { QuadricConstraint("q", I, z, std::nan(""), -1); }, {"'q'", "'c'"});
  expectInvalid([&] { QuadricConstraint("q", I, z, -1.0, 0); }, {"'q'", "'free_side'"});
  expectInvalid([&] { QuadricConstraint("q", I, z, -1.0, 2); }, {"'q'", "'free_side'"});
  expectInvalid([&] { QuadricConstraint("q", Matrix3d::Zero(), z, 1.0, 1); }, {"'q'", "constant"});
  expectInvalid([&] { QuadricConstraint("q", I, z, 1.0, -1); }, {"'q'", "empty"});       // |x|^2 + 1 = 0
  expectInvalid([&] { QuadricConstraint("q", -I, z, -1.0, -1); }, {"'q'", "empty"});     // -|x|^2 - 1 = 0
  expectInvalid([&] { QuadricConstraint("q", I, z, 0.0, -1); }, {"'q'", "degenerate"});  // a single point
  expectInvalid([&] { QuadricConstraint("q", Vector3d(1.0, 0.0, 0.0).asDiagonal(), z, 0.0, -1); },
                {"'q'", "degenerate"});  // double plane x^2 = 0
  // Elliptic cylinder parameters.
  expectInvalid([] { QuadricConstraint::ellipticCylinder("ell", Vector3d::Zero(), Vector3d::UnitZ(), -1.0, 1.0,
                                                         Vector3d::UnitX()); },
                {"'ell'", "'semi_axis_1'"});
  expectInvalid([] { QuadricConstraint::ellipticCylinder("ell", Vector3d::Zero(), Vector3d::UnitZ(), 1.0, 0.0,
                                                         Vector3d::UnitX()); },
                {"'ell'", "'semi_axis_2'"});
  expectInvalid([] { QuadricConstraint::ellipticCylinder("ell", Vector3d::Zero(), Vector3d::Zero(), 1.0, 1.0,
                                                         Vector3d::UnitX()); },
                {"'ell'", "'axis_direction'"});
  expectInvalid([] { QuadricConstraint::ellipticCylinder("ell", Vector3d::Zero(), Vector3d::UnitZ(), 1.0, 1.0,
                                                         Vector3d(0.0, 0.0, -2.0)); },
                {"'ell'", "'first_semi_axis_direction'"});
  expectInvalid([] { QuadricConstraint::ellipticCylinder("ell", Vector3d(0.0, std::nan(""), 0.0), Vector3d::UnitZ(),
                                                         1.0, 1.0, Vector3d::UnitX()); },
                {"'ell'", "'axis_point'"});
}

// ---------------------------------------------------------------------------------------------------------------
// Factory
// ---------------------------------------------------------------------------------------------------------------

namespace {
ConstraintDescription describe(const std::string& kind, const std::string& id) {
  ConstraintDescription d;
  d.kind = kind;
  d.id = id;
  return d;
}
}  // namespace

TEST(MakeConstraint, BuildsEveryKind) {
  const Vector3d p(0.3, -0.4, 0.5);
  const ArcLengthRegion region{0.01, 0.03};

  ConstraintDescription point = describe("point", "corner");
  point.vectors["position"] = Vector3d(1.0, 0.0, 0.0);
  point.region = region;
  ConstraintDescription plane = describe("plane", "floor");
  plane.vectors = {{"point", Vector3d(0.0, 0.0, -1.0)}, {"normal", Vector3d(0.0, 0.0, 5.0)}};
  ConstraintDescription sphere = describe("sphere", "sac");
  sphere.vectors["centre"] = Vector3d(0.0, 0.0, 0.2);
  sphere.scalars["radius"] = 2.0;
  sphere.options["side"] = "inside";
  ConstraintDescription cylinder = describe("cylinder", "ica");
  cylinder.vectors = {{"axis_point", Vector3d::Zero()}, {"axis_direction", Vector3d::UnitZ()}};
  cylinder.scalars["radius"] = 0.2;
  cylinder.options["side"] = "outside";
  ConstraintDescription quadric = describe("quadric", "bend");
  quadric.matrices["A"] = Vector3d(1.0, 1.0, -1.0).asDiagonal();
  quadric.vectors["origin"] = Vector3d(0.0, 0.0, 0.1);
  quadric.scalars = {{"c", -1.0}, {"free_side", -1.0}};
  quadric.options["distance"] = "exact";
  ConstraintDescription elliptic = describe("elliptic_cylinder", "oval");
  elliptic.vectors = {{"axis_point", Vector3d::Zero()},
                      {"axis_direction", Vector3d::UnitZ()},
                      {"first_semi_axis_direction", Vector3d::UnitX()}};
  elliptic.scalars = {{"semi_axis_1", 3.0}, {"semi_axis_2", 2.0}};

  const std::vector<std::unique_ptr<WallConstraint>> walls =
      makeConstraints({point, plane, sphere, cylinder, quadric, elliptic});
  ASSERT_EQ(walls.size(), 6u);
  const std::vector<std::string> kinds = {"point", "plane", "sphere", "cylinder", "quadric", "quadric"};
  const std::vector<std::string> ids = {"corner", "floor", "sac", "ica", "bend", "oval"};
  for (size_t i = 0; i < walls.size(); ++i) {
    EXPECT_EQ(walls[i]->kind(), kinds[i]);
    EXPECT_EQ(walls[i]->id(), ids[i]);
  }
  EXPECT_EQ(walls[0]->region(), std::optional<ArcLengthRegion>(region));
  EXPECT_FALSE(walls[1]->region().has_value());

  EXPECT_EQ(walls[0]->distance(p), PointConstraint("x", Vector3d(1.0, 0.0, 0.0)).distance(p));
  EXPECT_EQ(walls[1]->distance(p), 1.5);
  EXPECT_EQ(walls[2]->distance(p), SphereConstraint("x", Vector3d(0, 0, 0.2), 2.0, RobotSide::Inside).distance(p));
  EXPECT_EQ(walls[3]->distance(p),
            CylinderConstraint("x", Vector3d::Zero(), Vector3d::UnitZ(), 0.2, RobotSide::Outside).distance(p));
  EXPECT_TRUE(walls[4]->isExactDistance());
  EXPECT_EQ(walls[4]->distance(p), QuadricConstraint("x", Vector3d(0, 0, 0.1), Vector3d(1.0, 1.0, -1.0).asDiagonal(),
                                                     Vector3d::Zero(), -1.0, -1, QuadricDistance::Exact)
                                       .distance(p));
  EXPECT_TRUE(walls[5]->isExactDistance());  // the exact distance by default
  EXPECT_EQ(walls[5]->distance(p), ellipse32(QuadricDistance::Exact).distance(p));
}

TEST(MakeConstraint, APointsSolidNeedsBothParameters) {
  ConstraintDescription d = describe("point", "tip");
  d.vectors["position"] = Vector3d::Zero();
  d.vectors["solid_axis"] = -Vector3d::UnitZ();
  expectInvalid([&] { makeConstraint(d); }, {"'tip'", "'solid_half_angle'", "required"});
  d.scalars["solid_half_angle"] = 0.2;
  EXPECT_NEAR(makeConstraint(d)->distance(Vector3d(0.0, 0.0, -1.0)), -std::sin(0.2), 1e-15);
  d.vectors.erase("solid_axis");
  expectInvalid([&] { makeConstraint(d); }, {"'tip'", "'solid_axis'", "required"});
}

TEST(MakeConstraint, RejectsUnknownKindNamingTheId) {
  expectInvalid([] { makeConstraint(describe("torus", "aortic_arch")); }, {"'aortic_arch'", "unknown kind", "torus"});
  EXPECT_EQ(constraintKinds().size(), 6u);
}

TEST(MakeConstraint, RejectsMissingUnusedAndMalformedParameters) {
  ConstraintDescription sphere = describe("sphere", "sac");
  sphere.vectors["centre"] = Vector3d::Zero();
  sphere.options["side"] = "inside";
  expectInvalid([&] { makeConstraint(sphere); }, {"'sac'", "'radius'", "required"});
  sphere.scalars["radius"] = 1.0;
  sphere.scalars["raduis"] = 1.0;
  expectInvalid([&] { makeConstraint(sphere); }, {"'sac'", "'raduis'", "not used"});
  sphere.scalars.erase("raduis");
  sphere.options["side"] = "within";
  expectInvalid([&] { makeConstraint(sphere); }, {"'sac'", "'side'", "within"});
  sphere.options["side"] = "outside";
  sphere.scalars["radius"] = -1.0;
  expectInvalid([&] { makeConstraint(sphere); }, {"'sac'", "'radius'", "> 0"});  // from the constructor
  sphere.scalars["radius"] = 1.0;
  sphere.region = ArcLengthRegion{0.5, 0.1};
  expectInvalid([&] { makeConstraint(sphere); }, {"'sac'", "'region'"});
  sphere.region.reset();
  EXPECT_NO_THROW(makeConstraint(sphere));

  ConstraintDescription quadric = describe("quadric", "bend");
  quadric.matrices["A"] = Matrix3d::Identity();
  quadric.scalars = {{"c", -1.0}, {"free_side", 0.5}};
  expectInvalid([&] { makeConstraint(quadric); }, {"'bend'", "'free_side'"});
  quadric.scalars["free_side"] = 1.0;
  quadric.options["distance"] = "approximate";
  expectInvalid([&] { makeConstraint(quadric); }, {"'bend'", "'distance'"});
  quadric.options.erase("distance");
  EXPECT_NO_THROW(makeConstraint(quadric));

  ConstraintDescription anonymous = describe("plane", "");
  anonymous.vectors = {{"point", Vector3d::Zero()}, {"normal", Vector3d::UnitZ()}};
  expectInvalid([&] { makeConstraint(anonymous); }, {"non-empty id"});
  anonymous.id = "floor";
  expectInvalid([&] { makeConstraints({anonymous, anonymous}); }, {"'floor'", "duplicate"});
}
