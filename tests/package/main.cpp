// Solve one free-space step of a robot built in code: proves the installed package is usable.
#include <contactrod/solver/forward_solver.hpp>
#include <cstdio>

int main() {
  using namespace contactrod;
  RobotDescription d;
  d.material.youngs_modulus = 50e9;
  SectionDescription s;
  s.length = 0.05;
  s.outer_diameter = 1e-3;
  d.sections = {s};
  CableDescription c;
  c.offset = Eigen::Vector2d(0.4e-3, 0.0);
  c.routing = CableRouting::Continuous;
  d.cables = {c};
  const Robot robot = Robot::build(d);
  LoadCase lc;
  lc.tensions = {0.5};
  const Solution sol = ForwardSolver(robot).solve(lc);
  std::printf("%s %.6f\n", toString(sol.status), sol.converged() ? sol.tip().position.x() : 0.0);
  return sol.converged() ? 0 : 1;
}
