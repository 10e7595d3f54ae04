// The accuracy metrics of `contactrod compare` (MODEL.md §8) on result files with known answers.
#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sys/stat.h>

#include "contactrod/scenes/result_compare.hpp"

namespace contactrod {
namespace {

using json = nlohmann::json;

/// A result document with one step per entry of `shapes`: nodes (s, p(s), tangent angle in the x-z plane)
/// and the walls' (magnitude, location) pairs.
struct StepSpec {
  std::vector<double> s;
  std::function<Eigen::Vector3d(double)> p;
  std::function<double(double)> angle;  ///< rotation about body y: tangent (sin a, 0, cos a)
  std::vector<std::pair<std::string, std::pair<double, double>>> contacts;
  bool converged = true;
};

std::string writeResult(const std::string& name, double L, const std::vector<StepSpec>& steps) {
  json doc = {{"format", "contactrod-result"}, {"format_version", 1}, {"robot", {{"length", L}}}};
  json js = json::array();
  for (const StepSpec& st : steps) {
    json j = {{"converged", st.converged}};
    json s = json::array(), pos = json::array(), quat = json::array(), contacts = json::array();
    for (double si : st.s) {
      const Eigen::Vector3d p = st.p(si);
      const double a = st.angle(si);
      s.push_back(si);
      pos.push_back({p.x(), p.y(), p.z()});
      quat.push_back({std::cos(a / 2), 0.0, std::sin(a / 2), 0.0});
    }
    for (const auto& [id, c] : st.contacts)
      contacts.push_back({{"constraint", id}, {"magnitude", c.first},
                          {"location", c.first > 0 ? json(c.second) : json(nullptr)}});
    j["shape"] = {{"s", s}, {"position", pos}, {"quaternion_wxyz", quat}};
    j["contacts"] = contacts;
    js.push_back(j);
  }
  doc["steps"] = js;
  const std::string path = (std::filesystem::temp_directory_path() / ("contactrod_compare_" + name + ".json")).string();
  std::ofstream(path) << doc.dump();
  return path;
}

std::vector<double> grid(double L, int n, double offset = 0.0) {
  std::vector<double> s;
  for (int i = 0; i <= n; ++i) s.push_back(std::min(L, (i + offset) * L / n));
  s.erase(std::unique(s.begin(), s.end()), s.end());
  return s;
}

TEST(Compare, KnownOffsetsGiveExactErrors) {
  const double L = 0.026;
  auto straight = [](double dx) { return [dx](double s) { return Eigen::Vector3d(dx, 0.0, s); }; };
  auto zero = [](double) { return 0.0; };
  StepSpec truth{grid(L, 40), straight(0.0), zero, {{"wall", {0.20, 0.020}}, {"corner", {0.0, 0.0}}}};
  StepSpec est{grid(L, 40), straight(1e-3), zero, {{"wall", {0.25, 0.021}}, {"corner", {0.0, 0.0}}}};
  const Comparison c = compareResultFiles(writeResult("est", L, {est}), writeResult("truth", L, {truth}));
  ASSERT_EQ(c.steps.size(), 1u);
  EXPECT_NEAR(c.shape_error_mean, 1e-3, 1e-15);
  EXPECT_NEAR(c.shape_error_max, 1e-3, 1e-15);
  ASSERT_EQ(c.steps[0].contacts.size(), 1u);  // the unloaded corner is not a contact to compare
  EXPECT_EQ(c.steps[0].contacts[0].constraint, "wall");
  EXPECT_NEAR(c.force_error_mean, 0.05, 1e-15);
  ASSERT_TRUE(c.steps[0].contacts[0].location_error.has_value());
  EXPECT_NEAR(c.location_error_mean, 1e-3, 1e-15);
}

TEST(Compare, ArcSampledAtOtherArcLengthsHasNoShapeError) {
  // A circular arc of radius rho: truth at 30 nodes, estimate at the midpoints. The Hermite interpolation
  // of the truth must reproduce the arc far below the metrics' resolution (linear interpolation would err
  // by h^2 / (8 rho) = 3.6e-6 m here).
  const double L = 0.026, rho = 0.01;
  auto arc = [rho](double s) { return Eigen::Vector3d(rho * (1 - std::cos(s / rho)), 0.0, rho * std::sin(s / rho)); };
  auto angle = [rho](double s) { return s / rho; };
  StepSpec truth{grid(L, 30), arc, angle, {}};
  StepSpec est{grid(L, 30, 0.5), arc, angle, {}};
  const Comparison c = compareResultFiles(writeResult("arc_est", L, {est}), writeResult("arc_truth", L, {truth}));
  EXPECT_LT(c.shape_error_max, 2e-8);
  EXPECT_GT(c.shape_error_max, 0.0);
}

TEST(Compare, ForceOnOnlyOneSideCountsWithoutLocation) {
  const double L = 0.026;
  auto straight = [](double s) { return Eigen::Vector3d(0.0, 0.0, s); };
  auto zero = [](double) { return 0.0; };
  StepSpec truth{grid(L, 10), straight, zero, {{"wall", {0.3, 0.02}}}};
  StepSpec est{grid(L, 10), straight, zero, {{"wall", {0.0, 0.0}}}};
  StepSpec failed = est;
  failed.converged = false;
  const Comparison c =
      compareResultFiles(writeResult("one_est", L, {est, failed}), writeResult("one_truth", L, {truth, truth}));
  ASSERT_EQ(c.steps.size(), 2u);
  EXPECT_NEAR(c.force_error_mean, 0.3, 1e-15);
  EXPECT_FALSE(c.steps[0].contacts[0].location_error.has_value());
  EXPECT_EQ(c.locations_compared, 0);
  EXPECT_FALSE(c.steps[1].comparable);
  EXPECT_EQ(c.steps[1].why, "estimate did not converge");
  EXPECT_EQ(c.comparable_steps, 1);
  EXPECT_NE(comparisonTable(c).find("not compared"), std::string::npos);
  EXPECT_EQ(json::parse(comparisonJson(c, "a", "b"))["overall"]["comparable_steps"], 1);
}

// The estimate's own sigma (magnitude_std) turns each force error into z = (|F_est| - |F_true|) / sigma, and
// their rms says whether the sigmas are the errors' spread (docs/metrics.md). A wall without a sigma (null)
// or with sigma 0 (no contact in the estimate) has no z.
TEST(Compare, ForceErrorsInUnitsOfTheEstimatesSigma) {
  const double L = 0.026;
  auto straight = [](double s) { return Eigen::Vector3d(0.0, 0.0, s); };
  auto zero = [](double) { return 0.0; };
  StepSpec truth{grid(L, 10), straight, zero, {{"corner", {0.30, 0.02}}, {"wall", {0.10, 0.026}}, {"roof", {0.05, 0.01}}}};
  StepSpec est{grid(L, 10), straight, zero, {{"corner", {0.33, 0.02}}, {"wall", {0.06, 0.026}}, {"roof", {0.0, 0.0}}}};
  const std::string est_path = writeResult("z_est", L, {est, est});
  json doc = json::parse(std::ifstream(est_path));
  const std::map<std::string, json> sigma = {{"corner", 0.02}, {"wall", 0.04}, {"roof", 0.0}};
  for (json& c : doc["steps"][0]["contacts"]) c["magnitude_std"] = sigma.at(c["constraint"].get<std::string>());
  for (json& c : doc["steps"][1]["contacts"]) c["magnitude_std"] = nullptr;
  std::ofstream(est_path) << doc.dump();
  const Comparison c = compareResultFiles(est_path, writeResult("z_truth", L, {truth, truth}));
  ASSERT_EQ(c.steps.size(), 2u);
  std::map<std::string, const ContactComparison*> by;
  for (const ContactComparison& cc : c.steps[0].contacts) by[cc.constraint] = &cc;
  ASSERT_TRUE(by.at("corner")->magnitude_z && by.at("wall")->magnitude_z);
  EXPECT_NEAR(*by.at("corner")->magnitude_z, 1.5, 1e-12);
  EXPECT_NEAR(*by.at("wall")->magnitude_z, -1.0, 1e-12);
  EXPECT_FALSE(by.at("roof")->magnitude_z);  // sigma 0: no contact in the estimate
  for (const ContactComparison& cc : c.steps[1].contacts) EXPECT_FALSE(cc.magnitude_z) << cc.constraint;
  EXPECT_EQ(c.z_compared, 2);
  ASSERT_TRUE(c.force_z_rms);
  EXPECT_NEAR(*c.force_z_rms, std::sqrt((1.5 * 1.5 + 1.0) / 2.0), 1e-12);
  EXPECT_NE(comparisonTable(c).find("+1.50"), std::string::npos);
  const json out = json::parse(comparisonJson(c, "a", "b"));
  EXPECT_NEAR(out["overall"]["force_z_rms"].get<double>(), *c.force_z_rms, 1e-15);
  EXPECT_EQ(out["overall"]["z_compared"], 2);
  // Without any sigma there is no calibration to report.
  const Comparison none = compareResultFiles(writeResult("z_none", L, {est}), writeResult("z_truth1", L, {truth}));
  EXPECT_FALSE(none.force_z_rms);
  EXPECT_TRUE(json::parse(comparisonJson(none, "a", "b"))["overall"]["force_z_rms"].is_null());
}

TEST(Compare, BadFilesAreClearErrors) {
  const double L = 0.026;
  auto straight = [](double s) { return Eigen::Vector3d(0.0, 0.0, s); };
  auto zero = [](double) { return 0.0; };
  const std::string one = writeResult("bad_one", L, {{grid(L, 10), straight, zero, {}}});
  const std::string two = writeResult("bad_two", L, {{grid(L, 10), straight, zero, {}}, {grid(L, 10), straight, zero, {}}});
  const std::string other_length = writeResult("bad_len", 2 * L, {{grid(2 * L, 10), straight, zero, {}}});
  auto message = [](const std::string& a, const std::string& b) {
    try {
      compareResultFiles(a, b);
    } catch (const ResultReadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("/nonexistent/result.json", one).find("cannot open"), std::string::npos);
  EXPECT_NE(message(one, two).find("steps are compared one to one"), std::string::npos);
  EXPECT_NE(message(one, other_length).find("differ in length"), std::string::npos);
  // A broken field is named.
  json doc = json::parse(std::ifstream(one));
  doc["steps"][0]["shape"]["position"][3] = {0.0, "x", 0.0};
  const std::string broken = (std::filesystem::temp_directory_path() / "contactrod_compare_broken.json").string();
  std::ofstream(broken) << doc.dump();
  EXPECT_NE(message(broken, one).find("steps[0].shape[3].position: not a finite number"), std::string::npos)
      << message(broken, one);
  std::ofstream(broken) << "{not json";
  EXPECT_NE(message(broken, one).find("not valid JSON"), std::string::npos);
  // A number beyond double's range is the file's fault too (it read "a field of the wrong type" of
  // "either" file); a FIFO is refused, not waited on.
  std::ofstream(broken) << "{\"format\": \"contactrod-result\", \"x\": 1e400}";
  EXPECT_NE(message(broken, one).find("contactrod_compare_broken.json: not valid JSON"), std::string::npos)
      << message(broken, one);
  const std::string fifo = (std::filesystem::temp_directory_path() / "contactrod_compare_fifo").string();
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(message(one, fifo).find("contactrod_compare_fifo: not a regular file"), std::string::npos)
      << message(one, fifo);
  std::filesystem::remove(fifo);
  // Fields of the wrong type were internal errors (a JSON type exception, fuzz audit F7); a version this
  // program does not read was accepted.
  const std::vector<std::pair<std::function<void(json&)>, std::string>> edits = {
      {[](json& d) { d["steps"][0]["converged"] = "abc"; }, "steps[0].converged: not true or false"},
      {[](json& d) { d["steps"][0] = 3; }, "steps[0]: not an object"},
      {[](json& d) { d["steps"][0]["contacts"] = {{{"constraint", "w"}, {"magnitude", 0.1}, {"kind", 7}}}; },
       "steps[0].contacts[0].kind: not a string"},
      {[](json& d) { d["format_version"] = 99; }, "format_version: this program reads version 1"},
      {[](json& d) { d["format_version"] = "1"; }, "format_version: this program reads version 1"},
      // Values no result holds, accepted and printed as results before (session 25's audit): a negative or
      // absurd force, a location or arc length off the robot, a wall listed twice, a zero quaternion, a
      // negative sigma, a position whose square overflows, a missing or negative robot length.
      {[](json& d) { d["steps"][0]["contacts"] = {{{"constraint", "w"}, {"magnitude", -0.5}}}; },
       "steps[0].contacts[0].magnitude: not a force magnitude in [0, 10^6] N"},
      {[](json& d) { d["steps"][0]["contacts"] = {{{"constraint", "w"}, {"magnitude", 1e308}}}; },
       "steps[0].contacts[0].magnitude: not a force magnitude in [0, 10^6] N"},
      {[](json& d) { d["steps"][0]["contacts"] = {{{"constraint", "w"}, {"magnitude", 0.1}, {"location", 5.0}}}; },
       "steps[0].contacts[0].location: outside [0, L]"},
      {[](json& d) {
         d["steps"][0]["contacts"] = {{{"constraint", "w"}, {"magnitude", 0.1}}, {{"constraint", "w"}, {"magnitude", 0.2}}};
       },
       "steps[0].contacts[1].constraint: 'w' is listed twice"},
      {[](json& d) { d["steps"][0]["contacts"] = {{{"constraint", "w"}, {"magnitude", 0.1}, {"magnitude_std", -1.0}}}; },
       "steps[0].contacts[0].magnitude_std: not a 1-sigma in [0, 10^6] N"},
      {[](json& d) { d["steps"][0]["shape"]["quaternion_wxyz"][2] = {0.0, 0.0, 0.0, 0.0}; },
       "steps[0].shape[2].quaternion_wxyz: not a unit quaternion"},
      {[](json& d) { d["steps"][0]["shape"]["s"][10] = 2e300; }, "steps[0].shape[10].s: outside [0, L]"},
      {[](json& d) { d["steps"][0]["shape"]["position"][1] = {1e160, 0.0, 0.0}; },
       "steps[0].shape[1].position: farther than 10 km from the origin"},
      {[](json& d) { d.erase("robot"); }, "robot: missing"},
      {[](json& d) { d["robot"]["length"] = -0.026; }, "robot.length: not a length in (0, 1000] m"},
  };
  for (const auto& [edit, expected] : edits) {
    json d = json::parse(std::ifstream(one));
    edit(d);
    std::ofstream(broken) << d.dump();
    EXPECT_NE(message(broken, one).find("contactrod_compare_broken.json: " + expected), std::string::npos)
        << message(broken, one);
  }
}

// simulate and estimate write OUTDIR/result.json, synth OUTDIR/truth/result.json: a folder stands for the
// result file in it, and a folder without one is named in the error (it was an internal read error).
TEST(Compare, AFolderNamesTheResultFileInIt) {
  const double L = 0.026;
  auto straight = [](double s) { return Eigen::Vector3d(0.0, 0.0, s); };
  auto bent = [](double s) { return Eigen::Vector3d(1e-3 * s / 0.026, 0.0, s); };
  auto zero = [](double) { return 0.0; };
  const std::filesystem::path root = std::filesystem::temp_directory_path() / "contactrod_compare_folders";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root / "estimate");
  std::filesystem::create_directories(root / "empty");
  std::filesystem::rename(writeResult("folder_est", L, {{grid(L, 10), bent, zero, {}}}), root / "estimate" / "result.json");
  const std::string truth = writeResult("folder_truth", L, {{grid(L, 10), straight, zero, {}}});
  const Comparison by_folder = compareResultFiles((root / "estimate").string(), truth);
  const Comparison by_file = compareResultFiles((root / "estimate" / "result.json").string(), truth);
  EXPECT_GT(by_folder.shape_error_mean, 1e-4);
  EXPECT_EQ(by_folder.shape_error_mean, by_file.shape_error_mean);
  try {
    compareResultFiles((root / "empty").string(), truth);
    ADD_FAILURE() << "a folder without result.json was read";
  } catch (const ResultReadError& e) {
    EXPECT_NE(std::string(e.what()).find("empty: a folder without result.json"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(root);
}


// An experiment's measurement as the truth (docs/metrics.md, "Comparing with an experiment").
std::string writeMeasurement(const std::string& name, const json& steps) {
  const json doc = {{"format", "contactrod-measurement"}, {"format_version", 1}, {"steps", steps}};
  const std::string path =
      (std::filesystem::temp_directory_path() / ("contactrod_measurement_" + name + ".json")).string();
  std::ofstream(path) << doc.dump();
  return path;
}

// Measured centreline points against an estimated arc: a point with its arc length is compared with the
// estimate's point at that s, one without with the nearest point of the estimated centreline. The
// Hermite interpolation and the subdivided polyline reproduce the arc to about 1e-8 m (the test above).
TEST(CompareWithMeasurement, PointsGiveTheirDistanceToTheEstimate) {
  const double L = 0.026, rho = 0.01;
  auto arc = [rho](double s) { return Eigen::Vector3d(rho * (1 - std::cos(s / rho)), 0.0, rho * std::sin(s / rho)); };
  auto outward = [rho](double s) { return Eigen::Vector3d(-std::cos(s / rho), 0.0, std::sin(s / rho)); };
  auto angle = [rho](double s) { return s / rho; };
  const std::string est = writeResult("meas_arc", L, {{grid(L, 30), arc, angle, {}}});
  auto point = [](std::optional<double> s, const Eigen::Vector3d& p) {
    json j = {{"position", {p.x(), p.y(), p.z()}}};
    if (s) j["s"] = *s;
    return j;
  };
  const double d = 3e-4, ds = 2e-3;
  const json shape = {
      point(0.0071, arc(0.0071) + d * outward(0.0071)),                         // off the arc, radially: d
      point(0.0123, arc(0.0123) + Eigen::Vector3d(0.0, 5e-4, 0.0)),             // out of the plane: 0.5 mm
      point(std::nullopt, arc(0.0177) - d * outward(0.0177)),                   // nearest point, inside: d
      point(0.0150 + ds, arc(0.0150)),                                          // its s off by ds: the chord
      point(std::nullopt, arc(0.0150)),                                         // on the arc without s: 0
  };
  const Comparison c = compareResultFiles(est, writeMeasurement("arc", {{{"shape", shape}}}));
  ASSERT_EQ(c.steps.size(), 1u);
  ASSERT_TRUE(c.steps[0].comparable);
  EXPECT_EQ(c.steps[0].shape_points, 5);
  const double chord = 2 * rho * std::sin(ds / (2 * rho));
  EXPECT_NEAR(c.shape_error_max, chord, 5e-8);
  EXPECT_NEAR(c.shape_error_mean, (d + 5e-4 + d + chord + 0.0) / 5, 5e-8);
  EXPECT_EQ(c.truth_format, "contactrod-measurement");
  EXPECT_TRUE(c.steps[0].contacts.empty());
}

// A force gauge measures some contacts: those listed are compared (a listed zero is a measured absence,
// against which an estimated force counts in full), the others are not; a step with nothing measured is
// not compared, and one with forces alone has no shape error.
TEST(CompareWithMeasurement, ContactsAreComparedWhereListed) {
  const double L = 0.026;
  auto straight = [](double s) { return Eigen::Vector3d(0.0, 0.0, s); };
  auto zero = [](double) { return 0.0; };
  StepSpec est{grid(L, 10), straight, zero, {{"wall", {0.25, 0.021}}, {"corner", {0.1, 0.01}}, {"roof", {0.05, 0.005}}}};
  const std::string est_path = writeResult("meas_contacts", L, {est, est, est});
  const json on_axis = {{{"s", 0.01}, {"position", {0.0, 0.0, 0.01}}}};
  const json steps = {
      {{"shape", on_axis},
       {"contacts", {{{"constraint", "wall"}, {"magnitude", 0.2}, {"location", 0.02}},
                     {{"constraint", "roof"}, {"magnitude", 0.0}}}}},
      json::object(),
      {{"contacts", {{{"constraint", "corner"}, {"magnitude", 0.13}}}}},
  };
  const Comparison c = compareResultFiles(est_path, writeMeasurement("contacts", steps));
  ASSERT_EQ(c.steps.size(), 3u);
  ASSERT_EQ(c.steps[0].contacts.size(), 2u);
  std::map<std::string, const ContactComparison*> by;
  for (const ContactComparison& cc : c.steps[0].contacts) by[cc.constraint] = &cc;
  ASSERT_TRUE(by.count("wall") && by.count("roof"));
  EXPECT_NEAR(by.at("wall")->magnitude_error, 0.05, 1e-15);
  ASSERT_TRUE(by.at("wall")->location_error);
  EXPECT_NEAR(*by.at("wall")->location_error, 1e-3, 1e-15);
  EXPECT_NEAR(by.at("roof")->magnitude_error, 0.05, 1e-15);
  EXPECT_FALSE(by.at("roof")->location_error);
  EXPECT_FALSE(c.steps[1].comparable);
  EXPECT_EQ(c.steps[1].why, "nothing measured");
  ASSERT_TRUE(c.steps[2].comparable);
  EXPECT_EQ(c.steps[2].shape_points, 0);
  ASSERT_EQ(c.steps[2].contacts.size(), 1u);  // the corner alone: wall and roof are not listed
  EXPECT_NEAR(c.steps[2].contacts[0].magnitude_error, 0.03, 1e-15);
  EXPECT_FALSE(c.steps[2].contacts[0].location_error);  // no measured location
  EXPECT_EQ(c.comparable_steps, 2);
  EXPECT_EQ(c.shape_steps, 1);
  EXPECT_EQ(c.shape_error_mean, 0.0);
  EXPECT_EQ(c.contacts_compared, 3);
  EXPECT_NEAR(c.force_error_mean, (0.05 + 0.05 + 0.03) / 3, 1e-15);
  EXPECT_EQ(c.locations_compared, 1);
  const std::string table = comparisonTable(c);
  EXPECT_NE(table.find("over 1 steps with a shape"), std::string::npos) << table;
  const json out = json::parse(comparisonJson(c, "a", "b"));
  EXPECT_EQ(out["truth_format"], "contactrod-measurement");
  EXPECT_TRUE(out["steps"][2]["shape_error_mean"].is_null());
  EXPECT_EQ(out["steps"][2]["shape_points"], 0);
  EXPECT_EQ(out["overall"]["shape_steps"], 1);
}

TEST(CompareWithMeasurement, BadMeasurementsAreClearErrors) {
  const double L = 0.026;
  auto straight = [](double s) { return Eigen::Vector3d(0.0, 0.0, s); };
  auto zero = [](double) { return 0.0; };
  const std::string est = writeResult("meas_bad", L, {{grid(L, 10), straight, zero, {{"wall", {0.2, 0.02}}}}});
  auto message = [&](const std::string& name, const json& steps) {
    try {
      compareResultFiles(est, writeMeasurement(name, steps));
    } catch (const ResultReadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto contact = [](const json& c) { return json::array({{{"contacts", json::array({c})}}}); };
  auto shape = [](const json& p) { return json::array({{{"shape", json::array({p})}}}); };
  const std::vector<std::pair<json, std::string>> cases = {
      {contact({{"constraint", "walls"}, {"magnitude", 0.2}}),
       "steps[0].contacts[0].constraint: 'walls' is no wall or free load of the result's step"},
      {contact({{"constraint", "wall"}, {"magnitude", -0.2}}), "steps[0].contacts[0].magnitude: negative"},
      {contact({{"constraint", "wall"}}), "steps[0].contacts[0].magnitude: missing"},
      {contact({{"constraint", "wall"}, {"magnitude", 0.0}, {"location", 0.01}}),
       "steps[0].contacts[0].location: given for a contact measured without force"},
      {shape({{"s", 0.03}, {"position", {0.0, 0.0, 0.03}}}), "steps[0].shape[0].s: off the robot (robot.length"},
      {shape({{"s", 0.01}, {"position", {0.0, 0.01}}}), "steps[0].shape[0].position: not an array of 3 numbers"},
      {shape({{"position", {0.0, "x", 0.01}}}), "steps[0].shape[0].position: not a finite number"},
      {json::array({json::object(), json::object()}), "steps are compared one to one"},
      {json::array({1.0}), "steps[0]: not an object"},
      {json::array({{{"shape", json::array({3.0})}}}), "steps[0].shape[0]: not an object"},
      {shape({{"position", {1e160, 0.0, 0.01}}}), "steps[0].shape[0].position: farther than 10 km from the origin"},
      {contact({{"constraint", "wall"}, {"magnitude", 1e308}}), "steps[0].contacts[0].magnitude: above 10^6 N"},
      {contact({{"constraint", "wall"}, {"magnitude", 0.2}, {"location", 5.0}}),
       "steps[0].contacts[0].location: off the robot"},
      {contact({{"constraint", std::string("wa\0ll", 5)}, {"magnitude", 0.2}}),
       "steps[0].contacts[0].constraint: 'wa\\x00ll' is no wall"},
  };
  for (const auto& [steps, expected] : cases) {
    const std::string what = message("bad", steps);
    EXPECT_NE(what.find("contactrod_measurement_bad.json"), std::string::npos) << what;  // the file is named
    EXPECT_NE(what.find(expected), std::string::npos) << what;
  }
  // A file of neither format is named as such; a measurement cannot be the estimate.
  const std::string other = (std::filesystem::temp_directory_path() / "contactrod_measurement_other.json").string();
  std::ofstream(other) << R"({"format": "something", "steps": []})";
  try {
    compareResultFiles(est, other);
    ADD_FAILURE() << "a file of another format was read";
  } catch (const ResultReadError& e) {
    EXPECT_NE(std::string(e.what()).find("format: not a contactrod-result or contactrod-measurement file"),
              std::string::npos) << e.what();
  }
  try {
    compareResultFiles(writeMeasurement("as_estimate", json::array({json::object()})), est);
    ADD_FAILURE() << "a measurement was read as the estimate";
  } catch (const ResultReadError& e) {
    EXPECT_NE(std::string(e.what()).find("format: not a contactrod-result file"), std::string::npos) << e.what();
  }
}

// The table prints any wall id whole (a row was cut at 255 characters and ran into the next line), "-" for
// a mean over nothing (it printed 0), and "-" for a force error over a sigma so small that the quotient
// overflows (it printed -inf); the JSON writes null for the means.
TEST(CompareTable, LongIdsNothingComparedAndOverflowingQuotients) {
  const double L = 0.026;
  auto straight = [](double s) { return Eigen::Vector3d(0.0, 0.0, s); };
  auto zero = [](double) { return 0.0; };
  const std::string id(300, 'w');
  const std::string est = writeResult("table_est", L, {{grid(L, 10), straight, zero, {{id, {0.2, 0.02}}}}});
  const std::string truth = writeResult("table_truth", L, {{grid(L, 10), straight, zero, {{id, {0.1, 0.02}}}}});
  const std::string table = comparisonTable(compareResultFiles(est, truth));
  EXPECT_NE(table.find(id + "      100.000"), std::string::npos) << table;
  EXPECT_NE(table.find("\noverall (1 steps)"), std::string::npos) << table;

  const Comparison nothing = compareResultFiles(est, writeMeasurement("table_nothing", json::array({json::object()})));
  const std::string none = comparisonTable(nothing);
  EXPECT_NE(none.find("shape mean - mm, max - mm; force - mN mean over 0 contacts; location - mm mean over 0"),
            std::string::npos)
      << none;
  const json j = json::parse(comparisonJson(nothing, est, "m.json"));
  for (const char* key : {"shape_error_mean", "shape_error_max", "force_error_mean", "location_error_mean"})
    EXPECT_TRUE(j["overall"][key].is_null()) << key;

  json doc = json::parse(std::ifstream(est));
  doc["steps"][0]["contacts"][0]["magnitude_std"] = 1e-320;
  const std::string tiny = (std::filesystem::temp_directory_path() / "contactrod_compare_tiny_sigma.json").string();
  std::ofstream(tiny) << doc.dump();
  const Comparison c = compareResultFiles(tiny, truth);
  ASSERT_EQ(c.steps[0].contacts.size(), 1u);
  EXPECT_FALSE(c.steps[0].contacts[0].magnitude_z.has_value());
  EXPECT_EQ(comparisonTable(c).find("inf"), std::string::npos) << comparisonTable(c);
}

}  // namespace
}  // namespace contactrod
