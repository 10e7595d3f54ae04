#include "contactrod/meshes/phantoms.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace contactrod {

TriangleMesh extrudedPolygon(const std::vector<Eigen::Vector2d>& outline, const std::optional<Eigen::Vector2d>& kernel,
                             double length, double spacing, const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  if (outline.size() < 3 || !(length > 0.0) || !(spacing > 0.0))
    throw std::invalid_argument("extrudedPolygon: needs >= 3 corners, length > 0 and spacing > 0");
  const Eigen::Vector3d w = u.cross(v);
  std::vector<Eigen::Vector2d> ring;
  for (std::size_t i = 0; i < outline.size(); ++i) {
    const Eigen::Vector2d& a = outline[i];
    const Eigen::Vector2d& b = outline[(i + 1) % outline.size()];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing - 1e-9)));
    for (int k = 0; k < n; ++k) ring.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  const int nr = static_cast<int>(ring.size());
  const int nz = std::max(1, static_cast<int>(std::ceil(length / spacing - 1e-9)));
  TriangleMesh m;
  for (int k = 0; k <= nz; ++k) {
    const double z = length * k / nz;
    for (const auto& p : ring) m.vertices.push_back(p.x() * u + p.y() * v + z * w);
  }
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nr; ++i) {
      const int a = k * nr + i, b = k * nr + (i + 1) % nr, c = (k + 1) * nr + (i + 1) % nr, d = (k + 1) * nr + i;
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({a, c, d});
    }
  if (!kernel) return m;
  const int k0 = static_cast<int>(m.vertices.size());
  m.vertices.push_back(kernel->x() * u + kernel->y() * v);
  const int k1 = static_cast<int>(m.vertices.size());
  m.vertices.push_back(kernel->x() * u + kernel->y() * v + length * w);
  for (int i = 0; i < nr; ++i) {
    m.triangles.push_back({k0, (i + 1) % nr, i});
    m.triangles.push_back({k1, nz * nr + i, nz * nr + (i + 1) % nr});
  }
  return m;
}

TriangleMesh vesselA(const VesselAParameters& p) {
  const double hw = 0.5 * p.width;
  const std::vector<Eigen::Vector2d> outline = {{-hw, 0.0},           {hw, 0.0},
                                                {hw, p.rise},          {hw + p.reach, p.rise},
                                                {hw + p.reach, p.rise + p.width}, {-hw, p.rise + p.width}};
  // Outline in the x-z plane; u = x, v = z extrude along u x v = -y; shift to y in [-depth/2, depth/2].
  TriangleMesh m = extrudedPolygon(outline, Eigen::Vector2d(0.0, p.rise + hw), p.depth, p.spacing, Eigen::Vector3d::UnitX(),
                                   Eigen::Vector3d::UnitZ());
  for (auto& x : m.vertices) x.y() += 0.5 * p.depth;
  return m;
}

Eigen::Vector3d vesselACorner(const VesselAParameters& p) { return {0.5 * p.width, 0.0, p.rise}; }

TriangleMesh vesselB(const VesselBParameters& p) {
  if (!(std::abs(p.flat_offset) < p.radius)) throw std::invalid_argument("vesselB: |flat_offset| must be < radius");
  const double t0 = std::acos(p.flat_offset / p.radius);
  const int n = std::max(8, static_cast<int>(std::ceil((2.0 * M_PI - 2.0 * t0) * p.radius / p.spacing)));
  std::vector<Eigen::Vector2d> outline;
  for (int k = 0; k <= n; ++k) {
    const double t = t0 + (2.0 * M_PI - 2.0 * t0) * k / n;
    outline.emplace_back(p.radius * std::cos(t), p.radius * std::sin(t));
  }
  // The last arc point is the lower end of the chord; the chord closes the outline back to the first point.
  return extrudedPolygon(outline, Eigen::Vector2d(0.5 * (p.flat_offset - p.radius), 0.0), p.length, p.spacing);
}

namespace {
/// A hairpin outline in the x-z plane (CCW), extruded over y in [-4, 4], ends open. `septum` runs from the
/// floor up on the right of branch 1 and back down on the left of branch 2.
TriangleMesh hairpin(const std::vector<Eigen::Vector2d>& septum, double far_wall, double spacing) {
  std::vector<Eigen::Vector2d> outline = {{-2.32, -1.0}};
  outline.push_back({septum.front().x(), -1.0});
  outline.insert(outline.end(), septum.begin(), septum.end());
  outline.push_back({septum.back().x(), -1.0});
  outline.push_back({far_wall, -1.0});
  outline.push_back({far_wall, 30.0});
  outline.push_back({-2.32, 30.0});
  TriangleMesh m = extrudedPolygon(outline, std::nullopt, 8.0, spacing, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ());
  for (auto& x : m.vertices) x.y() += 4.0;  // u x v = -y: y in [-8, 0] -> [-4, 4]
  return m;
}
}  // namespace

TriangleMesh case1Vessel(double spacing) { return hairpin({{2.32, 19.0}, {2.82, 19.0}}, 6.40, spacing); }

TriangleMesh case2Vessel(double spacing) {
  std::vector<Eigen::Vector2d> septum;
  const int n = std::max(8, static_cast<int>(std::ceil(4.0 / spacing)));  // about the half-perimeter, 4 mm
  for (int k = 0; k <= n; ++k) {
    const double t = M_PI * (1.0 - static_cast<double>(k) / n);  // over the top from x = 2 to x = 4
    septum.push_back({3.0 + std::cos(t), 17.6 + 1.5 * std::sin(t)});
  }
  return hairpin(septum, 6.62, spacing);
}

TriangleMesh tessellatedCylinder(double radius, double length, int sides, double spacing) {
  std::vector<Eigen::Vector2d> outline;
  for (int k = 0; k < sides; ++k) {
    const double t = 2.0 * M_PI * k / sides;
    outline.emplace_back(radius * std::cos(t), radius * std::sin(t));
  }
  return extrudedPolygon(outline, Eigen::Vector2d(0.0, 0.0), length, spacing);
}

TriangleMesh icoSphere(double radius, int levels) {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  TriangleMesh m;
  m.vertices = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                 {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                 {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& v : m.vertices) v.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[static_cast<std::size_t>(a)] + m.vertices[static_cast<std::size_t>(b)]).normalized());
      return mid[key] = static_cast<int>(m.vertices.size()) - 1;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& t : m.triangles) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      next.push_back({t[0], a, c});
      next.push_back({t[1], b, a});
      next.push_back({t[2], c, b});
      next.push_back({a, b, c});
    }
    m.triangles = std::move(next);
  }
  for (auto& v : m.vertices) v *= radius;
  return m;
}

TriangleMesh box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double spacing) {
  TriangleMesh m;
  int n[3];
  for (int a = 0; a < 3; ++a) n[a] = std::max(1, static_cast<int>(std::ceil((hi[a] - lo[a]) / spacing - 1e-9)));
  auto coord = [&](int axis, int i) { return i == n[axis] ? hi[axis] : lo[axis] + (hi[axis] - lo[axis]) * i / n[axis]; };
  for (int axis = 0; axis < 3; ++axis) {
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      const int base = static_cast<int>(m.vertices.size());
      for (int j = 0; j <= n[a2]; ++j)
        for (int i = 0; i <= n[a1]; ++i) {
          Eigen::Vector3d p;
          p[axis] = side ? hi[axis] : lo[axis];
          p[a1] = coord(a1, i);
          p[a2] = coord(a2, j);
          m.vertices.push_back(p);
        }
      const int row = n[a1] + 1;
      for (int j = 0; j < n[a2]; ++j)
        for (int i = 0; i < n[a1]; ++i) {
          const int a = base + j * row + i, b = a + 1, c = a + row + 1, d = a + row;
          // (a1, a2, axis) is right-handed: a->b->c turns about +axis; the far side faces +axis.
          if (side) { m.triangles.push_back({a, b, c}); m.triangles.push_back({a, c, d}); }
          else { m.triangles.push_back({a, c, b}); m.triangles.push_back({a, d, c}); }
        }
    }
  }
  weldVertices(m, 1e-12 * (hi - lo).norm());
  return m;
}

}  // namespace contactrod
