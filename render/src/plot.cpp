#include "contactrod/render/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "contactrod/render/scene_geometry.hpp"

namespace contactrod::render {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const Rgba kPalette[] = {{0.85f, 0.15f, 0.10f, 1}, {0.10f, 0.35f, 0.80f, 1}, {0.15f, 0.60f, 0.25f, 1},
                         {0.55f, 0.25f, 0.70f, 1}, {0.90f, 0.55f, 0.05f, 1}, {0.20f, 0.65f, 0.70f, 1}};

/// Ticks at 1, 2 or 5 times a power of ten covering [lo, hi].
std::vector<double> ticks(double lo, double hi, int target) {
  const double raw = (hi - lo) / std::max(1, target);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  const double step = (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step) t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

std::string tickText(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// The axes of a plot: the data range [x0, x1] x [y0, y1] (y from 0) and its place in pixels.
struct PlotFrame {
  int unit;
  double left, right, top, bottom;
  double x0 = 1e300, x1 = -1e300, y0 = 0.0, y1 = 0.0;
  double X(double v) const { return left + (v - x0) / (x1 - x0) * (right - left); }
  double Y(double v) const { return bottom - (v - y0) / (y1 - y0) * (bottom - top); }
};

const Rgba kGrid{0.88f, 0.88f, 0.90f, 1}, kAxis{0.15f, 0.15f, 0.18f, 1};

/// The frame of `spec`: every series' x and finite y (and band tops), y from 0 with 8 % headroom.
PlotFrame plotFrame(const PlotSpec& spec) {
  const int unit = std::max(1, static_cast<int>(std::lround(spec.height / 400.0)));
  PlotFrame f{unit, 62.0 * unit, spec.width - 16.0 * unit, 34.0 * unit, spec.height - 44.0 * unit};
  for (const Series& s : spec.series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      f.x0 = std::min(f.x0, s.x[i]);
      f.x1 = std::max(f.x1, s.x[i]);
      if (std::isfinite(s.y[i])) f.y1 = std::max(f.y1, s.y[i]);
      if (i < s.hi.size() && std::isfinite(s.hi[i])) f.y1 = std::max(f.y1, s.hi[i]);
    }
  if (!(f.x0 <= f.x1)) f.x0 = 0, f.x1 = 1;
  if (f.x1 - f.x0 < 1e-12) f.x0 -= 0.5, f.x1 += 0.5;
  if (!(f.y1 > 0.0)) f.y1 = 1.0;
  f.y1 *= 1.08;
  return f;
}

/// Grid lines and tick labels; x ticks at integers only when the range is short (steps).
void drawGrid(Canvas& c, const PlotFrame& f) {
  const int unit = f.unit;
  for (double t : ticks(f.y0, f.y1, 6)) {
    c.line(f.left, f.Y(t), f.right, f.Y(t), 1.0, kGrid);
    c.text(f.left - 6 * unit, f.Y(t) - 4 * unit, tickText(t), unit, kAxis, 2);
  }
  std::vector<double> xt = ticks(f.x0, f.x1, 8);
  if (f.x1 - f.x0 < 30) {  // integer steps
    xt.erase(std::remove_if(xt.begin(), xt.end(), [](double v) { return std::abs(v - std::round(v)) > 1e-9; }), xt.end());
  }
  for (double t : xt) {
    c.line(f.X(t), f.top, f.X(t), f.bottom, 1.0, kGrid);
    c.text(f.X(t), f.bottom + 6 * unit, tickText(t), unit, kAxis, 1);
  }
}

/// A series' band [lo, hi]: one polygon per run of finite values, a bar for a run of one.
void drawBand(Canvas& c, const PlotFrame& f, const Series& s) {
  if (s.lo.size() != s.y.size() || s.hi.size() != s.y.size()) return;
  Rgba band = s.color;
  band.a = 0.22f;
  std::vector<std::array<double, 2>> poly;
  std::vector<std::size_t> run;
  for (std::size_t i = 0; i <= s.y.size(); ++i) {
    if (i < s.y.size() && std::isfinite(s.lo[i]) && std::isfinite(s.hi[i])) {
      run.push_back(i);
      continue;
    }
    for (std::size_t k : run) poly.push_back({f.X(s.x[k]), f.Y(std::max(f.y0, s.lo[k]))});
    for (auto it = run.rbegin(); it != run.rend(); ++it) poly.push_back({f.X(s.x[*it]), f.Y(s.hi[*it])});
    if (run.size() == 1) {  // a single step: a bar
      const std::size_t k = run[0];
      c.rect(f.X(s.x[k]) - 3 * f.unit, f.Y(s.hi[k]), f.X(s.x[k]) + 3 * f.unit, f.Y(std::max(f.y0, s.lo[k])), band);
      poly.clear();
    }
    if (poly.size() >= 4) c.polygon(poly, band);
    poly.clear();
    run.clear();
  }
}

/// A series' line through its finite values (broken at the others), and its markers.
void drawLine(Canvas& c, const PlotFrame& f, const Series& s) {
  std::vector<std::array<double, 2>> pts;
  for (std::size_t i = 0; i <= s.y.size(); ++i) {
    if (i < s.y.size() && std::isfinite(s.y[i])) {
      pts.push_back({f.X(s.x[i]), f.Y(s.y[i])});
      continue;
    }
    c.polyline(pts, 2.2 * f.unit, s.color);
    pts.clear();
  }
  if (s.markers)
    for (std::size_t i = 0; i < s.y.size(); ++i)
      if (std::isfinite(s.y[i])) c.disc(f.X(s.x[i]), f.Y(s.y[i]), 3.2 * f.unit, s.color);
}

/// The legend, top left inside the axes (curves of a loading sequence rise to the right).
void drawLegend(Canvas& c, const PlotFrame& f, const std::vector<Series>& series) {
  const int unit = f.unit;
  double ly = f.top + 10 * unit;
  for (const Series& s : series) {
    const double lx = f.left + 16 * unit;
    c.line(lx, ly + 4 * unit, lx + 24 * unit, ly + 4 * unit, 2.0 * unit, s.color);
    if (s.lo.size() == s.y.size() && !s.lo.empty()) {
      Rgba band = s.color;
      band.a = 0.22f;
      c.rect(lx, ly - 1 * unit, lx + 24 * unit, ly + 9 * unit, band);
    }
    c.text(lx + 30 * unit, ly, s.name, unit, kAxis, 0);
    ly += 14 * unit;
  }
}

}  // namespace

Image linePlot(const PlotSpec& spec) {
  Canvas c(spec.width, spec.height, 3);
  const PlotFrame f = plotFrame(spec);
  drawGrid(c, f);
  for (const Series& s : spec.series) drawBand(c, f, s);  // bands first, then lines and markers over them
  for (const Series& s : spec.series) drawLine(c, f, s);
  const int unit = f.unit;
  c.line(f.left, f.bottom, f.right, f.bottom, 1.5 * unit, kAxis);
  c.line(f.left, f.top, f.left, f.bottom, 1.5 * unit, kAxis);
  c.text(spec.width / 2.0, 9.0 * unit, spec.title, unit + 1, kAxis, 1);
  c.text((f.left + f.right) / 2, f.bottom + 24 * unit, spec.x_label, unit, kAxis, 1);
  c.textVertical(12.0 * unit, (f.top + f.bottom) / 2, spec.y_label, unit, kAxis);
  drawLegend(c, f, spec.series);
  return c.finish();
}

PlotSpec forcePlot(const ResultDocument& doc) {
  PlotSpec spec;
  spec.title = (doc.scene_name.empty() ? std::string() : doc.scene_name + ": ") + "contact force per constraint";
  spec.x_label = "step";
  spec.y_label = "contact force (mN)";
  std::vector<std::string> ids;
  for (const WallEntry& w : doc.environment) ids.push_back(w.description.id);
  for (const StepFrames& st : doc.steps)
    for (const ContactForce& c : st.contacts)
      if (std::find(ids.begin(), ids.end(), c.constraint) == ids.end()) ids.push_back(c.constraint);
  for (std::size_t k = 0; k < ids.size(); ++k) {
    Series s;
    s.name = ids[k];
    s.color = kPalette[k % 6];
    bool any_std = false;
    for (const StepFrames& st : doc.steps) {
      s.x.push_back(static_cast<double>(st.index + 1));
      double y = kNaN, sd = kNaN;
      if (st.converged) {
        y = 0.0;
        for (const ContactForce& c : st.contacts)
          if (c.constraint == ids[k]) {
            y = c.magnitude * 1e3;
            if (c.magnitude_std) sd = *c.magnitude_std * 1e3, any_std = true;
          }
      }
      s.y.push_back(y);
      s.lo.push_back(std::isfinite(sd) ? y - sd : kNaN);
      s.hi.push_back(std::isfinite(sd) ? y + sd : kNaN);
    }
    if (any_std) s.name += " (1-sigma band)";
    else s.lo.clear(), s.hi.clear();
    spec.series.push_back(std::move(s));
  }
  return spec;
}

PlotSpec shapeErrorPlot(const ResultDocument& doc, const ResultDocument& truth) {
  PlotSpec spec;
  spec.title = (doc.scene_name.empty() ? std::string() : doc.scene_name + ": ") + "shape error against the truth";
  spec.x_label = "step";
  spec.y_label = "shape error (mm)";
  Series rms{"rms over the nodes", kPalette[1], {}, {}, {}, {}, true};
  Series mx{"max over the nodes", kPalette[0], {}, {}, {}, {}, true};
  for (const StepFrames& st : doc.steps) {
    rms.x.push_back(static_cast<double>(st.index + 1));
    mx.x.push_back(static_cast<double>(st.index + 1));
    std::optional<std::pair<double, double>> e;
    if (st.index < truth.steps.size()) e = shapeError(st, truth.steps[st.index]);
    rms.y.push_back(e ? e->first * 1e3 : kNaN);
    mx.y.push_back(e ? e->second * 1e3 : kNaN);
  }
  spec.series = {rms, mx};
  return spec;
}

}  // namespace contactrod::render
