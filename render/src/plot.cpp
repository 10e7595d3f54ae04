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

}  // namespace

Image linePlot(const PlotSpec& spec) {
  Canvas c(spec.width, spec.height, 3);
  const int unit = std::max(1, static_cast<int>(std::lround(spec.height / 400.0)));
  const double left = 62.0 * unit, right = spec.width - 16.0 * unit, top = 34.0 * unit, bottom = spec.height - 44.0 * unit;
  double x0 = 1e300, x1 = -1e300, y1 = 0.0;
  for (const Series& s : spec.series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      if (std::isfinite(s.y[i])) y1 = std::max(y1, s.y[i]);
      if (i < s.hi.size() && std::isfinite(s.hi[i])) y1 = std::max(y1, s.hi[i]);
    }
  if (!(x0 <= x1)) x0 = 0, x1 = 1;
  if (x1 - x0 < 1e-12) x0 -= 0.5, x1 += 0.5;
  if (!(y1 > 0.0)) y1 = 1.0;
  y1 *= 1.08;
  const double y0 = 0.0;
  auto X = [&](double v) { return left + (v - x0) / (x1 - x0) * (right - left); };
  auto Y = [&](double v) { return bottom - (v - y0) / (y1 - y0) * (bottom - top); };
  const Rgba grid{0.88f, 0.88f, 0.90f, 1}, axis{0.15f, 0.15f, 0.18f, 1};
  for (double t : ticks(y0, y1, 6)) {
    c.line(left, Y(t), right, Y(t), 1.0, grid);
    c.text(left - 6 * unit, Y(t) - 4 * unit, tickText(t), unit, axis, 2);
  }
  std::vector<double> xt = ticks(x0, x1, 8);
  if (x1 - x0 < 30) {  // integer steps
    xt.erase(std::remove_if(xt.begin(), xt.end(), [](double v) { return std::abs(v - std::round(v)) > 1e-9; }), xt.end());
  }
  for (double t : xt) {
    c.line(X(t), top, X(t), bottom, 1.0, grid);
    c.text(X(t), bottom + 6 * unit, tickText(t), unit, axis, 1);
  }
  // bands, then lines and markers
  for (const Series& s : spec.series) {
    if (s.lo.size() != s.y.size() || s.hi.size() != s.y.size()) continue;
    Rgba band = s.color;
    band.a = 0.22f;
    std::vector<std::array<double, 2>> poly;
    auto flush = [&] {
      if (poly.size() >= 4) c.polygon(poly, band);
      poly.clear();
    };
    std::vector<std::size_t> run;
    for (std::size_t i = 0; i <= s.y.size(); ++i) {
      if (i < s.y.size() && std::isfinite(s.lo[i]) && std::isfinite(s.hi[i])) {
        run.push_back(i);
        continue;
      }
      for (std::size_t k : run) poly.push_back({X(s.x[k]), Y(std::max(y0, s.lo[k]))});
      for (auto it = run.rbegin(); it != run.rend(); ++it) poly.push_back({X(s.x[*it]), Y(s.hi[*it])});
      if (run.size() == 1) {  // a single step: a bar
        const std::size_t k = run[0];
        c.rect(X(s.x[k]) - 3 * unit, Y(s.hi[k]), X(s.x[k]) + 3 * unit, Y(std::max(y0, s.lo[k])), band);
        poly.clear();
      }
      flush();
      run.clear();
    }
  }
  for (const Series& s : spec.series) {
    std::vector<std::array<double, 2>> pts;
    for (std::size_t i = 0; i <= s.y.size(); ++i) {
      if (i < s.y.size() && std::isfinite(s.y[i])) {
        pts.push_back({X(s.x[i]), Y(s.y[i])});
        continue;
      }
      c.polyline(pts, 2.2 * unit, s.color);
      pts.clear();
    }
    if (s.markers)
      for (std::size_t i = 0; i < s.y.size(); ++i)
        if (std::isfinite(s.y[i])) c.disc(X(s.x[i]), Y(s.y[i]), 3.2 * unit, s.color);
  }
  c.line(left, bottom, right, bottom, 1.5 * unit, axis);
  c.line(left, top, left, bottom, 1.5 * unit, axis);
  c.text(spec.width / 2.0, 9.0 * unit, spec.title, unit + 1, axis, 1);
  c.text((left + right) / 2, bottom + 24 * unit, spec.x_label, unit, axis, 1);
  c.textVertical(12.0 * unit, (top + bottom) / 2, spec.y_label, unit, axis);
  // legend, top right inside the axes
  double ly = top + 10 * unit;
  for (const Series& s : spec.series) {
    const double lx = left + 16 * unit;  // top left: curves of a loading sequence rise to the right
    c.line(lx, ly + 4 * unit, lx + 24 * unit, ly + 4 * unit, 2.0 * unit, s.color);
    if (s.lo.size() == s.y.size() && !s.lo.empty()) {
      Rgba band = s.color;
      band.a = 0.22f;
      c.rect(lx, ly - 1 * unit, lx + 24 * unit, ly + 9 * unit, band);
    }
    c.text(lx + 30 * unit, ly, s.name, unit, axis, 0);
    ly += 14 * unit;
  }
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
