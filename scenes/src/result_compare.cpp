// Accuracy metrics between two result files (MODEL.md §8), see result_compare.hpp.
#include "contactrod/scenes/result_compare.hpp"

#include "contactrod/scenes/result_io.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

namespace contactrod {
namespace {

using json = nlohmann::json;

/// Reads fields of one result file with messages that name the file and the field.
class Reader {
 public:
  explicit Reader(const std::string& path) : path_(resultFileAt(path)) {
    if (path_.empty()) throw ResultReadError(path + ": a folder without result.json");
    std::ifstream in(path_, std::ios::binary);
    if (!in) throw ResultReadError(path_ + ": cannot open the file");
    try {
      doc_ = json::parse(in);
    } catch (const json::parse_error& e) {
      throw ResultReadError(path_ + ": not valid JSON (" + e.what() + ")");
    }
    if (!doc_.is_object() || doc_.value("format", "") != "contactrod-result")
      throw ResultReadError(path_ + ": format: not a contactrod result file");
  }
  const json& doc() const { return doc_; }
  const std::string& path() const { return path_; }

  const json& at(const json& parent, const std::string& key, const std::string& where) const {
    if (!parent.is_object() || !parent.contains(key)) fail(where + key, "missing");
    return parent[key];
  }
  double number(const json& parent, const std::string& key, const std::string& where) const {
    const json& v = at(parent, key, where);
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail(where + key, "not a finite number");
    return v.get<double>();
  }
  const json& array(const json& parent, const std::string& key, const std::string& where) const {
    const json& v = at(parent, key, where);
    if (!v.is_array()) fail(where + key, "not an array");
    return v;
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vector(const json& v, const std::string& field) const {
    if (!v.is_array() || v.size() != N) fail(field, "not an array of " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) fail(field, "not a finite number");
      out[i] = v[i].get<double>();
    }
    return out;
  }
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ResultReadError(path_ + ": " + field + ": " + what);
  }

 private:
  std::string path_;
  json doc_;
};

/// The centreline of one converged step: arc lengths, points and unit tangents.
struct Centreline {
  std::vector<double> s;
  std::vector<Eigen::Vector3d> p, t;
};

Centreline readCentreline(const Reader& r, const json& step, const std::string& where) {
  const json& shape = r.at(step, "shape", where);
  const json& s = r.array(shape, "s", where + "shape.");
  const json& pos = r.array(shape, "position", where + "shape.");
  const json& quat = r.array(shape, "quaternion_wxyz", where + "shape.");
  if (s.size() < 2 || pos.size() != s.size() || quat.size() != s.size())
    r.fail(where + "shape", "s, position and quaternion_wxyz need the same length (>= 2)");
  Centreline c;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const std::string at = where + "shape[" + std::to_string(i) + "]";
    if (!s[i].is_number()) r.fail(at + ".s", "not a number");
    c.s.push_back(s[i].get<double>());
    if (i > 0 && !(c.s[i] > c.s[i - 1])) r.fail(where + "shape.s", "not strictly increasing");
    c.p.push_back(r.vector<3>(pos[i], at + ".position"));
    const Eigen::Vector4d q = r.vector<4>(quat[i], at + ".quaternion_wxyz").normalized();
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    // Third column of R(q): the body z axis, the centreline tangent (docs/result-format.md).
    c.t.emplace_back(2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y));
  }
  return c;
}

/// p(s) by cubic Hermite interpolation between nodes with their tangents (error O(h^4), far below the
/// metrics' resolution; linear interpolation would err by h^2 kappa / 8, tens of micrometres here).
Eigen::Vector3d pointAt(const Centreline& c, double s) {
  if (s <= c.s.front()) return c.p.front();
  if (s >= c.s.back()) return c.p.back();
  const std::size_t k = static_cast<std::size_t>(std::upper_bound(c.s.begin(), c.s.end(), s) - c.s.begin()) - 1;
  const double h = c.s[k + 1] - c.s[k], u = (s - c.s[k]) / h;
  const double stretch = (c.p[k + 1] - c.p[k]).norm() / h;  // |dp/ds| of the chord (1 for an inextensible rod)
  const double h00 = (1 + 2 * u) * (1 - u) * (1 - u), h10 = u * (1 - u) * (1 - u), h01 = u * u * (3 - 2 * u),
               h11 = u * u * (u - 1);
  return h00 * c.p[k] + h10 * h * stretch * c.t[k] + h01 * c.p[k + 1] + h11 * h * stretch * c.t[k + 1];
}

struct ContactReading {
  double magnitude = 0.0;
  std::optional<double> location;
  std::optional<double> magnitude_std;  ///< an estimate's 1-sigma (null or absent: none)
  std::optional<std::pair<double, double>> interval;  ///< a free load's candidate interval (estimates)
};

std::map<std::string, ContactReading> readContacts(const Reader& r, const json& step, const std::string& where) {
  std::map<std::string, ContactReading> out;
  if (!step.contains("contacts")) return out;
  const json& list = r.array(step, "contacts", where);
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string at = where + "contacts[" + std::to_string(i) + "].";
    const json& id = r.at(list[i], "constraint", at);
    if (!id.is_string()) r.fail(at + "constraint", "not a string");
    ContactReading c;
    c.magnitude = r.number(list[i], "magnitude", at);
    if (list[i].contains("location") && !list[i]["location"].is_null()) c.location = r.number(list[i], "location", at);
    if (list[i].contains("magnitude_std") && !list[i]["magnitude_std"].is_null())
      c.magnitude_std = r.number(list[i], "magnitude_std", at);
    if (list[i].value("kind", std::string()) == "free_load") {
      const json& iv = r.array(list[i], "interval", at);
      if (iv.size() != 2 || !iv[0].is_number() || !iv[1].is_number()) r.fail(at + "interval", "expected [s_min, s_max]");
      c.interval = std::make_pair(iv[0].get<double>(), iv[1].get<double>());
    }
    out[id.get<std::string>()] = c;
  }
  return out;
}

/// The truth of an estimate's free loads: the true point loads (input.point_loads of the truth step), each
/// given to the free load whose candidate interval holds it (the nearest estimate when several do), under
/// the free load's id, so that they are compared like walls.
void addTrueLoads(const Reader& r, const json& step, const std::string& where,
                  const std::map<std::string, ContactReading>& estimate, std::map<std::string, ContactReading>& truth) {
  if (!step.contains("input") || !step["input"].contains("point_loads")) return;
  const json& loads = r.array(step["input"], "point_loads", where + "input.");
  for (std::size_t k = 0; k < loads.size(); ++k) {
    const std::string at = where + "input.point_loads[" + std::to_string(k) + "].";
    const double s = r.number(loads[k], "s", at);
    const json& f = r.array(loads[k], "force", at);
    double f2 = 0.0;
    for (const json& x : f) f2 += x.is_number() ? x.get<double>() * x.get<double>() : 0.0;
    std::string best;
    double best_ds = std::numeric_limits<double>::infinity();
    for (const auto& [id, c] : estimate) {
      if (!c.interval || s < c.interval->first - 1e-12 || s > c.interval->second + 1e-12 || truth.count(id)) continue;
      const double ds = c.location ? std::abs(*c.location - s) : 0.5 * (c.interval->second - c.interval->first);
      if (ds < best_ds) best_ds = ds, best = id;
    }
    if (!best.empty()) truth[best] = ContactReading{std::sqrt(f2), s, std::nullopt, std::nullopt};
  }
}

/// The contacts of one step compared by constraint id: every one that carries force in the estimate or
/// the truth; the location only where both do.
std::vector<ContactComparison> compareContacts(const std::map<std::string, ContactReading>& ec,
                                               const std::map<std::string, ContactReading>& tc) {
  std::map<std::string, int> ids;  // 1: loaded in the estimate, 2: in the truth
  for (const auto& [id, c] : ec) ids[id] |= c.magnitude > 0.0 ? 1 : 0;
  for (const auto& [id, c] : tc) ids[id] |= c.magnitude > 0.0 ? 2 : 0;
  std::vector<ContactComparison> out;
  for (const auto& [id, loaded] : ids) {
    if (!loaded) continue;
    ContactComparison cc;
    cc.constraint = id;
    if (auto it = ec.find(id); it != ec.end()) {
      cc.magnitude_estimate = it->second.magnitude;
      cc.magnitude_std = it->second.magnitude_std;
    }
    if (auto it = tc.find(id); it != tc.end()) cc.magnitude_truth = it->second.magnitude;
    cc.magnitude_error = std::abs(cc.magnitude_estimate - cc.magnitude_truth);
    if (loaded == 3 && ec.at(id).location && tc.at(id).location)
      cc.location_error = std::abs(*ec.at(id).location - *tc.at(id).location);
    if (cc.magnitude_std && *cc.magnitude_std > 0.0)
      cc.magnitude_z = (cc.magnitude_estimate - cc.magnitude_truth) / *cc.magnitude_std;
    out.push_back(cc);
  }
  return out;
}

/// One step of both files (MODEL.md §8 metrics): the shape error at the estimate's nodes against the
/// truth's centreline, and the contacts (an estimate's free loads against the truth's point loads).
StepComparison compareStep(const Reader& est, const Reader& tru, const json& e, const json& t, std::size_t i) {
  const std::string where = "steps[" + std::to_string(i) + "].";
  StepComparison sc;
  sc.index = static_cast<int>(i);
  const bool e_ok = e.value("converged", false), t_ok = t.value("converged", false);
  if (!e_ok || !t_ok) {
    sc.why = !e_ok ? "estimate did not converge" : "truth did not converge";
    return sc;
  }
  const Centreline ce = readCentreline(est, e, where), ct = readCentreline(tru, t, where);
  double sum = 0.0;
  for (std::size_t k = 0; k < ce.s.size(); ++k) {
    const double err = (ce.p[k] - pointAt(ct, ce.s[k])).norm();
    sum += err;
    sc.shape_error_max = std::max(sc.shape_error_max, err);
  }
  sc.shape_error_mean = sum / static_cast<double>(ce.s.size());
  const auto ec = readContacts(est, e, where);
  auto tc = readContacts(tru, t, where);
  addTrueLoads(tru, t, where, ec, tc);
  sc.contacts = compareContacts(ec, tc);
  sc.comparable = true;
  return sc;
}

}  // namespace

Comparison compareResultFiles(const std::string& estimate_path, const std::string& truth_path) {
  const Reader est(estimate_path), tru(truth_path);
  const json& es = est.array(est.doc(), "steps", "");
  const json& ts = tru.array(tru.doc(), "steps", "");
  if (es.size() != ts.size())
    throw ResultReadError(estimate_path + " has " + std::to_string(es.size()) + " steps, " + truth_path + " has " +
                          std::to_string(ts.size()) + ": steps are compared one to one");
  const double L_est = est.number(est.at(est.doc(), "robot", ""), "length", "robot.");
  const double L_tru = tru.number(tru.at(tru.doc(), "robot", ""), "length", "robot.");
  if (std::abs(L_est - L_tru) > 1e-9 * std::max(L_est, L_tru))
    throw ResultReadError("the robots differ in length (" + std::to_string(L_est) + " m and " +
                          std::to_string(L_tru) + " m)");
  // The overall metrics: means over the comparable steps, the compared contacts and the compared locations.
  Comparison out;
  double shape_sum = 0.0, force_sum = 0.0, location_sum = 0.0, z2_sum = 0.0;
  for (std::size_t i = 0; i < es.size(); ++i) {
    StepComparison sc = compareStep(est, tru, es[i], ts[i], i);
    if (sc.comparable) {
      for (const ContactComparison& cc : sc.contacts) {
        force_sum += cc.magnitude_error;
        ++out.contacts_compared;
        if (cc.magnitude_z) {
          z2_sum += *cc.magnitude_z * *cc.magnitude_z;
          ++out.z_compared;
        }
        if (cc.location_error) {
          location_sum += *cc.location_error;
          ++out.locations_compared;
        }
      }
      ++out.comparable_steps;
      shape_sum += sc.shape_error_mean;
      out.shape_error_max = std::max(out.shape_error_max, sc.shape_error_max);
    }
    out.steps.push_back(std::move(sc));
  }
  if (out.comparable_steps) out.shape_error_mean = shape_sum / out.comparable_steps;
  if (out.contacts_compared) out.force_error_mean = force_sum / out.contacts_compared;
  if (out.locations_compared) out.location_error_mean = location_sum / out.locations_compared;
  if (out.z_compared) out.force_z_rms = std::sqrt(z2_sum / out.z_compared);
  return out;
}

std::string comparisonTable(const Comparison& c) {
  std::ostringstream os;
  char line[256];
  std::snprintf(line, sizeof line, "%5s  %14s  %13s  %-16s  %11s  %11s  %8s\n", "step", "shape mean mm", "shape max mm",
                "contact", "|dF| mN", "|ds| mm", "dF/sigma");
  os << line;
  for (const StepComparison& s : c.steps) {
    if (!s.comparable) {
      std::snprintf(line, sizeof line, "%5d  not compared: %s\n", s.index, s.why.c_str());
      os << line;
      continue;
    }
    std::snprintf(line, sizeof line, "%5d  %14.4f  %13.4f", s.index, s.shape_error_mean * 1e3, s.shape_error_max * 1e3);
    os << line;
    if (s.contacts.empty()) os << "  -\n";
    for (std::size_t k = 0; k < s.contacts.size(); ++k) {
      const ContactComparison& cc = s.contacts[k];
      if (k > 0) os << std::string(36, ' ');
      char loc[32] = "-";
      if (cc.location_error) std::snprintf(loc, sizeof loc, "%.4f", *cc.location_error * 1e3);
      char z[32] = "-";
      if (cc.magnitude_z) std::snprintf(z, sizeof z, "%+.2f", *cc.magnitude_z);
      std::snprintf(line, sizeof line, "  %-16s  %11.3f  %11s  %8s\n", cc.constraint.c_str(), cc.magnitude_error * 1e3,
                    loc, z);
      os << line;
    }
  }
  std::snprintf(line, sizeof line, "overall (%d steps): shape mean %.4f mm, max %.4f mm; force %.3f mN mean over %d contacts; "
                "location %.4f mm mean over %d\n",
                c.comparable_steps, c.shape_error_mean * 1e3, c.shape_error_max * 1e3, c.force_error_mean * 1e3,
                c.contacts_compared, c.location_error_mean * 1e3, c.locations_compared);
  os << line;
  if (c.force_z_rms) {
    std::snprintf(line, sizeof line,
                  "force error over the estimate's own sigma: rms %.3f over %d contacts (1: the sigmas are the "
                  "errors' spread)\n",
                  *c.force_z_rms, c.z_compared);
    os << line;
  }
  return os.str();
}

std::string comparisonJson(const Comparison& c, const std::string& estimate_path, const std::string& truth_path) {
  json steps = json::array();
  for (const StepComparison& s : c.steps) {
    json j = {{"index", s.index}, {"comparable", s.comparable}};
    if (!s.comparable) {
      j["why"] = s.why;
    } else {
      j["shape_error_mean"] = s.shape_error_mean;
      j["shape_error_max"] = s.shape_error_max;
      json contacts = json::array();
      for (const ContactComparison& cc : s.contacts)
        contacts.push_back({{"constraint", cc.constraint},
                            {"magnitude_estimate", cc.magnitude_estimate},
                            {"magnitude_truth", cc.magnitude_truth},
                            {"magnitude_error", cc.magnitude_error},
                            {"location_error", cc.location_error ? json(*cc.location_error) : json(nullptr)},
                            {"magnitude_std", cc.magnitude_std ? json(*cc.magnitude_std) : json(nullptr)},
                            {"magnitude_z", cc.magnitude_z ? json(*cc.magnitude_z) : json(nullptr)}});
      j["contacts"] = contacts;
    }
    steps.push_back(j);
  }
  const json doc = {{"format", "contactrod-comparison"},
                    {"format_version", 1},
                    {"units", "SI (m, N)"},
                    {"estimate", estimate_path},
                    {"truth", truth_path},
                    {"steps", steps},
                    {"overall",
                     {{"comparable_steps", c.comparable_steps},
                      {"shape_error_mean", c.shape_error_mean},
                      {"shape_error_max", c.shape_error_max},
                      {"force_error_mean", c.force_error_mean},
                      {"contacts_compared", c.contacts_compared},
                      {"location_error_mean", c.location_error_mean},
                      {"locations_compared", c.locations_compared},
                      {"force_z_rms", c.force_z_rms ? json(*c.force_z_rms) : json(nullptr)},
                      {"z_compared", c.z_compared}}}};
  return doc.dump() + "\n";
}

}  // namespace contactrod
