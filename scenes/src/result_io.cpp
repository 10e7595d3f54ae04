#include "contactrod/scenes/result_io.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

namespace contactrod {
namespace {

using nlohmann::json;

json vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

json pointLoadsJson(const std::vector<PointLoad>& loads) {
  json a = json::array();
  for (const PointLoad& p : loads) a.push_back({{"s", p.s}, {"force", vec(p.force)}});
  return a;
}

const char* branchName(Branch b) { return b == Branch::Loading ? "loading" : "unloading"; }

json cableJson(const std::vector<GuideState>& guides) {
  json c;
  c["tension"] = json::array();
  c["guides"] = json::array();
  for (const GuideState& g : guides) {
    if (!g.anchor) c["tension"].push_back(g.tension_out);
    c["guides"].push_back({{"s", g.s},
                           {"point", vec(g.point)},
                           {"tension_in", g.tension_in},
                           {"tension_out", g.tension_out},
                           {"direction_in", vec(g.t_in)},
                           {"direction_out", vec(g.t_out)},
                           {"normal_force", g.normal_force},
                           {"anchor", g.anchor},
                           {"continuous_after", g.continuous_after}});
  }
  c["tension_at_anchor"] = guides.empty() ? 0.0 : guides.back().tension_in;
  return c;
}

json optionalNumber(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

/// What an estimate adds to a step: its status, the estimated quantities with their sigmas, the
/// observability and the tip residual (MODEL.md §8).
json estimateJson(const StepEstimate& e, bool timing) {
  json q = json::array();
  for (const EstimatedQuantity& x : e.quantities)
    q.push_back({{"name", x.name},
                 {"value", x.value},
                 {"sigma", optionalNumber(x.sigma)},
                 {"prior", optionalNumber(x.prior)},
                 {"prior_sigma", optionalNumber(x.prior_sigma)}});
  const Observability& o = e.observability;
  return {{"status", toString(e.status)},
          {"message", e.message},
          {"iterations", e.iterations},
          {"forward_solves", e.forward_solves},
          {"restarted", e.restarted},
          {"time_s", timing ? e.time_s : 0.0},
          {"cost", e.cost},
          {"quantities", q},
          {"observability",
           {{"parameters", o.parameters},
            {"rank", o.rank},
            {"tip_rank", o.tip_rank},
            {"condition", std::isfinite(o.condition) ? json(o.condition) : json(nullptr)}}},
          {"measured_tip", vec(e.measured_tip)},
          {"tip_sigma", e.tip_sigma},
          {"tip_residual", vec(e.tip_residual)},
          {"tip_residual_norm", e.tip_residual.norm()},
          {"measured_tip_direction", e.measured_tip_direction ? vec(*e.measured_tip_direction) : json(nullptr)},
          {"tip_direction_sigma", e.measured_tip_direction ? json(e.tip_direction_sigma) : json(nullptr)},
          {"tip_direction_residual", optionalNumber(e.tip_direction_residual)}};
}

/// A free load of an estimate as a contacts[] entry (kind free_load), so that readers draw and compare it
/// like a wall's resultant; `interval` is its candidate interval.
json freeLoadJson(const FreeLoadEstimate& f, const FreeLoad& d) {
  const bool loaded = f.magnitude > 0.0;
  return {{"constraint", f.id},
          {"kind", "free_load"},
          {"force", vec(f.force)},
          {"magnitude", f.magnitude},
          {"location", loaded ? json(f.location) : json(nullptr)},
          {"extent", loaded ? json::array({f.location, f.location}) : json(nullptr)},
          {"interval", {d.s_min, d.s_max}},
          {"min_gap", nullptr},
          {"active_nodes", loaded ? 1 : 0},
          {"magnitude_std", optionalNumber(f.magnitude_sigma)},
          {"location_std", loaded ? optionalNumber(f.location_sigma) : json(nullptr)}};
}

/// The step's loads as solved (`input`).
json inputJson(const LoadCase& loads) {
  return {{"tension", loads.tensions},
          {"base_position", vec(loads.base_position)},
          {"base_quaternion_wxyz", vec(loads.base_orientation)},
          {"tip_force", vec(loads.tip_force)},
          {"tip_moment", vec(loads.tip_moment)},
          {"point_loads", pointLoadsJson(loads.point_loads)}};
}

/// The centreline and its internal wrench at every node (`shape`).
json shapeJson(const Solution& sol) {
  json s = json::array(), p = json::array(), q = json::array(), n = json::array(), m = json::array();
  for (const RodNode& node : sol.nodes) {
    s.push_back(node.s);
    p.push_back(vec(node.position));
    q.push_back(vec(node.quaternion));
    n.push_back(vec(node.force));
    m.push_back(vec(node.moment));
  }
  return {{"s", s}, {"position", p}, {"quaternion_wxyz", q}, {"internal_force", n}, {"internal_moment", m}};
}

/// The peak strain of the robot and of each portion (`strain`).
json strainJson(const Solution& sol, const Robot& robot) {
  json portions = json::array();
  double peak = 0.0;
  for (std::size_t i = 0; i < robot.portions().size(); ++i) {
    const Portion& por = robot.portions()[i];
    portions.push_back({{"index", i},
                        {"kind", toString(por.kind)},
                        {"section", robot.description().sections[por.section].name},
                        {"s", {por.s0, por.s0 + por.length}},
                        {"peak_strain", sol.peak_strain[i]}});
    peak = std::max(peak, sol.peak_strain[i]);
  }
  return {{"peak", peak}, {"portions", portions}};
}

/// Every wall's contact (with its sigmas in an estimate), then the estimate's free loads (`contacts`).
json contactsJson(const StepResult& st, const std::vector<FreeLoad>& free_loads) {
  const Solution& sol = st.solution;
  json contacts = json::array();
  for (std::size_t w = 0; w < sol.contacts.size(); ++w) {
    const WallContact& c = sol.contacts[w];
    json entry = {{"constraint", c.id},
                  {"force", vec(c.force)},
                  {"magnitude", c.magnitude},
                  {"location", c.active_nodes ? json(c.location) : json(nullptr)},
                  {"extent", c.active_nodes ? json::array({c.extent_min, c.extent_max}) : json(nullptr)},
                  {"min_gap", std::isfinite(c.min_gap) ? json(c.min_gap) : json(nullptr)},
                  {"active_nodes", c.active_nodes}};
    if (st.estimate && w < st.estimate->contact_uncertainty.size()) {
      const ContactUncertainty& u = st.estimate->contact_uncertainty[w];
      entry["magnitude_std"] = optionalNumber(u.magnitude_sigma);
      entry["location_std"] = optionalNumber(u.location_sigma);
    }
    contacts.push_back(entry);
  }
  if (st.estimate)
    for (const FreeLoadEstimate& f : st.estimate->free_loads)
      for (const FreeLoad& d : free_loads)
        if (d.id == f.id) contacts.push_back(freeLoadJson(f, d));
  return contacts;
}

json stepJson(std::size_t index, const StepResult& st, const Robot& robot, bool timing,
              const std::vector<FreeLoad>& free_loads) {
  const Solution& sol = st.solution;
  json j;
  j["index"] = index;
  j["label"] = st.label;
  j["status"] = sol.converged() ? std::string("converged") : std::string(toString(sol.status)) + ": " + sol.message;
  j["converged"] = sol.converged();
  j["iterations"] = sol.iterations;
  j["continuation_stages"] = sol.continuation_stages;
  j["solve_time_s"] = timing ? sol.solve_time_s : 0.0;
  j["branch"] = branchName(st.loads.branch);
  j["input"] = inputJson(st.loads);
  if (st.estimate) {
    j["estimate"] = estimateJson(*st.estimate, timing);
    j["measured_tip"] = vec(st.estimate->measured_tip);
  }
  if (!sol.converged()) return j;  // a failed solve reports its status, never numbers that look valid
  j["residual"] = sol.residual;
  const RodNode& tip = sol.tip();
  j["tip"] = {{"s", tip.s},
              {"position", vec(tip.position)},
              {"quaternion_wxyz", vec(tip.quaternion)},
              {"bend_angle_deg", tipBendAngle(sol, st.loads) * 180.0 / M_PI}};
  j["base"] = {{"position", vec(st.loads.base_position)},
               {"quaternion_wxyz", vec(st.loads.base_orientation)},
               {"force", vec(sol.base_force)},
               {"moment", vec(sol.base_moment)}};
  j["shape"] = shapeJson(sol);
  json cables = json::array();
  for (const auto& g : sol.guides) cables.push_back(cableJson(g));
  j["cables"] = cables;
  if (!cables.empty()) j["cable"] = cables.front();
  j["strain"] = strainJson(sol, robot);
  j["contacts"] = contactsJson(st, free_loads);
  return j;
}

/// The robot's shape for drawing (render/): per section its arc-length range, radii and notch cuts.
json geometryJson(const Robot& robot) {
  const RobotDescription& d = robot.description();
  json sections = json::array();
  for (std::size_t i = 0; i < d.sections.size(); ++i) {
    const SectionDescription& sd = d.sections[i];
    double s0 = robot.length(), s1 = 0.0;
    json notches = json::array();
    for (const Portion& p : robot.portions()) {
      if (p.section != static_cast<int>(i)) continue;
      s0 = std::min(s0, p.s0);
      s1 = std::max(s1, p.s0 + p.length);
      if (p.kind == Portion::Kind::NotchCut) notches.push_back({p.s0, p.s0 + p.length, sd.notch_depth});
    }
    const bool generic = sd.kind == SectionDescription::Kind::Generic;
    sections.push_back({{"name", sd.name},
                        {"kind", generic ? "generic" : sd.kind == SectionDescription::Kind::Notched ? "notched" : "tube"},
                        {"s", {std::min(s0, s1), s1}},
                        {"outer_radius", generic ? sd.generic_outer_radius : 0.5 * sd.outer_diameter},
                        {"inner_radius", generic ? 0.0 : 0.5 * sd.inner_diameter},
                        {"notches", notches},
                        {"cut_side_body", {1.0, 0.0, 0.0}}});
  }
  return {{"sections", sections}};
}

/// Every wall of the scene as written there (type, id, region and its parameters, SI, world frame).
json environmentJson(const std::vector<ConstraintDescription>& walls) {
  json a = json::array();
  for (const ConstraintDescription& w : walls) {
    json j = {{"id", w.id}, {"type", w.kind}};
    j["region"] = w.region ? json::array({w.region->first, w.region->second}) : json(nullptr);
    for (const auto& [k, v] : w.scalars) j[k] = v;
    for (const auto& [k, v] : w.vectors) j[k] = vec(v);
    for (const auto& [k, m] : w.matrices) j[k] = {vec(m.row(0).transpose()), vec(m.row(1).transpose()), vec(m.row(2).transpose())};
    for (const auto& [k, v] : w.options) j[k] = v;
    // A mesh file is named relative to the working directory of this run; its absolute path lets a reader in
    // another directory (contactrod render) find it. An object, so that readers turning the wall's string keys
    // back into scene options pass it over.
    if (const auto f = w.options.find("file"); w.kind == "mesh" && f != w.options.end()) {
      std::error_code ec;  // no working directory: leave it out, `file` still names the mesh
      const std::filesystem::path absolute = std::filesystem::absolute(f->second, ec);
      if (!ec) j["resolved"] = {{"file", absolute.lexically_normal().string()}};
    }
    a.push_back(j);
  }
  return a;
}

/// Write `text` to a temporary file beside `path` and return its name.
std::filesystem::path writeTemporary(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) {
    const std::string why = std::strerror(errno);
    throw ResultWriteError("cannot write " + path.string() + " (its temporary " + tmp.filename().string() + ": " + why + ")");
  }
  out << text;
  out.flush();
  if (!out) {
    out.close();
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw ResultWriteError("cannot write " + path.string() + " (its temporary " + tmp.filename().string() +
                           " could not be completed: disk full?)");
  }
  return tmp;
}

/// A target that exists as something else than a regular file is not replaced: the rename would put a
/// regular file in the place of a device (as root, `-o /dev/null` replaced the system's), a FIFO or a
/// symbolic link (which a reader would expect to be written through), or fail on a folder.
void refuseSpecialTarget(const std::filesystem::path& target) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::symlink_status(target, ec);
  if (ec || !std::filesystem::exists(st) || std::filesystem::is_regular_file(st)) return;
  const char* what = std::filesystem::is_directory(st)  ? "a folder"
                     : std::filesystem::is_symlink(st)  ? "a symbolic link"
                     : std::filesystem::is_fifo(st)     ? "a FIFO"
                     : std::filesystem::is_socket(st)   ? "a socket"
                                                        : "a device";
  throw ResultWriteError("cannot write " + target.string() + ": it exists as " + what +
                         ", not a regular file, and is not replaced");
}

/// Move finished temporaries into place as one unit: the previous files are set aside first and put
/// back when any rename fails, so that a reader sees either the old pair or the new pair.
void commitFiles(const std::vector<std::pair<std::filesystem::path, std::filesystem::path>>& moves) {
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> backups, done;
  std::error_code ec;
  try {
    for (const auto& m : moves) refuseSpecialTarget(m.second);
  } catch (...) {
    std::error_code ignored;
    for (const auto& m : moves) std::filesystem::remove(m.first, ignored);
    throw;
  }
  auto rollback = [&]() {
    std::error_code ignored;
    for (const auto& m : done) std::filesystem::remove(m.second, ignored);
    for (const auto& b : backups) std::filesystem::rename(b.second, b.first, ignored);
    for (const auto& m : moves) std::filesystem::remove(m.first, ignored);
  };
  for (const auto& [tmp, target] : moves) {
    if (std::filesystem::exists(target, ec) && !std::filesystem::is_directory(target, ec)) {
      const std::filesystem::path backup = target.string() + ".previous" + std::to_string(::getpid());
      std::filesystem::rename(target, backup, ec);
      if (ec) {
        const std::string why = ec.message();
        rollback();
        throw ResultWriteError("cannot replace " + target.string() + ": " + why);
      }
      backups.emplace_back(target, backup);
    }
    std::filesystem::rename(tmp, target, ec);
    if (ec) {
      const std::string why = ec.message();
      rollback();
      throw ResultWriteError("cannot move the result into place at " + target.string() + ": " + why);
    }
    done.emplace_back(tmp, target);
  }
  std::error_code ignored;
  for (const auto& b : backups) std::filesystem::remove(b.second, ignored);
}

}  // namespace

namespace {
/// The folder of `path`, created if missing.
void createFolderOf(const std::filesystem::path& target, const std::string& path) {
  std::error_code ec;
  if (target.has_parent_path() && !std::filesystem::is_directory(target.parent_path(), ec)) {
    std::filesystem::create_directories(target.parent_path(), ec);
    if (ec) throw ResultWriteError("cannot create the folder " + target.parent_path().string() + " for " + path + ": " +
                                   ec.message());
  }
}
}  // namespace

void writeFileAtomically(const std::string& path, const std::string& text) {
  const std::filesystem::path target(path);
  refuseSpecialTarget(target);
  // Its folder is created if missing, as the commands' output folders are.
  createFolderOf(target, path);
  const std::filesystem::path tmp = writeTemporary(target, text);
  std::error_code ec;
  std::filesystem::rename(tmp, target, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw ResultWriteError("cannot write " + path + ": " + ec.message());
  }
}

void writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> moves;
  try {
    for (const auto& [path, text] : files) {
      const std::filesystem::path target(path);
      createFolderOf(target, path);
      moves.emplace_back(writeTemporary(target, text), target);
    }
  } catch (...) {
    std::error_code ignored;
    for (const auto& m : moves) std::filesystem::remove(m.first, ignored);
    throw;
  }
  commitFiles(moves);
}

void moveFilesIntoPlace(const std::vector<std::pair<std::string, std::string>>& staged) {
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> moves;
  for (const auto& [from, to] : staged) moves.emplace_back(from, to);
  commitFiles(moves);
}

double tipBendAngle(const Solution& sol, const LoadCase& loads) {
  const Vec3 base_axis = quatToRotation(loads.base_orientation).col(2);
  const Vec3 tip_axis = sol.tip().tangent();
  return std::atan2(base_axis.cross(tip_axis).norm(), base_axis.dot(tip_axis));
}

namespace {
/// The joint estimate's starts (Estimator::jointStarts): where each began and ended, and its cost.
json jointJson(const std::vector<Estimator::JointStart>& starts) {
  json arr = json::array();
  for (const Estimator::JointStart& s : starts) {
    json start = json::object(), end = json::object();
    for (std::size_t k = 0; k < s.names.size(); ++k) {
      start[s.names[k]] = s.start[k];
      end[s.names[k]] = s.end[k];
    }
    arr.push_back({{"from", s.from}, {"start", start}, {"end", end}, {"cost", s.usable ? json(s.cost) : json(nullptr)},
                   {"kept", s.kept}});
  }
  return {{"starts", arr}};
}
}  // namespace

std::string resultJson(const RunInfo& info, const Scene& scene, const Robot& robot,
                       const std::vector<StepResult>& steps) {
  json doc;
  doc["format"] = "contactrod-result";
  doc["format_version"] = 1;
  doc["units"] = "SI (m, N, N m, rad; only bend_angle_deg is in degrees); quaternions scalar first (w, x, y, z)";
  doc["command"] = info.command;
  doc["scene"] = {{"name", scene.name}, {"file", info.scene_file}, {"description", scene.description}};
  doc["robot"] = {{"name", robot.description().name},
                  {"length", robot.length()},
                  {"portions", robot.portions().size()},
                  {"cables", robot.cables().size()},
                  {"reference_bending_stiffness", robot.referenceBendingStiffness()},
                  {"geometry", geometryJson(robot)}};
  doc["environment"] = environmentJson(scene.environment);
  const std::vector<FreeLoad> free_loads = scene.estimation ? scene.estimation->setup.free_loads : std::vector<FreeLoad>{};
  std::size_t converged = 0;
  json arr = json::array();
  // An estimate's steps also count by the estimate's status (a step's own `converged` is its model's
  // forward solve at the estimate), as the command's summary line does.
  json estimates = json::object();
  for (EstimateStatus status : {EstimateStatus::Converged, EstimateStatus::IllPosed, EstimateStatus::Inconsistent,
                                EstimateStatus::NotConverged, EstimateStatus::Failed})
    estimates[toString(status)] = 0;
  bool estimated = false;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    arr.push_back(stepJson(i, steps[i], robot, info.include_timing, free_loads));
    converged += steps[i].solution.converged() ? 1 : 0;
    if (steps[i].estimate) {
      estimated = true;
      estimates[toString(steps[i].estimate->status)] = estimates[toString(steps[i].estimate->status)].get<int>() + 1;
    }
  }
  doc["summary"] = {{"steps", steps.size()}, {"converged", converged}, {"failed", steps.size() - converged}};
  if (estimated) doc["summary"]["estimates"] = estimates;
  if (!info.joint_starts.empty()) doc["joint"] = jointJson(info.joint_starts);
  doc["steps"] = arr;
  // Compact: a sequence holds thousands of nodes. A scene's text (a label, a file name) that is not UTF-8
  // is written with U+FFFD in place of its bad bytes (JSON text is UTF-8).
  return doc.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
}

std::string shapeCsv(const std::vector<StepResult>& steps) {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "step,s,x,y,z,qw,qx,qy,qz\n";
  for (std::size_t i = 0; i < steps.size(); ++i) {
    if (!steps[i].solution.converged()) continue;
    for (const RodNode& n : steps[i].solution.nodes) {
      out << i << ',' << n.s;
      for (int k = 0; k < 3; ++k) out << ',' << n.position[k];
      for (int k = 0; k < 4; ++k) out << ',' << n.quaternion[k];
      out << '\n';
    }
  }
  return out.str();
}

std::vector<std::pair<std::string, std::string>> resultFiles(const std::string& dir, const RunInfo& info,
                                                             const Scene& scene, const Robot& robot,
                                                             const std::vector<StepResult>& steps) {
  return {{(std::filesystem::path(dir) / "shape.csv").string(), shapeCsv(steps)},
          {(std::filesystem::path(dir) / "result.json").string(), resultJson(info, scene, robot, steps)}};
}

void writeResultFiles(const std::string& dir, const RunInfo& info, const Scene& scene, const Robot& robot,
                      const std::vector<StepResult>& steps) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw ResultWriteError("cannot create the output folder " + dir + ": " +
                           (ec ? ec.message() : std::string("a file of that name is in the way")));
  // Both texts are complete before either file is touched.
  writeFilesAtomically(resultFiles(dir, info, scene, robot, steps));
}

std::string quotedForMessage(const std::string& text) {
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < 80; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + (text.size() > 80 ? "...'" : "'");
}

std::string resultFileAt(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_directory(path, ec)) return path;
  const std::filesystem::path inside = std::filesystem::path(path) / "result.json";
  return std::filesystem::is_regular_file(inside, ec) ? inside.string() : std::string();
}

}  // namespace contactrod
