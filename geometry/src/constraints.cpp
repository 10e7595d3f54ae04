#include "contactrod/geometry/constraints.hpp"

#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

namespace contactrod {

namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

/// Reads the parameters of one description, remembering which were used so that leftovers can be rejected.
class ParameterReader {
 public:
  explicit ParameterReader(const ConstraintDescription& d) : d_(d) {}

  [[noreturn]] void fail(const std::string& parameter, const std::string& problem) const {
    throw std::invalid_argument("constraint '" + d_.id + "' (" + d_.kind + "): parameter '" + parameter + "' " +
                                problem);
  }

  double scalar(const std::string& name) { return require(d_.scalars, name, kScalar); }
  Eigen::Vector3d vector(const std::string& name) { return require(d_.vectors, name, kVector); }
  Eigen::Matrix3d matrix(const std::string& name) { return require(d_.matrices, name, kMatrix); }
  std::string option(const std::string& name) { return require(d_.options, name, kOption); }

  std::optional<double> scalarIfGiven(const std::string& name) { return optional(d_.scalars, name, kScalar); }
  std::optional<Eigen::Vector3d> vectorIfGiven(const std::string& name) { return optional(d_.vectors, name, kVector); }

  Eigen::Vector3d vectorOr(const std::string& name, const Eigen::Vector3d& fallback) {
    return optional(d_.vectors, name, kVector).value_or(fallback);
  }
  std::string optionOr(const std::string& name, const std::string& fallback) {
    return optional(d_.options, name, kOption).value_or(fallback);
  }

  RobotSide side() {
    const std::string s = option("side");
    if (s == "inside") return RobotSide::Inside;
    if (s == "outside") return RobotSide::Outside;
    fail("side", "must be 'inside' or 'outside' (got '" + s + "')");
  }

  QuadricDistance distanceMode() {
    // The exact distance is the default: the first-order estimate over-estimates gaps off the wall (a
    // robot would sink into a vessel wall by a fraction of a millimetre before its gap reads zero).
    const std::string s = optionOr("distance", "exact");
    if (s == "first_order") return QuadricDistance::FirstOrder;
    if (s == "exact") return QuadricDistance::Exact;
    fail("distance", "must be 'first_order' or 'exact' (got '" + s + "')");
  }

  /// Throws on any parameter that was never read, or was given in another form than the one read (a
  /// scalar `b` where the quadric reads a vector: it was ignored).
  void rejectUnused() const {
    checkUnused(d_.scalars, kScalar);
    checkUnused(d_.vectors, kVector);
    checkUnused(d_.matrices, kMatrix);
    checkUnused(d_.options, kOption);
  }

 private:
  static constexpr const char* kScalar = "a scalar";
  static constexpr const char* kVector = "a vector";
  static constexpr const char* kMatrix = "a 3x3 matrix";
  static constexpr const char* kOption = "an option";

  template <class Map>
  typename Map::mapped_type require(const Map& map, const std::string& name, const char* what) {
    used_[name] = what;
    const auto it = map.find(name);
    if (it == map.end()) {
      if (givenAs(name)) fail(name, std::string("must be ") + what + " (got " + givenAs(name) + ")");
      fail(name, std::string("is required (") + what + ")");
    }
    return it->second;
  }
  template <class Map>
  std::optional<typename Map::mapped_type> optional(const Map& map, const std::string& name, const char* what) {
    used_[name] = what;
    const auto it = map.find(name);
    if (it == map.end()) {
      // Given in another form: named as such here, before a rule that needs it reads "is required".
      if (givenAs(name)) fail(name, std::string("must be ") + what + " (got " + givenAs(name) + ")");
      return std::nullopt;
    }
    return it->second;
  }
  static const char* shortName(const char* what) {
    return what == kScalar ? "scalar" : what == kVector ? "vector" : what == kMatrix ? "matrix" : "option";
  }
  /// The form `name` was given in, or null.
  const char* givenAs(const std::string& name) const {
    if (d_.scalars.count(name)) return kScalar;
    if (d_.vectors.count(name)) return kVector;
    if (d_.matrices.count(name)) return kMatrix;
    if (d_.options.count(name)) return kOption;
    return nullptr;
  }
  template <class Map>
  void checkUnused(const Map& map, const char* what) const {
    for (const auto& entry : map) {
      const auto it = used_.find(entry.first);
      if (it == used_.end()) fail(entry.first, std::string("(") + shortName(what) + ") is not used by this kind");
      if (it->second != what) fail(entry.first, std::string("must be ") + it->second + " (got " + what + ")");
    }
  }

  const ConstraintDescription& d_;
  std::map<std::string, const char*> used_;  ///< every parameter read, and the form it was read in
};

}  // namespace

const std::vector<std::string>& constraintKinds() {
  static const std::vector<std::string> kinds = {"point", "plane", "sphere", "cylinder", "quadric",
                                                 "elliptic_cylinder"};
  return kinds;
}

namespace {
std::mutex& registryMutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, ConstraintFactory>& registry() {
  static std::map<std::string, ConstraintFactory> r;
  return r;
}
}  // namespace

void registerConstraintKind(const std::string& kind, ConstraintFactory factory) {
  const std::lock_guard<std::mutex> lock(registryMutex());
  registry()[kind] = std::move(factory);
}

std::vector<std::string> registeredConstraintKinds() {
  const std::lock_guard<std::mutex> lock(registryMutex());
  std::vector<std::string> kinds;
  for (const auto& entry : registry()) kinds.push_back(entry.first);
  return kinds;
}

std::unique_ptr<WallConstraint> makeConstraint(const ConstraintDescription& d) {
  if (d.id.empty()) throw std::invalid_argument("constraint of kind '" + d.kind + "' needs a non-empty id");
  ConstraintFactory external;
  {
    const std::lock_guard<std::mutex> lock(registryMutex());
    const auto it = registry().find(d.kind);
    if (it != registry().end()) external = it->second;
  }
  if (external) return external(d);
  ParameterReader in(d);
  std::unique_ptr<WallConstraint> out;
  if (d.kind == "point") {
    // The solid behind the corner (optional): both of its parameters or neither.
    const std::optional<Eigen::Vector3d> axis = in.vectorIfGiven("solid_axis");
    const std::optional<double> half_angle = in.scalarIfGiven("solid_half_angle");
    if (axis && !half_angle) in.fail("solid_half_angle", "is required with solid_axis");
    if (half_angle && !axis) in.fail("solid_axis", "is required with solid_half_angle");
    std::optional<CornerSolid> solid;
    if (axis) solid = CornerSolid{*axis, *half_angle};
    out = std::make_unique<PointConstraint>(d.id, in.vector("position"), d.region, solid);
  } else if (d.kind == "plane") {
    out = std::make_unique<PlaneConstraint>(d.id, in.vector("point"), in.vector("normal"), d.region);
  } else if (d.kind == "sphere") {
    const Eigen::Vector3d centre = in.vector("centre");
    const double radius = in.scalar("radius");
    out = std::make_unique<SphereConstraint>(d.id, centre, radius, in.side(), d.region);
  } else if (d.kind == "cylinder") {
    const Eigen::Vector3d point = in.vector("axis_point"), axis = in.vector("axis_direction");
    const double radius = in.scalar("radius");
    out = std::make_unique<CylinderConstraint>(d.id, point, axis, radius, in.side(), d.region);
  } else if (d.kind == "quadric") {
    const Eigen::Matrix3d A = in.matrix("A");
    const Eigen::Vector3d b = in.vectorOr("b", Eigen::Vector3d::Zero());
    const Eigen::Vector3d origin = in.vectorOr("origin", Eigen::Vector3d::Zero());
    const double c = in.scalar("c");
    const double side = in.scalar("free_side");
    if (side != 1.0 && side != -1.0) in.fail("free_side", "must be +1 or -1 (got " + formatValue(side) + ")");
    out = std::make_unique<QuadricConstraint>(d.id, origin, A, b, c, side > 0.0 ? 1 : -1, in.distanceMode(),
                                              d.region);
  } else if (d.kind == "elliptic_cylinder") {
    const Eigen::Vector3d point = in.vector("axis_point"), axis = in.vector("axis_direction");
    const Eigen::Vector3d first = in.vector("first_semi_axis_direction");
    const double a1 = in.scalar("semi_axis_1"), a2 = in.scalar("semi_axis_2");
    out = std::make_unique<QuadricConstraint>(
        QuadricConstraint::ellipticCylinder(d.id, point, axis, a1, a2, first, in.distanceMode(), d.region));
  } else {
    throw std::invalid_argument("constraint '" + d.id + "': unknown kind '" + d.kind + "' (known: " +
                                joined(constraintKinds()) +
                                (registeredConstraintKinds().empty() ? "" : ", " + joined(registeredConstraintKinds())) +
                                ")");
  }
  in.rejectUnused();
  return out;
}

std::vector<std::unique_ptr<WallConstraint>> makeConstraints(const std::vector<ConstraintDescription>& descriptions) {
  std::vector<std::unique_ptr<WallConstraint>> out;
  std::set<std::string> ids;
  for (const auto& d : descriptions) {
    if (!d.id.empty() && !ids.insert(d.id).second) {
      throw std::invalid_argument("constraint '" + d.id + "': duplicate id");
    }
    out.push_back(makeConstraint(d));
  }
  return out;
}

}  // namespace contactrod
