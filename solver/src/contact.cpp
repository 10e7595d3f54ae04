#include "contactrod/solver/contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace contactrod {

ContactSet::ContactSet(const Robot& robot, std::vector<const WallConstraint*> walls, double spacing)
    : walls_(std::move(walls)) {
  for (int w = 0; w < static_cast<int>(walls_.size()); ++w) {
    const auto& region = walls_[w]->region();
    const double a = region ? std::max(region->first, 0.0) : 0.0;
    const double b = region ? std::min(region->second, robot.length()) : robot.length();
    addNodes(robot, w, a, b, spacing);
  }
}

ContactSet ContactSet::fromShape(const Robot& robot, std::vector<const WallConstraint*> walls,
                                 const std::vector<Vec3>& positions, const std::vector<double>& s, double margin,
                                 double widen, double spacing) {
  ContactSet set;
  set.walls_ = std::move(walls);
  for (int w = 0; w < static_cast<int>(set.walls_.size()); ++w) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i = 0; i < positions.size(); ++i) {
      if (set.walls_[w]->gap(positions[i], robot.outerRadiusAt(s[i])) < margin) {
        lo = std::min(lo, s[i]);
        hi = std::max(hi, s[i]);
      }
    }
    const auto& region = set.walls_[w]->region();
    if (region) {  // a region given by the user is taken whole
      set.addNodes(robot, w, std::max(0.0, region->first), std::min(robot.length(), region->second), spacing);
      continue;
    }
    if (lo > hi) continue;  // this wall is out of reach of the shape
    set.addNodes(robot, w, std::max(0.0, lo - widen), std::min(robot.length(), hi + widen), spacing);
  }
  return set;
}

void ContactSet::addNodes(const Robot& robot, int wall, double a, double b, double spacing) {
  const double h = spacing > 0.0 ? spacing : robot.length() / 96.0;
  a = std::max(a, 1e-9 * robot.length());  // a force at s = 0 would act on the fixture, not the robot
  if (b < a) return;
  const int n = std::max(1, static_cast<int>(std::ceil((b - a) / h - 1e-9)));
  for (int k = 0; k <= n; ++k) {
    const double s = a + (b - a) * k / n;
    nodes_.push_back({wall, s, robot.outerRadiusAt(s)});
    if (b - a <= 0.0) break;
  }
}

}  // namespace contactrod
