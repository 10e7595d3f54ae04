// Constraint extraction: points and normals of the wall, RANSAC (ransac.cpp), least-squares refinement, quadrics
// on smooth patches (quadric_fit.cpp), sharp ridges from dihedral angles, and the environment block writer. No
// CGAL here.
#include "contactrod/meshes/extraction.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <functional>
#include <iomanip>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>
#include <unordered_map>

#include "contactrod/geometry/constraints.hpp"
#include "ransac.hpp"

namespace contactrod {

namespace {

template <class F>
void residuals(const std::vector<Eigen::Vector3d>& points, F distance, double& rms, double& max) {
  double sum = 0.0;
  max = 0.0;
  for (const auto& x : points) {
    const double r = std::abs(distance(x));
    sum += r * r;
    max = std::max(max, r);
  }
  rms = points.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(points.size()));
}

Eigen::Vector3d centroid(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  return points.empty() ? c : Eigen::Vector3d(c / static_cast<double>(points.size()));
}

/// Two unit vectors orthogonal to the unit vector a.
std::pair<Eigen::Vector3d, Eigen::Vector3d> basis(const Eigen::Vector3d& a) {
  const Eigen::Vector3d t = std::abs(a.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = a.cross(t).normalized();
  return {e1, a.cross(e1)};
}

std::string number(double v) {
  std::ostringstream out;
  out << std::setprecision(9) << v;
  return out.str();
}
std::string vec(const Eigen::Vector3d& v) { return "[" + number(v.x()) + ", " + number(v.y()) + ", " + number(v.z()) + "]"; }
std::string matrix(const Eigen::Matrix3d& m) {
  return "[" + vec(m.row(0).transpose()) + ", " + vec(m.row(1).transpose()) + ", " + vec(m.row(2).transpose()) + "]";
}

/// Union-find over integers 0..n-1 (path halving).
struct DisjointSets {
  std::vector<int> parent;
  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int root(int x) {
    while (parent[static_cast<std::size_t>(x)] != x)
      x = parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
    return x;
  }
  void join(int a, int b) { parent[static_cast<std::size_t>(root(a))] = root(b); }
};

void setSourceRegion(FittedConstraint& fc, const std::vector<Eigen::Vector3d>& src) {
  fc.support = src.size();
  fc.region_min = fc.region_max = src.front();
  for (const auto& p : src) { fc.region_min = fc.region_min.cwiseMin(p); fc.region_max = fc.region_max.cwiseMax(p); }
  fc.region_centroid = centroid(src);
}

/// The wall points grouped by smooth patch (patch id of each point; -1: none), in a deterministic order.
std::map<int, std::vector<std::size_t>> pointsByPatch(const std::vector<int>& point_patch) {
  std::map<int, std::vector<std::size_t>> patches;
  for (std::size_t i = 0; i < point_patch.size(); ++i)
    if (point_patch[i] >= 0) patches[point_patch[i]].push_back(i);
  return patches;
}

/// The largest fraction of `patch` that one of the shapes (their inlier lists) has.
double bestCoverage(const std::vector<std::size_t>& patch, const std::vector<int>& point_patch,
                    const std::vector<std::vector<std::size_t>>& inliers_of) {
  const int id = point_patch[patch.front()];
  double best = 0.0;
  for (const auto& inliers : inliers_of) {
    const auto in_patch = std::count_if(inliers.begin(), inliers.end(), [&](std::size_t i) { return point_patch[i] == id; });
    best = std::max(best, static_cast<double>(in_patch) / static_cast<double>(patch.size()));
  }
  return best;
}

/// Fits a quadric to a smooth patch; empty unless it fits (rms at most `rms_limit`, 95 % of the points within
/// `epsilon`, the RANSAC inlier distance). The free side is where the points' free-side normals point.
std::optional<FittedConstraint> quadricOfPatch(const std::vector<Eigen::Vector3d>& src,
                                               const std::vector<Eigen::Vector3d>& src_normals, double epsilon,
                                               double rms_limit) {
  const QuadricFit fit = fitQuadric(src, 10.0 * rms_limit);
  if (!fit.valid || !(fit.rms <= rms_limit)) return std::nullopt;
  const QuadricConstraint surface("fit", fit.origin, fit.A, fit.b, fit.c, 1, QuadricDistance::Exact);
  std::size_t within = 0;
  double toward_positive = 0.0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    if (std::abs(surface.distance(src[i])) <= epsilon) ++within;
    toward_positive += src_normals[i].dot(surface.implicitGradient(src[i]));
  }
  if (static_cast<double>(within) < 0.95 * static_cast<double>(src.size())) return std::nullopt;
  FittedConstraint fc;
  setSourceRegion(fc, src);
  fc.rms_residual = fit.rms;
  fc.max_residual = fit.max;
  fc.method = "quadric on a smooth patch: Taubin algebraic fit + Sampson-distance refinement (Ceres)";
  ConstraintDescription& d = fc.description;
  d.kind = "quadric";
  d.matrices["A"] = fit.A;
  d.vectors["b"] = fit.b;
  d.vectors["origin"] = fit.origin;
  d.scalars["c"] = fit.c;
  d.scalars["free_side"] = toward_positive >= 0.0 ? 1.0 : -1.0;
  d.options["distance"] = "exact";
  return fc;
}

/// Quadrics for the smooth patches that no single plane, sphere or cylinder covers: a fitted quadric replaces the
/// shapes that had most of their inliers in its patch (an elliptic cylinder, which RANSAC splits into strips of
/// cylinders and planes, becomes one quadric). `inliers_of` lists the source points of each entry of `out`.
void addQuadrics(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals,
                 const std::vector<int>& point_patch, std::size_t min_points, double epsilon,
                 const ExtractionOptions& options, std::vector<FittedConstraint>& out,
                 std::vector<std::vector<std::size_t>>& inliers_of) {
  int n_quadric = 0;
  for (const auto& [id, patch] : pointsByPatch(point_patch)) {
    if (patch.size() < min_points || bestCoverage(patch, point_patch, inliers_of) >= options.quadric_coverage) continue;
    std::vector<Eigen::Vector3d> src, src_normals;
    for (std::size_t i : patch) {
      src.push_back(points[i]);
      src_normals.push_back(normals[i]);
    }
    std::optional<FittedConstraint> fc = quadricOfPatch(src, src_normals, epsilon, options.quadric_rms * epsilon);
    if (!fc) continue;
    for (std::size_t k = out.size(); k-- > 0;) {
      const auto& inliers = inliers_of[k];
      const auto in_patch = std::count_if(inliers.begin(), inliers.end(), [&, id = id](std::size_t i) { return point_patch[i] == id; });
      if (2 * static_cast<std::size_t>(in_patch) > inliers.size()) {
        out.erase(out.begin() + static_cast<long>(k));
        inliers_of.erase(inliers_of.begin() + static_cast<long>(k));
      }
    }
    fc->description.id = "quadric_" + std::to_string(++n_quadric);
    out.push_back(std::move(*fc));
    inliers_of.push_back(patch);
  }
}

}  // namespace

PlaneFit fitPlane(const std::vector<Eigen::Vector3d>& points) {
  PlaneFit fit;
  fit.point = centroid(points);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - fit.point) * (p - fit.point).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  fit.normal = eig.eigenvectors().col(0).normalized();
  residuals(points, [&](const Eigen::Vector3d& x) { return (x - fit.point).dot(fit.normal); }, fit.rms, fit.max);
  return fit;
}

SphereFit fitSphere(const std::vector<Eigen::Vector3d>& points) {
  SphereFit fit;
  // Algebraic fit |x|^2 = 2 c.x + k, then Gauss-Newton on the geometric residual |x - c| - r.
  const Eigen::Vector3d m = centroid(points);
  Eigen::MatrixXd A(points.size(), 4);
  Eigen::VectorXd b(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d x = points[i] - m;
    A.row(static_cast<Eigen::Index>(i)) << 2 * x.x(), 2 * x.y(), 2 * x.z(), 1.0;
    b[static_cast<Eigen::Index>(i)] = x.squaredNorm();
  }
  const Eigen::Vector4d sol = A.colPivHouseholderQr().solve(b);
  Eigen::Vector3d c = sol.head<3>();
  double r = std::sqrt(std::max(0.0, sol[3] + c.squaredNorm()));
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix4d JtJ = Eigen::Matrix4d::Zero();
    Eigen::Vector4d Jtr = Eigen::Vector4d::Zero();
    for (const auto& p : points) {
      const Eigen::Vector3d u = p - m - c;
      const double n = std::max(u.norm(), 1e-300);
      Eigen::Vector4d J;
      J << -u / n, -1.0;
      const double res = n - r;
      JtJ += J * J.transpose();
      Jtr += J * res;
    }
    const Eigen::Vector4d step = JtJ.ldlt().solve(-Jtr);
    c += step.head<3>();
    r += step[3];
    if (step.norm() < 1e-14 * std::max(1.0, r)) break;
  }
  fit.centre = c + m;
  fit.radius = r;
  residuals(points, [&](const Eigen::Vector3d& x) { return (x - fit.centre).norm() - fit.radius; }, fit.rms, fit.max);
  return fit;
}

CylinderFit fitCylinder(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& axis_point,
                        const Eigen::Vector3d& axis_direction, double radius) {
  Eigen::Vector3d a = axis_direction.normalized();
  const Eigen::Vector3d m = centroid(points);
  Eigen::Vector3d c = axis_point + (m - axis_point).dot(a) * a;  // the axis point nearest the centroid
  double r = radius;
  auto cost = [&](const Eigen::Vector3d& cc, const Eigen::Vector3d& aa, double rr) {
    double s = 0.0;
    for (const auto& p : points) {
      const Eigen::Vector3d u = p - cc;
      const double e = (u - u.dot(aa) * aa).norm() - rr;
      s += e * e;
    }
    return s;
  };
  double current = cost(c, a, r);
  for (int it = 0; it < 30; ++it) {
    // Parameters: axis tilt (t1, t2), axis shift (q1, q2) perpendicular to it, radius.
    const auto [e1, e2] = basis(a);
    Eigen::Matrix<double, 5, 5> JtJ = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> Jtr = Eigen::Matrix<double, 5, 1>::Zero();
    for (const auto& p : points) {
      const Eigen::Vector3d u = p - c;
      const double h = u.dot(a);
      const Eigen::Vector3d w = u - h * a;
      const double rho = std::max(w.norm(), 1e-300);
      const Eigen::Vector3d wn = w / rho;
      // d rho / d tilt along e_k: the axis turns a -> a + t e_k, w changes by -h e_k - (u.e_k) a.
      Eigen::Matrix<double, 5, 1> J;
      J << -h * wn.dot(e1), -h * wn.dot(e2), -wn.dot(e1), -wn.dot(e2), -1.0;
      const double res = rho - r;
      JtJ += J * J.transpose();
      Jtr += J * res;
    }
    Eigen::Matrix<double, 5, 1> step = JtJ.ldlt().solve(-Jtr);
    for (int k = 0; k < 30; ++k) {
      const Eigen::Vector3d a2 = (a + step[0] * e1 + step[1] * e2).normalized();
      const Eigen::Vector3d c2 = c + step[2] * e1 + step[3] * e2;
      const double r2 = r + step[4];
      const double next = cost(c2, a2, r2);
      if (next <= current) {
        a = a2;
        c = c2;
        r = r2;
        current = next;
        break;
      }
      step *= 0.5;
    }
    if (step.norm() < 1e-14 * std::max(1.0, r)) break;
  }
  CylinderFit fit;
  fit.axis_direction = a;
  fit.axis_point = c + (m - c).dot(a) * a;
  fit.radius = r;
  residuals(points,
            [&](const Eigen::Vector3d& x) {
              const Eigen::Vector3d u = x - fit.axis_point;
              return (u - u.dot(a) * a).norm() - r;
            },
            fit.rms, fit.max);
  return fit;
}

namespace {

/// Refits each curved shape as a sphere and as a cylinder and keeps the sphere unless the cylinder fits clearly
/// better (RANSAC often covers a sphere with cylinder patches); then merges shapes of one kind whose fitted
/// parameters agree within `tol` (one wall found in several pieces), refitting on the union.
void mergeShapes(std::vector<RansacShape>& shapes, const std::vector<Eigen::Vector3d>& points, double tol) {
  auto gather = [&](const RansacShape& s) {
    std::vector<Eigen::Vector3d> src;
    for (std::size_t i : s.inliers) src.push_back(points[i]);
    return src;
  };
  auto refit = [&](RansacShape& s) {
    const std::vector<Eigen::Vector3d> src = gather(s);
    if (src.size() < 10) return;
    if (s.kind == RansacShape::Kind::Plane) {
      const PlaneFit f = fitPlane(src);
      s.a = f.point;
      s.b = f.normal;
    } else if (s.kind == RansacShape::Kind::Sphere) {
      const SphereFit f = fitSphere(src);
      s.a = f.centre;
      s.radius = f.radius;
    } else {
      const CylinderFit f = fitCylinder(src, s.a, s.b, s.radius);
      s.a = f.axis_point;
      s.b = f.axis_direction;
      s.radius = f.radius;
    }
  };
  for (RansacShape& s : shapes) {
    if (s.kind == RansacShape::Kind::Cylinder && s.inliers.size() >= 10) {
      const std::vector<Eigen::Vector3d> src = gather(s);
      const SphereFit sp = fitSphere(src);
      const CylinderFit cy = fitCylinder(src, s.a, s.b, s.radius);
      if (sp.radius > 0.0 && sp.rms <= 1.5 * cy.rms + 1e-12 * cy.radius) {
        s.kind = RansacShape::Kind::Sphere;
        s.a = sp.centre;
        s.radius = sp.radius;
        continue;
      }
    }
    refit(s);
  }
  auto same = [&](const RansacShape& x, const RansacShape& y) {
    if (x.kind != y.kind) return false;
    switch (x.kind) {
      case RansacShape::Kind::Plane:
        return std::abs(x.b.dot(y.b)) > 0.999 && std::abs((y.a - x.a).dot(x.b)) < tol;
      case RansacShape::Kind::Sphere:
        return (x.a - y.a).norm() < tol && std::abs(x.radius - y.radius) < tol;
      case RansacShape::Kind::Cylinder: {
        const Eigen::Vector3d u = y.a - x.a;
        return std::abs(x.b.dot(y.b)) > 0.999 && (u - u.dot(x.b) * x.b).norm() < tol && std::abs(x.radius - y.radius) < tol;
      }
    }
    return false;
  };
  for (std::size_t i = 0; i < shapes.size(); ++i)
    for (std::size_t j = i + 1; j < shapes.size();) {
      if (same(shapes[i], shapes[j])) {
        shapes[i].inliers.insert(shapes[i].inliers.end(), shapes[j].inliers.begin(), shapes[j].inliers.end());
        shapes.erase(shapes.begin() + static_cast<long>(j));
        refit(shapes[i]);
        j = i + 1;
      } else {
        ++j;
      }
    }
}

/// Whether p lies in the options' region of interest (everywhere without one).
bool inRoi(const ExtractionOptions& options, const Eigen::Vector3d& p) {
  return !options.roi || ((p.array() >= options.roi->first.array()).all() && (p.array() <= options.roi->second.array()).all());
}

/// A sharp edge of the wall that protrudes into the lumen (a corner's ridge), by its vertices.
struct Ridge {
  int a, b;
};

/// The wall's surface as the extraction reads it: per face its normal into the free side and its area;
/// the feature vertices (on sharp edges or open rims), which are no wall samples; the ridges; and the
/// smooth patches, faces joined across the edges that are not sharp.
struct Surface {
  std::vector<Eigen::Vector3d> face_normal;
  std::vector<double> face_area;
  std::vector<int> vertex_face;  ///< one face around each vertex
  std::vector<char> feature_vertex;
  std::vector<Ridge> ridges;
  DisjointSets smooth_patch{0};
};

Surface analyseSurface(const TriangleMesh& mesh, const ExtractionOptions& options, double into_free) {
  const std::size_t nf = mesh.triangles.size(), nv = mesh.vertices.size();
  Surface s;
  s.face_normal.resize(nf);
  s.face_area.resize(nf);
  s.vertex_face.assign(nv, -1);
  for (std::size_t f = 0; f < nf; ++f) {
    for (int v : mesh.triangles[f]) s.vertex_face[static_cast<std::size_t>(v)] = static_cast<int>(f);
    const auto& t = mesh.triangles[f];
    const Eigen::Vector3d c = (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    s.face_area[f] = 0.5 * c.norm();
    s.face_normal[f] = s.face_area[f] > 0.0 ? Eigen::Vector3d(into_free * c.normalized()) : Eigen::Vector3d::Zero();
  }
  // Edges and their faces.
  struct EdgeFaces { int f0 = -1, f1 = -1; };
  std::unordered_map<std::uint64_t, EdgeFaces> edges;
  auto key = [](int a, int b) {
    return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint64_t>(std::max(a, b));
  };
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      EdgeFaces& e = edges[key(mesh.triangles[f][static_cast<std::size_t>(k)], mesh.triangles[f][static_cast<std::size_t>((k + 1) % 3)])];
      (e.f0 < 0 ? e.f0 : e.f1) = static_cast<int>(f);
    }
  const double cos_sharp = std::cos(options.sharp_angle_deg * M_PI / 180.0);
  s.feature_vertex.assign(nv, 0);
  s.smooth_patch = DisjointSets(nf);
  for (const auto& [k, e] : edges) {
    if (e.f1 < 0) continue;
    const auto n0 = s.face_normal[static_cast<std::size_t>(e.f0)], n1 = s.face_normal[static_cast<std::size_t>(e.f1)];
    if (n0.dot(n1) >= cos_sharp) {
      s.smooth_patch.join(e.f0, e.f1);
      continue;
    }
    const int a = static_cast<int>(k >> 32), b = static_cast<int>(k & 0xFFFFFFFFu);
    s.feature_vertex[static_cast<std::size_t>(a)] = s.feature_vertex[static_cast<std::size_t>(b)] = 1;
    // The edge protrudes into the free side when the far corner of face 1 lies on the free side of face 0.
    const auto& t1 = mesh.triangles[static_cast<std::size_t>(e.f1)];
    int far = t1[0];
    for (int v : t1) if (v != a && v != b) far = v;
    const Eigen::Vector3d& pa = mesh.vertices[static_cast<std::size_t>(a)];
    if ((mesh.vertices[static_cast<std::size_t>(far)] - pa).dot(n0) < 0.0 &&
        inRoi(options, 0.5 * (pa + mesh.vertices[static_cast<std::size_t>(b)])))
      s.ridges.push_back({a, b});
  }
  // Rim vertices (open ends) are not wall samples either.
  for (const auto& [k, e] : edges)
    if (e.f1 < 0) s.feature_vertex[static_cast<std::size_t>(k >> 32)] = s.feature_vertex[static_cast<std::size_t>(k & 0xFFFFFFFFu)] = 1;
  return s;
}

/// Points of the wall with their free-side normals and smooth patches.
struct WallSamples {
  std::vector<Eigen::Vector3d> points, normals;
  std::vector<int> point_patch;  ///< the smooth patch of each point (a smooth vertex has all its faces in one)
};

/// The smooth vertices in the region of interest, then area-weighted samples on its faces up to min_points.
WallSamples sampleWall(const TriangleMesh& mesh, Surface& surface, const ExtractionOptions& options) {
  const std::size_t nf = mesh.triangles.size(), nv = mesh.vertices.size();
  WallSamples w;
  std::vector<Eigen::Vector3d> vn(nv, Eigen::Vector3d::Zero());
  for (std::size_t f = 0; f < nf; ++f)
    for (int v : mesh.triangles[f]) vn[static_cast<std::size_t>(v)] += surface.face_area[f] * surface.face_normal[f];
  for (std::size_t v = 0; v < nv; ++v) {
    if (surface.feature_vertex[v] || !inRoi(options, mesh.vertices[v]) || vn[v].norm() == 0.0) continue;
    w.points.push_back(mesh.vertices[v]);
    w.normals.push_back(vn[v].normalized());
    w.point_patch.push_back(surface.vertex_face[v] < 0 ? -1 : surface.smooth_patch.root(surface.vertex_face[v]));
  }
  std::vector<std::size_t> roi_faces;
  double roi_area = 0.0;
  for (std::size_t f = 0; f < nf; ++f) {
    const auto& t = mesh.triangles[f];
    if (surface.face_area[f] > 0.0 && inRoi(options, (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0)) {
      roi_faces.push_back(f);
      roi_area += surface.face_area[f];
    }
  }
  if (roi_faces.empty()) throw MeshError("(extraction)", "the region of interest holds no wall triangle");
  if (w.points.size() >= options.min_points) return w;
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const std::size_t wanted = options.min_points - w.points.size();
  for (std::size_t f : roi_faces) {
    const double expected = static_cast<double>(wanted) * surface.face_area[f] / roi_area;
    std::size_t n = static_cast<std::size_t>(expected);
    if (u01(rng) < expected - static_cast<double>(n)) ++n;
    const auto& t = mesh.triangles[f];
    for (std::size_t k = 0; k < n; ++k) {
      double r1 = u01(rng), r2 = u01(rng);
      if (r1 + r2 > 1.0) { r1 = 1.0 - r1; r2 = 1.0 - r2; }
      w.points.push_back(mesh.vertices[t[0]] + r1 * (mesh.vertices[t[1]] - mesh.vertices[t[0]]) +
                         r2 * (mesh.vertices[t[2]] - mesh.vertices[t[0]]));
      w.normals.push_back(surface.face_normal[f]);
      w.point_patch.push_back(surface.smooth_patch.root(static_cast<int>(f)));
    }
  }
  return w;
}

/// The ids given so far per kind of primitive.
struct PrimitiveCounts {
  int plane = 0, sphere = 0, cylinder = 0;
};

/// The constraint of one RANSAC shape, refined by least squares on its inliers; none for a shape of fewer
/// than 10 inliers or a sphere or cylinder of no (or an absurd) radius.
std::optional<FittedConstraint> primitiveConstraint(const RansacShape& shape, const WallSamples& w, double diag,
                                                    PrimitiveCounts& count) {
  std::vector<Eigen::Vector3d> src;
  Eigen::Vector3d mean_normal = Eigen::Vector3d::Zero();
  for (std::size_t i : shape.inliers) { src.push_back(w.points[i]); mean_normal += w.normals[i]; }
  if (src.size() < 10) return std::nullopt;
  FittedConstraint fc;
  setSourceRegion(fc, src);
  fc.method = "Efficient RANSAC + least squares";
  ConstraintDescription& d = fc.description;
  if (shape.kind == RansacShape::Kind::Plane) {
    const PlaneFit f = fitPlane(src);
    d.kind = "plane";
    d.id = "plane_" + std::to_string(++count.plane);
    d.vectors["point"] = f.point;
    d.vectors["normal"] = f.normal.dot(mean_normal) >= 0.0 ? f.normal : Eigen::Vector3d(-f.normal);
    fc.rms_residual = f.rms;
    fc.max_residual = f.max;
  } else if (shape.kind == RansacShape::Kind::Sphere) {
    const SphereFit f = fitSphere(src);
    if (!(f.radius > 0.0) || f.radius > 10.0 * diag) return std::nullopt;
    double toward = 0.0;  // free-side normals pointing to the centre: the robot is inside the sphere
    for (std::size_t i : shape.inliers) toward += w.normals[i].dot(f.centre - w.points[i]);
    d.kind = "sphere";
    d.id = "sphere_" + std::to_string(++count.sphere);
    d.vectors["centre"] = f.centre;
    d.scalars["radius"] = f.radius;
    d.options["side"] = toward > 0.0 ? "inside" : "outside";
    fc.rms_residual = f.rms;
    fc.max_residual = f.max;
  } else {
    const CylinderFit f = fitCylinder(src, shape.a, shape.b, shape.radius);
    if (!(f.radius > 0.0) || f.radius > 10.0 * diag) return std::nullopt;
    double toward = 0.0;
    for (std::size_t i : shape.inliers) {
      const Eigen::Vector3d u = w.points[i] - f.axis_point;
      toward -= w.normals[i].dot(u - u.dot(f.axis_direction) * f.axis_direction);
    }
    d.kind = "cylinder";
    d.id = "cylinder_" + std::to_string(++count.cylinder);
    d.vectors["axis_point"] = f.axis_point;
    d.vectors["axis_direction"] = f.axis_direction;
    d.scalars["radius"] = f.radius;
    d.options["side"] = toward > 0.0 ? "inside" : "outside";
    fc.rms_residual = f.rms;
    fc.max_residual = f.max;
  }
  return fc;
}

/// Planes, spheres and cylinders by Efficient RANSAC (ransac.cpp), merged and refined.
void addPrimitives(const WallSamples& w, double diag, std::size_t min_support, double into_free,
                   const ExtractionOptions& options, std::vector<FittedConstraint>& out,
                   std::vector<std::vector<std::size_t>>& inliers_of) {
  RansacParameters rp;
  rp.epsilon = options.epsilon * diag;
  rp.cluster_epsilon = options.cluster_epsilon * diag;
  rp.normal_threshold = options.normal_threshold;
  rp.min_points = min_support;
  rp.planes = options.planes;
  rp.spheres = options.spheres;
  rp.cylinders = options.cylinders;
  rp.seed = options.seed;
  // CGAL's sphere test wants normals that point away from the centre: give RANSAC the faces' own orientation
  // (out of the lumen) and keep the free-side normals for the signs below.
  std::vector<Eigen::Vector3d> outward(w.normals.size());
  for (std::size_t i = 0; i < w.normals.size(); ++i) outward[i] = into_free * w.normals[i];
  std::vector<RansacShape> shapes = detectShapes(w.points, outward, rp);
  mergeShapes(shapes, w.points, 2.0 * rp.epsilon);
  PrimitiveCounts count;
  for (const RansacShape& shape : shapes)
    if (std::optional<FittedConstraint> fc = primitiveConstraint(shape, w, diag, count)) {
      out.push_back(std::move(*fc));
      inliers_of.push_back(shape.inliers);
    }
}

/// The point constraint of one connected chain of ridge edges, with the chain's length; none for a chain
/// shorter than three mean edges (isolated sharp edges are noise of the surface).
std::optional<std::pair<double, FittedConstraint>> cornerOfChain(const TriangleMesh& mesh, const std::vector<Ridge>& chain,
                                                                 double mean_edge, const ExtractionOptions& options) {
  double length = 0.0;
  Eigen::Vector3d mid = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> src;
  for (const Ridge& r : chain) {
    const auto& pa = mesh.vertices[static_cast<std::size_t>(r.a)];
    const auto& pb = mesh.vertices[static_cast<std::size_t>(r.b)];
    const double l = (pb - pa).norm();
    length += l;
    mid += 0.5 * l * (pa + pb);
    src.push_back(pa);
    src.push_back(pb);
  }
  if (length < 3.0 * mean_edge) return std::nullopt;
  // The point: the chain point nearest the ROI centre, else nearest the length-weighted centre of the chain.
  const Eigen::Vector3d target = options.roi ? Eigen::Vector3d(0.5 * (options.roi->first + options.roi->second))
                                             : Eigen::Vector3d(mid / length);
  Eigen::Vector3d best = src.front();
  double best_d = std::numeric_limits<double>::infinity();
  for (const Ridge& r : chain) {
    const auto& pa = mesh.vertices[static_cast<std::size_t>(r.a)];
    const auto& pb = mesh.vertices[static_cast<std::size_t>(r.b)];
    const double t = std::clamp((target - pa).dot(pb - pa) / std::max((pb - pa).squaredNorm(), 1e-300), 0.0, 1.0);
    const Eigen::Vector3d q = pa + t * (pb - pa);
    if ((q - target).norm() < best_d) { best_d = (q - target).norm(); best = q; }
  }
  FittedConstraint fc;
  setSourceRegion(fc, src);
  // Residual: how far the ridge vertices are from their best straight line (0 for a straight edge).
  const Eigen::Vector3d c = centroid(src);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : src) cov += (p - c) * (p - c).transpose();
  const Eigen::Vector3d dir = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(2);
  residuals(src, [&](const Eigen::Vector3d& x) { const Eigen::Vector3d u = x - c; return (u - u.dot(dir) * dir).norm(); },
            fc.rms_residual, fc.max_residual);
  fc.method = "sharp ridge into the lumen (dihedral > " + number(options.sharp_angle_deg) + " deg), " +
              std::to_string(chain.size()) + " edges, length " + number(length) + " m";
  fc.description.kind = "point";
  fc.description.vectors["position"] = best;
  return std::make_pair(length, std::move(fc));
}

/// Corners: a point constraint per connected chain of ridge edges (union-find over their vertices), the
/// longest first.
void addCorners(const TriangleMesh& mesh, const std::vector<Ridge>& ridges, const ExtractionOptions& options,
                std::vector<FittedConstraint>& out) {
  std::unordered_map<int, int> parent;
  std::function<int(int)> findRoot = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Ridge& r : ridges) {
    if (!parent.count(r.a)) parent[r.a] = r.a;
    if (!parent.count(r.b)) parent[r.b] = r.b;
    parent[findRoot(r.a)] = findRoot(r.b);
  }
  std::map<int, std::vector<Ridge>> chains;
  for (const Ridge& r : ridges) chains[findRoot(r.a)].push_back(r);
  double mean_edge = 0.0;
  for (const auto& t : mesh.triangles) mean_edge += (mesh.vertices[t[1]] - mesh.vertices[t[0]]).norm();
  mean_edge /= static_cast<double>(mesh.triangles.size());
  std::vector<std::pair<double, FittedConstraint>> corners;
  for (const auto& [root, chain] : chains)
    if (auto corner = cornerOfChain(mesh, chain, mean_edge, options)) corners.push_back(std::move(*corner));
  std::stable_sort(corners.begin(), corners.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
  int n_corner = 0;
  for (auto& c : corners) {
    c.second.description.id = "corner_" + std::to_string(++n_corner);
    out.push_back(std::move(c.second));
  }
}

}  // namespace

std::vector<FittedConstraint> extractConstraints(const RepairedMesh& repaired, const ExtractionOptions& options) {
  const TriangleMesh& mesh = repaired.wall;
  const double into_free = options.side == WallSide::Inside ? -1.0 : 1.0;  // faces point out of the lumen
  Surface surface = analyseSurface(mesh, options, into_free);
  const WallSamples w = sampleWall(mesh, surface, options);
  Eigen::Vector3d lo = w.points.empty() ? Eigen::Vector3d::Zero() : w.points.front(), hi = lo;
  for (const auto& p : w.points) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
  const double diag = (hi - lo).norm();

  std::vector<FittedConstraint> out;
  std::vector<std::vector<std::size_t>> inliers_of;  // the source points of each entry of `out`
  const std::size_t min_support =
      std::max<std::size_t>(30, static_cast<std::size_t>(options.min_support * static_cast<double>(w.points.size())));
  if ((options.planes || options.spheres || options.cylinders) && w.points.size() >= 10 && diag > 0.0)
    addPrimitives(w, diag, min_support, into_free, options, out, inliers_of);
  if (options.quadrics && diag > 0.0)
    addQuadrics(w.points, w.normals, w.point_patch, min_support, options.epsilon * diag, options, out, inliers_of);
  // Unbounded fits that the rest of the wall crosses: some of the lumen lies past them.
  for (FittedConstraint& fc : out) {
    const std::unique_ptr<WallConstraint> wall = makeConstraint(fc.description);
    std::size_t past = 0;
    for (const auto& v : mesh.vertices)
      if (wall->distance(v) < -2.0 * options.epsilon * diag) ++past;
    fc.cut_fraction = static_cast<double>(past) / static_cast<double>(std::max<std::size_t>(1, mesh.vertices.size()));
  }
  // Order: planes, cylinders, spheres, quadrics (RANSAC order is by size within a run; keep it within a kind).
  std::stable_sort(out.begin(), out.end(), [](const FittedConstraint& x, const FittedConstraint& y) {
    auto rank = [](const std::string& k) { return k == "plane" ? 0 : k == "cylinder" ? 1 : k == "sphere" ? 2 : 3; };
    return rank(x.description.kind) < rank(y.description.kind);
  });
  if (options.corners && !surface.ridges.empty()) addCorners(mesh, surface.ridges, options, out);
  return out;
}

std::string environmentYaml(const std::vector<FittedConstraint>& constraints, const std::vector<std::string>& header) {
  std::ostringstream out;
  for (const auto& line : header) out << "# " << line << '\n';
  out << "environment:\n";
  bool any = false;
  for (const FittedConstraint& fc : constraints) any = any || !fc.cutsLumen();
  if (!any) out << "  []\n";
  for (const FittedConstraint& fc : constraints) {
    const ConstraintDescription& d = fc.description;
    out << "  # " << d.id << ": " << fc.method << "; " << fc.support << " source points, residual rms "
        << number(fc.rms_residual) << " m, max " << number(fc.max_residual) << " m; source region "
        << vec(fc.region_min) << " - " << vec(fc.region_max) << " m\n";
    if (fc.cutsLumen())
      out << "  # " << d.id << " is left out: " << number(100.0 * fc.cut_fraction)
          << " % of the wall lies past it (it would cut the lumen off); give it a region to use it\n  #";
    else
      out << "  ";
    out << "- {id: " << d.id << ", type: " << d.kind;
    for (const auto& [k, v] : d.matrices) out << ", " << k << ": " << matrix(v);
    for (const auto& [k, v] : d.vectors) out << ", " << k << ": " << vec(v);
    for (const auto& [k, v] : d.scalars) out << ", " << k << ": " << number(v);
    for (const auto& [k, v] : d.options) out << ", " << k << ": " << v;
    out << "}\n";
  }
  return out.str();
}

}  // namespace contactrod
