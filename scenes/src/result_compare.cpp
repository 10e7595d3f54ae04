// Accuracy metrics between two result files, or a result file and a measurement (MODEL.md §8), see
// result_compare.hpp.
#include "contactrod/scenes/result_compare.hpp"

#include "contactrod/scenes/result_io.hpp"
#include "json_file_reader.hpp"
#include "measurement.hpp"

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

using Reader = detail::JsonFileReader;

/// The centreline of one converged step: arc lengths, points and unit tangents.
struct Centreline {
  std::vector<double> s;
  std::vector<Eigen::Vector3d> p, t;
};

/// robot.length of a result file: positive, and at most kLongestRobot, as the scene loader allows (the arc
/// lengths and locations are checked against it).
double robotLength(const Reader& r) {
  return r.bounded(r.at(r.doc(), "robot", ""), "length", "robot.", std::numeric_limits<double>::min(), kLongestRobot,
                   "not a length in (0, 1000] m");
}

/// An arc length s of a robot of length L must lie on it (to the rounding of L).
bool onTheRobot(double s, double L) { return s >= 0.0 && s <= L * (1.0 + 1e-9); }

Centreline readCentreline(const Reader& r, const json& step, const std::string& where, double L) {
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
    if (!onTheRobot(c.s[i], L)) r.fail(at + ".s", "outside [0, L] (robot.length " + std::to_string(L) + " m)");
    if (i > 0 && !(c.s[i] > c.s[i - 1])) r.fail(where + "shape.s", "not strictly increasing");
    c.p.push_back(r.position(pos[i], at + ".position"));
    const Eigen::Vector4d q_given = r.vector<4>(quat[i], at + ".quaternion_wxyz");
    if (!(std::abs(q_given.norm() - 1.0) <= 1e-6)) r.fail(at + ".quaternion_wxyz", "not a unit quaternion");
    const Eigen::Vector4d q = q_given.normalized();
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

/// The centreline as the polyline through the Hermite curve's points at sixteen subdivisions of every
/// interval, whose chords depart from the curve by (h/16)^2 kappa / 8 (below 1e-8 m for nodes 0.3 mm apart
/// at a curvature of 200 1/m); with, per interval, a ball that holds its seventeen points, so that the
/// distance from a measured point skips the intervals whose ball lies farther than the nearest chord so far.
class CentrelinePolyline {
 public:
  static constexpr int kSubdivisions = 16;
  explicit CentrelinePolyline(const Centreline& c) {
    points_.push_back(c.p.front());
    for (std::size_t k = 0; k + 1 < c.s.size(); ++k) {
      for (int j = 1; j <= kSubdivisions; ++j)
        points_.push_back(pointAt(c, c.s[k] + (c.s[k + 1] - c.s[k]) * j / kSubdivisions));
      const std::size_t first = points_.size() - kSubdivisions - 1;
      const Eigen::Vector3d centre = 0.5 * (points_[first] + points_.back());
      double radius = 0.0;
      for (std::size_t i = first; i < points_.size(); ++i) radius = std::max(radius, (points_[i] - centre).norm());
      balls_.push_back({centre, radius});
    }
  }
  /// The distance from p to the polyline (its chords and ends).
  double distance(const Eigen::Vector3d& p) const {
    double best = (points_.front() - p).norm();
    for (std::size_t k = 0; k < balls_.size(); ++k) {
      if ((p - balls_[k].first).norm() - balls_[k].second >= best) continue;  // no chord of it is nearer
      for (int j = 0; j < kSubdivisions; ++j) {
        const Eigen::Vector3d& a = points_[k * kSubdivisions + j];
        const Eigen::Vector3d ab = points_[k * kSubdivisions + j + 1] - a;
        const double u = ab.squaredNorm() > 0.0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
        best = std::min(best, (a + u * ab - p).norm());
      }
    }
    return best;
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<std::pair<Eigen::Vector3d, double>> balls_;  ///< centre and radius per interval
};

struct ContactReading {
  double magnitude = 0.0;
  std::optional<double> location;
  std::optional<double> magnitude_std;  ///< an estimate's 1-sigma (null or absent: none)
  std::optional<std::pair<double, double>> interval;  ///< a free load's candidate interval (estimates)
};

std::map<std::string, ContactReading> readContacts(const Reader& r, const json& step, const std::string& where,
                                                   double L) {
  std::map<std::string, ContactReading> out;
  if (!step.contains("contacts")) return out;
  const json& list = r.array(step, "contacts", where);
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string at = where + "contacts[" + std::to_string(i) + "].";
    const json& id = r.at(list[i], "constraint", at);
    if (!id.is_string() || id.get<std::string>().empty()) r.fail(at + "constraint", "not a non-empty string");
    if (out.count(id.get<std::string>())) r.fail(at + "constraint", quotedForMessage(id.get<std::string>()) + " is listed twice");
    ContactReading c;
    c.magnitude = r.bounded(list[i], "magnitude", at, 0.0, r.kLargestForce, "not a force magnitude in [0, 10^6] N");
    if (list[i].contains("location") && !list[i]["location"].is_null()) {
      c.location = r.number(list[i], "location", at);
      if (!onTheRobot(*c.location, L)) r.fail(at + "location", "outside [0, L] (robot.length " + std::to_string(L) + " m)");
    }
    if (list[i].contains("magnitude_std") && !list[i]["magnitude_std"].is_null())
      c.magnitude_std = r.bounded(list[i], "magnitude_std", at, 0.0, r.kLargestForce, "not a 1-sigma in [0, 10^6] N");
    if (r.text(list[i], "kind", at, std::string()) == "free_load") {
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
    const double f = r.vector<3>(r.at(loads[k], "force", at), at + "force").norm();
    if (!(f <= r.kLargestForce)) r.fail(at + "force", "above 10^6 N");
    std::string best;
    double best_ds = std::numeric_limits<double>::infinity();
    for (const auto& [id, c] : estimate) {
      if (!c.interval || s < c.interval->first - 1e-12 || s > c.interval->second + 1e-12 || truth.count(id)) continue;
      const double ds = c.location ? std::abs(*c.location - s) : 0.5 * (c.interval->second - c.interval->first);
      if (ds < best_ds) best_ds = ds, best = id;
    }
    if (!best.empty()) truth[best] = ContactReading{f, s, std::nullopt, std::nullopt};
  }
}

/// The contacts of one step compared by constraint id: every one that carries force in the estimate or
/// the truth (with `listed_only`, only those the truth lists: a measurement's); the location only where both
/// do.
std::vector<ContactComparison> compareContacts(const std::map<std::string, ContactReading>& ec,
                                               const std::map<std::string, ContactReading>& tc,
                                               bool listed_only = false) {
  std::map<std::string, int> ids;  // 1: loaded in the estimate, 2: in the truth
  for (const auto& [id, c] : tc) ids[id] |= c.magnitude > 0.0 ? 2 : 0;
  for (const auto& [id, c] : ec)
    if (!listed_only || tc.count(id)) ids[id] |= c.magnitude > 0.0 ? 1 : 0;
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
    // Over a sigma so small (a denormal) that the quotient overflows there is no number to report.
    if (cc.magnitude_std && *cc.magnitude_std > 0.0) {
      const double z = (cc.magnitude_estimate - cc.magnitude_truth) / *cc.magnitude_std;
      if (std::isfinite(z)) cc.magnitude_z = z;
    }
    out.push_back(cc);
  }
  return out;
}

/// One step of both files (MODEL.md §8 metrics): the shape error at the estimate's nodes against the
/// truth's centreline, and the contacts (an estimate's free loads against the truth's point loads).
StepComparison compareStep(const Reader& est, const Reader& tru, const json& e, const json& t, std::size_t i,
                           double L) {
  const std::string where = "steps[" + std::to_string(i) + "].";
  StepComparison sc;
  sc.index = static_cast<int>(i);
  const bool e_ok = est.flag(e, "converged", where, false), t_ok = tru.flag(t, "converged", where, false);
  if (!e_ok || !t_ok) {
    sc.why = !e_ok ? "estimate did not converge" : "truth did not converge";
    return sc;
  }
  const Centreline ce = readCentreline(est, e, where, L), ct = readCentreline(tru, t, where, L);
  double sum = 0.0;
  for (std::size_t k = 0; k < ce.s.size(); ++k) {
    const double err = (ce.p[k] - pointAt(ct, ce.s[k])).norm();
    sum += err;
    sc.shape_error_max = std::max(sc.shape_error_max, err);
  }
  sc.shape_points = static_cast<int>(ce.s.size());
  sc.shape_error_mean = sum / static_cast<double>(ce.s.size());
  const auto ec = readContacts(est, e, where, L);
  auto tc = readContacts(tru, t, where, L);
  addTrueLoads(tru, t, where, ec, tc);
  sc.contacts = compareContacts(ec, tc);
  sc.comparable = true;
  return sc;
}

/// One step of an estimate against an experiment's measurement of it (docs/metrics.md, "Comparing with an
/// experiment"): the shape error at the measured points, at their arc length on the estimate's centreline
/// or to its nearest point, and the contacts the measurement lists.
StepComparison compareMeasuredStep(const Reader& est, const Reader& meas, const json& e, const MeasuredStep& m,
                                   std::size_t i, double L) {
  const std::string where = "steps[" + std::to_string(i) + "].";
  StepComparison sc;
  sc.index = static_cast<int>(i);
  if (m.shape.empty() && m.contacts.empty()) {
    sc.why = "nothing measured";
    return sc;
  }
  const bool converged = est.flag(e, "converged", where, false);
  std::map<std::string, ContactReading> ec;
  std::vector<std::string> walls;
  if (converged) ec = readContacts(est, e, where, L);
  for (const auto& entry : ec) walls.push_back(entry.first);
  checkMeasuredStep(m, i, L, converged ? &walls : nullptr, meas.path());
  if (!converged) {
    sc.why = "estimate did not converge";
    return sc;
  }
  const Centreline ce = readCentreline(est, e, where, L);
  std::optional<CentrelinePolyline> polyline;  // for the points without an arc length, built once per step
  double sum = 0.0;
  for (const MeasuredPoint& mp : m.shape) {
    if (!mp.s && !polyline) polyline.emplace(ce);
    const double err = mp.s ? (pointAt(ce, *mp.s) - mp.position).norm() : polyline->distance(mp.position);
    sum += err;
    sc.shape_error_max = std::max(sc.shape_error_max, err);
  }
  sc.shape_points = static_cast<int>(m.shape.size());
  if (sc.shape_points) sc.shape_error_mean = sum / sc.shape_points;
  std::map<std::string, ContactReading> tc;
  for (const MeasuredContact& mc : m.contacts)
    tc[mc.constraint] = ContactReading{mc.magnitude, mc.location, std::nullopt, std::nullopt};
  sc.contacts = compareContacts(ec, tc, true);
  sc.comparable = true;
  return sc;
}

/// Steps are compared one to one: the two files must hold as many.
void checkStepCounts(const std::string& a, std::size_t na, const std::string& b, std::size_t nb) {
  if (na != nb)
    throw ResultReadError(a + " has " + std::to_string(na) + " steps, " + b + " has " + std::to_string(nb) +
                          ": steps are compared one to one");
}

/// The overall metrics: means over the comparable steps (the shape's over those with a compared shape),
/// the compared contacts and the compared locations.
class Overall {
 public:
  void add(StepComparison sc) {
    if (sc.comparable) {
      for (const ContactComparison& cc : sc.contacts) {
        force_sum_ += cc.magnitude_error;
        ++out_.contacts_compared;
        if (cc.magnitude_z) {
          z2_sum_ += *cc.magnitude_z * *cc.magnitude_z;
          ++out_.z_compared;
        }
        if (cc.location_error) {
          location_sum_ += *cc.location_error;
          ++out_.locations_compared;
        }
      }
      ++out_.comparable_steps;
      if (sc.shape_points > 0) {
        ++out_.shape_steps;
        shape_sum_ += sc.shape_error_mean;
        out_.shape_error_max = std::max(out_.shape_error_max, sc.shape_error_max);
      }
    }
    out_.steps.push_back(std::move(sc));
  }
  Comparison result() const {
    Comparison out = out_;
    if (out.shape_steps) out.shape_error_mean = shape_sum_ / out.shape_steps;
    if (out.contacts_compared) out.force_error_mean = force_sum_ / out.contacts_compared;
    if (out.locations_compared) out.location_error_mean = location_sum_ / out.locations_compared;
    if (out.z_compared) out.force_z_rms = std::sqrt(z2_sum_ / out.z_compared);
    return out;
  }

 private:
  Comparison out_;
  double shape_sum_ = 0.0, force_sum_ = 0.0, location_sum_ = 0.0, z2_sum_ = 0.0;
};

Comparison compareWithMeasurement(const Reader& est, const Reader& meas) {
  const json& es = est.array(est.doc(), "steps", "");
  const std::vector<MeasuredStep> ms = detail::readMeasurementSteps(meas);
  checkStepCounts(est.path(), es.size(), meas.path(), ms.size());
  const double L = robotLength(est);
  Overall overall;
  for (std::size_t i = 0; i < es.size(); ++i) overall.add(compareMeasuredStep(est, meas, es[i], ms[i], i, L));
  Comparison out = overall.result();
  out.truth_format = kMeasurementFormat;
  return out;
}

Comparison compareFiles(const std::string& estimate_path, const std::string& truth_path) {
  const Reader est(estimate_path, {"contactrod-result"});
  const Reader tru(truth_path, {"contactrod-result", kMeasurementFormat});
  if (tru.format() == kMeasurementFormat) return compareWithMeasurement(est, tru);
  const json& es = est.array(est.doc(), "steps", "");
  const json& ts = tru.array(tru.doc(), "steps", "");
  checkStepCounts(estimate_path, es.size(), truth_path, ts.size());
  const double L_est = robotLength(est), L_tru = robotLength(tru);
  if (std::abs(L_est - L_tru) > 1e-9 * std::max(L_est, L_tru))
    throw ResultReadError("the robots differ in length (" + std::to_string(L_est) + " m and " +
                          std::to_string(L_tru) + " m)");
  Overall overall;
  for (std::size_t i = 0; i < es.size(); ++i) overall.add(compareStep(est, tru, es[i], ts[i], i, L_est));
  return overall.result();
}

}  // namespace

Comparison compareResultFiles(const std::string& estimate_path, const std::string& truth_path) {
  try {
    return compareFiles(estimate_path, truth_path);
  } catch (const nlohmann::json::exception& e) {  // a field of an unforeseen type: still the files' fault
    throw ResultReadError(estimate_path + " or " + truth_path + ": a field of the wrong type (" + e.what() + ")");
  }
}

namespace {
/// printf into a string of any length (a table row with a long wall id was cut at a fixed buffer's end).
template <class... Args>
std::string format(const char* fmt, Args... args) {
  const int n = std::snprintf(nullptr, 0, fmt, args...);
  std::string out(static_cast<std::size_t>(std::max(n, 0)) + 1, '\0');
  std::snprintf(out.data(), out.size(), fmt, args...);
  out.pop_back();
  return out;
}
/// A mean for the table: "-" when nothing was compared (the JSON writes null).
std::string meanOrDash(bool any, double value_si, double to_unit, const char* fmt) {
  return any ? format(fmt, value_si * to_unit) : std::string("-");
}
}  // namespace

std::string comparisonTable(const Comparison& c) {
  std::ostringstream os;
  os << format("%5s  %14s  %13s  %-16s  %11s  %11s  %8s\n", "step", "shape mean mm", "shape max mm", "contact",
               "|dF| mN", "|ds| mm", "dF/sigma");
  for (const StepComparison& s : c.steps) {
    if (!s.comparable) {
      os << format("%5d  not compared: %s\n", s.index, s.why.c_str());
      continue;
    }
    if (s.shape_points > 0)
      os << format("%5d  %14.4f  %13.4f", s.index, s.shape_error_mean * 1e3, s.shape_error_max * 1e3);
    else
      os << format("%5d  %14s  %13s", s.index, "-", "-");
    if (s.contacts.empty()) os << "  -\n";
    for (std::size_t k = 0; k < s.contacts.size(); ++k) {
      const ContactComparison& cc = s.contacts[k];
      if (k > 0) os << std::string(36, ' ');
      const std::string loc = cc.location_error ? format("%.4f", *cc.location_error * 1e3) : "-";
      const std::string z = cc.magnitude_z ? format("%+.2f", *cc.magnitude_z) : "-";
      os << format("  %-16s  %11.3f  %11s  %8s\n", cc.constraint.c_str(), cc.magnitude_error * 1e3, loc.c_str(),
                   z.c_str());
    }
  }
  const bool shapes = c.shape_steps > 0;
  os << format("overall (%d steps): shape mean %s mm, max %s mm", c.comparable_steps,
               meanOrDash(shapes, c.shape_error_mean, 1e3, "%.4f").c_str(),
               meanOrDash(shapes, c.shape_error_max, 1e3, "%.4f").c_str());
  if (c.shape_steps != c.comparable_steps) os << " over " << c.shape_steps << " steps with a shape";
  os << format("; force %s mN mean over %d contacts; location %s mm mean over %d\n",
               meanOrDash(c.contacts_compared > 0, c.force_error_mean, 1e3, "%.3f").c_str(), c.contacts_compared,
               meanOrDash(c.locations_compared > 0, c.location_error_mean, 1e3, "%.4f").c_str(),
               c.locations_compared);
  if (c.force_z_rms)
    os << format("force error over the estimate's own sigma: rms %.3f over %d contacts (1: the sigmas are the "
                 "errors' spread)\n",
                 *c.force_z_rms, c.z_compared);
  return os.str();
}

std::string comparisonJson(const Comparison& c, const std::string& estimate_path, const std::string& truth_path) {
  json steps = json::array();
  for (const StepComparison& s : c.steps) {
    json j = {{"index", s.index}, {"comparable", s.comparable}};
    if (!s.comparable) {
      j["why"] = s.why;
    } else {
      j["shape_points"] = s.shape_points;
      j["shape_error_mean"] = s.shape_points ? json(s.shape_error_mean) : json(nullptr);
      j["shape_error_max"] = s.shape_points ? json(s.shape_error_max) : json(nullptr);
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
                    {"truth_format", c.truth_format},
                    {"steps", steps},
                    {"overall",
                     {{"comparable_steps", c.comparable_steps},
                      {"shape_steps", c.shape_steps},
                      // null where nothing was compared, as the table's "-"
                      {"shape_error_mean", c.shape_steps ? json(c.shape_error_mean) : json(nullptr)},
                      {"shape_error_max", c.shape_steps ? json(c.shape_error_max) : json(nullptr)},
                      {"force_error_mean", c.contacts_compared ? json(c.force_error_mean) : json(nullptr)},
                      {"contacts_compared", c.contacts_compared},
                      {"location_error_mean", c.locations_compared ? json(c.location_error_mean) : json(nullptr)},
                      {"locations_compared", c.locations_compared},
                      {"force_z_rms", c.force_z_rms ? json(*c.force_z_rms) : json(nullptr)},
                      {"z_compared", c.z_compared}}}};
  return doc.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";  // paths need not be UTF-8
}

}  // namespace contactrod
