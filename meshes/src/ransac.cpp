// CGAL Efficient RANSAC (Schnabel et al. 2007) for planes, spheres and cylinders. One of the few CGAL TUs.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Random.h>
#include <CGAL/Shape_detection/Efficient_RANSAC.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <tuple>
#include <utility>

#include "ransac.hpp"

namespace contactrod {

namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
// The third member is the caller's index: preprocess() reorders the input range (its octree sorts the points in
// place), so indices_of_assigned_points() refer to the reordered range.
using PointNormal = std::tuple<K::Point_3, K::Vector_3, std::size_t>;
using PointNormals = std::vector<PointNormal>;
using Traits = CGAL::Shape_detection::Efficient_RANSAC_traits<K, PointNormals, CGAL::Nth_of_tuple_property_map<0, PointNormal>,
                                                              CGAL::Nth_of_tuple_property_map<1, PointNormal>>;
using Ransac = CGAL::Shape_detection::Efficient_RANSAC<Traits>;
using Plane = CGAL::Shape_detection::Plane<Traits>;
using Sphere = CGAL::Shape_detection::Sphere<Traits>;
using Cylinder = CGAL::Shape_detection::Cylinder<Traits>;

Eigen::Vector3d toEigen(const K::Point_3& p) { return {p.x(), p.y(), p.z()}; }
Eigen::Vector3d toEigen(const K::Vector_3& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

std::vector<RansacShape> detectShapes(const std::vector<Eigen::Vector3d>& points,
                                      const std::vector<Eigen::Vector3d>& normals, const RansacParameters& parameters) {
  // Efficient_RANSAC works in a normalised frame here: centred on the points' box, unit diagonal (its octree and
  // sampling behave badly on millimetre-sized input in metres).
  Eigen::Vector3d lo = points.empty() ? Eigen::Vector3d::Zero() : points.front(), hi = lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double unit = std::max((hi - lo).norm(), 1e-300);
  PointNormals input;
  input.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d q = (points[i] - centre) / unit;
    input.emplace_back(K::Point_3(q.x(), q.y(), q.z()), K::Vector_3(normals[i].x(), normals[i].y(), normals[i].z()), i);
  }
  // Efficient_RANSAC draws from CGAL's default generator: reseed it so that a run is reproducible.
  CGAL::get_default_random() = CGAL::Random(parameters.seed);
  Ransac ransac;
  ransac.set_input(input);
  if (parameters.planes) ransac.add_shape_factory<Plane>();
  if (parameters.spheres) ransac.add_shape_factory<Sphere>();
  if (parameters.cylinders) ransac.add_shape_factory<Cylinder>();
  ransac.preprocess();
  Ransac::Parameters p;
  p.probability = 0.01;
  p.min_points = parameters.min_points;
  p.epsilon = parameters.epsilon / unit;
  p.cluster_epsilon = parameters.cluster_epsilon / unit;
  p.normal_threshold = parameters.normal_threshold;
  ransac.detect(p);
  std::vector<RansacShape> out;
  for (const auto& shape : ransac.shapes()) {
    RansacShape s;
    for (std::size_t i : shape->indices_of_assigned_points()) s.inliers.push_back(std::get<2>(input[i]));
    if (const auto* plane = dynamic_cast<const Plane*>(shape.get())) {
      const K::Plane_3 pl = static_cast<K::Plane_3>(*plane);
      s.kind = RansacShape::Kind::Plane;
      s.a = centre + unit * toEigen(pl.point());
      s.b = toEigen(pl.orthogonal_vector()).normalized();
    } else if (const auto* sphere = dynamic_cast<const Sphere*>(shape.get())) {
      s.kind = RansacShape::Kind::Sphere;
      s.a = centre + unit * toEigen(sphere->center());
      s.radius = unit * sphere->radius();
    } else if (const auto* cylinder = dynamic_cast<const Cylinder*>(shape.get())) {
      s.kind = RansacShape::Kind::Cylinder;
      const K::Line_3 axis = cylinder->axis();
      s.a = centre + unit * toEigen(axis.point(0));
      s.b = toEigen(axis.to_vector()).normalized();
      s.radius = unit * cylinder->radius();
    } else {
      continue;
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace contactrod
