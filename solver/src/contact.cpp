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
  sortOrder();
}

ContactSet ContactSet::fromShape(const Robot& robot, std::vector<const WallConstraint*> walls,
                                 const std::vector<Vec3>& positions, const std::vector<double>& s, double margin,
                                 double widen, double spacing) {
  ContactSet set;
  set.walls_ = std::move(walls);
  std::vector<double> radii(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) radii[i] = robot.outerRadiusAt(s[i]);
  for (int w = 0; w < static_cast<int>(set.walls_.size()); ++w) {
    const auto& region = set.walls_[w]->region();
    if (region) {  // a region given by the user is taken whole
      set.addNodes(robot, w, std::max(0.0, region->first), std::min(robot.length(), region->second), spacing);
      continue;
    }
    // The wall decides where the shape comes near it (analytic walls: the nodes; meshes: a capsule chain).
    // Intervals that overlap once widened are merged so that no node is placed twice.
    double lo = 0.0, hi = -1.0;
    for (const ArcLengthRegion& r : set.walls_[w]->candidateRegions(positions, s, radii, margin)) {
      const double a = std::max(0.0, r.first - widen), b = std::min(robot.length(), r.second + widen);
      if (hi >= lo && a <= hi) {
        hi = std::max(hi, b);
        continue;
      }
      if (hi >= lo) set.addNodes(robot, w, lo, hi, spacing);
      lo = a;
      hi = b;
    }
    if (hi >= lo) set.addNodes(robot, w, lo, hi, spacing);  // none: this wall is out of reach of the shape
  }
  set.sortOrder();
  return set;
}

void ContactSet::sortOrder() {
  order_.resize(nodes_.size());
  for (std::size_t j = 0; j < nodes_.size(); ++j) order_[j] = static_cast<int>(j);
  std::stable_sort(order_.begin(), order_.end(), [&](int a, int b) { return nodes_[a].s < nodes_[b].s; });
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
