#include "contactrod/model/cross_section.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace contactrod {

CircularSegment circularSegment(double r, double c0) {
  CircularSegment seg;
  if (r <= 0.0 || c0 >= r) return seg;  // the chord misses the circle: nothing left
  const double alpha = c0 <= -r ? M_PI : std::acos(c0 / r);
  const double s = std::sin(alpha), c = std::cos(alpha);
  const double a = alpha - s * c;
  const double r2 = r * r, r4 = r2 * r2;
  seg.area = r2 * a;
  seg.centroid_distance = a > 0.0 ? (2.0 * r / 3.0) * s * s * s / a : r;
  seg.I_chord_parallel = r4 / 4.0 * (a + 2.0 * s * s * s * c);
  seg.I_chord_normal = r4 / 12.0 * (3.0 * alpha - 3.0 * s * c - 2.0 * s * s * s * c);
  return seg;
}

SectionProperties tubeSection(double ro, double ri) {
  if (!(ro > 0.0) || ri < 0.0 || ri >= ro) throw std::invalid_argument("tube section needs 0 <= inner < outer radius");
  SectionProperties p;
  p.area = M_PI * (ro * ro - ri * ri);
  p.I_xx = p.I_yy = M_PI / 4.0 * (std::pow(ro, 4) - std::pow(ri, 4));
  p.J = 2.0 * p.I_xx;
  p.outer_radius = ro;
  p.inner_radius = ri;
  p.x_min = -ro;
  p.x_max = ro;
  p.y_extent = ro;
  p.cut_chord = std::numeric_limits<double>::infinity();
  return p;
}

SectionProperties notchedSection(double ro, double ri, double g) {
  if (!(g > 0.0) || g >= 2.0 * ro) throw std::invalid_argument("notch depth must be in (0, outer diameter)");
  const double c0 = g - ro;  // chord distance from the centre; material kept at x <= -c0
  const CircularSegment outer = circularSegment(ro, c0);
  const CircularSegment inner = circularSegment(ri, c0);
  SectionProperties p;
  p.area = outer.area - inner.area;
  // Both segment centroids sit on the -x side at distance ybar from the centre.
  const double ybar = (outer.area * outer.centroid_distance - inner.area * inner.centroid_distance) / p.area;
  p.centroid = Eigen::Vector2d(-ybar, 0.0);
  const double I_centre_parallel = outer.I_chord_parallel - inner.I_chord_parallel;
  p.I_yy = I_centre_parallel - p.area * ybar * ybar;  // I_xx,n = I_x0 - A ybar^2 (MODEL.md §2)
  p.I_xx = outer.I_chord_normal - inner.I_chord_normal;
  p.J = p.I_xx + p.I_yy;
  p.outer_radius = ro;
  p.inner_radius = ri;
  p.x_min = -ro;
  p.x_max = -c0;
  p.y_extent = c0 <= 0.0 ? ro : std::sqrt(ro * ro - c0 * c0);
  p.cut_chord = c0;
  p.cut = true;
  return p;
}

double sectionWidthAt(const SectionProperties& sec, double x) {
  if (x < sec.x_min || x > sec.x_max) return 0.0;
  const double ro = sec.outer_radius, ri = sec.inner_radius;
  const double w_out = 2.0 * std::sqrt(std::max(0.0, ro * ro - x * x));
  const double w_in = 2.0 * std::sqrt(std::max(0.0, ri * ri - x * x));
  return w_out - w_in;
}

double peakLinearStrain(const SectionProperties& section, double axial, const Eigen::Vector2d& gradient) {
  const double ro = section.outer_radius, b = gradient.norm();
  if (!(b > 0.0) || !(ro > 0.0)) return std::abs(axial);
  // max of d . f over the hull, for d = +-gradient: on the circle at f = ro d/|d| where that point is kept,
  // else at an end of the arc x <= x_max, which is an end (x_max, +-y_c) of the cut chord.
  const double yc = std::sqrt(std::max(0.0, ro * ro - section.x_max * section.x_max));
  auto largest = [&](const Eigen::Vector2d& d) {
    if (!section.cut || ro * d.x() <= section.x_max * b) return ro * b;
    return d.x() * section.x_max + std::abs(d.y()) * yc;
  };
  return std::max(std::abs(axial + largest(gradient)), std::abs(axial - largest(-gradient)));
}

}  // namespace contactrod
