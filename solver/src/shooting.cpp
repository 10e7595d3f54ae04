#include "contactrod/solver/shooting.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace contactrod {

const char* toString(SolveStatus status) {
  switch (status) {
    case SolveStatus::Converged: return "converged";
    case SolveStatus::NotConverged: return "not converged";
    case SolveStatus::Diverged: return "diverged";
    case SolveStatus::FrictionLock: return "cable friction lock";
    case SolveStatus::InvalidInput: return "invalid input";
  }
  return "?";
}

namespace {

constexpr double kTol = 1e-12;

/// Where the grid breaks: the ends, every portion start, every guide and anchor, every point load, and
/// the candidate nodes that are breakpoints (`isBreak`); sorted, duplicates within kTol merged.
template <class IsBreak>
std::vector<double> gridBreaks(const Robot& robot, const LoadCase& loads, const ContactSet* contacts, IsBreak isBreak) {
  const double L = robot.length();
  std::vector<double> breaks = {0.0, L};
  for (const Portion& p : robot.portions()) breaks.push_back(p.s0);
  for (const CableRoute& c : robot.cables()) {
    breaks.insert(breaks.end(), c.guides.begin() + 1, c.guides.end());
    breaks.push_back(c.anchor_s);
  }
  for (const PointLoad& pl : loads.point_loads) breaks.push_back(pl.s);
  const int n_nodes = contacts ? static_cast<int>(contacts->nodes().size()) : 0;
  for (int j = 0; j < n_nodes; ++j)
    if (isBreak(j)) breaks.push_back(contacts->nodes()[j].s);
  std::sort(breaks.begin(), breaks.end());
  std::vector<double> unique;
  for (double b : breaks)
    if (unique.empty() || b > unique.back() + kTol) unique.push_back(std::min(b, L));
  return unique;
}

// The step of a portion grows with its bending stiffness: under a moment of similar size its curvature
// is smaller in proportion, and the RKMK4 error per step scales with (kappa h)^4. The softest portion
// takes max_step; no portion takes more than L/8.
// Against walls, the cut portions of notched sections take at least kContactCutSteps steps: a contact force
// makes the moment, and so the curvature, vary along the portion, and the superelastic law with notch
// closure is only C1 there, so RK4 is about second order. (Without a wall, a cable-only load keeps the
// curvature nearly constant over a portion, which RKMK4 follows almost exactly.) On the contact scenes of
// the reference robot this keeps the tip within 0.05 um of a 32x finer grid (one step per cut portion:
// 5.5 um; docs/model.md §7). The step depends on the portion, not on the breakpoints: a node that loads
// splits the interval it falls in, and both parts keep the portion's step.
constexpr int kContactCutSteps = 3;
struct PortionStep {
  double L, max_step, ei_min;
  bool contacts;
  PortionStep(const Robot& robot, double max_step_, bool contacts_)
      : L(robot.length()), max_step(max_step_), ei_min(std::numeric_limits<double>::infinity()), contacts(contacts_) {
    for (const Portion& p : robot.portions()) ei_min = std::min(ei_min, p.law.bending_stiffness.head<2>().minCoeff());
  }
  double operator()(const Portion& p) const {
    const double h = std::min(L / 8.0, max_step * p.law.bending_stiffness.head<2>().minCoeff() / ei_min);
    if (contacts && p.kind == Portion::Kind::NotchCut) return std::min(h, p.length / kContactCutSteps);
    return h;
  }
};

}  // namespace

ShootingGrid ShootingGrid::build(const Robot& robot, const LoadCase& loads, double max_step,
                                 const ContactSet* contacts, const std::vector<char>* breakpoints) {
  const double L = robot.length();
  const int n_nodes = contacts ? static_cast<int>(contacts->nodes().size()) : 0;
  auto isBreak = [&](int j) {
    return !breakpoints || (j < static_cast<int>(breakpoints->size()) && (*breakpoints)[j]);
  };
  const std::vector<double> unique = gridBreaks(robot, loads, contacts, isBreak);
  const PortionStep stepOf(robot, max_step, contacts != nullptr);
  ShootingGrid grid;
  grid.intervals.reserve(unique.size());
  std::size_t event_count = loads.point_loads.size() + static_cast<std::size_t>(n_nodes);
  for (const CableRoute& c : robot.cables()) event_count += c.guides.size() + 1;
  grid.events.reserve(event_count);
  grid.inner_nodes.reserve(static_cast<std::size_t>(n_nodes));
  // The guides of each cable are ascending (CableRoute) and every one is a breakpoint: one merge sweep
  // finds those at each interval's end (a scan of every guide per interval took most of the build). The
  // candidate nodes, in increasing s, are swept alongside: a node belongs to the first interval that
  // ends at or past it (the last one past L).
  const int nc = static_cast<int>(robot.cables().size());
  std::vector<int> next_guide(static_cast<std::size_t>(nc), 1);
  const std::vector<int> no_nodes;
  const std::vector<int>& by_s = contacts ? contacts->sOrder() : no_nodes;
  std::size_t next_node = 0;
  for (std::size_t i = 0; i + 1 < unique.size(); ++i) {
    Interval iv;
    iv.s0 = unique[i];
    iv.s1 = unique[i + 1];
    iv.portion = robot.portionAt(0.5 * (iv.s0 + iv.s1));
    const double h = stepOf(robot.portions()[iv.portion]);
    const double steps = std::ceil((iv.s1 - iv.s0) / h - 1e-9);  // bounded: h >= L/1e6 is validated
    iv.substeps = std::max(1, static_cast<int>(std::min(steps, 1e7)));
    iv.events_begin = static_cast<int>(grid.events.size());
    iv.inner_begin = static_cast<int>(grid.inner_nodes.size());
    for (int c = 0; c < nc; ++c) {
      const CableRoute& route = robot.cables()[c];
      const int guides = static_cast<int>(route.guides.size());
      int& k = next_guide[static_cast<std::size_t>(c)];
      while (k < guides && route.guides[k] <= iv.s1 - kTol) ++k;  // passed (none: each is a breakpoint)
      for (; k < guides && std::abs(route.guides[k] - iv.s1) < kTol; ++k)
        grid.events.push_back({Event::Type::Guide, c, k});
      if (std::abs(route.anchor_s - iv.s1) < kTol) grid.events.push_back({Event::Type::Anchor, c, -1});
    }
    for (int j = 0; j < static_cast<int>(loads.point_loads.size()); ++j)
      if (std::abs(loads.point_loads[j].s - iv.s1) < kTol)
        grid.events.push_back({Event::Type::PointLoad, -1, j});
    const bool last = i + 2 == unique.size();
    const double hs = (iv.s1 - iv.s0) / iv.substeps;  // the interval's substep, for the inner nodes' places
    for (; next_node < by_s.size(); ++next_node) {
      const int j = by_s[next_node];
      const double s = std::min(contacts->nodes()[j].s, L);
      if (!last && iv.s1 < s - kTol) break;  // beyond this interval
      if (isBreak(j)) {
        grid.events.push_back({Event::Type::Contact, -1, j});
        continue;
      }
      const double x = (s - iv.s0) / hs;
      const int k = std::clamp(static_cast<int>(std::floor(x)), 0, iv.substeps - 1);
      grid.inner_nodes.push_back({j, k, std::clamp(x - k, 0.0, 1.0)});
    }
    iv.events_end = static_cast<int>(grid.events.size());
    iv.inner_end = static_cast<int>(grid.inner_nodes.size());
    grid.intervals.push_back(iv);
  }
  return grid;
}

CableDirections straightCableDirections(const Robot& robot) {
  CableDirections dirs;
  for (const CableRoute& c : robot.cables()) dirs.emplace_back(c.guides.size(), Vec3::UnitZ());
  return dirs;
}

}  // namespace contactrod
