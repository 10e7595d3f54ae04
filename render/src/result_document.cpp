#include "contactrod/render/result_document.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "contactrod/meshes/triangle_mesh.hpp"
#include "contactrod/scenes/measurement.hpp"
#include "contactrod/scenes/result_compare.hpp"
#include "contactrod/scenes/result_io.hpp"

namespace contactrod::render {
namespace {

using nlohmann::json;

/// A JSON value together with its path in the document, so that every error names the field.
class Node {
 public:
  Node(const json& j, std::string path, const std::string& file) : j_(j), path_(std::move(path)), file_(file) {}

  [[noreturn]] void fail(const std::string& message) const { throw ResultFormatError(file_, path_, message); }
  const std::string& path() const { return path_; }
  const json& raw() const { return j_; }

  bool has(const char* key) const { return j_.is_object() && j_.contains(key); }
  Node at(const char* key) const {
    if (!j_.is_object()) fail("expected an object");
    const std::string p = path_.empty() ? key : path_ + "." + key;
    if (!j_.contains(key)) throw ResultFormatError(file_, p, "missing");
    return Node(j_.at(key), p, file_);
  }
  std::optional<Node> optional(const char* key) const {
    if (!has(key) || j_.at(key).is_null()) return std::nullopt;
    return at(key);
  }
  std::vector<Node> items() const {
    if (!j_.is_array()) fail("expected an array");
    std::vector<Node> out;
    for (std::size_t i = 0; i < j_.size(); ++i) out.emplace_back(j_[i], path_ + "[" + std::to_string(i) + "]", file_);
    return out;
  }
  double number() const {
    if (!j_.is_number()) fail("expected a number");
    const double v = j_.get<double>();
    if (!std::isfinite(v)) fail("expected a finite number");
    return v;
  }
  std::string text() const {
    if (!j_.is_string()) fail("expected a string");
    return j_.get<std::string>();
  }
  bool boolean() const {
    if (!j_.is_boolean()) fail("expected true or false");
    return j_.get<bool>();
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vector() const {
    if (!j_.is_array() || j_.size() != static_cast<std::size_t>(N))
      fail("expected an array of " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> v;
    const std::vector<Node> it = items();
    for (int i = 0; i < N; ++i) v[i] = it[static_cast<std::size_t>(i)].number();
    return v;
  }
  /// A position (m) within kFarthestPosition of the origin, as every position a run writes is (result_io.hpp;
  /// far beyond, the framing of the view overflows and the picture comes out blank).
  Vec3 position() const {
    const Vec3 p = vector<3>();
    if (!(p.norm() <= kFarthestPosition)) fail("farther than 10 km from the origin");
    return p;
  }
  std::vector<double> numbers() const {
    std::vector<double> v;
    for (const Node& n : items()) v.push_back(n.number());
    return v;
  }

 private:
  const json& j_;
  std::string path_;
  const std::string& file_;
};

SectionGeometry parseSection(const Node& n) {
  SectionGeometry sec;
  sec.name = n.at("name").text();
  sec.kind = n.at("kind").text();
  const Eigen::Vector2d s = n.at("s").vector<2>();
  sec.s0 = s[0];
  sec.s1 = s[1];
  if (!(sec.s0 <= sec.s1)) n.at("s").fail("s0 must not exceed s1");
  sec.outer_radius = n.at("outer_radius").number();
  sec.inner_radius = n.at("inner_radius").number();
  if (!(sec.outer_radius >= 0.0)) n.at("outer_radius").fail("must be >= 0");
  if (!(sec.inner_radius >= 0.0 && (sec.inner_radius < sec.outer_radius || sec.inner_radius == 0.0)))
    n.at("inner_radius").fail("must be >= 0 and below outer_radius");
  for (const Node& c : n.at("notches").items()) {
    const Eigen::Vector3d v = c.vector<3>();
    if (!(v[0] >= sec.s0 - 1e-12 && v[0] < v[1] && v[1] <= sec.s1 + 1e-12))
      c.fail("a notch [s_start, s_end, depth] must lie inside its section with s_start < s_end");
    if (!(v[2] > 0.0 && v[2] <= 2.0 * sec.outer_radius)) c.fail("the depth must be in (0, 2 outer_radius]");
    sec.notches.push_back({v[0], v[1], v[2]});
  }
  return sec;
}

/// The mesh file of a mesh wall: the absolute path of the run when that file exists (the result may be read from
/// another directory), else `file` as written (relative to the working directory, like in a scene).
std::string meshPath(const Node& n, std::string& tried) {
  const std::string given = n.at("file").text();
  if (const auto resolved = n.optional("resolved"))
    if (const auto absolute = resolved->optional("file")) {
      tried = absolute->text();
      std::error_code ec;
      if (std::filesystem::is_regular_file(tried, ec)) return tried;
    }
  return given;
}

/// Reads the triangles of a `type: mesh` wall the way the scene's wall was built (importMesh with its scale, then
/// its offset), so that the picture shows the surface the solver saw.
std::shared_ptr<const WallMesh> loadWallMesh(const Node& n) {
  const double scale = n.at("scale").number();
  if (!(scale > 0.0)) n.at("scale").fail("must be > 0");
  const Vec3 offset = n.has("offset") ? Vec3(n.at("offset").vector<3>()) : Vec3::Zero();
  std::string tried;
  const std::string path = meshPath(n, tried);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    if (std::filesystem::exists(path, ec))  // a device or a FIFO: it exists, but is no file to read
      n.at("file").fail("the mesh file " + path + " is not a regular file");
    n.at("file").fail("the mesh file " + path + " does not exist" + (tried.empty() || tried == path ? "" : " (nor " + tried + ")"));
  }
  RepairedMesh repaired;
  try {
    repaired = importMesh(path, ImportOptions{scale});
  } catch (const MeshError& e) {
    n.at("file").fail(std::string("the mesh cannot be used: ") + e.what());
  }
  // With `caps: walls` the caps closing the open ends push too: draw them as well.
  const bool caps = n.has("caps") && n.at("caps").text() == "walls";
  const TriangleMesh& surface = caps ? repaired.closed : repaired.wall;
  auto mesh = std::make_shared<WallMesh>();
  mesh->path = path;
  mesh->vertices.reserve(surface.vertices.size());
  for (const Eigen::Vector3d& v : surface.vertices) mesh->vertices.push_back(v + offset);
  mesh->triangles.reserve(surface.triangles.size());
  for (const std::array<int, 3>& t : surface.triangles)
    mesh->triangles.push_back({static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]),
                               static_cast<std::uint32_t>(t[2])});
  return mesh;
}

WallEntry parseWall(const Node& n) {
  WallEntry w;
  ConstraintDescription& d = w.description;
  d.id = n.at("id").text();
  d.kind = n.at("type").text();
  if (auto r = n.optional("region")) {
    const Eigen::Vector2d v = r->vector<2>();
    d.region = ArcLengthRegion{v[0], v[1]};
  }
  if (!n.raw().is_object()) n.fail("expected an object");
  for (const auto& [key, value] : n.raw().items()) {
    if (key == "id" || key == "type" || key == "region") continue;
    const Node v = n.at(key.c_str());
    if (value.is_number()) {
      d.scalars[key] = v.number();
    } else if (value.is_string()) {
      d.options[key] = value.get<std::string>();
    } else if (value.is_array() && !value.empty() && value[0].is_array()) {
      const std::vector<Node> rows = v.items();
      if (rows.size() != 3) v.fail("expected a 3x3 matrix (3 rows)");
      Eigen::Matrix3d m;
      for (int i = 0; i < 3; ++i) m.row(i) = rows[static_cast<std::size_t>(i)].vector<3>().transpose();
      d.matrices[key] = m;
    } else if (value.is_array()) {
      d.vectors[key] = v.vector<3>();
    }
    // other values (objects, booleans) belong to kinds this build does not know; they are kept out
  }
  if (d.kind == "mesh") {  // drawn from its triangles, whether or not this program registered the mesh kind
    w.mesh = loadWallMesh(n);
    return w;
  }
  const std::vector<std::string>& known = constraintKinds();
  const bool builtin = std::find(known.begin(), known.end(), d.kind) != known.end();
  try {
    makeConstraint(d);
  } catch (const std::exception& e) {
    if (builtin) n.fail(e.what());
    w.drawable = false;  // e.g. a mesh wall when the mesh kind is not registered in this program
  }
  return w;
}

ContactForce parseContact(const Node& n) {
  ContactForce c;
  c.constraint = n.at("constraint").text();
  c.force = n.at("force").vector<3>();
  c.magnitude = n.at("magnitude").number();
  if (!(c.magnitude >= 0.0)) n.at("magnitude").fail("must be >= 0");
  if (auto l = n.optional("location")) c.location = l->number();
  if (auto sd = n.optional("magnitude_std")) {
    c.magnitude_std = sd->number();
    if (!(*c.magnitude_std >= 0.0)) sd->fail("must be >= 0");
  }
  return c;
}

StepFrames parseStep(const Node& n, std::size_t i) {
  StepFrames st;
  st.index = i;
  st.label = n.at("label").text();
  st.converged = n.at("converged").boolean();
  st.status = n.at("status").text();
  const Node input = n.at("input");
  st.tension = input.at("tension").numbers();
  st.base_position = input.at("base_position").position();
  st.base_quaternion = input.at("base_quaternion_wxyz").vector<4>();
  if (std::abs(st.base_quaternion.norm() - 1.0) > 1e-6) input.at("base_quaternion_wxyz").fail("not a unit quaternion");
  if (!st.converged) return st;
  const Node shape = n.at("shape");
  st.s = shape.at("s").numbers();
  for (const Node& p : shape.at("position").items()) st.position.push_back(p.position());
  for (const Node& q : shape.at("quaternion_wxyz").items()) {
    Quat v = q.vector<4>();
    if (std::abs(v.norm() - 1.0) > 1e-6) q.fail("not a unit quaternion");
    st.quaternion.push_back(v);
  }
  if (st.s.size() < 2) shape.at("s").fail("a shape needs at least 2 nodes");
  if (st.position.size() != st.s.size()) shape.at("position").fail("needs one entry per node of shape.s");
  if (st.quaternion.size() != st.s.size()) shape.at("quaternion_wxyz").fail("needs one entry per node of shape.s");
  for (std::size_t k = 1; k < st.s.size(); ++k)
    if (!(st.s[k] > st.s[k - 1]))
      shape.at("s").items()[k].fail("arc lengths must be strictly increasing");
  st.tip = n.at("tip").at("position").position();
  if (auto m = n.optional("measured_tip")) st.measured_tip = m->vector<3>();
  for (const Node& c : n.at("contacts").items()) st.contacts.push_back(parseContact(c));
  return st;
}

}  // namespace

ResultFormatError::ResultFormatError(const std::string& file, const std::string& field, const std::string& message)
    : std::runtime_error(file + ": " + (field.empty() ? std::string() : field + ": ") + message), field_(field) {}

double ResultDocument::outerRadiusAt(double s) const {
  for (const SectionGeometry& sec : sections)
    if (s < sec.s1) return sec.outer_radius;
  return sections.empty() ? 0.0 : sections.back().outer_radius;
}

ResultDocument parseResultDocument(const std::string& text, const std::string& file) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // a syntax error, or a number beyond double's range (1e400)
    throw ResultFormatError(file, "", std::string("not valid JSON (") + e.what() + ")");
  }
  const Node root(j, "", file);
  if (!j.is_object()) root.fail("expected a JSON object (a contactrod result.json)");
  if (root.at("format").text() != "contactrod-result") root.at("format").fail("expected \"contactrod-result\"");
  if (root.at("format_version").number() != 1.0) root.at("format_version").fail("this program reads version 1");
  ResultDocument doc;
  doc.file = file;
  doc.command = root.at("command").text();
  doc.scene_name = root.at("scene").at("name").text();
  const Node robot = root.at("robot");
  doc.length = robot.at("length").number();
  if (!(doc.length > 0.0)) robot.at("length").fail("must be > 0");
  const Node geometry = robot.at("geometry");
  for (const Node& s : geometry.at("sections").items()) doc.sections.push_back(parseSection(s));
  if (doc.sections.empty()) geometry.at("sections").fail("needs at least one section");
  for (const Node& w : root.at("environment").items()) doc.environment.push_back(parseWall(w));
  const std::vector<Node> steps = root.at("steps").items();
  for (std::size_t i = 0; i < steps.size(); ++i) doc.steps.push_back(parseStep(steps[i], i));
  return doc;
}

ResultDocument readResultDocument(const std::string& named) {
  const std::string path = resultFileAt(named);
  if (path.empty()) throw ResultFormatError(named, "", "a folder without result.json");
  std::error_code ec;  // not a FIFO or a device: reading one waits for a writer, or never ends
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw ResultFormatError(path, "", "not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ResultFormatError(path, "", "cannot be read");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in.good() && !in.eof()) throw ResultFormatError(path, "", "cannot be read");
  return parseResultDocument(ss.str(), path);
}

void attachMeasurement(ResultDocument& doc, const std::string& path) {
  std::vector<MeasuredStep> steps;
  try {
    steps = readMeasurement(path);
    if (steps.size() != doc.steps.size())
      throw ResultFormatError(path, "steps", "has " + std::to_string(steps.size()) + " steps, the result " +
                                                 std::to_string(doc.steps.size()) + ": they are matched one to one");
    // What compare refuses against its result is refused here too.
    for (std::size_t i = 0; i < steps.size(); ++i) {
      std::vector<std::string> walls;
      for (const ContactForce& f : doc.steps[i].contacts) walls.push_back(f.constraint);
      checkMeasuredStep(steps[i], i, doc.length, doc.steps[i].converged ? &walls : nullptr, path);
    }
  } catch (const ResultReadError& e) {  // "FILE: FIELD: MESSAGE" already
    const std::string what = e.what(), prefix = path + ": ";
    throw ResultFormatError(path, "", what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
  }
  for (std::size_t i = 0; i < steps.size(); ++i) {
    doc.steps[i].measured_shape.clear();
    for (const MeasuredPoint& p : steps[i].shape) doc.steps[i].measured_shape.push_back(p.position);
  }
}

}  // namespace contactrod::render
