// Triangle meshes of what a frame shows: the notched tube, arrows, markers and wall patches.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "contactrod/render/scene_geometry.hpp"

namespace contactrod::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3 anyPerpendicular(const Vec3& v) {
  const Vec3 a = std::abs(v.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  return v.cross(a).normalized();
}

std::string formatForce(double newtons) {
  char buf[48];
  const double mn = newtons * 1e3;
  if (mn >= 100.0)
    std::snprintf(buf, sizeof buf, "%.0f mN", mn);
  else if (mn >= 10.0)
    std::snprintf(buf, sizeof buf, "%.1f mN", mn);
  else
    std::snprintf(buf, sizeof buf, "%.2f mN", mn);
  return buf;
}

/// One stretch of constant profile along the tube.
struct Stretch {
  double a = 0.0, b = 0.0;
  double ro = 0.0, ri = 0.0;
  double xc = std::numeric_limits<double>::infinity();  ///< cut chord x (body frame); +inf = uncut
  bool cut() const { return std::isfinite(xc); }
};

std::vector<Stretch> stretches(const ResultDocument& doc, bool notches) {
  std::vector<Stretch> out;
  for (const SectionGeometry& sec : doc.sections) {
    double s = sec.s0;
    auto add = [&](double a, double b, double xc) {
      if (b - a > 1e-12) out.push_back({a, b, sec.outer_radius, sec.inner_radius, xc});
    };
    if (notches)
      for (const auto& n : sec.notches) {
        add(s, n[0], std::numeric_limits<double>::infinity());
        add(n[0], n[1], sec.outer_radius - n[2]);
        s = n[1];
      }
    add(s, sec.s1, std::numeric_limits<double>::infinity());
  }
  return out;
}

/// Arc lengths of the rings over [a, b]: the ends, every node in between, and subdivisions no longer than `h`.
std::vector<double> ringStations(const std::vector<double>& nodes, double a, double b, double h) {
  std::vector<double> knots{a};
  for (double s : nodes)
    if (s > a + 1e-12 && s < b - 1e-12) knots.push_back(s);
  knots.push_back(b);
  std::vector<double> out{a};
  for (std::size_t k = 1; k < knots.size(); ++k) {
    const int n = std::max(1, static_cast<int>(std::ceil((knots[k] - knots[k - 1]) / h)));
    for (int j = 1; j <= n; ++j) out.push_back(knots[k - 1] + (knots[k] - knots[k - 1]) * j / n);
  }
  return out;
}

struct Frame {
  Vec3 p;
  Eigen::Matrix3d R;
  Vec3 world(double x, double y) const { return p + R.col(0) * x + R.col(1) * y; }
  Vec3 dir(double x, double y) const { return R.col(0) * x + R.col(1) * y; }
};

/// A strip of surface between consecutive rings, over a list of (x, y) profile points with normals (body frame).
void strip(Mesh& m, const std::vector<Frame>& rings, const std::vector<Eigen::Vector2d>& pts,
           const std::vector<Eigen::Vector2d>& nrm, const Rgba& c, bool flip) {
  if (pts.size() < 2 || rings.size() < 2) return;
  const std::uint32_t n = static_cast<std::uint32_t>(pts.size());
  const std::uint32_t base = static_cast<std::uint32_t>(m.positions.size());
  for (const Frame& f : rings)
    for (std::size_t j = 0; j < pts.size(); ++j) m.addVertex(f.world(pts[j].x(), pts[j].y()), f.dir(nrm[j].x(), nrm[j].y()), c);
  for (std::uint32_t k = 0; k + 1 < rings.size(); ++k)
    for (std::uint32_t j = 0; j + 1 < n; ++j) {
      const std::uint32_t a = base + k * n + j, b = a + 1, d = a + n, e = d + 1;
      if (!flip) {
        m.addTriangle(a, b, e);
        m.addTriangle(a, e, d);
      } else {
        m.addTriangle(a, e, b);
        m.addTriangle(a, d, e);
      }
    }
}

/// Points of an arc of radius r from angle t0 to t1 (n segments), normals radial (sign).
void arc(double r, double t0, double t1, int n, double sign, std::vector<Eigen::Vector2d>& pts,
         std::vector<Eigen::Vector2d>& nrm) {
  pts.clear();
  nrm.clear();
  for (int j = 0; j <= n; ++j) {
    const double t = t0 + (t1 - t0) * j / n;
    pts.emplace_back(r * std::cos(t), r * std::sin(t));
    nrm.emplace_back(sign * std::cos(t), sign * std::sin(t));
  }
}

/// A flat face in the cross-section plane at frame f: the part of the annulus ri <= r <= ro where
/// `inside(x, y)` selects (sampled over angles), with normal `n` (world).
void annularFace(Mesh& m, const Frame& f, double ro, double ri, double xc, bool removed_part, int sides,
                 const Vec3& n, const Rgba& c) {
  // For each angle, the radial interval [r_lo, r_hi] of the face.
  const int count = 2 * sides;
  std::vector<std::pair<double, double>> iv;
  std::vector<double> angles;
  for (int j = 0; j <= count; ++j) angles.push_back(-kPi + 2.0 * kPi * j / count);
  if (std::isfinite(xc)) {  // add the exact corner angles so the face meets the chord and the arcs
    for (double r : {ro, ri})
      if (r > 0.0 && std::abs(xc) < r) {
        const double t = std::acos(xc / r);
        angles.push_back(t);
        angles.push_back(-t);
      }
    std::sort(angles.begin(), angles.end());
  }
  const bool front = n.dot(f.R.col(2)) > 0.0;
  std::uint32_t prev_lo = 0, prev_hi = 0;
  bool prev_ok = false, first = true;
  for (double t : angles) {
    const double ct = std::cos(t);
    double lo = ri, hi = ro;
    if (std::isfinite(xc)) {
      // removed part: r cos t > xc; kept part: r cos t <= xc
      const bool want_greater = removed_part;
      if (std::abs(ct) < 1e-15) {
        const bool all = want_greater ? (0.0 > xc) : (0.0 <= xc);
        if (!all) hi = lo;
      } else {
        const double r0 = xc / ct;  // r cos t = xc
        const bool greater_means_larger_r = ct > 0.0;
        if (want_greater == greater_means_larger_r)
          lo = std::max(lo, r0);
        else
          hi = std::min(hi, r0);
      }
    }
    const bool ok = hi > lo + 1e-12 * ro;
    if (!ok) hi = lo = std::clamp(lo, ri, ro);
    const std::uint32_t a = m.addVertex(f.world(lo * ct, lo * std::sin(t)), n, c);
    const std::uint32_t b = m.addVertex(f.world(hi * ct, hi * std::sin(t)), n, c);
    if (!first && (prev_ok || ok)) {
      if (front) {
        m.addTriangle(prev_lo, b, a);
        m.addTriangle(prev_lo, prev_hi, b);
      } else {
        m.addTriangle(prev_lo, a, b);
        m.addTriangle(prev_lo, b, prev_hi);
      }
    }
    prev_lo = a;
    prev_hi = b;
    prev_ok = ok;
    first = false;
  }
}

// ---- marching tetrahedra -----------------------------------------------------------------------------

void marchTet(Mesh& m, const std::array<Vec3, 4>& p, const std::array<double, 4>& d, const WallConstraint& wall,
              const Rgba& c) {
  int inside[4], outside[4], ni = 0, no = 0;
  for (int k = 0; k < 4; ++k) (d[k] < 0.0 ? inside[ni++] : outside[no++]) = k;
  if (ni == 0 || no == 0) return;
  auto cross = [&](int a, int b) {
    const double t = d[a] / (d[a] - d[b]);
    return Vec3(p[a] + t * (p[b] - p[a]));
  };
  std::vector<Vec3> poly;
  if (ni == 1)
    for (int k = 0; k < 3; ++k) poly.push_back(cross(inside[0], outside[k]));
  else if (no == 1)
    for (int k = 0; k < 3; ++k) poly.push_back(cross(outside[0], inside[k]));
  else
    poly = {cross(inside[0], outside[0]), cross(inside[0], outside[1]), cross(inside[1], outside[1]),
            cross(inside[1], outside[0])};
  // Orient along the gradient (into the free side).
  Vec3 grad = Vec3::Zero();
  for (int k = 0; k < no; ++k) grad += p[outside[k]];
  for (int k = 0; k < ni; ++k) grad -= p[inside[k]] * (static_cast<double>(no) / ni);
  std::vector<std::uint32_t> ids;
  for (const Vec3& q : poly) {
    Vec3 n = wall.query(q).normal;
    if (!(n.norm() > 1e-9) || !n.allFinite()) n = grad;
    ids.push_back(m.addVertex(q, n.normalized(), c));
  }
  const Vec3 fn = (poly[1] - poly[0]).cross(poly[2] - poly[0]);
  const bool flip = fn.dot(grad) < 0.0;
  for (std::size_t k = 1; k + 1 < ids.size(); ++k)
    flip ? m.addTriangle(ids[0], ids[k + 1], ids[k]) : m.addTriangle(ids[0], ids[k], ids[k + 1]);
}

// ---- vessel wall meshes ---------------------------------------------------------------------------------

/// Area-weighted vertex normals (the cross product is twice the area), for smooth shading over the facets.
std::vector<Vec3> vertexNormals(const WallMesh& wall) {
  std::vector<Vec3> n(wall.vertices.size(), Vec3::Zero());
  for (const auto& t : wall.triangles) {
    const Vec3 fn = (wall.vertices[t[1]] - wall.vertices[t[0]]).cross(wall.vertices[t[2]] - wall.vertices[t[0]]);
    for (std::uint32_t v : t) n[v] += fn;
  }
  for (Vec3& v : n) v = v.norm() > 0.0 ? Vec3(v.normalized()) : Vec3(Vec3::UnitZ());
  return n;
}

struct ClipVertex {
  Vec3 p, n;
};
/// A triangle clipped by the six planes of a box has at most 9 corners.
using ClipPolygon = std::array<ClipVertex, 12>;

/// Sutherland-Hodgman step: the part of the convex polygon `in` (`count` corners) where sign * (p[axis] - bound)
/// <= 0, into `out`; returns its corner count. Normals are interpolated like the positions.
int clipAgainst(const ClipPolygon& in, int count, int axis, double bound, double sign, ClipPolygon& out) {
  int m = 0;
  for (int k = 0; k < count; ++k) {
    const ClipVertex& a = in[static_cast<std::size_t>(k)];
    const ClipVertex& b = in[static_cast<std::size_t>((k + 1) % count)];
    const double da = sign * (a.p[axis] - bound), db = sign * (b.p[axis] - bound);
    if (da <= 0.0) out[static_cast<std::size_t>(m++)] = a;
    if ((da < 0.0) != (db < 0.0) && da != 0.0 && db != 0.0) {  // a corner on the plane is kept as it is
      const double t = da / (da - db);
      out[static_cast<std::size_t>(m++)] = {a.p + t * (b.p - a.p), a.n + t * (b.n - a.n)};
    }
  }
  return m;
}

/// Clips a triangle to `box`; returns the corner count of what is left (0 when nothing).
int clipToBox(ClipPolygon& poly, ClipPolygon& scratch, const Box& box) {
  int count = 3;
  for (int axis = 0; axis < 3 && count >= 3; ++axis) {
    count = clipAgainst(poly, count, axis, box.hi[axis], 1.0, scratch);
    if (count >= 3) count = clipAgainst(scratch, count, axis, box.lo[axis], -1.0, poly);
  }
  return count >= 3 ? count : 0;
}

}  // namespace

const char* toString(Layer layer) {
  switch (layer) {
    case Layer::Background: return "background";
    case Layer::Wall: return "wall";
    case Layer::Constraint: return "constraint";
    case Layer::Robot: return "robot";
    case Layer::Truth: return "truth";
    case Layer::Tip: return "tip";
    case Layer::Arrow: return "arrow";
  }
  return "?";
}

std::uint32_t Mesh::addVertex(const Vec3& p, const Vec3& n, const Rgba& c) {
  positions.push_back(p);
  normals.push_back(n);
  colors.push_back(c);
  return static_cast<std::uint32_t>(positions.size() - 1);
}

void Mesh::addTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  triangles.push_back(a);
  triangles.push_back(b);
  triangles.push_back(c);
}

void Mesh::append(const Mesh& other) {
  const std::uint32_t base = static_cast<std::uint32_t>(positions.size());
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  for (std::uint32_t i : other.triangles) triangles.push_back(base + i);
}

Eigen::Matrix3d quaternionToRotation(const Quat& q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}

Centreline::Centreline(const StepFrames& step) : s_(step.s), p_(step.position), q_(step.quaternion) {
  for (std::size_t i = 1; i < q_.size(); ++i)
    if (q_[i].dot(q_[i - 1]) < 0.0) q_[i] = -q_[i];  // same hemisphere for the interpolation
}

std::size_t Centreline::segment(double s) const {
  const auto it = std::upper_bound(s_.begin(), s_.end(), s);
  const std::size_t i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, it - s_.begin()));
  return std::min(i, s_.size() - 1) - 1;
}

Vec3 Centreline::position(double s) const {
  const std::size_t i = segment(s);
  const double h = s_[i + 1] - s_[i];
  const double t = std::clamp((s - s_[i]) / h, 0.0, 1.0);
  const Vec3 m0 = quaternionToRotation(q_[i]).col(2) * h, m1 = quaternionToRotation(q_[i + 1]).col(2) * h;
  // Hermite with the node tangents; the chord keeps the ends exact whatever the stretch.
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * p_[i] + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * p_[i + 1] + (t3 - t2) * m1;
}

Eigen::Matrix3d Centreline::rotation(double s) const {
  const std::size_t i = segment(s);
  const double t = std::clamp((s - s_[i]) / (s_[i + 1] - s_[i]), 0.0, 1.0);
  return quaternionToRotation((1.0 - t) * q_[i] + t * q_[i + 1]);
}

Mesh tubeMesh(const ResultDocument& doc, const StepFrames& step, const TubeStyle& style) {
  Mesh m;
  if (!step.converged || step.s.size() < 2) return m;
  const Centreline line(step);
  const int n = std::max(8, style.sides);
  const std::vector<Stretch> parts = stretches(doc, style.notches);
  auto frameAt = [&](double s) { return Frame{line.position(s), line.rotation(s)}; };
  std::vector<Eigen::Vector2d> pts, nrm;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    Stretch st = parts[k];
    st.ro *= style.radius_scale;
    st.ri *= style.radius_scale;
    if (st.ro <= 0.0) continue;
    const std::vector<double> stations = ringStations(step.s, st.a, st.b, std::max(st.ro * 0.8, doc.length / 400));
    std::vector<Frame> rings;
    for (double s : stations) rings.push_back(frameAt(s));
    if (!st.cut()) {
      arc(st.ro, -kPi, kPi, n, 1.0, pts, nrm);
      strip(m, rings, pts, nrm, style.outer, false);
      if (st.ri > 0.0) {
        arc(st.ri, -kPi, kPi, n, -1.0, pts, nrm);
        strip(m, rings, pts, nrm, style.inner, true);
      }
    } else {
      const double to = std::acos(std::clamp(st.xc / st.ro, -1.0, 1.0));
      const int no = std::max(4, static_cast<int>(std::ceil(n * (kPi - to) / kPi)));
      arc(st.ro, to, 2 * kPi - to, no, 1.0, pts, nrm);
      strip(m, rings, pts, nrm, style.outer, false);
      const double yo = std::sqrt(std::max(0.0, st.ro * st.ro - st.xc * st.xc));
      if (st.ri > 0.0 && st.xc < st.ri) {
        const double ti = std::acos(std::clamp(st.xc / st.ri, -1.0, 1.0));
        arc(st.ri, ti, 2 * kPi - ti, std::max(4, static_cast<int>(std::ceil(n * (kPi - ti) / kPi))), -1.0, pts, nrm);
        strip(m, rings, pts, nrm, style.inner, true);
        const double yi = std::sqrt(std::max(0.0, st.ri * st.ri - st.xc * st.xc));
        // the two chord faces at x = xc, facing body +x
        strip(m, rings, {{st.xc, yi}, {st.xc, yo}}, {{1, 0}, {1, 0}}, style.cut, true);
        strip(m, rings, {{st.xc, -yo}, {st.xc, -yi}}, {{1, 0}, {1, 0}}, style.cut, true);
      } else {
        if (st.ri > 0.0) {
          arc(st.ri, -kPi, kPi, n, -1.0, pts, nrm);
          strip(m, rings, pts, nrm, style.inner, true);
        }
        strip(m, rings, {{st.xc, -yo}, {st.xc, yo}}, {{1, 0}, {1, 0}}, style.cut, true);
      }
      // the walls of the cut at both ends, facing into the gap
      annularFace(m, rings.front(), st.ro, st.ri, st.xc, true, n, rings.front().R.col(2), style.cut);
      annularFace(m, rings.back(), st.ro, st.ri, st.xc, true, n, -rings.back().R.col(2), style.cut);
    }
    // caps at the base and the tip
    if (k == 0) annularFace(m, rings.front(), st.ro, st.ri, st.cut() ? st.xc : INFINITY, false, n, -rings.front().R.col(2), style.outer);
    if (k + 1 == parts.size())
      annularFace(m, rings.back(), st.ro, st.ri, st.cut() ? st.xc : INFINITY, false, n, rings.back().R.col(2), style.outer);
  }
  return m;
}

Mesh sphereMesh(const Vec3& centre, double radius, const Rgba& color, int rings) {
  Mesh m;
  const int seg = 2 * rings;
  for (int i = 0; i <= rings; ++i) {
    const double th = kPi * i / rings;
    for (int j = 0; j <= seg; ++j) {
      const double ph = 2 * kPi * j / seg;
      const Vec3 n(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
      m.addVertex(centre + radius * n, n, color);
    }
  }
  const std::uint32_t w = static_cast<std::uint32_t>(seg + 1);
  for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(rings); ++i)
    for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(seg); ++j) {
      const std::uint32_t a = i * w + j, b = a + 1, c = a + w, d = c + 1;
      m.addTriangle(a, c, d);
      m.addTriangle(a, d, b);
    }
  return m;
}

Mesh arrowMesh(const Vec3& tail, const Vec3& head, double r, const Rgba& color) {
  Mesh m;
  const Vec3 axis = head - tail;
  const double len = axis.norm();
  if (!(len > 0.0)) return m;
  const Vec3 t = axis / len, u = anyPerpendicular(t), v = t.cross(u);
  const double head_len = std::min(0.45 * len, 5.0 * r), head_r = 2.4 * r;
  const Vec3 neck = head - t * head_len;
  const int n = 24;
  auto ring = [&](const Vec3& c, double rad, double nt, double nr) {
    const std::uint32_t base = static_cast<std::uint32_t>(m.positions.size());
    for (int j = 0; j <= n; ++j) {
      const double a = 2 * kPi * j / n;
      const Vec3 d = u * std::cos(a) + v * std::sin(a);
      m.addVertex(c + rad * d, (nr * d + nt * t).normalized(), color);
    }
    return base;
  };
  auto band = [&](std::uint32_t a, std::uint32_t b) {
    for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(n); ++j) {
      m.addTriangle(a + j, a + j + 1, b + j + 1);
      m.addTriangle(a + j, b + j + 1, b + j);
    }
  };
  band(ring(tail, r, 0, 1), ring(neck, r, 0, 1));
  const double slope = head_r / head_len;
  band(ring(neck, head_r, slope, 1), ring(head, 0.0, slope, 1));
  // the flat discs at the tail and under the head
  const std::uint32_t c0 = m.addVertex(tail, -t, color), r0 = ring(tail, r, -1, 0);
  for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(n); ++j) m.addTriangle(c0, r0 + j + 1, r0 + j);
  const std::uint32_t c1 = m.addVertex(neck, -t, color), r1 = ring(neck, head_r, -1, 0);
  for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(n); ++j) m.addTriangle(c1, r1 + j + 1, r1 + j);
  return m;
}

Mesh wallSurface(const WallConstraint& wall, const Box& box, int cells, const Rgba& color) {
  Mesh m;
  if (!box.valid()) return m;
  const Vec3 ext = box.hi - box.lo;
  const double h = ext.maxCoeff() / std::max(4, cells);
  Eigen::Array3i n;
  for (int k = 0; k < 3; ++k) n[k] = std::max(1, static_cast<int>(std::ceil(ext[k] / h)));
  const Vec3 step(ext[0] / n[0], ext[1] / n[1], ext[2] / n[2]);
  const double big = 1e3 * ext.maxCoeff();
  auto idx = [&](int i, int j, int k) { return (static_cast<std::size_t>(k) * (n[1] + 1) + j) * (n[0] + 1) + i; };
  std::vector<double> d(static_cast<std::size_t>((n[0] + 1) * (n[1] + 1) * (n[2] + 1)));
  for (int k = 0; k <= n[2]; ++k)
    for (int j = 0; j <= n[1]; ++j)
      for (int i = 0; i <= n[0]; ++i) {
        const Vec3 p = box.lo + Vec3(i * step[0], j * step[1], k * step[2]);
        double v = wall.query(p).distance;
        if (!std::isfinite(v)) v = std::signbit(v) ? -big : big;
        if (v == 0.0) v = 1e-15 * h;  // keep the surface off the grid points
        d[idx(i, j, k)] = v;
      }
  // Six tetrahedra per cube around the diagonal 0-6 (corners numbered by bits x, y, z).
  static const int tets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        std::array<Vec3, 8> cp;
        std::array<double, 8> cd;
        bool neg = false, pos = false;
        for (int c = 0; c < 8; ++c) {
          const int ci = i + (c & 1), cj = j + ((c >> 1) & 1), ck = k + ((c >> 2) & 1);
          cp[c] = box.lo + Vec3(ci * step[0], cj * step[1], ck * step[2]);
          cd[c] = d[idx(ci, cj, ck)];
          (cd[c] < 0 ? neg : pos) = true;
        }
        if (!(neg && pos)) continue;
        for (const auto& t : tets)
          marchTet(m, {cp[t[0]], cp[t[1]], cp[t[2]], cp[t[3]]}, {cd[t[0]], cd[t[1]], cd[t[2]], cd[t[3]]}, wall, color);
      }
  return m;
}

Mesh wallMeshSurface(const WallMesh& wall, const Box& box, const Rgba& color) {
  Mesh m;
  if (!box.valid()) return m;
  const std::vector<Vec3> normals = vertexNormals(wall);
  // Triangles wholly inside share their vertices; cut ones get their own corners.
  std::vector<std::uint32_t> shared(wall.vertices.size(), std::numeric_limits<std::uint32_t>::max());
  auto sharedVertex = [&](std::uint32_t v) {
    if (shared[v] == std::numeric_limits<std::uint32_t>::max()) shared[v] = m.addVertex(wall.vertices[v], normals[v], color);
    return shared[v];
  };
  auto inside = [&](const Vec3& p) { return (p.array() >= box.lo.array()).all() && (p.array() <= box.hi.array()).all(); };
  ClipPolygon poly, scratch;
  for (const auto& t : wall.triangles) {
    const Vec3 &a = wall.vertices[t[0]], &b = wall.vertices[t[1]], &c = wall.vertices[t[2]];
    if (inside(a) && inside(b) && inside(c)) {
      m.addTriangle(sharedVertex(t[0]), sharedVertex(t[1]), sharedVertex(t[2]));
      continue;
    }
    const Vec3 lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    if ((hi.array() < box.lo.array()).any() || (lo.array() > box.hi.array()).any()) continue;  // wholly outside
    for (int k = 0; k < 3; ++k) poly[static_cast<std::size_t>(k)] = {wall.vertices[t[k]], normals[t[k]]};
    const int count = clipToBox(poly, scratch, box);
    if (count == 0) continue;
    const std::uint32_t first = static_cast<std::uint32_t>(m.positions.size());
    for (int k = 0; k < count; ++k) {
      const ClipVertex& v = poly[static_cast<std::size_t>(k)];
      m.addVertex(v.p, v.n.norm() > 0.0 ? Vec3(v.n.normalized()) : Vec3(Vec3::UnitZ()), color);
    }
    for (int k = 1; k + 1 < count; ++k) m.addTriangle(first, first + k, first + k + 1);  // a convex fan
  }
  return m;
}

std::optional<std::pair<double, double>> shapeError(const StepFrames& step, const StepFrames& truth) {
  if (!step.converged || !truth.converged || step.s.size() < 2 || truth.s.size() < 2) return std::nullopt;
  const Centreline t(truth);
  double sum = 0.0, peak = 0.0;
  for (std::size_t i = 0; i < step.s.size(); ++i) {
    const double e = (step.position[i] - t.position(std::clamp(step.s[i], t.s0(), t.s1()))).norm();
    sum += e * e;
    peak = std::max(peak, e);
  }
  return std::make_pair(std::sqrt(sum / static_cast<double>(step.s.size())), peak);
}

// ---- the sequence ------------------------------------------------------------------------------------

SequenceGeometry::SequenceGeometry(const ResultDocument& doc, const ResultDocument* truth, const ContentOptions& options)
    : doc_(doc), truth_(truth), options_(options) {
  double r_max = 0.0;
  for (const SectionGeometry& s : doc.sections) r_max = std::max(r_max, s.outer_radius);
  const double max_force = focusOnShapes(r_max);
  force_scale_ = options.force_scale > 0.0 ? options.force_scale : (max_force > 0.0 ? 0.35 * doc.length / max_force : 0.0);
  focusOnArrows();
  const std::vector<std::unique_ptr<WallConstraint>> walls = drawableWalls();
  if (!focus_.valid()) {
    focus_.add(Vec3::Zero());
    focus_.add(Vec3::Constant(doc.length));
  }
  if (!doc.steps.empty()) base_frame_ = quaternionToRotation(doc.steps.front().base_quaternion);
  // Wall patches: the focus box grown by a quarter of its diagonal (and at least a robot length).
  const double margin = std::max(0.25 * focus_.diagonal(), 0.3 * doc.length);
  wall_box_.add(focus_.lo - Vec3::Constant(margin));
  wall_box_.add(focus_.hi + Vec3::Constant(margin));
  addWallParts(walls, r_max);
}

// The focus box around every converged shape of the estimate and the truth and every measured point (grown
// by the largest outer radius) and the base of every failed step; returns the largest contact force of the
// sequence.
double SequenceGeometry::focusOnShapes(double r_max) {
  double max_force = 0.0;
  auto addShape = [&](const StepFrames& st) {
    for (const Vec3& p : st.position) {
      focus_.add(p + Vec3::Constant(r_max));
      focus_.add(p - Vec3::Constant(r_max));
    }
  };
  for (const StepFrames& st : doc_.steps) {
    for (const Vec3& p : st.measured_shape) {  // an experiment's points, drawn for every step
      focus_.add(p + Vec3::Constant(r_max));
      focus_.add(p - Vec3::Constant(r_max));
    }
    if (!st.converged) {
      focus_.add(st.base_position);
      continue;
    }
    addShape(st);
    for (const ContactForce& c : st.contacts) max_force = std::max(max_force, c.magnitude);
  }
  if (truth_)
    for (const StepFrames& st : truth_->steps)
      if (st.converged) addShape(st);
  return max_force;
}

// The contact arrows' tails belong in the picture too (their length is the force times force_scale_).
void SequenceGeometry::focusOnArrows() {
  for (const StepFrames& st : doc_.steps) {
    if (!st.converged) continue;
    const Centreline line(st);
    for (const ContactForce& c : st.contacts)
      if (c.magnitude > 0.0 && c.location) {
        const Vec3 dir = c.force / c.magnitude;
        const Vec3 head = line.position(*c.location) - doc_.outerRadiusAt(*c.location) * dir;
        focus_.add(head - dir * c.magnitude * force_scale_);
      }
  }
}

// The walls drawn from their constraints, one entry per environment entry: none for a mesh (drawn from its
// triangles) and for a kind this build cannot draw (listed in undrawn_). Point markers join the focus.
std::vector<std::unique_ptr<WallConstraint>> SequenceGeometry::drawableWalls() {
  std::vector<std::unique_ptr<WallConstraint>> walls;
  for (const WallEntry& w : doc_.environment) {
    if (w.mesh) {
      walls.push_back(nullptr);
      continue;
    }
    if (!w.drawable) {
      undrawn_.push_back(w.description.id);
      walls.push_back(nullptr);
      continue;
    }
    walls.push_back(makeConstraint(w.description));
    if (w.description.kind == "point") focus_.add(w.description.vectors.at("position"));
  }
  return walls;
}

// The parts of the environment, cut to wall_box_: vessel meshes, a point's marker (and its solid's cone),
// the other constraints' transparent patches.
void SequenceGeometry::addWallParts(const std::vector<std::unique_ptr<WallConstraint>>& walls, double r_max) {
  for (std::size_t i = 0; i < walls.size(); ++i) {
    if (const WallEntry& w = doc_.environment[i]; w.mesh) {
      // Cut to the same box as the patches: a whole carotid would fill the picture in front of the robot.
      walls_.push_back(Part{"wall " + w.description.id, Layer::Wall, true, wallMeshSurface(*w.mesh, wall_box_, colors::kWall)});
      continue;
    }
    if (!walls[i]) continue;
    const ConstraintDescription& d = doc_.environment[i].description;
    Part part;
    part.name = "constraint " + d.id;
    part.layer = Layer::Constraint;
    if (d.kind == "point") {
      part.mesh = sphereMesh(d.vectors.at("position"), 0.6 * r_max, colors::kPointMarker, 12);
      if (d.vectors.count("solid_axis")) {  // the solid behind the corner: its cone, like any other wall
        walls_.push_back(Part{"constraint " + d.id + " solid", Layer::Constraint, true,
                              wallSurface(*walls[i], wall_box_, options_.wall_cells, colors::kConstraint)});
      }
    } else {
      part.transparent = true;
      part.mesh = wallSurface(*walls[i], wall_box_, options_.wall_cells, colors::kConstraint);
    }
    walls_.push_back(std::move(part));
  }
}

namespace {
/// A colour at full opacity (a legend swatch of a translucent part).
Rgba opaque(Rgba c) {
  c.a = 1.0f;
  return c;
}

/// An experiment's measured centreline points (render --measurement): translucent beads wider than the
/// tube (`r_tip`, its outer radius at the tip), so that they show around it where the estimate meets them
/// and the tube shows through them; 10 rings suffice for beads a few pixels wide.
/// The measured points as beads: of more than kMaxBeads, kMaxBeads evenly spread over their list, the first
/// and the last (often the tip) among them, so that a dense measurement (an FBG read at 100 000 points)
/// draws as its shape, not as 6 GB of spheres (docs/rendering.md).
Part measuredShape(const StepFrames& st, double r_tip) {
  constexpr std::size_t kMaxBeads = 500;
  const std::size_t n = st.measured_shape.size(), m = std::min(n, kMaxBeads);
  Mesh beads;
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t k = m > 1 ? (j * (n - 1) + (m - 1) / 2) / (m - 1) : 0;  // round(j (n - 1) / (m - 1))
    beads.append(sphereMesh(st.measured_shape[k], 1.3 * r_tip, colors::kMeasured, 10));
  }
  return Part{"measured shape", Layer::Truth, true, std::move(beads)};
}
}  // namespace

FrameGeometry SequenceGeometry::frame(std::size_t i) const {
  FrameGeometry f;
  const StepFrames& st = doc_.steps.at(i);
  f.parts = walls_;
  char buf[256];
  std::string title = doc_.scene_name.empty() ? std::string("contactrod") : doc_.scene_name;
  std::snprintf(buf, sizeof buf, "  step %zu/%zu  %s", i + 1, doc_.steps.size(), st.label.c_str());
  title += buf;
  if (!st.tension.empty()) {
    title += "  T =";
    for (std::size_t k = 0; k < st.tension.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%s %.3g", k ? "," : "", st.tension[k]);
      title += buf;
    }
    title += " N";
  }
  f.title.push_back(title);
  if (!st.converged) {
    f.title.push_back("not converged: " + st.status.substr(0, 90));
  } else {
    const double r_max = doc_.outerRadiusAt(doc_.length);
    Part robot{"robot", Layer::Robot, false, tubeMesh(doc_, st, TubeStyle{options_.notches, options_.tube_sides})};
    f.parts.push_back(std::move(robot));
    const Vec3 tip = st.measured_tip ? *st.measured_tip : st.tip;
    f.parts.push_back(Part{"tip", Layer::Tip, false, sphereMesh(tip, 0.75 * r_max, colors::kTip, 12)});
    const Centreline line(st);
    const double shaft = std::max(0.3 * r_max, 0.004 * focus_.diagonal());
    for (const ContactForce& c : st.contacts) {
      if (!(c.magnitude > 0.0) || !c.location) continue;
      const Vec3 dir = c.force / c.magnitude;
      const Vec3 head = line.position(*c.location) - doc_.outerRadiusAt(*c.location) * dir;
      const Vec3 tail = head - dir * c.magnitude * force_scale_;
      f.parts.push_back(Part{"force " + c.constraint, Layer::Arrow, false, arrowMesh(tail, head, shaft, colors::kArrow)});
      std::string text = c.constraint + " " + formatForce(c.magnitude);
      if (c.magnitude_std) text += " (+- " + formatForce(*c.magnitude_std) + ")";
      f.labels.push_back(Label{tail, text, colors::kArrow});
    }
    f.lines.push_back(Polyline{"centreline", Layer::Robot, st.position, colors::kRobotInner});
  }
  if (!st.measured_shape.empty()) f.parts.push_back(measuredShape(st, doc_.outerRadiusAt(doc_.length)));
  bool truth_drawn = false;
  if (truth_ && i < truth_->steps.size() && truth_->steps[i].converged) {
    TubeStyle ts{false, 24, colors::kTruth, colors::kTruth, colors::kTruth, 1.12};
    f.parts.push_back(Part{"truth", Layer::Truth, true, tubeMesh(*truth_, truth_->steps[i], ts)});
    f.lines.push_back(Polyline{"truth centreline", Layer::Truth, truth_->steps[i].position, Rgba{0.1f, 0.5f, 0.2f, 1.0f}});
    truth_drawn = true;
    if (auto e = shapeError(st, truth_->steps[i])) {
      std::snprintf(buf, sizeof buf, "shape error: rms %.3f mm, max %.3f mm", e->first * 1e3, e->second * 1e3);
      f.title.push_back(buf);
    }
  }
  f.legend.push_back({"robot", colors::kRobot});
  if (st.converged) f.legend.push_back({st.measured_tip ? "measured tip" : "tip", colors::kTip});
  bool any_force = false;
  for (const ContactForce& c : st.contacts) any_force = any_force || c.magnitude > 0.0;
  if (any_force) f.legend.push_back({"contact force", colors::kArrow});
  auto shows = [&](Layer layer) {
    return std::any_of(walls_.begin(), walls_.end(), [&](const Part& p) { return p.layer == layer; });
  };
  if (shows(Layer::Wall)) f.legend.push_back({"vessel wall", Rgba{0.95f, 0.70f, 0.70f, 1.0f}});
  if (shows(Layer::Constraint)) f.legend.push_back({"constraint", Rgba{0.35f, 0.55f, 0.90f, 1.0f}});
  if (truth_drawn) f.legend.push_back({"ground truth", Rgba{0.15f, 0.65f, 0.30f, 1.0f}});
  if (!st.measured_shape.empty()) f.legend.push_back({"measured shape", opaque(colors::kMeasured)});
  return f;
}

}  // namespace contactrod::render
