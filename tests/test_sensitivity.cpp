// The implicit-function derivatives of a converged equilibrium (ForwardSolver::sensitivity, MODEL.md §8)
// against central finite differences of full forward solves, for every kind of uncertain quantity:
// cable tension, friction coefficient, stiffness scale, point-load force and point-load location, in free
// space and with contacts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "contactrod/geometry/plane_constraint.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/navigation_solver.hpp"

namespace contactrod {
namespace {

// theta = (tension, friction, stiffness scale, load magnitude along -x, load location).
LoadCase withTheta(LoadCase lc, const Eigen::VectorXd& theta, bool with_load) {
  lc.tensions = {theta[0]};
  lc.friction = theta[1];
  lc.stiffness_scale = theta[2];
  if (with_load) lc.point_loads = {PointLoad{theta[4], Vec3(-theta[3], 0.0, 0.0)}};
  return lc;
}

ParameterSeeds seedsFor(bool with_load) {
  ParameterSeeds seeds;
  seeds.tension = {0};
  seeds.friction = 1;
  seeds.stiffness_scale = 2;
  if (with_load) {
    seeds.load_force.push_back({0, 3, Vec3(-1.0, 0.0, 0.0)});
    seeds.load_location.push_back({0, 4});
  }
  return seeds;
}

/// scenes/vsnc_wall.yaml: its robot and the candidate nodes of its wall (constructed in place: the
/// contact set points to the walls).
struct VsncWall {
  Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc_wall.yaml");
  Robot robot = Robot::build(scene.robot);
  std::vector<std::unique_ptr<WallConstraint>> walls = makeConstraints(scene.environment);
  ContactSet contacts{robot, pointers(walls), scene.solver.contact_spacing};
  static std::vector<const WallConstraint*> pointers(const std::vector<std::unique_ptr<WallConstraint>>& owned) {
    std::vector<const WallConstraint*> out;
    for (const auto& w : owned) out.push_back(w.get());
    return out;
  }
};

struct Probe {
  Vec3 tip;
  std::vector<double> forces;
  Eigen::Matrix<double, 6, 1> base;  ///< (E0, M0) of the converged solve
  CableDirections directions;        ///< its cable pieces' directions
};

Probe solveAt(const ForwardSolver& solver, const LoadCase& lc, const WarmStart& from, const ContactSet* contacts) {
  WarmStart warm = from;
  const Solution sol = solver.solve(lc, warm, contacts);
  EXPECT_TRUE(sol.converged()) << sol.message;
  Eigen::Matrix<double, 6, 1> base;
  base << warm.E0, warm.M0;
  return {sol.tip().position, sol.contact_force, base, warm.directions};
}

void expectMatchesFiniteDifferences(const Robot& robot, const LoadCase& base, const Eigen::VectorXd& theta,
                                    const Eigen::VectorXd& steps, bool with_load, const ContactSet* contacts,
                                    double max_step = 0.0) {
  ForwardOptions options;
  options.max_step = max_step;
  const ForwardSolver solver(robot, options);
  WarmStart warm;
  const LoadCase lc = withTheta(base, theta, with_load);
  const Solution sol = solver.solve(lc, warm, contacts);
  ASSERT_TRUE(sol.converged()) << sol.message;
  const int P = static_cast<int>(theta.size());
  const Sensitivity sens = solver.sensitivity(lc, warm, contacts, seedsFor(with_load), P);
  ASSERT_TRUE(sens.ok) << sens.message;
  for (int k = 0; k < P; ++k) {
    Eigen::VectorXd up = theta, down = theta;
    up[k] += steps[k];
    down[k] -= steps[k];
    const Probe a = solveAt(solver, withTheta(base, up, with_load), warm, contacts);
    const Probe b = solveAt(solver, withTheta(base, down, with_load), warm, contacts);
    const Vec3 fd = (a.tip - b.tip) / (2.0 * steps[k]);
    const Vec3 ad = sens.tip_position.col(k);
    EXPECT_LT((fd - ad).norm(), 1e-5 * fd.norm() + 1e-12) << "parameter " << k << ": fd " << fd.transpose()
                                                           << " ift " << ad.transpose();
    // The base unknowns' derivatives (the predictor of an estimate's trial solves), force and moment parts
    // each relative to their own size.
    const Eigen::Matrix<double, 6, 1> fdb = (a.base - b.base) / (2.0 * steps[k]);
    for (int part = 0; part < 2; ++part) {
      const Vec3 f = fdb.segment<3>(3 * part), d = sens.base.col(k).segment<3>(3 * part);
      EXPECT_LT((f - d).norm(), 1e-5 * f.norm() + 1e-9 * (part == 0 ? 1.0 : robot.length()))
          << "parameter " << k << (part == 0 ? " dE0: fd " : " dM0: fd ") << f.transpose() << " ift " << d.transpose();
    }
    for (std::size_t i = 0; i < a.forces.size(); ++i) {
      const double fdf = (a.forces[i] - b.forces[i]) / (2.0 * steps[k]);
      EXPECT_NEAR(sens.contact_force(static_cast<Eigen::Index>(i), k), fdf, 1e-5 * std::abs(fdf) + 1e-7)
          << "parameter " << k << " node " << i;
    }
    // The pieces' directions (the predictor of a trial's pieces). A solve's direction is its accepted
    // iterate, exact to the piece acceptance (c |g|^2 < piece_tolerance^2 rad), so each difference quotient
    // carries up to piece_tolerance^2 / step of that on top of its truncation.
    ASSERT_EQ(sens.directions.size(), a.directions.size());
    const double floor = std::pow(ForwardOptions{}.piece_tolerance, 2) / steps[k];
    for (std::size_t c = 0; c < a.directions.size(); ++c)
      for (std::size_t g = 0; g < a.directions[c].size(); ++g) {
        const Vec3 f = (a.directions[c][g] - b.directions[c][g]) / (2.0 * steps[k]);
        const Vec3 d = sens.directions[c].block<3, 1>(static_cast<Eigen::Index>(3 * g), k);
        EXPECT_LT((f - d).norm(), 1e-5 * f.norm() + floor)
            << "parameter " << k << " piece " << g << ": fd " << f.transpose() << " ift " << d.transpose();
      }
  }
}

TEST(Sensitivity, FreeSpaceTipDerivativesMatchFiniteDifferences) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  Eigen::VectorXd theta(5), steps(5);
  theta << 2.2, 0.1, 0.9, 0.15, 24.5e-3;  // a 150 mN load at 24.5 mm, inside a cut of section C  // a 150 mN load at 20.3 mm, inside a cut of section B
  steps << 1e-4, 1e-5, 1e-5, 1e-5, 2e-7;
  // The derivative with respect to the load's location is the continuum one; finite differences see the
  // discrete solution, whose RK4 steps inside the cut change length with the location. Their difference
  // falls at fourth order (3e-3 relative at the default step L/48, 1.5e-4 at 0.2 mm, 1.1e-5 at 0.1 mm),
  // so the comparison runs at 0.05 mm.
  expectMatchesFiniteDifferences(robot, LoadCase{}, theta, steps, true, nullptr, 5e-5);
}

TEST(Sensitivity, ContactForceAndTipDerivativesMatchFiniteDifferences) {
  const VsncWall wall;
  const Robot& robot = wall.robot;
  const ContactSet& contacts = wall.contacts;
  Eigen::VectorXd theta(3), steps(3);
  theta << 3.6, 0.12, 1.05;
  steps << 1e-4, 1e-5, 1e-5;
  expectMatchesFiniteDifferences(robot, LoadCase{}, theta, steps, false, &contacts);
}

// A planar state is differentiated by planar passes (one local slot per cable piece, the three in-plane
// base unknowns; differentiation.cpp) when its bending plane is normal to the world y axis, and by the
// general passes (two local slots, all six base unknowns) otherwise. The same state turned 90 degrees about
// the base axis, bending plane normal to x, must have the same derivatives turned with it, and the contact
// solves (planar reduced Newton steps in one frame, general ones in the other) the same solution, to
// rounding (measured: 6e-19 m, 5e-15 relative).
TEST(Sensitivity, PlanarPassesGiveTheDerivativesOfTheGeneralPassesInAnotherFrame) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc_wall.yaml");
  const Robot robot = Robot::build(scene.robot);
  const Mat3 Rz = Eigen::AngleAxisd(0.5 * M_PI, Vec3::UnitZ()).toRotationMatrix();
  const ArcLengthRegion region{0.013, 0.02608};
  const PlaneConstraint wall("wall", Vec3(5.0e-3, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0), region);
  const PlaneConstraint turned_wall("wall", Rz * Vec3(5.0e-3, 0.0, 0.0), Rz * Vec3(-1.0, 0.0, 0.0), region);
  const ContactSet contacts(robot, {&wall}), turned_contacts(robot, {&turned_wall});
  Eigen::VectorXd theta(3);
  theta << 3.6, 0.12, 1.05;
  const LoadCase lc = withTheta(LoadCase{}, theta, false);
  LoadCase turned = lc;
  turned.base_orientation = Quat(std::cos(0.25 * M_PI), 0.0, 0.0, std::sin(0.25 * M_PI));
  const ForwardSolver solver(robot);
  WarmStart warm, turned_warm;
  const Solution sol = solver.solve(lc, warm, &contacts);
  const Solution turned_sol = solver.solve(turned, turned_warm, &turned_contacts);
  ASSERT_TRUE(sol.converged()) << sol.message;
  ASSERT_TRUE(turned_sol.converged()) << turned_sol.message;
  ASSERT_GT(sol.contacts[0].magnitude, 0.05);  // the tip presses on the wall
  EXPECT_LT((turned_sol.tip().position - Rz * sol.tip().position).norm(), 1e-15);  // measured 6e-19 m
  ASSERT_EQ(sol.contact_force.size(), turned_sol.contact_force.size());
  for (std::size_t i = 0; i < sol.contact_force.size(); ++i)
    EXPECT_NEAR(turned_sol.contact_force[i], sol.contact_force[i], 1e-13) << "node " << i;

  const Sensitivity sens = solver.sensitivity(lc, warm, &contacts, seedsFor(false), 3);
  const Sensitivity turned_sens = solver.sensitivity(turned, turned_warm, &turned_contacts, seedsFor(false), 3);
  ASSERT_TRUE(sens.ok) << sens.message;
  ASSERT_TRUE(turned_sens.ok) << turned_sens.message;
  for (int k = 0; k < 3; ++k) {
    const Vec3 d = Rz * sens.tip_position.col(k);
    EXPECT_LT((turned_sens.tip_position.col(k) - d).norm(), 1e-12 * d.norm()) << "parameter " << k;  // 5e-15
    for (int part = 0; part < 2; ++part) {
      const Vec3 b = Rz * sens.base.col(k).segment<3>(3 * part);
      EXPECT_LT((turned_sens.base.col(k).segment<3>(3 * part) - b).norm(), 1e-12 * b.norm() + 1e-18)
          << "parameter " << k << " part " << part;
    }
    for (Eigen::Index i = 0; i < sens.contact_force.rows(); ++i)
      EXPECT_NEAR(turned_sens.contact_force(i, k), sens.contact_force(i, k), 1e-12 * sens.contact_force.col(k).norm())
          << "parameter " << k << " node " << i;
  }
}

// The sensitivity on the way (ForwardSolver::solve with a SensitivityRequest, contact_solver.cpp): the
// contact solve differentiates an iterate within 1e-6 (scaled) of its solution instead of only evaluating
// it. Its derivatives must be those of the solution, and the solution the one of a plain solve from the
// same start: for a start at the solution before, a start predicted to first order over an estimate's last
// short step, and one predicted over a long step (which lies too far from the solution for its own
// derivatives: it may come without a sensitivity, never with one from far away). The bound is 1e-5
// relative, the accuracy of every differentiated pass (its cable pieces are accepted at a mismatch below
// 1e-5, to which their derivatives are first order; the finite-difference tests above use the same bound).
// Measured: 5e-8 (differentiated at |R| = 7e-10), 3.7e-6 (at 1.4e-9) and 5e-12 (at 2e-14, after the
// predicted start at 1.7e-5 was not kept).
TEST(Sensitivity, OnTheWayIsTheSensitivityOfTheSolution) {
  const VsncWall wall;
  const Robot& robot = wall.robot;
  const ContactSet& contacts = wall.contacts;
  const ForwardSolver solver(robot);
  const ParameterSeeds seeds = seedsFor(false);
  Eigen::VectorXd theta(3);
  theta << 3.6, 0.12, 1.05;
  WarmStart warm;
  ASSERT_TRUE(solver.solve(withTheta(LoadCase{}, theta, false), warm, &contacts).converged());
  const Sensitivity at_theta = solver.sensitivity(withTheta(LoadCase{}, theta, false), warm, &contacts, seeds, 3);
  ASSERT_TRUE(at_theta.ok) << at_theta.message;
  // The predicted start: the base unknowns and the loaded nodes' forces moved by their derivatives.
  auto predictedAt = [&](const Eigen::VectorXd& next) {
    WarmStart predicted = warm;
    const Eigen::VectorXd d = next - theta;
    predicted.E0 += (at_theta.base * d).head<3>();
    predicted.M0 += (at_theta.base * d).tail<3>();
    const Eigen::VectorXd dlambda = at_theta.contact_force * d;
    for (std::size_t i = 0; i < predicted.contact_forces.size(); ++i)
      if (predicted.contact_forces[i] > 0.0) predicted.contact_forces[i] += dlambda[static_cast<Eigen::Index>(i)];
    return predicted;
  };
  struct Case {
    const char* what;
    Eigen::Vector3d step;
    bool predicted, must_have;
  };
  const Case cases[] = {{"start at the solution before", {0.02, 1e-3, -1e-3}, false, true},
                        {"predicted over a short step", {1e-4, 5e-5, -5e-5}, true, true},
                        {"predicted over a long step", {0.02, 1e-3, -1e-3}, true, false}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const Eigen::VectorXd next = theta + c.step;
    const LoadCase lc = withTheta(LoadCase{}, next, false);
    const WarmStart start = c.predicted ? predictedAt(next) : warm;
    WarmStart plain = start, differentiated = start;
    const Solution a = solver.solve(lc, plain, &contacts);
    const SensitivityRequest request{&seeds, 3, c.predicted};
    Sensitivity on_the_way;
    const Solution b = solver.solve(lc, differentiated, &contacts, &request, &on_the_way);
    ASSERT_TRUE(a.converged()) << a.message;
    ASSERT_TRUE(b.converged()) << b.message;
    EXPECT_LT((a.tip().position - b.tip().position).norm(), 1e-12);
    if (c.must_have) {
      EXPECT_TRUE(on_the_way.ok) << on_the_way.message;
    }
    if (!on_the_way.ok) continue;
    const Sensitivity at_solution = solver.sensitivity(lc, differentiated, &contacts, seeds, 3);
    ASSERT_TRUE(at_solution.ok) << at_solution.message;
    auto relative = [](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) { return (x - y).norm() / y.norm(); };
    const double tip = relative(on_the_way.tip_position, at_solution.tip_position);
    const double force = relative(on_the_way.contact_force, at_solution.contact_force);
    const double base = relative(on_the_way.base, at_solution.base);
    std::printf("%s: tip %.2e, forces %.2e, base %.2e relative; tips %.2e m apart\n", c.what, tip, force, base,
                (a.tip().position - b.tip().position).norm());
    EXPECT_LT(tip, 1e-5);
    EXPECT_LT(force, 1e-5);
    EXPECT_LT(base, 1e-5);
  }
}

// A first-order end (SensitivityRequest::first_order_end, contact_solver.cpp): the solve stops at the Newton
// step from its differentiated iterate (its way, |R| < 1e-4), without the value pass that would confirm it.
// The steps: vsnc_wall from 3.6 N by 0.02 N, 0.2 N and 0.4 N (a node closes: refined Jacobians first);
// case 1's last step, and its sixth at friction 0.05 (the way differentiated at the Newton step from an
// exact Jacobian, kFreshReach). Their ways lay at 3.2e-6, 1.5e-5, 1.9e-7, 1.8e-5 and 7.7e-6.
// - The state it leaves must lie within C |R_way|^2 of the solution, in Newton's quadratic basin: the plain
//   solve started there takes at most one iteration (one after the 0.2 N step and case 1's last, none
//   after the others).
// - It must say that it has no shape.
// - Its tip and gaps must be those of the plain solve from the same start to 1e-12 m and 1e-11 L
//   (measured 1.7e-13 m and 1.1e-13 m at most).
// - Its contact forces and base unknowns must be too, to what two solutions near the tolerance may differ
//   by: their residuals times the inverse Jacobian's norm. Measured 1e-11 to 8e-10 scaled; bound 1e-8. An
//   end without its Newton step would be off by about its way's residual, and fail.
// - Its sensitivity is differentiated at the way, so it lies within about the way's residual of the
//   solution's: 1e-4 relative (measured 3.9e-6 to 2.2e-5).
void expectFirstOrderEnd(const Robot& robot, const ContactSet& contacts, const LoadCase& from, const LoadCase& lc,
                         const char* what) {
  SCOPED_TRACE(what);
  const ForwardSolver solver(robot);
  const ParameterSeeds seeds = seedsFor(false);
  WarmStart warm;
  ASSERT_TRUE(solver.solve(from, warm, &contacts).converged());
  WarmStart plain = warm, ended = warm;
  const Solution a = solver.solve(lc, plain, &contacts);
  const SensitivityRequest request{&seeds, 3, false, true};
  Sensitivity on_the_way;
  const Solution b = solver.solve(lc, ended, &contacts, &request, &on_the_way);
  ASSERT_TRUE(a.converged()) << a.message;
  ASSERT_TRUE(b.converged()) << b.message;
  EXPECT_FALSE(a.first_order);
  ASSERT_TRUE(b.first_order);
  ASSERT_EQ(b.nodes.size(), 1u);
  EXPECT_EQ(b.nodes[0].s, robot.length());
  EXPECT_TRUE(b.guides.empty());
  const double tip = (a.tip().position - b.tip().position).norm();
  EXPECT_LT(tip, 1e-12);
  ASSERT_EQ(a.contact_force.size(), b.contact_force.size());
  double force = 0.0, gap = 0.0;
  int loaded = 0;
  for (std::size_t i = 0; i < a.contact_force.size(); ++i) {
    EXPECT_EQ(a.contact_force[i] > 0.0, b.contact_force[i] > 0.0) << "node " << i;
    loaded += a.contact_force[i] > 0.0;
    force = std::max(force, std::abs(a.contact_force[i] - b.contact_force[i]));
    gap = std::max(gap, std::abs(a.contact_gap[i] - b.contact_gap[i]));
  }
  EXPECT_GT(loaded, 0);
  EXPECT_LT(force, 1e-8 * solver.forceScale());
  EXPECT_LT(gap, 1e-11 * robot.length());
  EXPECT_LT((plain.E0 - ended.E0).norm(), 1e-8 * solver.forceScale());
  EXPECT_LT((plain.M0 - ended.M0).norm(), 1e-8 * solver.momentScale());
  ASSERT_TRUE(on_the_way.ok) << on_the_way.message;
  const Sensitivity at_solution = solver.sensitivity(lc, plain, &contacts, seeds, 3);
  ASSERT_TRUE(at_solution.ok) << at_solution.message;
  const double dtip = (on_the_way.tip_position - at_solution.tip_position).norm() / at_solution.tip_position.norm();
  std::printf("first-order end, %s: tip %.2e m, forces %.2e F_s, gaps %.2e m from the plain solve; d tip %.2e "
              "relative\n", what, tip, force / solver.forceScale(), gap, dtip);
  EXPECT_LT(dtip, 1e-4);
  // The state it leaves starts the plain solve in its quadratic basin: one Newton step at most.
  WarmStart again = ended;
  const Solution c = solver.solve(lc, again, &contacts);
  ASSERT_TRUE(c.converged()) << c.message;
  EXPECT_LE(c.iterations, 1);
  EXPECT_LT((c.tip().position - a.tip().position).norm(), 1e-12);
}

TEST(Sensitivity, FirstOrderEndIsTheSolution) {
  const VsncWall wall;
  Eigen::VectorXd theta(3), small(3), step(3);
  theta << 3.6, 0.12, 1.05;
  small << 0.02, 1e-3, -1e-3;
  const LoadCase from = withTheta(LoadCase{}, theta, false);
  expectFirstOrderEnd(wall.robot, wall.contacts, from, withTheta(LoadCase{}, theta + small, false), "vsnc_wall +0.02 N");
  step << 0.2, 0.0, 0.0;
  expectFirstOrderEnd(wall.robot, wall.contacts, from, withTheta(LoadCase{}, theta + step, false), "vsnc_wall +0.2 N");
  step << 0.4, 0.0, 0.0;
  expectFirstOrderEnd(wall.robot, wall.contacts, from, withTheta(LoadCase{}, theta + step, false), "vsnc_wall +0.4 N");
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/case1_point_plane.yaml");
  const Robot robot = Robot::build(scene.robot);
  const std::vector<std::unique_ptr<WallConstraint>> walls = makeConstraints(scene.environment);
  const ContactSet contacts(robot, VsncWall::pointers(walls), scene.solver.contact_spacing);
  std::vector<LoadCase> cases = loadCases(scene);
  for (LoadCase& lc : cases) {
    lc.friction = 0.1;
    lc.stiffness_scale = 1.0;
  }
  expectFirstOrderEnd(robot, contacts, cases[cases.size() - 2], cases.back(), "case 1, last step");
  for (LoadCase& lc : cases) lc.friction = 0.05;
  expectFirstOrderEnd(robot, contacts, cases[4], cases[5], "case 1, sixth step, friction 0.05");
}

// The trial solves of an estimate start from the first-order prediction of their equilibrium, the cable
// pieces' directions included (TipMeasurementCost::predict): its error must be of second order in the
// step, where starting from the last solution's directions errs at first order.
TEST(Sensitivity, PredictedPieceDirectionsAreSecondOrder) {
  const VsncWall wall;
  const ForwardSolver solver(wall.robot);
  Eigen::VectorXd theta(3), step(3);
  theta << 3.6, 0.12, 1.05;
  step << 2e-3, 1e-4, -1e-4;
  WarmStart warm;
  ASSERT_TRUE(solver.solve(withTheta(LoadCase{}, theta, false), warm, &wall.contacts).converged());
  const Sensitivity sens =
      solver.sensitivity(withTheta(LoadCase{}, theta, false), warm, &wall.contacts, seedsFor(false), 3);
  ASSERT_TRUE(sens.ok) << sens.message;
  ASSERT_EQ(sens.directions.size(), warm.directions.size());
  WarmStart next = warm;
  ASSERT_TRUE(solver.solve(withTheta(LoadCase{}, theta + step, false), next, &wall.contacts).converged());
  double first = 0.0, second = 0.0;
  int pieces = 0;
  for (std::size_t c = 0; c < warm.directions.size(); ++c)
    for (std::size_t g = 0; g < warm.directions[c].size(); ++g) {
      const Vec3 moved = sens.directions[c].block(static_cast<Eigen::Index>(3 * g), 0, 3, 3) * step;
      if (moved.isZero()) continue;  // a continuously routed span's entry: no piece
      ++pieces;
      first = std::max(first, (next.directions[c][g] - warm.directions[c][g]).norm());
      second = std::max(second, (next.directions[c][g] - warm.directions[c][g] - moved).norm());
    }
  std::printf("%d pieces: directions %.2e rad from the last solution's, %.2e from the prediction\n", pieces,
              first, second);
  EXPECT_GT(pieces, 10);
  EXPECT_GT(first, 1e-5);
  EXPECT_LT(second, 1e-2 * first);
}

}  // namespace
}  // namespace contactrod
