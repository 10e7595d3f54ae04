#pragma once
// Helpers that let the physics be written once for double and for ceres::Jet (automatic derivatives).
#include <ceres/jet.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace contactrod {

template <typename T>
using Vec3T = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat3T = Eigen::Matrix<T, 3, 3>;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// The value part of a scalar (double or Jet), for branching decisions that must not be differentiated.
inline double valueOf(double x) { return x; }
template <typename T, int N>
double valueOf(const ceres::Jet<T, N>& x) {
  return x.a;
}

}  // namespace contactrod
