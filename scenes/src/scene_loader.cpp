// Scene files (YAML) -> Scene (docs/scene-format.md). A scene either loads completely or fails with one
// SceneError that names the file, the line and column of the offending node and its dotted path, so that
// a user can fix the file without reading this code.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <utility>

#include "contactrod/meshes/mesh_wall.hpp"
#include "contactrod/model/material.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"

namespace contactrod {
namespace {

using Keys = std::vector<std::string>;

// Caps that keep a hostile or mistyped file from exhausting memory; no real robot or ramp comes close.
constexpr int kMaxNotches = 10000;
constexpr int kMaxRampSteps = 10000;
// Lengths and arc lengths are sums of decimal inputs; a bound hit within rounding is accepted.
constexpr double kRelativeSlack = 1e-9;

std::string formatNumber(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// yaml-cpp counts lines and columns from 0; editors and compilers count from 1. No mark = position 0:0.
SceneError errorAt(const std::string& file, const YAML::Mark& mark, const std::string& field,
                   const std::string& message) {
  const bool known = !mark.is_null();
  return SceneError(file, known ? mark.line + 1 : 0, known ? mark.column + 1 : 0, field, message);
}

std::string joined(const Keys& keys) {
  std::string out;
  for (const std::string& k : keys) out += (out.empty() ? "" : ", ") + k;
  return out;
}

// A YAML node with the dotted path that names it in errors. All typed reads go through here, so every
// value in a scene is checked for type, finiteness and range in one place.
class Field {
 public:
  Field(const std::string& file, YAML::Node node, std::string path)
      : file_(&file), node_(std::move(node)), path_(std::move(path)) {}

  std::string displayPath() const { return path_.empty() ? "(document)" : path_; }
  int line() const { return node_.Mark().is_null() ? 0 : node_.Mark().line + 1; }
  int column() const { return node_.Mark().is_null() ? 0 : node_.Mark().column + 1; }
  const std::string& fileName() const { return *file_; }

  [[noreturn]] void fail(const std::string& message) const { failAt(node_.Mark(), displayPath(), message); }
  [[noreturn]] void failAt(const YAML::Mark& mark, const std::string& field, const std::string& message) const {
    throw errorAt(*file_, mark, field, message);
  }

  std::string describe() const { return describeNode(node_); }
  bool isMap() const { return node_.IsMap(); }
  bool isList() const { return node_.IsSequence(); }
  bool isScalar() const { return node_.IsScalar(); }
  std::string scalarText() const { return node_.IsScalar() ? node_.Scalar() : std::string(); }

  void expectMap() const {
    if (!node_.IsMap()) fail("expected a map, got " + describe());
  }
  void expectList() const {
    if (!node_.IsSequence()) fail("expected a list, got " + describe());
  }

  // Rejects unknown and repeated keys; `what` tells the user which kind of map was being read.
  void checkKeys(const Keys& allowed, const std::string& what) const {
    expectMap();
    Keys seen;
    for (const auto& entry : node_) {
      const YAML::Node& key = entry.first;
      if (!key.IsScalar()) failAt(key.Mark(), displayPath(), "keys must be plain names, got " + describeNode(key));
      const std::string name = key.Scalar();
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
        failAt(key.Mark(), childPath(name),
               "unknown key '" + name + "' in " + what + " (allowed: " + joined(allowed) + ")");
      }
      if (std::find(seen.begin(), seen.end(), name) != seen.end()) {
        failAt(key.Mark(), childPath(name), "duplicate key '" + name + "'");
      }
      seen.push_back(name);
    }
  }

  std::optional<Field> optional(const std::string& key) const {
    const YAML::Node child = node_[key];
    if (!child.IsDefined()) return std::nullopt;
    return Field(*file_, child, childPath(key));
  }
  // A missing key is reported at the map that should contain it: that is where the user must add it.
  [[noreturn]] void missing(const std::string& key, const std::string& needed_by = "") const {
    failAt(node_.Mark(), childPath(key),
           "missing required key '" + key + "'" + (needed_by.empty() ? "" : " (needed by " + needed_by + ")"));
  }
  Field required(const std::string& key) const {
    std::optional<Field> child = optional(key);
    if (!child) missing(key);
    return *child;
  }

  std::vector<Field> items() const {
    expectList();
    std::vector<Field> out;
    for (std::size_t i = 0; i < node_.size(); ++i) {
      out.emplace_back(*file_, node_[i], path_ + "[" + std::to_string(i) + "]");
    }
    return out;
  }
  std::vector<Field> items(std::size_t count) const {
    std::vector<Field> out = items();
    if (out.size() != count) {
      fail("expected a list of " + std::to_string(count) + " values, got " + std::to_string(out.size()));
    }
    return out;
  }

  // Any real number, +infinity included; callers decide whether infinity makes sense.
  double numberOrInfinity() const {
    const double v = convert<double>("a number");
    if (std::isnan(v)) fail("NaN is not allowed");
    if (v == -HUGE_VAL) fail("-infinity is not allowed");
    return v;
  }
  double number() const {
    const double v = numberOrInfinity();
    if (!std::isfinite(v)) fail("infinity is not allowed here");
    return v;
  }
  double positive() const {
    const double v = number();
    return checked(v, v > 0.0, "> 0");
  }
  double nonNegative() const {
    const double v = number();
    return checked(v, v >= 0.0, ">= 0");
  }
  int integer() const { return convert<int>("an integer"); }
  // Only the words the format names (docs/scene-format.md): yaml-cpp would also take yes/no, on/off, y/n.
  bool boolean() const {
    const bool value = convert<bool>("true or false");
    if (node_.Scalar() != (value ? "true" : "false")) fail("expected true or false, got " + describe());
    return value;
  }
  std::string text() const {
    if (!node_.IsScalar()) fail("expected a string, got " + describe());
    return node_.Scalar();
  }
  /// A plain (unquoted) scalar that reads as a number.
  bool isNumber() const {
    if (!node_.IsScalar() || node_.Tag() == "!") return false;
    try {
      node_.as<double>();
      return true;
    } catch (const YAML::BadConversion&) {
      return false;
    }
  }
  /// The keys, in file order, of a map whose keys are open (a wall's parameters), each once: yaml-cpp keeps a repeated
  /// key, and the first value would win silently.
  std::vector<std::string> keys() const {
    expectMap();
    std::vector<std::string> out;
    for (const auto& entry : node_) {
      const YAML::Node& key = entry.first;
      if (!key.IsScalar()) failAt(key.Mark(), displayPath(), "keys must be plain names, got " + describeNode(key));
      if (std::find(out.begin(), out.end(), key.Scalar()) != out.end())
        failAt(key.Mark(), childPath(key.Scalar()), "duplicate key '" + key.Scalar() + "'");
      out.push_back(key.Scalar());
    }
    return out;
  }

  template <int N>
  Eigen::Matrix<double, N, 1> vector() const {
    const std::vector<Field> parts = items(static_cast<std::size_t>(N));
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = parts[static_cast<std::size_t>(i)].number();
    return v;
  }

  template <typename Enum>
  Enum choice(const std::vector<std::pair<std::string, Enum>>& options) const {
    const std::string value = text();
    Keys names;
    for (const auto& [name, e] : options) {
      if (name == value) return e;
      names.push_back(name);
    }
    fail("'" + value + "' is not one of: " + joined(names));
  }

 private:
  std::string childPath(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  static std::string describeNode(const YAML::Node& n) {
    switch (n.Type()) {
      case YAML::NodeType::Null: return "nothing (null)";
      case YAML::NodeType::Scalar: {
        const std::string& s = n.Scalar();
        return "'" + (s.size() > 40 ? s.substr(0, 40) + "..." : s) + "'";
      }
      case YAML::NodeType::Sequence: return "a list";
      case YAML::NodeType::Map: return "a map";
      default: return "an undefined value";
    }
  }

  double checked(double v, bool ok, const char* rule) const {
    if (!ok) fail(std::string("must be ") + rule + ", got " + formatNumber(v));
    return v;
  }

  template <typename T>
  T convert(const std::string& expected) const {
    if (!node_.IsScalar()) fail("expected " + expected + ", got " + describe());
    // yaml-cpp tags quoted scalars "!": in YAML "1.0" in quotes is a string, so it is refused as a number.
    if (node_.Tag() == "!") fail("expected " + expected + ", got the quoted string " + describe());
    try {
      return node_.as<T>();
    } catch (const YAML::BadConversion&) {
      fail("expected " + expected + ", got " + describe());
    }
  }

  const std::string* file_;
  YAML::Node node_;
  std::string path_;
};

// ---- robot ----------------------------------------------------------------------------------------

/// A superelastic hysteresis dissipates: over the strains both tables cover, unloading lies on or below
/// loading (at every point of either table; between them both are linear). One above it is a contradiction.
void checkHysteresis(const std::vector<StressStrainPoint>& loading, const std::vector<StressStrainPoint>& unloading,
                     const Field& f) {
  const double common = std::min(loading.back().strain, unloading.back().strain);
  const StressStrainCurve up_curve(loading), down_curve(unloading);  // the model's interpolants (valid tables)
  std::vector<double> strains;
  for (const auto* t : {&loading, &unloading})
    for (const StressStrainPoint& p : *t)
      if (p.strain <= common) strains.push_back(p.strain);
  for (double e : strains) {
    const double up = up_curve.stress(e), down = down_curve.stress(e);
    if (down > up + 1e-9 * std::abs(up)) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "lies above the loading table at strain %.6g (%.6g Pa against %.6g Pa): the "
                    "unloading curve of a hysteresis lies on or below its loading curve", e, down, up);
      f.fail(buf);
    }
  }
}

std::vector<StressStrainPoint> parseTable(const Field& f) {
  const std::vector<Field> rows = f.items();
  if (rows.size() < 2) f.fail("a stress-strain table needs at least 2 points");
  std::vector<StressStrainPoint> table;
  for (const Field& row : rows) {
    const Eigen::Vector2d p = row.vector<2>();
    // Strictly increasing in both columns keeps the curve invertible and the tangent modulus positive.
    if (table.empty() && (p[0] != 0.0 || p[1] != 0.0)) row.fail("the first point must be exactly [0, 0]");
    if (!table.empty() && p[0] <= table.back().strain) row.fail("strains must be strictly increasing");
    if (!table.empty() && p[1] <= table.back().stress) row.fail("stresses must be strictly increasing");
    table.push_back({p[0], p[1]});
  }
  return table;
}

MaterialDescription parseMaterial(const Field& f) {
  f.expectMap();
  MaterialDescription m;
  m.kind = f.required("type").choice<MaterialDescription::Kind>(
      {{"linear", MaterialDescription::Kind::Linear}, {"superelastic", MaterialDescription::Kind::Superelastic}});
  if (m.kind == MaterialDescription::Kind::Linear) {
    f.checkKeys({"type", "youngs_modulus", "poisson_ratio"}, "a linear material");
    m.youngs_modulus = f.required("youngs_modulus").positive();
  } else {
    // The modulus of a superelastic material is the initial slope of its loading table, never given.
    f.checkKeys({"type", "poisson_ratio", "loading", "unloading"}, "a superelastic material");
    m.loading = parseTable(f.required("loading"));
    const Field unloading = f.required("unloading");
    m.unloading = parseTable(unloading);
    checkHysteresis(m.loading, m.unloading, unloading);
  }
  if (auto nu = f.optional("poisson_ratio")) {
    m.poisson_ratio = nu->number();
    if (!(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5)) nu->fail("must be in (-1, 0.5)");
  }
  return m;
}

void parseDiameters(const Field& f, SectionDescription& s) {
  s.outer_diameter = f.required("outer_diameter").positive();
  const Field inner = f.required("inner_diameter");
  s.inner_diameter = inner.nonNegative();
  if (s.inner_diameter >= s.outer_diameter) {
    inner.fail("must be smaller than outer_diameter (" + formatNumber(s.outer_diameter) + ")");
  }
}

void parseNotch(const Field& f, SectionDescription& s) {
  f.checkKeys({"count", "depth", "height", "spacing", "offset"}, "a notch");
  const Field count = f.required("count");
  s.notch_count = count.integer();
  if (s.notch_count < 1 || s.notch_count > kMaxNotches) {
    count.fail("must be an integer in [1, " + std::to_string(kMaxNotches) + "]");
  }
  const Field depth = f.required("depth");
  s.notch_depth = depth.positive();
  if (s.notch_depth >= s.outer_diameter) {
    depth.fail("the notch must be shallower than the tube: depth must be < outer_diameter (" +
               formatNumber(s.outer_diameter) + ")");
  }
  s.notch_height = f.required("height").positive();
  s.notch_spacing = f.required("spacing").nonNegative();
  if (auto offset = f.optional("offset")) s.notch_offset = offset->nonNegative();
}

void parseStiffness(const Field& f, SectionDescription& s) {
  f.checkKeys({"EI_x", "EI_y", "GJ", "EA", "GA"}, "a generic stiffness");
  s.EI_x = f.required("EI_x").positive();
  s.EI_y = f.required("EI_y").positive();
  s.GJ = f.required("GJ").positive();
  // Infinite axial and shear stiffness is how a generic section is made inextensible and unshearable.
  for (auto [key, target] : {std::pair{"EA", &s.EA}, std::pair{"GA", &s.GA}}) {
    const Field value = f.required(key);
    *target = value.numberOrInfinity();
    if (!(*target > 0.0)) value.fail("must be > 0");
  }
}

// Notched sections need not state their length: the notch layout already fixes it.
void parseNotchedLength(const Field& f, SectionDescription& s) {
  const double layout = s.notch_offset + s.notch_count * (s.notch_height + s.notch_spacing);
  s.length = layout;
  if (auto given = f.optional("length")) {
    const double length = given->positive();
    if (length < layout * (1.0 - kRelativeSlack)) {
      given->fail("must be >= offset + count*(height+spacing) = " + formatNumber(layout));
    }
    s.length = std::max(length, layout);
  }
}

SectionDescription parseSection(const Field& f) {
  f.expectMap();
  SectionDescription s;
  s.kind = f.required("type").choice<SectionDescription::Kind>({{"tube", SectionDescription::Kind::Tube},
                                                                 {"notched", SectionDescription::Kind::Notched},
                                                                 {"generic", SectionDescription::Kind::Generic}});
  Keys keys = {"name", "type", "length", "rest_curvature"};
  if (s.kind == SectionDescription::Kind::Generic) {
    // A generic section's stiffnesses are given directly: a material would have no effect.
    keys.insert(keys.end(), {"stiffness", "outer_radius"});
    f.checkKeys(keys, "a generic section");
    s.length = f.required("length").positive();
    parseStiffness(f.required("stiffness"), s);
    if (auto r = f.optional("outer_radius")) s.generic_outer_radius = r->nonNegative();
  } else {
    const bool notched = s.kind == SectionDescription::Kind::Notched;
    keys.insert(keys.end(), {"outer_diameter", "inner_diameter", "inextensible", "material"});
    if (notched) keys.push_back("notch");
    f.checkKeys(keys, notched ? "a notched section" : "a tube section");
    parseDiameters(f, s);
    if (notched) {
      parseNotch(f.required("notch"), s);
      parseNotchedLength(f, s);
    } else {
      s.length = f.required("length").positive();
    }
    if (auto inext = f.optional("inextensible")) s.inextensible = inext->boolean();
  }
  if (auto name = f.optional("name")) s.name = name->text();
  if (auto u = f.optional("rest_curvature")) s.rest_curvature = u->vector<3>();
  if (auto m = f.optional("material")) s.material = parseMaterial(*m);
  return s;
}

double totalLength(const RobotDescription& robot) {
  double length = 0.0;
  for (const SectionDescription& s : robot.sections) length += s.length;
  return length;
}

// An arc length on the robot, 0 < s <= L; a value at L within rounding is taken as the tip.
double parseArcLength(const Field& f, double length) {
  const double s = f.number();
  if (!(s > 0.0) || s > length * (1.0 + kRelativeSlack)) {
    f.fail("must be in (0, L] with L = " + formatNumber(length) + " m (the robot length), got " + formatNumber(s));
  }
  return std::min(s, length);
}

/// A spacing along the robot (of cable guides, of candidate contact nodes): positive, and at least
/// L / kMostAlongTheRobot, so that a typo cannot ask for millions of guides or nodes (their dense algebra
/// would exhaust the memory, or take hours).
constexpr double kMostAlongTheRobot = 2000.0;
double atLeastFraction(const Field& f, double length, const char* what) {
  const double v = f.positive();
  if (v < length / kMostAlongTheRobot)
    f.fail(formatNumber(v) + " m would place more than " + formatNumber(kMostAlongTheRobot) + " " + what +
           " along the " + formatNumber(length) + " m robot (the least spacing is L/" + formatNumber(kMostAlongTheRobot) +
           " = " + formatNumber(length / kMostAlongTheRobot) + " m)");
  return v;
}

CableDescription parseCable(const Field& f, double length) {
  f.checkKeys({"name", "offset", "anchor", "friction", "routing", "guide_spacing"}, "a cable");
  CableDescription c;
  if (auto name = f.optional("name")) c.name = name->text();
  c.offset = f.required("offset").vector<2>();
  if (auto anchor = f.optional("anchor")) {
    if (!(anchor->isScalar() && anchor->scalarText() == "tip")) c.anchor_s = parseArcLength(*anchor, length);
  }
  if (auto mu = f.optional("friction")) c.friction = mu->nonNegative();
  const std::optional<Field> routing = f.optional("routing");
  if (routing) {
    c.routing = routing->choice<CableRouting>({{"notch_edges", CableRouting::NotchEdges},
                                               {"guide_spacing", CableRouting::GuideSpacing},
                                               {"continuous", CableRouting::Continuous}});
  }
  const std::optional<Field> spacing = f.optional("guide_spacing");
  if (spacing) c.guide_spacing = atLeastFraction(*spacing, length, "guides");
  // Continuous routing has no guides, so a spacing would be silently ignored: refuse it instead.
  if (spacing && c.routing == CableRouting::Continuous) spacing->fail("has no effect with routing: continuous");
  if (!spacing && c.routing == CableRouting::GuideSpacing) f.missing("guide_spacing", "routing: guide_spacing");
  return c;
}

RobotDescription parseRobot(const Field& f) {
  f.checkKeys({"name", "material", "sections", "cables"}, "robot");
  RobotDescription robot;
  if (auto name = f.optional("name")) robot.name = name->text();
  robot.material = parseMaterial(f.required("material"));
  const Field sections = f.required("sections");
  for (const Field& s : sections.items()) robot.sections.push_back(parseSection(s));
  if (robot.sections.empty()) sections.fail("the robot needs at least one section");
  const double length = totalLength(robot);
  // The result files' readers (compare, render) take what a run can write (result_io.hpp, kLongestRobot).
  if (!(length <= kLongestRobot)) sections.fail("the robot is " + formatNumber(length) + " m long: at most 1000 m");
  if (auto cables = f.optional("cables")) {
    for (const Field& c : cables->items()) robot.cables.push_back(parseCable(c, length));
  }
  return robot;
}

// ---- base, loads, solver ---------------------------------------------------------------------------

void parseBase(const Field& f, Scene& scene) {
  f.checkKeys({"position", "quaternion_wxyz"}, "base");
  if (auto p = f.optional("position")) {
    scene.base_position = p->vector<3>();
    if (!(scene.base_position.norm() <= kFarthestBase)) p->fail("the base lies farther than 1000 m from the origin");
  }
  if (auto q = f.optional("quaternion_wxyz")) {
    const Quat value = q->vector<4>();
    // A visibly non-unit quaternion is a typo, not rounding; only rounding is corrected.
    if (std::abs(value.norm() - 1.0) > 1e-6) {
      q->fail("must be a unit quaternion (norm within 1e-6 of 1), norm is " + formatNumber(value.norm()));
    }
    scene.base_orientation = value / value.norm();
  }
}

std::vector<PointLoad> parsePointLoads(const Field& f, double length) {
  std::vector<PointLoad> loads;
  for (const Field& item : f.items()) {
    item.checkKeys({"s", "force"}, "a point load");
    loads.push_back({parseArcLength(item.required("s"), length), item.required("force").vector<3>()});
  }
  return loads;
}

void parseLoads(const Field& f, double length, Scene& scene) {
  f.checkKeys({"tip_force", "tip_moment", "point_loads"}, "loads");
  if (auto v = f.optional("tip_force")) scene.tip_force = v->vector<3>();
  if (auto v = f.optional("tip_moment")) scene.tip_moment = v->vector<3>();
  if (auto v = f.optional("point_loads")) scene.point_loads = parsePointLoads(*v, length);
}

SolverSettings parseSolver(const Field& f, double length) {
  f.checkKeys({"max_step", "tolerance", "contact_spacing"}, "solver");
  SolverSettings settings;
  if (auto v = f.optional("max_step")) settings.max_step = v->positive();
  if (auto v = f.optional("tolerance")) settings.tolerance = v->positive();
  if (auto v = f.optional("contact_spacing")) settings.contact_spacing = atLeastFraction(*v, length, "candidate nodes");
  return settings;
}

// ---- environment -------------------------------------------------------------------------------------

/// The parameters given as a list of other than 3 values: a vector of the wrong length, or a list where the
/// kind reads a number or a word (`radius: [0.001]`). Only the geometry library knows which: the complete
/// description, with a placeholder vector in each such place, is built, and a form it refuses is named as
/// such; else the first one's length is wrong.
[[noreturn]] void reportListForms(const ConstraintDescription& d, const std::vector<std::pair<std::string, Field>>& lists) {
  try {
    makeConstraint(d);
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    for (const auto& [key, v] : lists) {
      const std::size_t at = message.find("parameter '" + key + "' must be "), got = message.find(" (got a vector)", at);
      if (at == std::string::npos || got == std::string::npos) continue;
      const std::size_t n = v.items().size();
      v.fail(message.substr(0, got) + " (got a list of " + std::to_string(n) + (n == 1 ? " value)" : " values)"));
    }
  }
  const Field& first = lists.front().second;
  const std::size_t n = first.items().size();
  first.fail("expected a list of 3 values, got a list of " + std::to_string(n) + (n == 1 ? " value" : " values"));
}

/// One wall constraint: `type`, `id`, optional `region: [s_min, s_max]`, and the parameters of its kind
/// (numbers, 3-vectors, 3x3 matrices as lists of rows, or words such as `side: inside`). The geometry
/// library validates the parameters; its message is reported at this entry.
ConstraintDescription parseConstraint(const Field& f, double length) {
  f.expectMap();
  ConstraintDescription d;
  d.kind = f.required("type").text();
  d.id = f.required("id").text();
  std::vector<std::pair<std::string, Field>> wrong_lengths;
  for (const std::string& key : f.keys()) {
    if (key == "type" || key == "id") continue;
    const Field v = f.required(key);
    if (key == "region") {
      const Eigen::Vector2d r = v.vector<2>();
      if (!(r[0] >= 0.0 && r[0] <= r[1] && r[1] <= length * (1.0 + 1e-9)))
        v.fail("the region must satisfy 0 <= s_min <= s_max <= L (L = " + formatNumber(length) + " m)");
      d.region = ArcLengthRegion{r[0], std::min(r[1], length)};
    } else if (v.isNumber()) {
      d.scalars[key] = v.number();
    } else if (v.isScalar()) {
      d.options[key] = v.text();
      // A mesh file is named relative to the scene file (docs/scene-format.md, type mesh).
      if (d.kind == "mesh" && key == "file" && std::filesystem::path(d.options[key]).is_relative())
        d.options[key] = (std::filesystem::path(f.fileName()).parent_path() / d.options[key]).lexically_normal().string();
    } else if (v.isList() && !v.items().empty() && v.items().front().isList()) {
      const std::vector<Field> rows = v.items(3);
      Eigen::Matrix3d m;
      for (int i = 0; i < 3; ++i) m.row(i) = rows[static_cast<std::size_t>(i)].vector<3>().transpose();
      d.matrices[key] = m;
    } else if (v.isList() && v.items().size() != 3) {
      wrong_lengths.emplace_back(key, v);
      d.vectors[key] = Eigen::Vector3d::Zero();  // a placeholder: reportListForms
    } else {
      d.vectors[key] = v.vector<3>();
    }
  }
  if (!wrong_lengths.empty()) reportListForms(d, wrong_lengths);
  try {
    makeConstraint(d);
  } catch (const std::invalid_argument& e) {
    f.fail(e.what());
  }
  return d;
}

std::vector<ConstraintDescription> parseEnvironment(const Field& f, double length) {
  registerMeshConstraintKind();  // type: mesh (contactrod::meshes)
  std::vector<ConstraintDescription> walls;
  for (const Field& item : f.items()) {
    walls.push_back(parseConstraint(item, length));
    for (std::size_t k = 0; k + 1 < walls.size(); ++k)
      if (walls[k].id == walls.back().id) item.required("id").fail("duplicate constraint id '" + walls.back().id + "'");
  }
  return walls;
}

// ---- steps -----------------------------------------------------------------------------------------

std::vector<double> parseTensions(const Field& f, std::size_t cables) {
  // A bare number is shorthand for the common single-cable robot; otherwise one value per cable.
  if (f.isScalar()) {
    if (cables != 1) {
      f.fail("a single number is allowed only for a robot with exactly one cable; give a list of " +
             std::to_string(cables) + " values");
    }
    return {f.nonNegative()};
  }
  if (!f.isList()) f.fail("expected a number or a list of numbers (one per cable), got " + f.describe());
  std::vector<Field> values = f.items();
  if (values.size() != cables) {
    f.fail("expected " + std::to_string(cables) + " tension value(s), one per cable, got " +
           std::to_string(values.size()));
  }
  std::vector<double> tensions;
  for (const Field& v : values) tensions.push_back(v.nonNegative());
  return tensions;
}

/// Tension sigmas: one number for every cable, or one per cable (N, >= 0; 0 = known exactly).
std::vector<double> parseSigmas(const Field& f, std::size_t cables) {
  if (f.isScalar()) return std::vector<double>(cables, f.nonNegative());
  std::vector<double> out;
  for (const Field& v : f.items(cables)) out.push_back(v.nonNegative());
  return out;
}

StepDescription parseStep(const Field& f, const RobotDescription& robot, std::size_t index) {
  f.checkKeys({"label", "tension", "insertion", "rotation", "tip_force", "tip_moment", "point_loads", "branch", "tip",
               "tip_sigma", "tension_sigma", "tip_direction", "tip_direction_sigma"},
              "a step");
  StepDescription step;
  step.line = f.line();
  step.column = f.column();
  step.label = "step " + std::to_string(index + 1);
  if (auto v = f.optional("label")) step.label = v->text();
  const std::size_t cables = robot.cables.size();
  if (auto v = f.optional("tension")) {
    step.tensions = parseTensions(*v, cables);
  } else if (cables > 0) {
    f.missing("tension", "a robot with cables");
  }
  if (auto v = f.optional("insertion")) {
    step.insertion = v->number();
    // The readers of result files take bases within 10 km of the origin (result_io.hpp): a step's base is the
    // scene's (within 1000 m) moved along its axis by the insertion.
    if (!(std::abs(step.insertion) <= kFarthestBase)) v->fail("must lie within 1000 m either way (got " + formatNumber(step.insertion) + " m)");
  }
  if (auto v = f.optional("rotation")) step.rotation = v->number();
  if (auto v = f.optional("tip_force")) step.tip_force = v->vector<3>();
  if (auto v = f.optional("tip_moment")) step.tip_moment = v->vector<3>();
  if (auto v = f.optional("point_loads")) step.point_loads = parsePointLoads(*v, totalLength(robot));
  if (auto v = f.optional("branch")) {
    step.branch = v->choice<Branch>({{"loading", Branch::Loading}, {"unloading", Branch::Unloading}});
  }
  if (auto v = f.optional("tip")) step.tip = v->vector<3>();
  if (auto v = f.optional("tip_sigma")) step.tip_sigma = v->positive();
  if (auto v = f.optional("tension_sigma")) step.tension_sigma = parseSigmas(*v, cables);
  if (auto v = f.optional("tip_direction")) {
    const Vec3 d = v->vector<3>();
    if (!(d.norm() > 0.0)) v->fail("must be a nonzero vector (the measured tip tangent; normalised on load)");
    step.tip_direction = d.normalized();
  }
  if (auto v = f.optional("tip_direction_sigma")) step.tip_direction_sigma = v->positive();
  return step;
}

std::vector<StepDescription> parseRamp(const Field& f, std::size_t cables) {
  f.checkKeys({"from", "to", "count", "cable", "return"}, "a ramp");
  if (cables == 0) f.fail("a ramp needs a robot with at least one cable");
  const double from = f.required("from").nonNegative();
  const double to = f.required("to").nonNegative();
  const Field count_field = f.required("count");
  const int count = count_field.integer();
  if (count < 2 || count > kMaxRampSteps) {
    count_field.fail("must be an integer in [2, " + std::to_string(kMaxRampSteps) + "]");
  }
  int cable = 0;
  if (auto c = f.optional("cable")) {
    cable = c->integer();
    if (cable < 0 || static_cast<std::size_t>(cable) >= cables) {
      c->fail("must be a cable index in [0, " + std::to_string(cables - 1) + "]");
    }
  }
  const bool back = f.optional("return") ? f.required("return").boolean() : false;

  // Up count-1 intervals, then (optionally) down again without repeating the peak.
  std::vector<int> positions;
  for (int k = 0; k < count; ++k) positions.push_back(k);
  if (back) {
    for (int k = count - 2; k >= 0; --k) positions.push_back(k);
  }
  std::vector<StepDescription> steps;
  for (int k : positions) {
    StepDescription step;
    step.label = "ramp " + std::to_string(steps.size() + 1);
    step.tensions.assign(cables, 0.0);
    // The end point is set exactly so that the peak equals `to` regardless of rounding.
    step.tensions[static_cast<std::size_t>(cable)] = k == count - 1 ? to : from + (to - from) * k / (count - 1);
    steps.push_back(step);
  }
  return steps;
}

std::vector<StepDescription> parseSteps(const Field& f, const RobotDescription& robot) {
  if (f.isMap()) {
    f.checkKeys({"ramp"}, "steps (a map form of steps holds only a ramp)");
    return parseRamp(f.required("ramp"), robot.cables.size());
  }
  if (!f.isList()) f.fail("expected a list of steps or a map {ramp: ...}, got " + f.describe());
  std::vector<StepDescription> steps;
  const std::vector<Field> items = f.items();
  for (std::size_t i = 0; i < items.size(); ++i) steps.push_back(parseStep(items[i], robot, i));
  if (steps.empty()) f.fail("at least one step is needed");
  return steps;
}

// ---- estimation ------------------------------------------------------------------------------------

/// A prior {prior, sigma, min, max}, or `fixed` (not estimated). `fallback` is the default mean.
/// A prior block; a `min` below `floor` (or at it, unless `floor_allowed`) is refused at its own line.
std::optional<Prior> parsePrior(const Field& f, double fallback, double lower, double upper, double floor,
                                bool floor_allowed) {
  if (f.isScalar() && f.scalarText() == "fixed") return std::nullopt;
  f.checkKeys({"prior", "sigma", "min", "max"}, "a prior (or the word fixed)");
  Prior p{fallback, f.required("sigma").positive(), lower, upper};
  if (auto v = f.optional("prior")) p.mean = v->number();
  if (auto v = f.optional("min")) {
    p.lower = v->number();
    if (p.lower < floor || (!floor_allowed && p.lower == floor))
      v->fail(std::string(floor_allowed ? "must be >= " : "must be > ") + formatNumber(floor));
  }
  if (auto v = f.optional("max")) p.upper = v->number();
  if (!(p.lower < p.upper)) f.fail("min must be below max");
  if (p.mean < p.lower || p.mean > p.upper) f.fail("the prior mean " + formatNumber(p.mean) + " lies outside [min, max]");
  return p;
}

FreeLoad parseFreeLoad(const Field& f, double length, std::size_t steps) {
  f.checkKeys({"id", "interval", "s", "direction", "magnitude_sigma", "steps"}, "a free load");
  FreeLoad load;
  load.id = f.required("id").text();
  if (load.id.empty()) f.required("id").fail("must not be empty (it names the load in results)");
  if (auto v = f.optional("s")) {
    if (f.optional("interval")) v->fail("give either s (a known location) or interval, not both");
    load.s_min = load.s_max = parseArcLength(*v, length);
  } else {
    const Field interval = f.required("interval");
    const std::vector<Field> ends = interval.items(2);
    load.s_min = parseArcLength(ends[0], length);
    load.s_max = parseArcLength(ends[1], length);
    if (!(load.s_min < load.s_max)) interval.fail("expected [s_min, s_max] with s_min < s_max");
  }
  if (auto v = f.optional("direction")) {
    const Vec3 d = v->vector<3>();
    if (!(d.norm() > 0.0)) v->fail("the direction must not be zero");
    load.direction = d.normalized();
  }
  if (auto v = f.optional("magnitude_sigma")) load.magnitude_sigma = v->positive();
  if (auto v = f.optional("steps")) {
    for (const Field& item : v->items()) {
      const int k = item.integer();
      if (k < 0 || static_cast<std::size_t>(k) >= steps)
        item.fail("must be a step index in [0, " + std::to_string(steps) + ")");
      load.steps.push_back(k);
    }
  }
  return load;
}

EstimationDescription parseEstimation(const Field& f, const RobotDescription& robot, std::size_t steps) {
  f.checkKeys({"tip_sigma", "tension_sigma", "tip_direction_sigma", "friction", "stiffness_scale", "free_loads", "carry_posterior", "joint",
               "joint_search", "max_iterations"},
              "the estimation block");
  EstimationDescription e;
  if (auto v = f.optional("tip_sigma")) e.tip_sigma = v->positive();
  if (auto v = f.optional("tip_direction_sigma")) e.tip_direction_sigma = v->positive();
  if (auto v = f.optional("tension_sigma")) e.tension_sigma = v->nonNegative();
  e.setup.tension_uncertain = e.tension_sigma > 0.0;
  // Defaults (MODEL.md §8): the friction coefficient around the cables' own, a stiffness scale around 1.
  const double mu = robot.cables.empty() ? 0.0 : robot.cables.front().friction;
  e.setup.friction = Prior{mu, 0.1, 0.0, 0.9};
  e.setup.stiffness_scale = Prior{1.0, 0.1, 0.2, 5.0};
  if (robot.cables.empty()) e.setup.friction.reset();
  if (auto v = f.optional("friction")) e.setup.friction = parsePrior(*v, mu, 0.0, 0.9, 0.0, true);
  if (auto v = f.optional("stiffness_scale")) e.setup.stiffness_scale = parsePrior(*v, 1.0, 0.2, 5.0, 0.0, false);
  if (auto v = f.optional("free_loads"))
    for (const Field& item : v->items()) {
      e.setup.free_loads.push_back(parseFreeLoad(item, totalLength(robot), steps));
      for (std::size_t k = 0; k + 1 < e.setup.free_loads.size(); ++k)
        if (e.setup.free_loads[k].id == e.setup.free_loads.back().id)
          item.required("id").fail("duplicate free load id '" + e.setup.free_loads.back().id + "'");
    }
  if (auto v = f.optional("carry_posterior")) e.setup.carry_posterior = v->boolean();
  if (auto v = f.optional("joint")) e.setup.joint = v->boolean();
  if (auto v = f.optional("joint_search")) e.setup.joint_search = v->boolean();
  if (auto v = f.optional("max_iterations")) {
    e.setup.max_iterations = v->integer();
    if (e.setup.max_iterations < 1 || e.setup.max_iterations > 1000) v->fail("must be in [1, 1000]");
  }
  return e;
}

Scene parseDocument(const Field& root, const std::string& name, bool with_estimation) {
  if (!root.isMap()) root.fail("a scene file must be a map with keys name, robot, steps, ...");
  root.checkKeys({"name", "description", "robot", "base", "loads", "environment", "solver", "estimation", "steps"},
                 "the scene");
  Scene scene;
  scene.source_path = name;
  scene.name = root.required("name").text();
  if (auto d = root.optional("description")) scene.description = d->text();
  scene.robot = parseRobot(root.required("robot"));
  if (auto b = root.optional("base")) parseBase(*b, scene);
  if (auto l = root.optional("loads")) parseLoads(*l, totalLength(scene.robot), scene);
  if (auto e = root.optional("environment")) scene.environment = parseEnvironment(*e, totalLength(scene.robot));
  if (auto s = root.optional("solver")) scene.solver = parseSolver(*s, totalLength(scene.robot));
  scene.steps = parseSteps(root.required("steps"), scene.robot);
  if (auto e = root.optional("estimation"); e && with_estimation)
    scene.estimation = parseEstimation(*e, scene.robot, scene.steps.size());
  return scene;
}

/// The one YAML document of a file's text (`what` names its kind in the messages).
YAML::Node singleDocument(const std::string& yaml_text, const std::string& name, const std::string& what) {
  std::vector<YAML::Node> documents;
  try {
    documents = YAML::LoadAll(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw errorAt(name, e.mark, "(syntax)", e.msg);
  }
  if (documents.empty()) throw SceneError(name, 1, 1, "(document)", "the file is empty; expected " + what);
  if (documents.size() > 1) {
    throw errorAt(name, documents[1].Mark(), "(document)", "only one YAML document is allowed (" + what + ")");
  }
  return documents.front();
}

std::string readText(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw SceneError(path, 0, 0, "(file)", "is a directory, not a file");
  // Not a FIFO or a device: reading one waits for a writer, or never ends (/dev/zero).
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw SceneError(path, 0, 0, "(file)", "is not a regular file (a device, FIFO or socket)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path, 0, 0, "(file)", std::string("cannot open the file: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw SceneError(path, 0, 0, "(file)", "cannot read the file");
  return text.str();
}

Scene parseSceneText(const std::string& yaml_text, const std::string& name, bool with_estimation) {
  const YAML::Node document = singleDocument(yaml_text, name, "a scene map");
  try {
    return parseDocument(Field(name, document, ""), name, with_estimation);
  } catch (const YAML::Exception& e) {
    // Field checks every type before yaml-cpp sees it; this only keeps an unforeseen case from escaping.
    throw errorAt(name, e.mark, "(yaml)", e.msg);
  }
}

}  // namespace

Scene parseScene(const std::string& yaml_text, const std::string& name) { return parseSceneText(yaml_text, name, true); }

Scene loadScene(const std::string& path) { return parseSceneText(readText(path), path, true); }

Scene loadSceneWithoutEstimation(const std::string& path) { return parseSceneText(readText(path), path, false); }

EstimationDescription loadEstimationBlock(const std::string& path, const Scene& scene) {
  const YAML::Node document = singleDocument(readText(path), path, "the keys of an estimation block");
  try {
    const Field block(path, document, "estimation");
    if (!block.isMap()) block.fail("expected a map: the keys of an estimation block");
    return parseEstimation(block, scene.robot, scene.steps.size());
  } catch (const YAML::Exception& e) {
    throw errorAt(path, e.mark, "(yaml)", e.msg);
  }
}

}  // namespace contactrod
