#include "contactrod/model/robot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>

namespace contactrod {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// A section in messages: its name in quotes, or #index.
std::string sectionName(const SectionDescription& s, int index) {
  return s.name.empty() ? "#" + std::to_string(index) : "'" + s.name + "'";
}

std::invalid_argument sectionError(const SectionDescription& s, int index, const std::string& what) {
  return std::invalid_argument("section " + sectionName(s, index) + ": " + what);
}

double youngsModulus(const MaterialDescription& m) {
  if (m.kind == MaterialDescription::Kind::Superelastic) return StressStrainCurve(m.loading).initialModulus();
  return m.youngs_modulus;
}

/// Shared per-robot cache of moment-curvature tables, one per (section, cut or uncut) and branch.
struct TableCache {
  std::map<std::pair<int, bool>, std::pair<std::shared_ptr<const MomentCurvatureTable>,
                                           std::shared_ptr<const MomentCurvatureTable>>>
      tables;
};

SectionLaw elasticLaw(const SectionProperties& g, const MaterialDescription& m, bool inextensible) {
  const double E = youngsModulus(m);
  const double G = E / (2.0 * (1.0 + m.poisson_ratio));
  SectionLaw law;
  law.shear_extension_compliance =
      inextensible ? Vec3::Zero() : Vec3(1.0 / (G * g.area), 1.0 / (G * g.area), 1.0 / (E * g.area));
  law.bending_stiffness = Vec3(E * g.I_xx, E * g.I_yy, G * g.J);
  law.centroid = Vec3(g.centroid.x(), g.centroid.y(), 0.0);
  return law;
}

/// Tabulated bending law about body y: superelastic portions (MODEL.md §4) and every cut portion, whose
/// notch closes at kappa_c (NotchClosure). Plain linear portions keep the closed form EI kappa.
/// A valid section and material give a strictly increasing M(kappa); a table that is not (moments that
/// overflow the doubles, from sizes or stresses many orders of magnitude off SI) is the scene's error.
void attachBendingTable(SectionLaw& law, const SectionProperties& g, const SectionProperties& tube,
                        const MaterialDescription& m, const SectionDescription& sd, int section, TableCache& cache) {
  const bool superelastic = m.kind == MaterialDescription::Kind::Superelastic;
  if (!superelastic && !g.cut) return;
  auto& entry = cache.tables[{section, g.cut}];
  if (!entry.first) try {
    const double E = youngsModulus(m);
    std::optional<NotchClosure> closure;
    if (g.cut) closure = NotchClosure{1.0 / (g.outer_radius - g.centroid.x()), E * tube.I_yy};
    const StressStrainCurve linear({{0.0, 0.0}, {0.1, 0.1 * E}});
    entry.first = std::make_shared<MomentCurvatureTable>(superelastic ? StressStrainCurve(m.loading) : linear, g, closure);
    entry.second =
        std::make_shared<MomentCurvatureTable>(superelastic ? StressStrainCurve(m.unloading) : linear, g, closure);
  } catch (const std::logic_error& e) {
    cache.tables.erase({section, g.cut});
    throw sectionError(sd, section,
                       std::string("its bending moment cannot be tabulated (") + e.what() +
                           "): the moments overflow; are the dimensions in m and the stresses in Pa?");
  }
  law.bending_loading = entry.first;
  law.bending_unloading = entry.second;
}

double inverseOrZero(double k) { return std::isinf(k) ? 0.0 : 1.0 / k; }

void validateTubeSizes(const SectionDescription& s, int i) {
  if (!(s.outer_diameter > 0.0)) throw sectionError(s, i, "outer_diameter must be > 0");
  if (!(s.inner_diameter >= 0.0) || s.inner_diameter >= s.outer_diameter)
    throw sectionError(s, i, "inner_diameter must be >= 0 and < outer_diameter");
}

/// Arc lengths where a cable starts a straight piece between discrete guides.
std::vector<double> pieceStarts(const CableRoute& route) {
  std::vector<double> starts;
  for (std::size_t k = 0; k < route.guides.size(); ++k)
    if (!route.opens_continuous[k]) starts.push_back(route.guides[k]);
  return starts;
}

/// Discretely routed cables must meet the same guides (the guides are features of the tube: notch edges
/// or spacer disks), up to the nearer anchor; the solver solves the pieces of one guide together.
void checkSharedGuides(const std::vector<CableRoute>& cables) {
  for (std::size_t a = 0; a < cables.size(); ++a)
    for (std::size_t b = a + 1; b < cables.size(); ++b) {
      const std::vector<double> pa = pieceStarts(cables[a]), pb = pieceStarts(cables[b]);
      if (pa.empty() || pb.empty()) continue;
      const double reach = std::min(cables[a].anchor_s, cables[b].anchor_s);
      std::vector<double> ra, rb;
      for (double s : pa)
        if (s < reach - 1e-12) ra.push_back(s);
      for (double s : pb)
        if (s < reach - 1e-12) rb.push_back(s);
      bool same = ra.size() == rb.size();
      for (std::size_t k = 0; same && k < ra.size(); ++k) same = std::abs(ra[k] - rb[k]) < 1e-12;
      if (!same) {
        auto name = [&](std::size_t i) {
          return cables[i].description.name.empty() ? "#" + std::to_string(i) : "'" + cables[i].description.name + "'";
        };
        throw std::invalid_argument("cables " + name(a) + " and " + name(b) +
                                    ": cables routed through discrete guides must share the guide positions "
                                    "(give them the same routing and guide_spacing)");
      }
    }
}

/// The portions of a robot, laid out section by section from s = 0 (MODEL.md §2): a tube section is one
/// plain portion; a notched section is its offset, then per notch an uncut link (half a spacing before the
/// first cut) and a cut portion, then half a spacing of uncut link and the rest of its length; a generic
/// section is one portion of the given stiffnesses.
struct PortionLayout {
  std::vector<Portion> portions;
  std::vector<std::pair<double, double>> notch_edges;    ///< (s_begin, s_end) of each cut portion
  std::vector<std::pair<double, double>> section_spans;  ///< (s_begin, s_end) of each section
  double s = 0.0;                                        ///< where the next portion begins
  TableCache cache;

  void add(Portion::Kind kind, double len, const SectionProperties& g, const SectionLaw& law, int section, int notch,
           const Vec3& rest_curvature) {
    if (len <= 0.0) return;
    Portion p;
    p.kind = kind;
    p.section = section;
    p.notch = notch;
    p.s0 = s;
    p.length = len;
    p.geometry = g;
    p.law = law;
    p.law.rest_curvature = rest_curvature;
    portions.push_back(p);
    s += len;
  }

  void section(const SectionDescription& sd, const MaterialDescription& mat, int i) {
    const double start = s;
    if (sd.kind == SectionDescription::Kind::Generic) {
      generic(sd, i);
    } else {
      tube(sd, mat, i);
    }
    section_spans.emplace_back(start, s);
  }

  void generic(const SectionDescription& sd, int i) {
    if (!(sd.length > 0.0)) throw sectionError(sd, i, "length must be > 0");
    for (double k : {sd.EI_x, sd.EI_y, sd.GJ, sd.EA, sd.GA})
      if (!(k > 0.0)) throw sectionError(sd, i, "generic stiffnesses EI_x, EI_y, GJ, EA, GA must be > 0");
    SectionProperties g;
    g.outer_radius = g.y_extent = sd.generic_outer_radius;
    g.x_min = -sd.generic_outer_radius;
    g.x_max = sd.generic_outer_radius;
    SectionLaw law;
    law.shear_extension_compliance = Vec3(inverseOrZero(sd.GA), inverseOrZero(sd.GA), inverseOrZero(sd.EA));
    law.bending_stiffness = Vec3(sd.EI_x, sd.EI_y, sd.GJ);
    add(Portion::Kind::Generic, sd.length, g, law, i, -1, sd.rest_curvature);
  }

  /// A tube or notched section of material `mat`.
  void tube(const SectionDescription& sd, const MaterialDescription& mat, int i) {
    validateTubeSizes(sd, i);
    if (!(youngsModulus(mat) > 0.0)) throw sectionError(sd, i, "material needs a Young's modulus > 0");
    const double ro = sd.outer_diameter / 2, ri = sd.inner_diameter / 2;
    const SectionProperties tube = tubeSection(ro, ri);
    SectionLaw tube_law = elasticLaw(tube, mat, sd.inextensible);
    attachBendingTable(tube_law, tube, tube, mat, sd, i, cache);
    if (sd.kind == SectionDescription::Kind::Tube) {
      if (!(sd.length > 0.0)) throw sectionError(sd, i, "length must be > 0");
      add(Portion::Kind::Plain, sd.length, tube, tube_law, i, -1, sd.rest_curvature);
      return;
    }
    validateNotches(sd, i);
    const double needed = sd.notch_offset + sd.notch_count * (sd.notch_height + sd.notch_spacing);
    const SectionProperties cut = notchedSection(ro, ri, sd.notch_depth);
    SectionLaw cut_law = elasticLaw(cut, mat, sd.inextensible);
    attachBendingTable(cut_law, cut, tube, mat, sd, i, cache);
    const Vec3& k0 = sd.rest_curvature;
    add(Portion::Kind::Plain, sd.notch_offset, tube, tube_law, i, -1, k0);
    // Portion III of a notch and portion I of the next have the same uncut section: they form one
    // uncut link of length c between two cuts (c/2 before the first cut and after the last).
    for (int k = 0; k < sd.notch_count; ++k) {
      add(Portion::Kind::NotchUncut, k == 0 ? sd.notch_spacing / 2 : sd.notch_spacing, tube, tube_law, i, k, k0);
      const double cut_begin = s;
      add(Portion::Kind::NotchCut, sd.notch_height, cut, cut_law, i, k, k0);
      notch_edges.emplace_back(cut_begin, s);
    }
    add(Portion::Kind::NotchUncut, sd.notch_spacing / 2, tube, tube_law, i, sd.notch_count - 1, k0);
    add(Portion::Kind::Plain, std::max(0.0, sd.length - needed), tube, tube_law, i, -1, k0);
  }

  static void validateNotches(const SectionDescription& sd, int i) {
    if (sd.notch_count < 1) throw sectionError(sd, i, "notch count must be >= 1");
    if (!(sd.notch_depth > 0.0) || sd.notch_depth >= sd.outer_diameter)
      throw sectionError(sd, i, "notch depth must be > 0 and less than the outer diameter");
    if (!(sd.notch_height > 0.0)) throw sectionError(sd, i, "notch height must be > 0");
    if (!(sd.notch_spacing >= 0.0)) throw sectionError(sd, i, "notch spacing must be >= 0");
    if (!(sd.notch_offset >= 0.0)) throw sectionError(sd, i, "notch offset must be >= 0");
    const double needed = sd.notch_offset + sd.notch_count * (sd.notch_height + sd.notch_spacing);
    if (sd.length > 0.0 && sd.length < needed - 1e-12)
      throw sectionError(sd, i, "length is shorter than offset + count * (height + spacing)");
  }
};

/// The guides of cable `c` (MODEL.md §5) over the laid-out sections, with the continuous spans they open:
/// notch edges on notched sections (`notch_edges`), spacer disks every guide_spacing, or one continuous
/// span per section, up to the anchor.
CableRoute cableRoute(const CableDescription& cd, int c, const RobotDescription& d, const PortionLayout& layout) {
  const std::string cname = cd.name.empty() ? "#" + std::to_string(c) : "'" + cd.name + "'";
  CableRoute route;
  route.description = cd;
  route.offset = Vec3(cd.offset.x(), cd.offset.y(), 0.0);
  route.anchor_s = cd.anchor_s ? *cd.anchor_s : layout.s;
  if (!(route.anchor_s > 0.0) || route.anchor_s > layout.s + 1e-12)
    throw std::invalid_argument("cable " + cname + ": anchor must lie in (0, L]");
  if (cd.friction < 0.0 || !std::isfinite(cd.friction)) throw std::invalid_argument("cable " + cname + ": friction must be >= 0");
  // Routed through the notch edges of a notched tube, a cable runs inside the tube's wall or bore: an offset at
  // or beyond the outer radius of such a section is no robot (it failed only in the solve, as a piece folded
  // back on itself). Spacer disks may hold a tendon outside a backbone, and are not checked.
  const double radial = route.offset.norm();
  for (int i = 0; i < static_cast<int>(d.sections.size()); ++i) {
    const SectionDescription& sd = d.sections[i];
    const bool through_notches =
        cd.routing == CableRouting::NotchEdges && sd.kind == SectionDescription::Kind::Notched;
    if (!through_notches || layout.section_spans[i].first >= route.anchor_s || !(sd.outer_diameter > 0.0)) continue;
    if (!(radial < 0.5 * sd.outer_diameter)) {
      char what[160];
      std::snprintf(what, sizeof what, ": its offset (%.4g mm from the axis) lies outside section %s (outer radius %.4g mm)",
                    radial * 1e3, sectionName(sd, i).c_str(), 0.5 * sd.outer_diameter * 1e3);
      throw std::invalid_argument("cable " + cname + what);
    }
  }
  if (cd.routing == CableRouting::GuideSpacing && !(cd.guide_spacing > 0.0))
    throw std::invalid_argument("cable " + cname + ": routing guide_spacing needs guide_spacing > 0");
  std::vector<std::pair<double, bool>> guides = {{0.0, false}};
  auto addGuide = [&](double sg, bool opens) {
    if (sg >= route.anchor_s - 1e-12) return;
    if (std::abs(sg - guides.back().first) < 1e-12) {
      guides.back().second = guides.back().second || opens;
      return;
    }
    guides.emplace_back(sg, opens);
  };
  for (int i = 0; i < static_cast<int>(d.sections.size()); ++i) {
    const auto [a, b] = layout.section_spans[i];
    const bool notched = d.sections[i].kind == SectionDescription::Kind::Notched;
    const bool spaced = cd.routing == CableRouting::GuideSpacing ||
                        (cd.routing == CableRouting::NotchEdges && !notched && cd.guide_spacing > 0.0);
    if (cd.routing == CableRouting::Continuous || (cd.routing == CableRouting::NotchEdges && !notched && !spaced)) {
      addGuide(a, true);
      addGuide(b, false);
    } else if (spaced) {
      const int n = std::max(1, static_cast<int>(std::round((b - a) / cd.guide_spacing)));
      for (int k = 0; k <= n; ++k) addGuide(a + (b - a) * k / n, false);
    } else {  // notch edges of this section
      addGuide(a, false);
      for (const auto& [e0, e1] : layout.notch_edges)
        if (e0 >= a - 1e-12 && e1 <= b + 1e-12) {
          addGuide(e0, false);
          addGuide(e1, false);
        }
    }
  }
  for (const auto& [sg, opens] : guides) {
    route.guides.push_back(sg);
    route.opens_continuous.push_back(opens);
  }
  return route;
}

}  // namespace

const char* toString(Portion::Kind kind) {
  switch (kind) {
    case Portion::Kind::Plain: return "plain";
    case Portion::Kind::NotchUncut: return "notch_uncut";
    case Portion::Kind::NotchCut: return "notch_cut";
    case Portion::Kind::Generic: return "generic";
  }
  return "?";
}

Robot Robot::build(const RobotDescription& d) {
  Robot robot;
  robot.description_ = d;
  if (d.sections.empty()) throw std::invalid_argument("robot: at least one section is needed");
  PortionLayout layout;
  for (int i = 0; i < static_cast<int>(d.sections.size()); ++i) {
    const SectionDescription& sd = d.sections[i];
    layout.section(sd, sd.material ? *sd.material : d.material, i);
  }
  robot.portions_ = layout.portions;
  robot.length_ = layout.s;
  // The reference stiffness of the scaled residuals: the length-weighted harmonic mean of EI_y (the
  // portions in series).
  double compliance = 0.0;
  for (const Portion& p : robot.portions_) compliance += p.length / p.law.bending_stiffness.y();
  robot.reference_EI_ = robot.length_ / compliance;

  for (int c = 0; c < static_cast<int>(d.cables.size()); ++c) robot.cables_.push_back(cableRoute(d.cables[c], c, d, layout));
  checkSharedGuides(robot.cables_);
  int discrete = 0;
  for (const CableRoute& c : robot.cables_)
    if (std::find(c.opens_continuous.begin(), c.opens_continuous.end(), false) != c.opens_continuous.end()) ++discrete;
  if (discrete > 4) throw std::invalid_argument("robot: at most 4 cables may be routed through discrete guides");
  return robot;
}

int Robot::portionAt(double s) const {
  auto it = std::upper_bound(portions_.begin(), portions_.end(), s,
                             [](double v, const Portion& p) { return v < p.s0; });
  const int idx = static_cast<int>(it - portions_.begin()) - 1;
  return std::clamp(idx, 0, static_cast<int>(portions_.size()) - 1);
}

}  // namespace contactrod
