#pragma once
// Robots the physics tests share.
#include <limits>

#include "contactrod/model/robot.hpp"

namespace contactrod {

/// An inextensible, unshearable straight rod along +z: length L, bending stiffness EI, outer radius r.
inline Robot inextensibleRod(double L, double EI, double r = 0.0) {
  RobotDescription d;
  SectionDescription s;
  s.kind = SectionDescription::Kind::Generic;
  s.length = L;
  s.EI_x = s.EI_y = EI;
  s.GJ = EI / 1.3;
  s.EA = s.GA = std::numeric_limits<double>::infinity();
  s.generic_outer_radius = r;
  d.sections = {s};
  return Robot::build(d);
}

}  // namespace contactrod
