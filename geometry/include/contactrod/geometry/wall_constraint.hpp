#pragma once
// Common interface of the analytic wall constraints that keep the robot inside a vessel lumen.
// SI units, world frame. The geometry library knows nothing of the rod or the solver: it only answers, for a
// centreline point p, how far p is from the wall and in which direction the free side lies.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace contactrod {

/// Answer of a wall constraint for one point p.
///
/// `distance` d(p) is signed: positive on the free side (where the robot may be), negative past the wall.
/// `normal` is the gradient of `distance` with respect to p, i.e. it points into the free side. The solver's
/// gap is g = d(p) - r_rod and dg/dp = normal, so `normal` is the exact derivative of `distance` wherever
/// `distance` is differentiable. For every type whose distance is the exact Euclidean distance
/// (WallConstraint::isExactDistance()) |normal| = 1; for the first-order quadric estimate it is not (see
/// quadric_constraint.hpp). `closest` is a point on the wall surface nearest to p (the orthogonal foot point).
struct SurfaceQuery {
  double distance = 0.0;                                 ///< d(p), m
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();    ///< grad d(p), into the free side
  Eigen::Vector3d closest = Eigen::Vector3d::Zero();    ///< nearest point of the wall surface, m
};

/// Arc-length interval [s_min, s_max] of the robot (m, measured from the robot base) on which a constraint may act.
using ArcLengthRegion = std::pair<double, double>;

/// Which side of a closed wall (sphere, cylinder) the robot is on.
enum class RobotSide {
  Inside,  ///< robot in the lumen bounded by the surface (vessel, aneurysm sac); free side is the interior
  Outside  ///< robot outside an obstacle bounded by the surface; free side is the exterior
};

/// "inside" / "outside".
const char* toString(RobotSide side);

/// A parameter's value for a message, to 6 significant digits (std::to_string's fixed 6 decimals wrote
/// -1e-9 m as -0.000000).
std::string formatValue(double v);

/// Query of a round wall (sphere, cylinder) of `radius` around `foot`, the point of its centre (or axis)
/// nearest to p, for p at distance rho from it in the unit direction u.
SurfaceQuery roundWallQuery(const Eigen::Vector3d& foot, const Eigen::Vector3d& u, double rho, double radius,
                            RobotSide side);

/// Abstract wall constraint. Subclasses are immutable after construction and validate their parameters in the
/// constructor (std::invalid_argument naming the constraint id and the offending parameter).
class WallConstraint {
 public:
  virtual ~WallConstraint() = default;

  /// Name of the constraint as given in the scene (used in messages and results).
  const std::string& id() const { return id_; }
  /// Candidate arc-length region of the robot this constraint may act on; empty = the whole robot (the solver
  /// decides automatically which points are in contact).
  const std::optional<ArcLengthRegion>& region() const { return region_; }
  /// True when the robot point at arc length s is a candidate for this constraint (always true without region).
  bool actsOn(double arc_length) const;

  /// Signed distance, its gradient and the nearest wall point for the centreline point p (world frame, m).
  virtual SurfaceQuery query(const Eigen::Vector3d& p) const = 0;
  /// Type name: "point", "plane", "sphere", "cylinder", "quadric" or "mesh".
  virtual std::string kind() const = 0;
  /// True when query().distance is the exact Euclidean signed distance to the surface (then |normal| = 1).
  virtual bool isExactDistance() const { return true; }
  /// Polymorphic copy.
  virtual std::unique_ptr<WallConstraint> clone() const = 0;

  /// query(p).distance alone (types may compute it without the nearest point).
  virtual double distance(const Eigen::Vector3d& p) const { return query(p).distance; }
  /// The signed Euclidean distance from p to the boundary of the free side (positive on it, negative past the
  /// wall): a 1-Lipschitz function with the sign of distance(p), so that a centreline point within D of p lies on
  /// the free side only if this is > -D. A point past the boundary has a negative gap. Nothing when the type
  /// cannot give it (the first-order quadric estimate). The default is distance(p) for an exact distance; a mesh
  /// wall gives the distance to its capped (closed) surface, from which its distance takes its sign.
  virtual std::optional<double> freeSideDistance(const Eigen::Vector3d& p) const {
    if (!isExactDistance()) return std::nullopt;
    return distance(p);
  }
  /// How far distance(x) may lie below freeSideDistance(x) on the free side (m, >= 0): 0 for an exact distance
  /// (they are equal there) and for a mesh wall without smoothing (the capped surface holds the wall, so the
  /// wall is no nearer), the soft minimum's bound for a smoothed one. With it, a point p certifies that every
  /// x with freeSideDistance(p) - |x - p| - freeSideSlack() > 0 has distance(x) at least that large (the
  /// solver's far-node bound, shooting_pass.hpp). Meaningless where freeSideDistance() gives nothing.
  virtual double freeSideSlack() const { return 0.0; }
  /// True when distance() is freeSideDistance() itself (an exact distance to a closed or unbounded surface):
  /// then a query's distance is its own certificate. A mesh wall's distance to its open wall jumps at an
  /// open end, and is not.
  virtual bool distanceIsFreeSideDistance() const { return isExactDistance(); }
  /// Contact gap of a rod of outer radius rod_radius whose centreline passes through p: d(p) - rod_radius.
  /// Its gradient with respect to p is query(p).normal.
  double gap(const Eigen::Vector3d& p, double rod_radius) const { return distance(p) - rod_radius; }

  /// Candidate contact regions of a robot shape: the arc-length intervals where the robot comes within `margin`
  /// of this wall or past it. The shape is given by centreline points positions[i] at increasing arc lengths s[i]
  /// with outer radii radii[i] (all three the same size). The default (analytic walls) tests the nodes only and
  /// returns at most one interval, from the first to the last node whose gap() is < margin. Mesh walls override
  /// it with a capsule chain (FCL distance between the segments between nodes and the wall), which may return
  /// several disjoint intervals (sorted, non-overlapping).
  virtual std::vector<ArcLengthRegion> candidateRegions(const std::vector<Eigen::Vector3d>& positions,
                                                        const std::vector<double>& s,
                                                        const std::vector<double>& radii, double margin) const;

 protected:
  /// Checks the region (finite, s_min <= s_max); `kind` is only used in the message.
  WallConstraint(std::string id, std::optional<ArcLengthRegion> region, const char* kind);
  WallConstraint(const WallConstraint&) = default;
  WallConstraint& operator=(const WallConstraint&) = default;

  /// Throws std::invalid_argument("constraint '<id>' (<kind>): parameter '<parameter>' <problem>").
  [[noreturn]] static void reject(const std::string& id, const char* kind, const std::string& parameter,
                                  const std::string& problem);
  /// reject() with this constraint's id.
  [[noreturn]] void reject(const char* kind, const std::string& parameter, const std::string& problem) const {
    reject(id_, kind, parameter, problem);
  }
  /// Rejects a vector with a NaN or infinite component.
  void requireFinite(const char* kind, const std::string& parameter, const Eigen::Vector3d& v) const;
  /// Rejects a NaN or infinite scalar.
  void requireFinite(const char* kind, const std::string& parameter, double v) const;
  /// Normalises a direction, rejecting zero, NaN and infinite vectors.
  Eigen::Vector3d requireDirection(const char* kind, const std::string& parameter, const Eigen::Vector3d& v) const;

 private:
  std::string id_;
  std::optional<ArcLengthRegion> region_;
};

}  // namespace contactrod
