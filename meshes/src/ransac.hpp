#pragma once
// Private: CGAL Efficient RANSAC behind a CGAL-free interface (ransac.cpp is the only TU that includes it).
#include <Eigen/Core>
#include <vector>

namespace contactrod {

struct RansacShape {
  enum class Kind { Plane, Sphere, Cylinder } kind = Kind::Plane;
  std::vector<std::size_t> inliers;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  ///< plane: a point; sphere: centre; cylinder: an axis point
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  ///< plane: normal; cylinder: axis direction
  double radius = 0.0;
};

struct RansacParameters {
  double epsilon = 0.0, cluster_epsilon = 0.0, normal_threshold = 0.9;  // absolute lengths
  std::size_t min_points = 50;
  bool planes = true, spheres = true, cylinders = true;
  unsigned seed = 1;
};

std::vector<RansacShape> detectShapes(const std::vector<Eigen::Vector3d>& points,
                                      const std::vector<Eigen::Vector3d>& normals, const RansacParameters& parameters);

}  // namespace contactrod
