// An experiment's measurement file (docs/metrics.md, "Comparing with an experiment"), see
// contactrod/scenes/measurement.hpp.
#include "measurement.hpp"

#include <algorithm>
#include <set>

namespace contactrod::detail {
namespace {

using json = nlohmann::json;

std::vector<MeasuredPoint> readShape(const JsonFileReader& r, const json& step, const std::string& where) {
  std::vector<MeasuredPoint> out;
  if (!step.contains("shape")) return out;
  const json& shape = r.array(step, "shape", where);
  for (std::size_t k = 0; k < shape.size(); ++k) {
    const std::string at = where + "shape[" + std::to_string(k) + "].";
    MeasuredPoint p;
    p.position = r.position(r.at(shape[k], "position", at), at + "position");
    if (shape[k].contains("s") && !shape[k]["s"].is_null()) {
      p.s = r.number(shape[k], "s", at);
      if (*p.s < 0.0) r.fail(at + "s", "negative (the arc length from the base)");
    }
    out.push_back(p);
  }
  return out;
}

std::vector<MeasuredContact> readContacts(const JsonFileReader& r, const json& step, const std::string& where) {
  std::vector<MeasuredContact> out;
  if (!step.contains("contacts")) return out;
  const json& list = r.array(step, "contacts", where);
  std::set<std::string> seen;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = where + "contacts[" + std::to_string(k) + "].";
    MeasuredContact c;
    const json& id = r.at(list[k], "constraint", at);
    if (!id.is_string() || id.get<std::string>().empty()) r.fail(at + "constraint", "not a non-empty string");
    c.constraint = id.get<std::string>();
    if (!seen.insert(c.constraint).second) r.fail(at + "constraint", quotedForMessage(c.constraint) + " is listed twice");
    c.magnitude = r.number(list[k], "magnitude", at);
    if (c.magnitude < 0.0) r.fail(at + "magnitude", "negative (a force magnitude, N)");
    if (c.magnitude > r.kLargestForce) r.fail(at + "magnitude", "above 10^6 N (a force magnitude, N)");
    if (list[k].contains("location") && !list[k]["location"].is_null()) {
      c.location = r.number(list[k], "location", at);
      if (*c.location < 0.0) r.fail(at + "location", "negative (the arc length from the base)");
      if (c.magnitude == 0.0) r.fail(at + "location", "given for a contact measured without force");
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace

std::vector<MeasuredStep> readMeasurementSteps(const JsonFileReader& r) {
  const json& steps = r.array(r.doc(), "steps", "");
  std::vector<MeasuredStep> out;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const std::string where = "steps[" + std::to_string(i) + "].";
    if (!steps[i].is_object()) r.fail("steps[" + std::to_string(i) + "]", "not an object");
    out.push_back({readShape(r, steps[i], where), readContacts(r, steps[i], where)});
  }
  return out;
}

}  // namespace contactrod::detail

namespace contactrod {

std::vector<MeasuredStep> readMeasurement(const std::string& path) {
  return detail::readMeasurementSteps(detail::JsonFileReader(path, {kMeasurementFormat}));
}

void checkMeasuredStep(const MeasuredStep& step, std::size_t index, double length,
                       const std::vector<std::string>* walls, const std::string& file) {
  const std::string where = "steps[" + std::to_string(index) + "].";
  auto fail = [&](const std::string& field, const std::string& what) {
    throw ResultReadError(file + ": " + where + field + ": " + what);
  };
  auto onTheRobot = [&](double s) { return s >= 0.0 && s <= length * (1.0 + 1e-9); };  // L to its rounding
  const std::string off = "off the robot (robot.length " + std::to_string(length) + " m)";
  for (std::size_t k = 0; k < step.shape.size(); ++k)
    if (step.shape[k].s && !onTheRobot(*step.shape[k].s)) fail("shape[" + std::to_string(k) + "].s", off);
  for (std::size_t k = 0; k < step.contacts.size(); ++k) {
    const MeasuredContact& c = step.contacts[k];
    const std::string at = "contacts[" + std::to_string(k) + "].";
    if (c.location && !onTheRobot(*c.location)) fail(at + "location", off);
    if (walls && std::find(walls->begin(), walls->end(), c.constraint) == walls->end())
      fail(at + "constraint", quotedForMessage(c.constraint) + " is no wall or free load of the result's step");
  }
}

}  // namespace contactrod
