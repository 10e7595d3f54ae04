// The estimation benchmark's case (bench_estimate.cpp, estimate_driver.cpp): case 1 at its last step, where
// the corner and the wall both push, tips measured exactly from a truth with friction 0.05 and every
// stiffness 5 % high; friction (prior 0.15), stiffness scale (prior 1) and tension uncertain.
#pragma once

#include <memory>
#include <vector>

#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/estimator.hpp"

namespace contactrod::bench {

struct CaseOne {
  Scene scene = loadScene(CONTACTROD_SOURCE_DIR "/scenes/case1_point_plane.yaml");
  Robot robot = Robot::build(scene.robot);
  std::vector<std::unique_ptr<WallConstraint>> walls = makeConstraints(scene.environment);
  std::vector<const WallConstraint*> list;
  ContactOptions contact;
  EstimationSetup setup;
  std::vector<StepMeasurement> steps;
  std::vector<int> truth_contacts;  ///< walls that push in the truth, per step
  std::vector<Vec3> truth_tangents; ///< the true tips' tangents (a measured tip direction), per step
  CaseOne() {
    for (const auto& w : walls) list.push_back(w.get());
    contact.spacing = scene.solver.contact_spacing;
    setup.friction = Prior{0.15, 0.1, 0.0, 0.6};
    setup.stiffness_scale = Prior{1.0, 0.1, 0.5, 2.0};
    NavigationSolver truth(robot, {}, list, contact);
    for (const LoadCase& nominal : loadCases(scene)) {
      LoadCase lc = nominal;  // the truth: friction 0.05, stiffness 5 % high
      lc.friction = 0.05;
      lc.stiffness_scale = 1.05;
      StepMeasurement m;
      m.loads = nominal;
      m.tension_sigma = {0.05};
      const Solution sol = truth.step(lc);
      m.tip = sol.tip().position;
      int loaded = 0;
      for (const WallContact& wc : sol.contacts) loaded += wc.magnitude > 0.0;
      truth_contacts.push_back(loaded);
      truth_tangents.push_back(sol.tip().tangent());
      m.tip_sigma = 1e-4;
      steps.push_back(m);
    }
  }
};

const CaseOne& caseOne() {
  static const CaseOne c;
  return c;
}

constexpr int kStep = 6;

}  // namespace contactrod::bench
