#include "contactrod/geometry/wall_constraint.hpp"

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace contactrod {

std::string formatValue(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

const char* toString(RobotSide side) { return side == RobotSide::Inside ? "inside" : "outside"; }

SurfaceQuery roundWallQuery(const Eigen::Vector3d& foot, const Eigen::Vector3d& u, double rho, double radius,
                            RobotSide side) {
  SurfaceQuery q;
  // Inside the lumen the free side is toward the centre; outside an obstacle it is away from it.
  q.distance = side == RobotSide::Inside ? radius - rho : rho - radius;
  q.normal = side == RobotSide::Inside ? Eigen::Vector3d(-u) : u;
  q.closest = foot + radius * u;
  return q;
}

WallConstraint::WallConstraint(std::string id, std::optional<ArcLengthRegion> region, const char* kind)
    : id_(std::move(id)), region_(region) {
  if (region_) {
    requireFinite(kind, "region.s_min", region_->first);
    requireFinite(kind, "region.s_max", region_->second);
    if (region_->first > region_->second) {
      reject(kind, "region", "must satisfy s_min <= s_max (got [" + formatValue(region_->first) + ", " +
                                 formatValue(region_->second) + "])");
    }
  }
}

std::vector<ArcLengthRegion> WallConstraint::candidateRegions(const std::vector<Eigen::Vector3d>& positions,
                                                              const std::vector<double>& s,
                                                              const std::vector<double>& radii, double margin) const {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (gap(positions[i], radii[i]) < margin) {
      lo = std::min(lo, s[i]);
      hi = std::max(hi, s[i]);
    }
  }
  if (lo > hi) return {};
  return {ArcLengthRegion{lo, hi}};
}

bool WallConstraint::actsOn(double s) const {
  return !region_ || (s >= region_->first && s <= region_->second);
}

void WallConstraint::reject(const std::string& id, const char* kind, const std::string& parameter,
                            const std::string& problem) {
  throw std::invalid_argument("constraint '" + id + "' (" + kind + "): parameter '" + parameter + "' " + problem);
}

void WallConstraint::requireFinite(const char* kind, const std::string& parameter, const Eigen::Vector3d& v) const {
  if (!v.allFinite()) reject(kind, parameter, "must be finite (NaN or infinite component)");
}

void WallConstraint::requireFinite(const char* kind, const std::string& parameter, double v) const {
  if (!std::isfinite(v)) reject(kind, parameter, "must be finite (got " + formatValue(v) + ")");
}

Eigen::Vector3d WallConstraint::requireDirection(const char* kind, const std::string& parameter,
                                                 const Eigen::Vector3d& v) const {
  requireFinite(kind, parameter, v);
  const double largest = v.cwiseAbs().maxCoeff();
  if (!(largest > 0.0)) reject(kind, parameter, "must be a non-zero direction");
  // Far from overflow and underflow as it is; otherwise scaled by its largest component first, so that the
  // squares of a direction of any finite length neither overflow (1e200: its norm was inf, the normal 0) nor
  // underflow to zero.
  if (largest > 1e-150 && largest < 1e150) return v / v.norm();
  const Eigen::Vector3d u = v / largest;
  return u / u.norm();
}

}  // namespace contactrod
