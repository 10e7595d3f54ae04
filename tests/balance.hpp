#pragma once
// The global balance of a solution (MODEL.md §3), which the free-space and the contact tests share.
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "contactrod/solver/load_case.hpp"
#include "contactrod/solver/solution.hpp"

namespace contactrod {

/// Forces and their moments about the base p0, summed, with the largest term of each for the relative
/// residuals.
struct LoadBalance {
  Vec3 p0 = Vec3::Zero(), F = Vec3::Zero(), M = Vec3::Zero();
  double scale_F = 0.0, scale_M = 0.0;
  std::vector<double> missing_nodes;  ///< arc lengths of point loads without a recorded node

  void add(const Vec3& f, const Vec3& at) {
    F += f;
    M += (at - p0).cross(f);
    scale_F = std::max(scale_F, f.norm());
    scale_M = std::max(scale_M, ((at - p0).cross(f)).norm());
  }
  double forceResidual() const { return F.norm() / scale_F; }
  double momentResidual() const { return M.norm() / scale_M; }
};

/// The position of the recorded node at arc length s, if there is one.
inline std::optional<Vec3> nodePosition(const Solution& sol, double s) {
  for (const RodNode& n : sol.nodes)
    if (std::abs(n.s - s) < 1e-12) return n.position;
  return std::nullopt;
}

/// The base reaction against every load on the tube but the walls': the cable loads at the guides (with the
/// resultant of each continuously routed span), the tip force and moment and the point loads. A contact
/// test adds the wall forces at their nodes.
inline LoadBalance balanceOfLoads(const Solution& sol, const LoadCase& lc) {
  LoadBalance b;
  b.p0 = lc.base_position;
  b.F = sol.base_force;
  b.M = sol.base_moment;
  for (const auto& guides : sol.guides)
    for (std::size_t k = 0; k < guides.size(); ++k) {
      const GuideState& g = guides[k];
      b.add(g.tension_out * g.t_out - g.tension_in * g.t_in, g.point);
      if (g.continuous_after) {  // the resultant of a continuously routed span
        const GuideState& exit = guides[k + 1];
        b.add(exit.tension_in * exit.t_in, exit.point);
        b.add(-g.tension_out * g.t_out, g.point);
      }
    }
  b.add(lc.tip_force, sol.tip().position);
  b.M += lc.tip_moment;
  for (const PointLoad& pl : lc.point_loads) {
    const std::optional<Vec3> at = nodePosition(sol, pl.s);
    if (at) {
      b.add(pl.force, *at);
    } else {
      b.missing_nodes.push_back(pl.s);
    }
  }
  return b;
}

}  // namespace contactrod
