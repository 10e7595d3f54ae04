#pragma once
// Environment contact (MODEL.md §6): candidate nodes on the robot where a wall constraint may push it.
// At each candidate node i the wall exerts lambda_i >= 0 along its normal, with the complementarity
// lambda_i >= 0, g_i >= 0, lambda_i g_i = 0, where g_i = d(p(s_i)) - r_rod(s_i) is the gap of the robot's
// outer surface. Frictionless: the force passes through the centreline point p(s_i).
#include <string>
#include <vector>

#include "contactrod/geometry/wall_constraint.hpp"
#include "contactrod/model/robot.hpp"

namespace contactrod {

/// One candidate node: the wall it may touch and the arc length where it sits.
struct ContactNode {
  int wall = 0;
  double s = 0.0;
  double rod_radius = 0.0;  ///< outer radius of the robot at s
};

/// The walls of a solve and their candidate nodes.
class ContactSet {
 public:
  ContactSet() = default;
  /// Candidate nodes every `spacing` (0 = L/96) over each wall's region; a wall without a region is a
  /// candidate over (0, L]. Walls are borrowed and must outlive the set.
  ContactSet(const Robot& robot, std::vector<const WallConstraint*> walls, double spacing = 0.0);
  /// Candidate regions found from a shape (the paper's procedure: the contact-free shape first): a wall
  /// with a user-given region gets that region whole; a wall without one gets candidates where the shape
  /// comes within `margin` of it or past it, widened by `widen` on both sides, or none when it is out of
  /// reach.
  static ContactSet fromShape(const Robot& robot, std::vector<const WallConstraint*> walls,
                              const std::vector<Vec3>& positions, const std::vector<double>& s, double margin,
                              double widen, double spacing = 0.0);

  const std::vector<const WallConstraint*>& walls() const { return walls_; }
  const std::vector<ContactNode>& nodes() const { return nodes_; }
  /// The node indices in increasing s (each wall's nodes are in order; walls may interleave), ties in
  /// index order: the order a shooting grid sweeps them in.
  const std::vector<int>& sOrder() const { return order_; }
  bool empty() const { return nodes_.empty(); }
  /// Same walls and the same nodes (so that contact forces can be carried over as a warm start).
  bool sameNodes(const ContactSet& other) const {
    if (nodes_.size() != other.nodes_.size() || walls_ != other.walls_) return false;
    for (std::size_t i = 0; i < nodes_.size(); ++i)
      if (nodes_[i].wall != other.nodes_[i].wall || nodes_[i].s != other.nodes_[i].s) return false;
    return true;
  }

 private:
  void addNodes(const Robot& robot, int wall, double a, double b, double spacing);
  void sortOrder();
  std::vector<const WallConstraint*> walls_;
  std::vector<ContactNode> nodes_;
  std::vector<int> order_;
};

/// The resultant of one wall on the robot (MODEL.md §6, reported per constraint).
struct WallContact {
  std::string id;
  Vec3 force = Vec3::Zero();  ///< resultant, world, N
  double magnitude = 0.0;     ///< |force|, N
  double location = 0.0;      ///< force-weighted mean arc length, m (0 without contact)
  double extent_min = 0.0, extent_max = 0.0;  ///< arc lengths of the first and last loaded node
  double min_gap = 0.0;       ///< smallest gap over its candidate nodes, m
  int active_nodes = 0;
};

}  // namespace contactrod
