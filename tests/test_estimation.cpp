// Estimation from the tip position (MODEL.md §8, issue 4): recovery from synthetic truth made by the
// forward model, ill-posed problems reported as such, the covariance against the tip sigma, the residual
// derivatives against finite differences, and an unreachable tip.
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <optional>

#include "contactrod/scenes/scene.hpp"
#include "contactrod/scenes/synthetic.hpp"
#include "contactrod/solver/estimator.hpp"
#include "contactrod/solver/tip_measurement.hpp"
#include "../solver/src/estimator_detail.hpp"  // the convergence tests of the estimate

namespace contactrod {
namespace {

struct Walls {
  std::vector<std::unique_ptr<WallConstraint>> owned;
  std::vector<const WallConstraint*> list;
  explicit Walls(const Scene& scene) : owned(makeConstraints(scene.environment)) {
    for (const auto& w : owned) list.push_back(w.get());
  }
};

/// An estimation scene kept in tests/data: its robot, walls, solver options and measured steps.
struct EstimationData {
  Scene scene;
  Robot robot = Robot::build(scene.robot);
  Walls walls{scene};
  ContactOptions contact;
  ForwardOptions options;
  std::vector<StepMeasurement> ms = loadMeasurements(scene);
  explicit EstimationData(const std::string& file)
      : scene(loadScene(std::string(CONTACTROD_SOURCE_DIR "/tests/data/") + file)) {
    contact.spacing = scene.solver.contact_spacing;
    options.max_step = scene.solver.max_step;
  }
  std::vector<StepEstimate> estimate(bool joint) const {
    EstimationSetup setup = scene.estimation->setup;
    setup.joint = joint;
    return Estimator(robot, options, walls.list, contact, setup).sequence(ms);
  }
};

/// The wall scene at 3.6 N, where the tip presses on the flat wall (one contact), and its truth for a
/// given stiffness scale.
struct WallScene {
  Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc_wall.yaml");
  Robot robot = Robot::build(scene.robot);
  Walls walls{scene};
  Solution truth(double stiffness_scale) const {
    LoadCase lc;
    lc.tensions = {3.6};
    lc.stiffness_scale = stiffness_scale;
    NavigationSolver solver(robot, {}, walls.list);
    return solver.step(lc);
  }
};

TEST(Estimation, NoiseFreeRecoveryOfOneContactForce) {
  const WallScene ws;
  const Robot& robot = ws.robot;
  const Walls& walls = ws.walls;
  const Solution truth = ws.truth(0.93);
  ASSERT_TRUE(truth.converged()) << truth.message;
  ASSERT_GT(truth.contacts[1].magnitude, 0.05);

  EstimationSetup setup;
  setup.stiffness_scale = Prior{1.0, 0.3, 0.2, 5.0};
  Estimator estimator(robot, {}, walls.list, {}, setup);
  StepMeasurement m;
  m.loads.tensions = {3.6};       // measured exactly (tension and stiffness scale are one direction for
  m.tension_sigma = {0.0};        // the shape: TensionAndStiffnessScaleLookTheSameToTheTip)
  m.tip = truth.tip().position;  // exact,
  m.tip_sigma = 1e-9;             // and trusted far above the priors
  const StepEstimate est = estimator.step(m, 0);
  ASSERT_EQ(est.status, EstimateStatus::Converged) << est.message;
  EXPECT_NEAR(est.loads.stiffness_scale, 0.93, 1e-6);
  for (std::size_t w = 0; w < truth.contacts.size(); ++w)
    EXPECT_NEAR(est.solution.contacts[w].magnitude, truth.contacts[w].magnitude, 1e-6 * truth.contacts[1].magnitude)
        << truth.contacts[w].id;
  ASSERT_TRUE(est.contact_uncertainty[1].magnitude_sigma.has_value());
  EXPECT_GT(*est.contact_uncertainty[1].magnitude_sigma, 0.0);
}

// An estimate that stays at its initial guess: the second step of a sequence whose stiffness the first has
// found (the prior's mean is the truth, and the tip agrees). Ceres stops at once, and the model at the
// initial guess, which ended to first order without a shape (SensitivityRequest::first_order_end), is
// solved anew for the report, with its shape and walls.
TEST(Estimation, AnEstimateAtItsInitialGuessReportsAFullSolve) {
  const WallScene ws;
  NavigationSolver truth_solver(ws.robot, {}, ws.walls.list);
  EstimationSetup setup;
  setup.stiffness_scale = Prior{1.0, 0.3, 0.2, 5.0};
  Estimator estimator(ws.robot, {}, ws.walls.list, {}, setup);
  StepEstimate est;
  Solution truth;
  for (int step = 0; step < 2; ++step) {
    LoadCase lc;
    lc.tensions = {3.5 + 0.1 * step};
    truth = truth_solver.step(lc);
    ASSERT_TRUE(truth.converged()) << truth.message;
    StepMeasurement m;
    m.loads.tensions = lc.tensions;
    m.tension_sigma = {0.0};
    m.tip = truth.tip().position;
    m.tip_sigma = 1e-6;
    est = estimator.step(m, step);
    ASSERT_EQ(est.status, EstimateStatus::Converged) << est.message;
  }
  EXPECT_EQ(est.iterations, 0);
  EXPECT_EQ(est.forward_solves, 0);  // no trial: the reported model is not a trial's
  EXPECT_FALSE(est.solution.first_order);
  EXPECT_EQ(est.solution.nodes.size(), truth.nodes.size());
  EXPECT_FALSE(est.solution.guides.empty());
  EXPECT_LT((est.solution.tip().position - truth.tip().position).norm(), 1e-12);
  ASSERT_EQ(est.solution.contacts.size(), truth.contacts.size());
  for (std::size_t w = 0; w < truth.contacts.size(); ++w)
    EXPECT_NEAR(est.solution.contacts[w].magnitude, truth.contacts[w].magnitude, 1e-9) << truth.contacts[w].id;
}

// Scaling the tension and every stiffness by the same factor scales every load of the contact equilibrium
// with it and leaves the strains, hence the shape, unchanged: from the tip alone the two are one direction.
// The observability says so (tip rank 1 of 2) and the priors decide between them.
TEST(Estimation, TensionAndStiffnessScaleLookTheSameToTheTip) {
  const WallScene ws;
  const Robot& robot = ws.robot;
  const Walls& walls = ws.walls;
  const Solution truth = ws.truth(1.0);
  ASSERT_TRUE(truth.converged()) << truth.message;
  EstimationSetup setup;
  setup.stiffness_scale = Prior{1.1, 0.1, 0.2, 5.0};
  Estimator estimator(robot, {}, walls.list, {}, setup);
  StepMeasurement m;
  m.loads.tensions = {3.6};
  m.tension_sigma = {0.1};
  m.tip = truth.tip().position;
  m.tip_sigma = 1e-7;
  const StepEstimate est = estimator.step(m, 0);
  ASSERT_EQ(est.status, EstimateStatus::Converged) << est.message;
  EXPECT_EQ(est.observability.rank, 2);
  EXPECT_EQ(est.observability.tip_rank, 1);
  EXPECT_NEAR(est.loads.tensions[0] / est.loads.stiffness_scale, 3.6, 1e-5);  // the ratio is what the tip sees
  EXPECT_LT((est.solution.tip().position - truth.tip().position).norm(), 1e-9);
}

class ExpOne : public ::testing::Test {
 protected:
  void SetUp() override {
    scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/exp1_point_loads.yaml");
    robot.emplace(Robot::build(scene.robot));
  }
  /// The tip under a 196 mN load at 24.5 mm along -x (step 1 of the scene) at 2.6 N.
  Vec3 trueTip() const {
    LoadCase lc;
    lc.tensions = {2.6};
    lc.point_loads = {PointLoad{24.5e-3, Vec3(-0.1962, 0.0, 0.0)}};
    const Solution sol = ForwardSolver(*robot).solve(lc);
    EXPECT_TRUE(sol.converged());
    return sol.tip().position;
  }
  static FreeLoad load(const std::string& id, double a, double b, double sigma = 0.0) {
    FreeLoad f;
    f.id = id;
    f.s_min = a;
    f.s_max = b;
    f.direction = Vec3(-1.0, 0.0, 0.0);
    f.magnitude_sigma = sigma;
    return f;
  }
  StepEstimate estimate(const EstimationSetup& setup, const Vec3& tip, double sigma) const {
    Estimator estimator(*robot, {}, {}, {}, setup);
    StepMeasurement m;
    m.loads.tensions = {2.6};
    m.tension_sigma = {0.0};
    m.tip = tip;
    m.tip_sigma = sigma;
    return estimator.step(m, 0);
  }
  Scene scene;
  std::optional<Robot> robot;
};

TEST_F(ExpOne, RecoversASingleFreeLoadMagnitudeAndLocation) {
  EstimationSetup setup;
  setup.free_loads = {load("weight", 21.72e-3, 26.08e-3)};  // anywhere on section C
  const StepEstimate est = estimate(setup, trueTip(), 1e-9);
  ASSERT_EQ(est.status, EstimateStatus::Converged) << est.message;
  ASSERT_EQ(est.free_loads.size(), 1u);
  EXPECT_NEAR(est.free_loads[0].magnitude, 0.1962, 1e-6 * 0.1962);
  EXPECT_NEAR(est.free_loads[0].location, 24.5e-3, 1e-6 * 24.5e-3);
  EXPECT_EQ(est.observability.rank, 2);
}

TEST_F(ExpOne, TwoFreeLoadsFromTheTipAloneWithoutAPriorAreIllPosed) {
  EstimationSetup setup;
  setup.free_loads = {load("a", 13e-3, 21.72e-3), load("b", 21.72e-3, 26.08e-3)};
  const StepEstimate est = estimate(setup, trueTip(), 1e-4);
  EXPECT_EQ(est.status, EstimateStatus::IllPosed) << est.message;
  EXPECT_LT(est.observability.rank, est.observability.parameters);
  for (const FreeLoadEstimate& f : est.free_loads) EXPECT_FALSE(f.magnitude_sigma.has_value()) << f.id;
}

TEST_F(ExpOne, CovarianceShrinksWithTheTipSigma) {
  EstimationSetup setup;
  setup.free_loads = {load("weight", 21.72e-3, 26.08e-3)};
  const Vec3 tip = trueTip();
  const StepEstimate wide = estimate(setup, tip, 1e-4), narrow = estimate(setup, tip, 1e-5);
  ASSERT_EQ(wide.status, EstimateStatus::Converged) << wide.message;
  ASSERT_EQ(narrow.status, EstimateStatus::Converged) << narrow.message;
  // Without priors the covariance is (J^T J)^-1 sigma^2: a tenth of the sigma, a tenth of the spread.
  ASSERT_TRUE(wide.free_loads[0].magnitude_sigma && narrow.free_loads[0].magnitude_sigma);
  EXPECT_NEAR(*narrow.free_loads[0].magnitude_sigma / *wide.free_loads[0].magnitude_sigma, 0.1, 1e-3);
  EXPECT_NEAR(*narrow.free_loads[0].location_sigma / *wide.free_loads[0].location_sigma, 0.1, 1e-3);
}

TEST_F(ExpOne, AnUnreachableTipIsReportedNotCrashed) {
  EstimationSetup setup;
  setup.free_loads = {load("weight", 21.72e-3, 26.08e-3, 0.5)};
  const StepEstimate est = estimate(setup, trueTip() + Vec3(0.0, 0.0, 8e-3), 1e-4);  // 8 mm beyond the tip
  // An 8 mm axial stretch no load can give. The fit crawls towards the closest reachable tip (here it
  // stops at its iteration limit) and reports the residual in sigma either way, never a converged status.
  EXPECT_TRUE(est.status == EstimateStatus::Inconsistent || est.status == EstimateStatus::NotConverged)
      << toString(est.status) << ": " << est.message;
  EXPECT_GT(est.tip_residual.norm(), 5.0 * 1e-4);
  EXPECT_NE(est.message.find("sigma"), std::string::npos) << est.message;
}

/// The tip-residual tests' step of vsnc_wall: priors on friction and stiffness scale, a tip near the wall.
EstimationSetup wallStepPriors() {
  EstimationSetup setup;
  setup.friction = Prior{0.1, 0.05, 0.0, 0.9};
  setup.stiffness_scale = Prior{1.0, 0.1};
  return setup;
}
StepMeasurement wallStepMeasurement() {
  StepMeasurement m;
  m.loads.tensions = {3.6};
  m.tension_sigma = {0.1};
  m.tip = Vec3(4e-3, 0.0, 24e-3);
  m.tip_sigma = 1e-4;
  return m;
}

// The tip residual's Jacobian (implicit-function theorem through the contact equilibrium) against finite
// differences, for every kind of uncertain quantity at once (tension, friction, stiffness scale, the three
// components of a free force and its location); the prior residual is Ceres' NormalPrior (linear, its
// derivative is its A).
TEST(EstimationResiduals, TipResidualDerivativesMatchFiniteDifferences) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc_wall.yaml");
  const Robot robot = Robot::build(scene.robot);
  const Walls walls(scene);
  EstimationSetup setup = wallStepPriors();
  FreeLoad f;
  f.id = "push";
  f.s_min = 14e-3;
  f.s_max = 20e-3;
  f.magnitude_sigma = 0.1;  // free direction: three force components
  setup.free_loads = {f};
  const StepMeasurement m = wallStepMeasurement();
  const UncertainParameters params(setup, setup.friction, setup.stiffness_scale, m, 0);
  ASSERT_EQ(params.size(), 7);
  std::vector<double> theta = {3.6, 0.1, 1.02, -0.03, 0.01, 0.02, 17.3e-3};
  NavigationSolver nav(robot, {}, walls.list);
  ASSERT_TRUE(nav.step(params.apply(theta.data())).converged());
  const ContactSet contacts = nav.contactSet();
  ForwardOptions tight;  // re-solves converged far below the differences' steps
  tight.tolerance = 1e-13;
  const ForwardSolver solver(robot, tight);
  TipMeasurementCost cost(solver, &contacts, params, m.tip, m.tip_sigma, nav.warmStart());
  // The tip's direction too (a 5-DOF sensor's axis), 0.01 rad: three more residuals, from the tip tangent's
  // derivative rows of the same passes.
  cost.measureDirection(Vec3(0.6, 0.1, -0.8), 0.01);
  ASSERT_EQ(cost.num_residuals(), 6);
  // Central differences of full re-solves, steps of 1e-5 of each quantity's scale.
  const double scale[] = {3.6, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-2};
  const double* blocks[] = {theta.data()};
  double residual[6], jacobian[6 * 7];
  double* jacobians[] = {jacobian};
  ASSERT_TRUE(cost.Evaluate(blocks, residual, jacobians));
  for (int k = 0; k < 7; ++k) {
    const double h = 1e-5 * scale[k];
    std::vector<double> up = theta, down = theta;
    up[k] += h;
    down[k] -= h;
    double r_up[6], r_down[6];
    const double* b_up[] = {up.data()};
    const double* b_down[] = {down.data()};
    ASSERT_TRUE(cost.Evaluate(b_up, r_up, nullptr) && cost.Evaluate(b_down, r_down, nullptr));
    for (int block = 0; block < 2; ++block) {  // the tip position's rows, then the direction's
      Vec3 fd, ad;
      for (int i = 0; i < 3; ++i) {
        fd[i] = (r_up[3 * block + i] - r_down[3 * block + i]) / (2.0 * h);
        ad[i] = jacobian[(3 * block + i) * 7 + k];
      }
      EXPECT_LT((fd - ad).norm(), 1e-5 * fd.norm() + 1e-6)
          << params.entries()[k].name << (block ? " (direction)" : " (position)") << ": fd " << fd.transpose()
          << " analytic " << ad.transpose();
      EXPECT_GT(ad.norm(), 0.0) << params.entries()[k].name << " block " << block;
    }
  }
}

/// The wall scene's step of wallStepMeasurement with its quantities (tension, friction, stiffness scale).
struct WallStep {
  Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc_wall.yaml");
  Robot robot = Robot::build(scene.robot);
  Walls walls{scene};
  EstimationSetup setup = wallStepPriors();
  StepMeasurement m = wallStepMeasurement();
  UncertainParameters params{setup, setup.friction, setup.stiffness_scale, m, 0};
};

// After its last step Ceres returns the point before it and asks again for its derivatives (so do the
// observability and the covariance): the cost remembers its last two equilibria with their derivatives,
// and gives back the same numbers without solving again; a third theta replaces the older one.
TEST(EstimationResiduals, TipCostRemembersItsLastTwoEquilibria) {
  const WallStep step;
  const Robot& robot = step.robot;
  const Walls& walls = step.walls;
  const StepMeasurement& m = step.m;
  const UncertainParameters& params = step.params;
  ASSERT_EQ(params.size(), 3);
  std::vector<double> a = {3.6, 0.1, 1.0}, b = {3.6, 0.11, 1.0}, c = {3.6, 0.1, 1.01};
  NavigationSolver nav(robot, {}, walls.list);
  ASSERT_TRUE(nav.step(params.apply(a.data())).converged());
  const ContactSet contacts = nav.contactSet();
  const ForwardSolver solver(robot);
  TipMeasurementCost cost(solver, &contacts, params, m.tip, m.tip_sigma, nav.warmStart());
  auto evaluate = [&](const std::vector<double>& theta, double* r, double* jac) {
    const double* blocks[] = {theta.data()};
    double* jacobians[] = {jac};
    return cost.Evaluate(blocks, r, jac ? jacobians : nullptr);
  };
  double r_a[3], j_a[9], r[3], j[9];
  ASSERT_TRUE(evaluate(a, r_a, j_a));
  ASSERT_TRUE(evaluate(b, r, nullptr));
  EXPECT_EQ(cost.forwardSolves(), 2);
  ASSERT_TRUE(evaluate(a, r, j));  // remembered, derivatives included
  EXPECT_EQ(cost.forwardSolves(), 2);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(r[i], r_a[i]);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(j[i], j_a[i]);
  ASSERT_TRUE(evaluate(c, r, nullptr));  // replaces b, the older one
  ASSERT_TRUE(evaluate(a, r, nullptr));
  EXPECT_EQ(cost.forwardSolves(), 3);
  ASSERT_TRUE(evaluate(b, r, nullptr));
  EXPECT_EQ(cost.forwardSolves(), 4);
}

/// r(theta) = A theta - b with a residual orthogonal to the range of A at the least-squares solution.
class LinearResidual : public ceres::SizedCostFunction<3, 2> {
 public:
  bool Evaluate(double const* const* p, double* r, double** jac) const override {
    const Eigen::Map<const Eigen::Vector2d> theta(p[0]);
    Eigen::Map<Eigen::Vector3d> residual(r);
    residual = A() * theta - b();
    if (jac && jac[0]) {
      Eigen::Map<Eigen::Matrix<double, 3, 2, Eigen::RowMajor>> jacobian(jac[0]);
      jacobian = A();
    }
    return true;
  }
  static Eigen::Matrix<double, 3, 2> A() { return (Eigen::Matrix<double, 3, 2>() << 2, 0, 0, 1, 0, 0).finished(); }
  static Eigen::Vector3d b() { return {2.0, 3.0, 0.5}; }  // optimum (1, 3), residual (0, 0, -0.5) there
};

// The predicted test ends the solve exactly when the Gauss-Newton step would lower 1/2 chi^2 by less than
// kChiSquareChange / 2 (5e-9), whatever the cost left that no step can remove.
TEST(EstimationConvergence, EndsWhenNoStepOfTheModelCanChangeTheChiSquare) {
  const LinearResidual cost;
  auto verdict = [&](double dx) {
    const double theta[] = {1.0 + dx, 3.0};  // the Gauss-Newton step removes 1/2 (2 dx)^2
    estimation_detail::PredictedChiSquareConvergence test({&cost}, theta, 2);
    return test(ceres::IterationSummary{});
  };
  const double limit = 0.5 * estimation_detail::ChiSquareConvergence::kChiSquareChange;  // 1/2 (2 dx)^2
  EXPECT_EQ(verdict(0.0), ceres::SOLVER_TERMINATE_SUCCESSFULLY);  // cost 0.125 left, none removable
  EXPECT_EQ(verdict(0.99 * std::sqrt(limit / 2.0)), ceres::SOLVER_TERMINATE_SUCCESSFULLY);
  EXPECT_EQ(verdict(1.01 * std::sqrt(limit / 2.0)), ceres::SOLVER_CONTINUE);
  EXPECT_EQ(verdict(1e-2), ceres::SOLVER_CONTINUE);
}

// The stall test ends a solve whose trust region has closed and whose lowest 1/2 chi^2 came down by less
// than kChange over the last kWindow iterations (a kink of the tip map); it never ends one whose trust region
// is open (a smooth minimum: ChiSquareConvergence's), nor one that still gains, however slowly it started.
TEST(EstimationConvergence, EndsAStallOnAKinkButNotASolveThatStillGains) {
  using estimation_detail::ChiSquareStall;
  constexpr int W = ChiSquareStall::kWindow;
  const double open = estimation_detail::ChiSquareConvergence::kOpenTrustRegion;
  // Runs the test over iterations of the given costs and radii (step k taken when its cost is below every
  // cost before it, as with Ceres' monotonic steps; iteration 0 is "successful"); returns the iteration it
  // ends at, or -1.
  auto endsAt = [](const std::vector<double>& costs, const std::vector<double>& radii) {
    ChiSquareStall stall;
    for (std::size_t k = 0; k < costs.size(); ++k) {
      ceres::IterationSummary s;
      s.iteration = static_cast<int>(k);
      s.cost = costs[k];
      s.step_is_successful = k == 0 || costs[k] < *std::min_element(costs.begin(), costs.begin() + static_cast<long>(k));
      s.trust_region_radius = radii[k];
      if (stall(s) == ceres::SOLVER_TERMINATE_SUCCESSFULLY) return static_cast<int>(k);
    }
    return -1;
  };
  // Case 1's second step (session 27's trace): gains of 3e-4, 1.2e-4, 8e-5 ... as the radius shrinks.
  std::vector<double> kink = {0.3642}, shrinking = {open};
  for (int k = 1; k < 40; ++k) {
    kink.push_back(kink.back() - 3e-4 / k);
    shrinking.push_back(shrinking.back() * 0.6);
  }
  // The window's gain 3e-4 (1/14 + ... + 1/18) = 9.4e-5 first falls below kChange at iteration 18 (3e-4
  // (1/13 + ... + 1/17) = 1.01e-4 at 17); the radius is closed from iteration 3.
  EXPECT_EQ(endsAt(kink, shrinking), 18);
  // The same costs with the radius open: a smooth minimum's, not ended here.
  EXPECT_EQ(endsAt(kink, std::vector<double>(kink.size(), 10.0 * open)), -1);
  // Refused steps gain nothing: with the radius closed, refused steps and one taken step of 1e-5 in the
  // window (iterations 2 to 6) end the solve at 6.
  const std::vector<double> refused = {1.0, 0.5, 0.6, 0.6, 0.5 - 1e-5, 0.7, 0.6, 0.55, 0.6};
  EXPECT_EQ(endsAt(refused, std::vector<double>(refused.size(), 1.0)), 6);
  // Without that taken step the window holds none: not a stall (the next test).
  std::vector<double> untaken = refused;
  untaken[4] = 0.6;
  EXPECT_EQ(endsAt(untaken, std::vector<double>(untaken.size(), 1.0)), -1);
  // But steps that are only refused from the start (Ceres' radius halving from its initial 1e4 with each,
  // the candidates' cost DBL_MAX where the trial's solve failed) are a solve that has not begun: not a stall.
  const std::vector<double> never = {312.7, DBL_MAX, 400.0, DBL_MAX, DBL_MAX, 350.0, DBL_MAX, DBL_MAX};
  const std::vector<double> halving = {open, 5e3, 1250.0, 156.0, 9.8, 0.3, 5e-3, 4e-5};
  EXPECT_EQ(endsAt(never, halving), -1);
  // Nor is a solve that still gains 1e-3 on every other step, the steps between refused as failures.
  std::vector<double> alternating = {1.0}, alternating_radii = {open};
  for (int k = 1; k < 30; ++k) {
    alternating.push_back(k % 2 ? DBL_MAX : 1.0 - 1e-3 * k / 2);
    alternating_radii.push_back(1.0);
  }
  EXPECT_EQ(endsAt(alternating, alternating_radii), -1);
  // A closed radius and a window gaining 2 kChange: not a stall.
  std::vector<double> gaining = {1.0};
  for (int k = 1; k < 20; ++k) gaining.push_back(gaining.back() - 2.0 * ChiSquareStall::kChange / W);
  EXPECT_EQ(endsAt(gaining, std::vector<double>(gaining.size(), 1.0)), -1);
}

// The estimate's first evaluation is at the initial guess, where the navigation solver has just solved the
// model: the cost takes that solution (remember) and solves nothing for it.
TEST(EstimationResiduals, TipCostTakesTheModelAtTheStartWithoutSolving) {
  const WallStep step;
  const Robot& robot = step.robot;
  const Walls& walls = step.walls;
  const StepMeasurement& m = step.m;
  const UncertainParameters& params = step.params;
  std::vector<double> a = {3.6, 0.1, 1.0};
  NavigationSolver nav(robot, {}, walls.list);
  const Solution at_a = nav.step(params.apply(a.data()));
  ASSERT_TRUE(at_a.converged());
  const ContactSet contacts = nav.contactSet();
  const ForwardSolver solver(robot);
  TipMeasurementCost cost(solver, &contacts, params, m.tip, m.tip_sigma, nav.warmStart());
  cost.remember(a.data(), at_a);
  const double* blocks[] = {a.data()};
  double r[3], j[9];
  double* jacobians[] = {j};
  ASSERT_TRUE(cost.Evaluate(blocks, r, jacobians));
  EXPECT_EQ(cost.forwardSolves(), 0);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(r[i], (at_a.tip().position[i] - m.tip[i]) / m.tip_sigma);
  // The derivatives are those of the equilibrium solved afresh.
  TipMeasurementCost fresh(solver, &contacts, params, m.tip, m.tip_sigma, nav.warmStart());
  double r_f[3], j_f[9];
  double* jacobians_f[] = {j_f};
  ASSERT_TRUE(fresh.Evaluate(blocks, r_f, jacobians_f));
  EXPECT_EQ(fresh.forwardSolves(), 1);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r[i], r_f[i], 1e-9);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(j[i], j_f[i], 1e-9 * std::abs(j_f[i]) + 1e-9);
}

// Along a sequence the model of a step starts from the last two estimates continued along the measured
// loads, with the part of their change that theta caused taken out by the sensitivities
// (predictAlongSequence): on a smooth path (an insertion at a steady rate while the tension and the friction
// change) its error is of second order, far below the distance from the last estimate.
TEST(EstimationSequence, PredictedStartIsOfSecondOrderAlongTheMeasuredLoads) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc_wall.yaml");
  const Robot robot = Robot::build(scene.robot);
  const Walls walls(scene);
  const ContactSet contacts(robot, walls.list, scene.solver.contact_spacing);
  const ForwardSolver solver(robot);
  ParameterSeeds seeds;
  seeds.tension = {0};
  seeds.friction = 1;
  seeds.stiffness_scale = 2;
  const std::vector<std::vector<double>> thetas = {{3.6, 0.12, 1.0}, {3.62, 0.121, 1.002}, {3.64, 0.121, 1.002}};
  std::vector<EstimatedState> states;
  WarmStart warm;
  for (int k = 0; k < 3; ++k) {
    EstimatedState e;
    e.measured.base_position = Vec3(0.0, 0.0, 20e-6 * k);  // an insertion of 20 um per step
    LoadCase lc = e.measured;
    lc.tensions = {thetas[k][0]};
    lc.friction = thetas[k][1];
    lc.stiffness_scale = thetas[k][2];
    ASSERT_TRUE(solver.solve(lc, warm, &contacts).converged());
    e.state = warm;
    e.nodes = contacts;
    e.names = {"tension", "friction", "stiffness_scale"};
    e.theta = thetas[k];
    e.sensitivity = solver.sensitivity(lc, warm, &contacts, seeds, 3);
    ASSERT_TRUE(e.sensitivity.ok) << e.sensitivity.message;
    states.push_back(e);
  }
  const double L = robot.length();
  const std::optional<WarmStart> start = estimation_detail::predictAlongSequence(
      states[0], states[1], states[2].measured, thetas[2], L, solver.forceScale(), solver.momentScale());
  ASSERT_TRUE(start.has_value());
  const WarmStart &b = states[1].state, &c = states[2].state;
  auto distance = [&](const WarmStart& x) {
    double d = ((x.E0 - c.E0) / solver.forceScale()).norm() + ((x.M0 - c.M0) / solver.momentScale()).norm();
    for (std::size_t i = 0; i < c.contact_forces.size(); ++i)
      d += std::abs(x.contact_forces[i] - c.contact_forces[i]) / solver.forceScale();
    return d;
  };
  ASSERT_GT(distance(b), 1e-3);
  EXPECT_LT(distance(*start), 0.05 * distance(b)) << distance(*start) << " vs " << distance(b);
  // The cable pieces' directions too (through Sensitivity::directions).
  auto directionDistance = [&](const WarmStart& x) {
    double d = 0.0;
    for (std::size_t k = 0; k < c.directions.size(); ++k)
      for (std::size_t g = 0; g < c.directions[k].size(); ++g)
        d = std::max(d, (x.directions[k][g] - c.directions[k][g]).norm());
    return d;
  };
  ASSERT_GT(directionDistance(b), 1e-5);
  EXPECT_LT(directionDistance(*start), 0.05 * directionDistance(b))
      << directionDistance(*start) << " vs " << directionDistance(b);
  std::printf("predicted start: z %.2e vs %.2e, directions %.2e vs %.2e rad\n", distance(*start), distance(b),
              directionDistance(*start), directionDistance(b));
  // Not on a straight path of the measured loads: no prediction.
  LoadCase sideways = states[2].measured;
  sideways.base_position.x() = 20e-6;
  EXPECT_FALSE(estimation_detail::predictAlongSequence(states[0], states[1], sideways, thetas[2], L,
                                                       solver.forceScale(), solver.momentScale()));
}

// The model at an estimate is the trial solve's equilibrium there. NavigationSolver::adopt makes it the start
// of a step: at the adopted loads on the same candidate nodes the step converges at its first pass, to the
// solution the sequence reaches by itself; a state on other candidate nodes is not taken.
// NavigationSolver::accept takes it as the step itself when the step would place the same nodes.
TEST(EstimationResiduals, AnEquilibriumSolvedElsewhereIsTheStepOrItsStart) {
  const WallStep step;
  const Robot& robot = step.robot;
  const Walls& walls = step.walls;
  const UncertainParameters& params = step.params;
  std::vector<double> a = {3.6, 0.1, 1.0}, b = {3.6, 0.12, 0.97};
  NavigationSolver nav(robot, {}, walls.list);
  ASSERT_TRUE(nav.step(params.apply(a.data())).converged());
  const ContactSet contacts = nav.contactSet();
  WarmStart at_b = nav.warmStart();
  ASSERT_TRUE(ForwardSolver(robot).solve(params.apply(b.data()), at_b, &contacts).converged());

  NavigationSolver itself = nav, adopted = nav, elsewhere = nav;
  const Solution reference = itself.step(params.apply(b.data()));
  ASSERT_TRUE(reference.converged()) << reference.message;
  ASSERT_GT(reference.iterations, 1);
  ASSERT_GT(reference.contacts[1].magnitude, 0.05);  // on the wall

  adopted.adopt(at_b, params.apply(b.data()), contacts);
  const Solution from_adopted = adopted.step(params.apply(b.data()));
  ASSERT_TRUE(from_adopted.converged()) << from_adopted.message;
  EXPECT_EQ(from_adopted.iterations, 0);
  EXPECT_LT((from_adopted.tip().position - reference.tip().position).norm(), 1e-12);
  EXPECT_NEAR(from_adopted.contacts[1].magnitude, reference.contacts[1].magnitude, 1e-9);

  const ContactSet other(robot, walls.list, robot.length() / 50.0);  // other candidate nodes
  ASSERT_FALSE(other.sameNodes(contacts));
  elsewhere.adopt(at_b, params.apply(b.data()), other);
  const Solution ignored = elsewhere.step(params.apply(b.data()));
  EXPECT_EQ(ignored.iterations, reference.iterations);
  EXPECT_EQ(ignored.tip().position, reference.tip().position);

  // accept: the solution solved elsewhere is the step, every wall reported, and the sequence goes on from it
  // as from the step itself.
  WarmStart state_b = nav.warmStart();
  const Solution solved_b = ForwardSolver(robot).solve(params.apply(b.data()), state_b, &contacts);
  NavigationSolver accepted = nav;
  const Solution taken = accepted.accept(solved_b, state_b, params.apply(b.data()), contacts);
  ASSERT_TRUE(taken.converged());
  ASSERT_EQ(taken.contacts.size(), reference.contacts.size());
  EXPECT_LT((taken.tip().position - reference.tip().position).norm(), 1e-12);
  for (std::size_t w = 0; w < taken.contacts.size(); ++w) {
    EXPECT_EQ(taken.contacts[w].id, reference.contacts[w].id);
    EXPECT_NEAR(taken.contacts[w].magnitude, reference.contacts[w].magnitude, 1e-9);
    EXPECT_NEAR(taken.contacts[w].min_gap, reference.contacts[w].min_gap, 1e-12);
  }
  std::vector<double> c = {3.7, 0.12, 0.97};
  const Solution next_taken = accepted.step(params.apply(c.data()));
  const Solution next_itself = itself.step(params.apply(c.data()));
  ASSERT_TRUE(next_taken.converged() && next_itself.converged());
  EXPECT_LT((next_taken.tip().position - next_itself.tip().position).norm(), 1e-12);
  // On other nodes than the step's, the step is solved from it.
  NavigationSolver refused = nav;
  const Solution solved = refused.accept(solved_b, state_b, params.apply(b.data()), other);
  EXPECT_EQ(solved.iterations, reference.iterations);
}

}  // namespace
}  // namespace contactrod

namespace contactrod {
namespace {

// The joint estimate recovers the sequence constants from exact tips of a free-space ramp: friction and
// stiffness scale are shared by every step, the tensions measured at their true values and trusted (tension
// and stiffness scale are one direction for the shape, so the tension's sigma sets how well the stiffness
// scale can be known: with 0.05 N its prior would pull it 1.3e-3 towards 1).
// The reported 1-sigma is the width of the objective (issue 4 item 3: honest about uncertainty). Near its
// minimum the objective chi^2 (tips and priors, twice Ceres's cost) of a Gaussian posterior rises by 1 when
// one quantity is held one marginal sigma away from its estimate and every other is estimated anew: the
// profile of chi^2 (Press et al., Numerical Recipes, 3rd ed., 15.6.5). Checked on a joint estimate of
// three free-space steps with noisy tips, for both sequence constants and for one step's own tension; the
// mean of the two sides cancels the profile's cubic term. Measured: friction 1.014 / 0.835, stiffness
// scale 0.931 / 0.967, tension 1.004 / 0.972. The Gauss-Newton covariance (J^T J)^-1 leaves out the
// residuals' curvature, which with noisy tips makes the sigmas of the constants a few per cent narrow; a
// covariance scaled by the cost's factor 1/2 would read 0.5 or 2, one without the priors more than 1.
TEST(EstimationUncertainty, JointSigmasAreTheWidthOfTheChiSquareProfile) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  const ForwardSolver truth_solver(robot);
  const double tip_sigma = 1e-4, tension_sigma = 0.05;
  const std::vector<double> tensions = {1.5, 2.2, 2.9};
  const Vec3 noise[3] = {{0.8e-4, -0.4e-4, -0.6e-4}, {-0.5e-4, 0.7e-4, 0.9e-4}, {1.1e-4, 0.2e-4, -0.3e-4}};
  std::vector<StepMeasurement> measured;
  for (std::size_t i = 0; i < tensions.size(); ++i) {
    LoadCase lc;
    lc.tensions = {tensions[i]};
    lc.friction = 0.05;
    lc.stiffness_scale = 0.9;
    const Solution sol = truth_solver.solve(lc);
    ASSERT_TRUE(sol.converged()) << sol.message;
    StepMeasurement m;
    m.loads.tensions = {tensions[i]};
    m.tension_sigma = {tension_sigma};
    m.tip = sol.tip().position + noise[i];
    m.tip_sigma = tip_sigma;
    measured.push_back(m);
  }
  const Prior friction{0.15, 0.1, 0.0, 0.9}, stiffness{1.0, 0.1, 0.2, 5.0};
  auto sq = [](double x) { return x * x; };
  // chi^2 of an estimate under the full objective's priors, whichever quantities it held fixed.
  auto chiSquare = [&](const std::vector<StepEstimate>& est) {
    double c = sq((*est[0].loads.friction - friction.mean) / friction.sigma) +
               sq((est[0].loads.stiffness_scale - stiffness.mean) / stiffness.sigma);
    for (std::size_t i = 0; i < est.size(); ++i)
      c += est[i].tip_residual.squaredNorm() / sq(tip_sigma) +
           sq((est[i].loads.tensions[0] - measured[i].loads.tensions[0]) / tension_sigma);
    return c;
  };
  // The joint estimate with the friction and the stiffness scale as priors or held at given values.
  auto estimate = [&](std::optional<double> mu, std::optional<double> kappa, const std::vector<StepMeasurement>& ms) {
    EstimationSetup setup;
    setup.joint = true;
    std::vector<StepMeasurement> held = ms;
    if (mu) {
      for (StepMeasurement& m : held) m.loads.friction = *mu;
    } else {
      setup.friction = friction;
    }
    if (kappa) {
      for (StepMeasurement& m : held) m.loads.stiffness_scale = *kappa;
    } else {
      setup.stiffness_scale = stiffness;
    }
    Estimator estimator(robot, {}, {}, {}, setup);
    std::vector<StepEstimate> est = estimator.sequence(held);
    for (const StepEstimate& e : est) EXPECT_EQ(e.status, EstimateStatus::Converged) << e.message;
    return est;
  };
  auto sigmaOf = [](const StepEstimate& e, const std::string& name) {
    for (const EstimatedQuantity& q : e.quantities)
      if (q.name == name && q.sigma) return *q.sigma;
    ADD_FAILURE() << "no sigma for " << name;
    return 0.0;
  };
  const std::vector<StepEstimate> best = estimate(std::nullopt, std::nullopt, measured);
  ASSERT_EQ(best.size(), 3u);
  const double chi2 = chiSquare(best), mu = *best[0].loads.friction, kappa = best[0].loads.stiffness_scale;
  const double s_mu = sigmaOf(best[0], "friction"), s_kappa = sigmaOf(best[0], "stiffness_scale");
  const double tension = best[1].loads.tensions[0], s_tension = sigmaOf(best[1], "tension[0]");
  std::printf("  estimate: friction %.4f +- %.4f, stiffness scale %.4f +- %.4f, tension[1] %.4f +- %.4f N, "
              "chi2 %.4f\n", mu, s_mu, kappa, s_kappa, tension, s_tension, chi2);
  ASSERT_GT(mu - s_mu, friction.lower);  // both sides of the profile inside the bounds
  double rise[3][2];
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? -1.0 : 1.0;
    rise[0][side] = chiSquare(estimate(mu + sign * s_mu, std::nullopt, measured)) - chi2;
    rise[1][side] = chiSquare(estimate(std::nullopt, kappa + sign * s_kappa, measured)) - chi2;
    // Step 1's tension held at its estimate +- sigma: measured there exactly, its prior term added back.
    std::vector<StepMeasurement> held = measured;
    held[1].loads.tensions = {tension + sign * s_tension};
    held[1].tension_sigma = {0.0};
    std::vector<StepEstimate> est = estimate(std::nullopt, std::nullopt, held);
    est[1].loads.tensions = held[1].loads.tensions;
    rise[2][side] = chiSquare(est) - chi2;
  }
  const char* names[3] = {"friction", "stiffness scale", "tension[1]"};
  for (int q = 0; q < 3; ++q) {
    std::printf("  %s held at -1 / +1 sigma: chi2 rises by %.4f / %.4f\n", names[q], rise[q][0], rise[q][1]);
    EXPECT_NEAR(0.5 * (rise[q][0] + rise[q][1]), 1.0, 0.1) << names[q];
    for (double r : rise[q]) EXPECT_NEAR(r, 1.0, 0.25) << names[q];
  }
}

// Synthetic measured tensions (`synth --tension-noise`): Gaussian with the given sigma, drawn from a stream
// of their own, so that a seed's tips are the same with or without them; their sigma becomes the
// estimation block's tension_sigma, and every step keeps the true path's hysteresis branch (a noisy
// tension that falls would otherwise make a held step unloading).
TEST(Synthetic, NoisyTensionsHaveTheirSigmaAndLeaveTheTipsAlone) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/case1_point_plane.yaml");  // 4.2 N held from step 2
  const double sigma = 0.02;
  double sum = 0.0, sum2 = 0.0;
  int count = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const std::vector<std::vector<double>> measured = noisyTensions(scene, sigma, seed);
    ASSERT_EQ(measured.size(), scene.steps.size());
    EXPECT_EQ(measured, noisyTensions(scene, sigma, seed));  // deterministic
    for (std::size_t i = 0; i < measured.size(); ++i) {
      const double e = measured[i][0] - scene.steps[i].tensions[0];
      EXPECT_NE(e, 0.0);
      sum += e;
      sum2 += e * e;
      ++count;
    }
  }
  const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
  std::printf("  %d draws: mean %.4f N, sd %.4f N (sigma %.4f N)\n", count, mean, sd, sigma);
  EXPECT_LT(std::abs(mean), 4.0 * sigma / std::sqrt(count));
  EXPECT_NEAR(sd, sigma, 0.2 * sigma);  // 140 draws: the sd of a sample sd is 6 %
  EXPECT_EQ(noisyTensions(scene, 0.0, 3)[2], scene.steps[2].tensions);

  std::vector<Vec3> tips;
  for (std::size_t i = 0; i < scene.steps.size(); ++i) tips.push_back(Vec3(4e-3, 0.0, 22e-3 + 1e-4 * static_cast<double>(i)));
  SyntheticTruth exact, noisy;
  exact.tip_noise = noisy.tip_noise = 1e-4;
  exact.seed = noisy.seed = 5;
  noisy.tension_noise = sigma;
  const std::vector<Vec3> measured_tips = noisyTips(tips, 1e-4, 5);
  const Scene a = parseScene(estimationSceneYaml(scene, measured_tips, exact), "exact.yaml");
  const Scene b = parseScene(estimationSceneYaml(scene, measured_tips, noisy), "noisy.yaml");
  const std::vector<std::vector<double>> drawn = noisyTensions(scene, sigma, 5);
  const std::vector<LoadCase> true_cases = loadCases(scene), cases = loadCases(b);
  ASSERT_EQ(cases.size(), true_cases.size());
  bool falls = false;  // some measured tension falls where the true one does not
  for (std::size_t i = 1; i < drawn.size(); ++i)
    falls = falls || (drawn[i][0] < drawn[i - 1][0] && true_cases[i].branch == Branch::Loading);
  EXPECT_TRUE(falls);
  ASSERT_TRUE(a.estimation && b.estimation);
  EXPECT_EQ(b.estimation->tension_sigma, sigma);
  EXPECT_NE(a.estimation->tension_sigma, sigma);
  for (std::size_t i = 0; i < scene.steps.size(); ++i) {
    EXPECT_EQ(*a.steps[i].tip, *b.steps[i].tip);
    EXPECT_EQ(a.steps[i].tensions, scene.steps[i].tensions);
    EXPECT_EQ(b.steps[i].tensions, drawn[i]);
    EXPECT_EQ(cases[i].branch, true_cases[i].branch) << "step " << i;
  }
}

// The contact equilibria at given quantities need not be unique, and a warm start follows the branch of the
// step before. In this prior-drawn case 1 sequence (tests/data, from accuracy_benchmark --truth-from-priors,
// seed 18) the last step's sequential estimate is inconsistent: warm-started along the sequence its model
// rests on the wall alone, more than 5 sigma from the tip. The joint estimate starts that step's model from
// the contact-free shape instead (StepEstimate::restarted), and reaches its tip (0.25 mm, 2.5 sigma); the
// other steps keep their warm starts. (The data shows this with session 20's solver; a change that made
// the sequential step consistent would need other data here.)
TEST(EstimationSequence, AJointStepWhoseSequentialEstimateWasInconsistentStartsFromTheContactFreeShape) {
  const EstimationData data("case1_prior_draw_seed18.estimate.yaml");
  ASSERT_TRUE(data.scene.estimation);
  ASSERT_EQ(data.ms.size(), 7u);
  // Its sequential pass leaves the last step inconsistent (0.658 mm): restarted says so.
  const std::vector<StepEstimate> joint = data.estimate(true);
  ASSERT_EQ(joint.size(), 7u);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(joint[i].status, EstimateStatus::Converged) << "step " << i << ": " << joint[i].message;
    EXPECT_FALSE(joint[i].restarted) << "step " << i;
  }
  EXPECT_TRUE(joint[6].restarted);
  EXPECT_EQ(joint[6].status, EstimateStatus::Converged) << joint[6].message;
  std::printf("  last step: %.3f mm from the tip\n", joint[6].tip_residual.norm() * 1e3);
  EXPECT_LT(joint[6].tip_residual.norm(), 3.0 * joint[6].tip_sigma);
}

// The same in a sequential estimate (Estimator::step): in this case 2 sequence with tips at 0.5 mm (tests/data)
// the model warm-started along the sequence rests on the septum with 5.4 N (the truth: 0.35 N) in steps 1
// and 2, 8.7 and 7.7 mm from their tips. Step 2 estimated again from the contact-free shape reaches its tip
// (0.9 mm, 1.8 sigma) and is kept (restarted); step 1 from there lands where it did and stays inconsistent,
// and the steps after step 2 follow its branch and converge (before, step 2 was inconsistent too).
TEST(EstimationSequence, AStepOutOfReachOnTheBranchOfTheStepBeforeIsEstimatedAgainFromTheContactFreeShape) {
  const EstimationData data("case2_tips_0.5mm_seed3.estimate.yaml");
  ASSERT_TRUE(data.scene.estimation);
  ASSERT_EQ(data.ms.size(), 7u);
  const std::vector<StepEstimate> est = data.estimate(false);
  ASSERT_EQ(est.size(), 7u);
  EXPECT_EQ(est[1].status, EstimateStatus::Inconsistent) << est[1].message;
  EXPECT_FALSE(est[1].restarted);
  EXPECT_NE(est[1].message.find("nor when estimated again from the contact-free shape"), std::string::npos)
      << est[1].message;
  EXPECT_TRUE(est[2].restarted);
  EXPECT_EQ(est[2].status, EstimateStatus::Converged) << est[2].message;
  EXPECT_LT(est[2].tip_residual.norm(), 3.0 * est[2].tip_sigma);
  for (std::size_t i : {0u, 3u, 4u, 5u, 6u}) {
    EXPECT_EQ(est[i].status, EstimateStatus::Converged) << "step " << i << ": " << est[i].message;
    EXPECT_FALSE(est[i].restarted) << "step " << i;
  }
  // The joint estimate starts both from the contact-free shape: step 1 because it stayed out of reach,
  // step 2 because the sequential pass found its tip only from there. Every step then converges.
  const std::vector<StepEstimate> joint = data.estimate(true);
  ASSERT_EQ(joint.size(), 7u);
  for (std::size_t i = 0; i < joint.size(); ++i) {
    EXPECT_EQ(joint[i].status, EstimateStatus::Converged) << "step " << i << ": " << joint[i].message;
    EXPECT_EQ(joint[i].restarted, i == 1 || i == 2) << "step " << i;
  }
}

/// Three free-space steps of vsnc.yaml (1.5, 2.2, 2.9 N) whose truth has friction 0.05 and stiffness scale
/// 0.9, measured exactly (tips and tensions) with the given sigmas; with direction_sigma > 0 the tips'
/// tangents too.
std::vector<StepMeasurement> freeSpaceSequence(const Robot& robot, double tension_sigma, double tip_sigma,
                                               double direction_sigma = 0.0) {
  const ForwardSolver truth_solver(robot);
  std::vector<StepMeasurement> ms;
  for (double T : {1.5, 2.2, 2.9}) {
    LoadCase lc;
    lc.tensions = {T};
    lc.friction = 0.05;
    lc.stiffness_scale = 0.9;
    const Solution sol = truth_solver.solve(lc);
    EXPECT_TRUE(sol.converged()) << T;
    StepMeasurement m;
    m.loads.tensions = {T};
    m.tension_sigma = {tension_sigma};
    m.tip = sol.tip().position;
    m.tip_sigma = tip_sigma;
    if (direction_sigma > 0.0) {
      m.tip_direction = sol.tip().tangent();
      m.tip_direction_sigma = direction_sigma;
    }
    ms.push_back(m);
  }
  return ms;
}

// The tip's direction (a 5-DOF sensor's axis) adds what the position leaves open: friction and stiffness
// scale of three free-space steps with the tip at 0.1 mm, with and without the tangent at 0.005 rad (about
// an EM sensor's orientation accuracy). Both recover the truth within their sigmas; the direction shrinks
// the sigmas. (In case 1's accuracy study it takes the force error from 18 to 5 mN: docs/estimation.md.)
TEST(EstimationSequence, AMeasuredTipDirectionNarrowsTheSequenceConstants) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  EstimationSetup setup;
  setup.friction = Prior{0.15, 0.1, 0.0, 0.9};
  setup.stiffness_scale = Prior{1.0, 0.1, 0.2, 5.0};
  setup.joint = true;
  auto sigmaOf = [](const StepEstimate& e, const std::string& name) {
    for (const EstimatedQuantity& q : e.quantities)
      if (q.name == name && q.sigma) return *q.sigma;
    return -1.0;
  };
  std::vector<StepEstimate> est[2];
  for (int with = 0; with < 2; ++with) {
    Estimator estimator(robot, {}, {}, {}, setup);
    est[with] = estimator.sequence(freeSpaceSequence(robot, 0.05, 1e-4, with ? 0.005 : 0.0));
    ASSERT_EQ(est[with].size(), 3u);
    for (const StepEstimate& e : est[with]) {
      ASSERT_EQ(e.status, EstimateStatus::Converged) << e.message;
      EXPECT_EQ(e.tip_direction_residual.has_value(), with == 1);
      EXPECT_NEAR(*e.loads.friction, 0.05, 3.0 * sigmaOf(e, "friction"));
      EXPECT_NEAR(e.loads.stiffness_scale, 0.9, 3.0 * sigmaOf(e, "stiffness_scale"));
    }
    if (with) {
      // Exact directions: only the priors' pull on the constants is left (7.6e-5 rad measured), 0.1 sigma.
      EXPECT_LT(*est[with][1].tip_direction_residual, 0.1 * 0.005);
    }
  }
  for (const char* name : {"friction", "stiffness_scale"}) {
    const double without = sigmaOf(est[0][1], name), with = sigmaOf(est[1][1], name);
    ASSERT_GT(without, 0.0) << name;
    ASSERT_GT(with, 0.0) << name;
    EXPECT_LT(with, 0.8 * without) << name << ": sigma " << with << " with the direction, " << without << " without";
  }
}

// A wrong tension reading (0.05 N for 2.2 N) in the middle of a sequence. The tip is still reached, by a
// tension many sigma above the reading and a stiffness at its bound: no result, but a contradiction of the
// measurements, which the status says (MODEL.md §8, honest status). The next step starts from the last
// consistent estimate, not from the contradiction. (Found by mutating a scene: a tension of 0 in case 1
// took 4 min, estimated "converged" at 14.7 sigma from the reading, and dragged the later steps along.)
TEST(EstimationSequence, AStepReachedOnlyFarFromItsMeasuredTensionIsInconsistent) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  std::vector<StepMeasurement> ms = freeSpaceSequence(robot, 0.05, 1e-5);
  ms[1].loads.tensions = {0.05};  // the reading of the middle step is wrong
  EstimationSetup setup;
  setup.friction = Prior{0.15, 0.1, 0.0, 0.9};
  setup.stiffness_scale = Prior{1.0, 0.1, 0.2, 5.0};
  Estimator estimator(robot, {}, {}, {}, setup);
  const std::vector<StepEstimate> est = estimator.sequence(ms);
  ASSERT_EQ(est.size(), 3u);
  EXPECT_EQ(est[0].status, EstimateStatus::Converged) << est[0].message;
  EXPECT_EQ(est[1].status, EstimateStatus::Inconsistent) << toString(est[1].status) << ": " << est[1].message;
  EXPECT_LT(est[1].tipResidualSigmas(), setup.inconsistent_sigmas);  // the tip itself was reached
  EXPECT_TRUE(est[1].priorConflict(setup.inconsistent_sigmas));
  // Both quantities that make up for the reading are named: the tension and the stiffness scale, whose
  // prior is the first step's posterior (carry_posterior).
  EXPECT_NE(est[1].message.find("tension[0] = "), std::string::npos) << est[1].message;
  EXPECT_NE(est[1].message.find("sigma from its measured 0.05"), std::string::npos) << est[1].message;
  EXPECT_NE(est[1].message.find("stiffness_scale = "), std::string::npos) << est[1].message;
  ASSERT_EQ(est[2].status, EstimateStatus::Converged) << est[2].message;
  EXPECT_NEAR(est[2].loads.tensions[0], 2.9, 0.05);
  EXPECT_NEAR(est[2].loads.stiffness_scale, 0.9, 0.05);
}

TEST(EstimationSequence, JointEstimateRecoversTheSequenceConstants) {
  const Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  std::vector<StepMeasurement> ms = freeSpaceSequence(robot, 1e-4, 1e-9);
  EstimationSetup setup;
  setup.friction = Prior{0.15, 0.1, 0.0, 0.9};
  setup.stiffness_scale = Prior{1.0, 0.1, 0.2, 5.0};
  setup.joint = true;
  setup.joint_search = true;
  Estimator estimator(robot, {}, {}, {}, setup);
  const std::vector<StepEstimate> est = estimator.sequence(ms);
  ASSERT_EQ(est.size(), 3u);
  for (const StepEstimate& e : est) {
    ASSERT_EQ(e.status, EstimateStatus::Converged) << e.message;
    EXPECT_NEAR(*e.loads.friction, 0.05, 1e-4);
    EXPECT_NEAR(e.loads.stiffness_scale, 0.9, 1e-5);
    EXPECT_LT(e.tip_residual.norm(), 1e-10);
  }
  // Solved from the sequential estimates, from the priors' means, and (joint_search) from one sigma either
  // side of the better of those two along the major axis of its constants' covariance, the kept solution is
  // the one of lowest cost, and the steps report its constants; here every start reaches the same exact
  // solution. Without joint_search only the first two are solved.
  const auto& starts = estimator.jointStarts();
  ASSERT_EQ(starts.size(), 4u);
  EXPECT_EQ(starts[1].start, (std::vector<double>{0.15, 1.0}));
  const auto& better = starts[0].cost <= starts[1].cost ? starts[0] : starts[1];
  EXPECT_NE(starts[2].start, starts[3].start);
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(0.5 * (starts[2].start[k] + starts[3].start[k]), better.end[k], 1e-12);
  int kept = -1, count = 0;
  for (std::size_t i = 0; i < starts.size(); ++i)
    if (starts[i].kept) kept = static_cast<int>(i), ++count;
  ASSERT_EQ(count, 1);
  for (const auto& s : starts) EXPECT_LE(starts[kept].cost, s.cost) << s.from;
  EXPECT_EQ(*est[0].loads.friction, starts[kept].end[0]);
  EXPECT_EQ(est[0].loads.stiffness_scale, starts[kept].end[1]);
  for (const auto& s : starts) {
    EXPECT_TRUE(s.usable);
    EXPECT_NEAR(s.end[0], 0.05, 1e-4) << s.from;
  }
  setup.joint_search = false;
  Estimator two(robot, {}, {}, {}, setup);
  two.sequence(ms);
  EXPECT_EQ(two.jointStarts().size(), 2u);

  // Progress, as the command line shows it: each sequential step once, in order, then each start's
  // iterations from 0, with a cost that does not rise in this contact-free sequence (with contacts the
  // cost at an iterate can: a step's equilibrium may change branch); the estimates are those without it,
  // to the bit.
  Estimator heard(robot, {}, {}, {}, setup);
  std::vector<int> steps;
  std::vector<std::pair<std::string, Estimator::Progress>> iterations;
  const std::vector<StepEstimate> with = heard.sequence(ms, [&](const Estimator::Progress& p) {
    if (p.step >= 0) {
      steps.push_back(p.step);
      EXPECT_NE(p.estimate, nullptr);
    } else {
      iterations.push_back({p.joint_start, p});
    }
  });
  EXPECT_EQ(steps, (std::vector<int>{0, 1, 2}));
  ASSERT_FALSE(iterations.empty());
  EXPECT_EQ(iterations.front().first, "sequential estimates");
  EXPECT_EQ(iterations.back().first, "priors' means");
  for (std::size_t k = 0; k < iterations.size(); ++k) {
    const bool first = k == 0 || iterations[k].first != iterations[k - 1].first;
    if (first) {
      EXPECT_EQ(iterations[k].second.iteration, 0) << iterations[k].first;
    } else {
      EXPECT_EQ(iterations[k].second.iteration, iterations[k - 1].second.iteration + 1);
      EXPECT_LE(iterations[k].second.cost, iterations[k - 1].second.cost);
    }
  }
  const std::vector<StepEstimate> without = Estimator(robot, {}, {}, {}, setup).sequence(ms);
  ASSERT_EQ(with.size(), without.size());
  for (std::size_t i = 0; i < with.size(); ++i) {
    ASSERT_EQ(with[i].quantities.size(), without[i].quantities.size());
    for (std::size_t q = 0; q < with[i].quantities.size(); ++q) {
      EXPECT_EQ(with[i].quantities[q].value, without[i].quantities[q].value) << with[i].quantities[q].name;
      EXPECT_EQ(with[i].quantities[q].sigma, without[i].quantities[q].sigma) << with[i].quantities[q].name;
    }
    EXPECT_EQ(with[i].tip_residual, without[i].tip_residual);
  }
}

}  // namespace

namespace {

/// A trial of the wall step's tip cost from the last equilibrium at (T, mu, kappa) = (3.6, 0.1, 1.0): the
/// model there, its candidate nodes, and the reference of each trial, the paper's procedure.
struct TrialFromLastEquilibrium {
  const WallStep step;
  const UncertainParameters& params = step.params;
  const std::vector<double> from = {3.6, 0.1, 1.0};
  NavigationSolver nav{step.robot, {}, step.walls.list};
  const bool solved = nav.step(params.apply(from.data())).converged();
  const ContactSet contacts = nav.contactSet();
  const ForwardSolver solver{step.robot};
  const ParameterSeeds seeds = params.seeds();

  /// The warm contact solve of a trial at `to` from the last equilibrium, as the cost asks for it, with an
  /// iteration budget (0: none).
  Solution warmSolve(const std::vector<double>& to, int budget) const {
    SensitivityRequest request{&seeds, params.size(), false};
    request.load_continuation = SensitivityRequest::LoadContinuation::None;
    request.warm_iterations = budget;
    WarmStart warm = nav.warmStart();
    Sensitivity sensitivity;
    return solver.solve(params.apply(to.data()), warm, &contacts, &request, &sensitivity);
  }
  /// The tip cost, evaluated once at the last equilibrium (`started`).
  const TipMeasurementCost cost{solver, &contacts, params, step.m.tip, step.m.tip_sigma, nav.warmStart()};
  const bool started = !tipAt(from).hasNaN();

  /// The tip that the cost reaches at `theta` (from its whitened residual), or NaN when it fails there.
  Vec3 tipAt(const std::vector<double>& theta) const {
    double r[3];
    const double* blocks[] = {theta.data()};
    if (!cost.Evaluate(blocks, r, nullptr)) return Vec3::Constant(NAN);
    return step.m.tip + step.m.tip_sigma * Vec3(r[0], r[1], r[2]);
  }
  /// The reference: the model at `theta` from its contact-free shape (the paper's procedure).
  Vec3 paperTip(const std::vector<double>& theta) const {
    NavigationSolver cold(step.robot, {}, step.walls.list);
    const Solution sol = cold.step(params.apply(theta.data()));
    EXPECT_TRUE(sol.converged());
    return sol.tip().position;
  }
};

}  // namespace

// A trial far from the last equilibrium, which the warm contact solve does not reach, is found by
// continuation in the parameters along the segment from it (TipMeasurementCost::continueTo: more than one
// solve for the trial, where the load continuation from the straight rod is one), and it is the model's
// equilibrium there: that of the paper's procedure from the contact-free shape, to 1e-12 m at the tip.
TEST(EstimationResiduals, AFarTrialIsReachedByContinuationInTheParameters) {
  const TrialFromLastEquilibrium t;
  ASSERT_TRUE(t.solved && t.started);
  const std::vector<double> far = {3.6, 0.1, 0.6};  // 40 % softer: the warm solve stalls
  const Vec3 tip = t.tipAt(far);
  EXPECT_LT((tip - t.paperTip(far)).norm(), 1e-12);  // 2e-14 m measured; the solves' tolerance is ~3e-13 m
  EXPECT_GT(t.cost.forwardSolves(), 2);
}

// A trial whose warm solve would need 29 iterations (a trial 30 % softer than the last equilibrium; the
// solve unbounded converges there) is left to the continuation in the parameters after the budget of
// kTrialIterations: more solves than the one warm solve, and the same equilibrium as the paper's procedure
// from the contact-free shape.
TEST(EstimationResiduals, ASlowTrialIsLeftToTheContinuationAfterTheBudget) {
  const TrialFromLastEquilibrium t;
  ASSERT_TRUE(t.solved);
  const std::vector<double> slow = {3.6, 0.1, 0.7};
  const Solution unbounded = t.warmSolve(slow, 0);  // the premise: unbounded, it converges, slowly
  ASSERT_TRUE(unbounded.converged());
  ASSERT_GT(unbounded.iterations, 12);
  ASSERT_TRUE(t.started);
  const int before = t.cost.forwardSolves();
  const Vec3 tip = t.tipAt(slow);
  EXPECT_GT(t.cost.forwardSolves() - before, 1);  // 3: the budgeted warm solve, then two continuation steps
  EXPECT_LT((tip - t.paperTip(slow)).norm(), 1e-12);  // 5e-15 m measured (2e-16 m by the unbounded solve)
}

// SensitivityRequest::warm_iterations bounds a warm contact solve (an estimate's trial from the last
// equilibrium, which continues in the parameters when it fails): a trial that needs more iterations stops at
// the budget, not converged, and says so; the same trial without a budget converges.
TEST(EstimationResiduals, ATrialsWarmSolveStopsAtItsIterationBudget) {
  const TrialFromLastEquilibrium t;
  ASSERT_TRUE(t.solved);
  const std::vector<double> to = {3.6, 0.1, 0.9};
  const Solution unbounded = t.warmSolve(to, 0);
  ASSERT_TRUE(unbounded.converged()) << unbounded.message;
  const int needed = unbounded.iterations;  // 5
  ASSERT_GE(needed, 3);
  const Solution short_of_it = t.warmSolve(to, needed - 1);  // one iteration short
  EXPECT_FALSE(short_of_it.converged());
  EXPECT_LE(short_of_it.iterations, needed - 1);
  EXPECT_NE(short_of_it.message.find("in " + std::to_string(needed - 1) + " iterations"), std::string::npos)
      << short_of_it.message;
  // A budget that suffices changes nothing: the same iterations, the same tip to the bit.
  const Solution enough = t.warmSolve(to, needed);
  ASSERT_TRUE(enough.converged()) << enough.message;
  EXPECT_EQ(enough.iterations, needed);
  EXPECT_EQ(enough.tip().position, unbounded.tip().position);
}

}  // namespace contactrod
