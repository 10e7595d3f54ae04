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

/// Zero with no derivative: a term it multiplies can be skipped without changing value or derivatives.
inline bool isExactZero(double x) { return x == 0.0; }
template <typename T, int N>
bool isExactZero(const ceres::Jet<T, N>& x) {
  return x.a == 0.0 && x.v.isZero();
}

/// Whether x carries a non-zero derivative (never for a double).
inline bool hasDerivative(double /*x*/) { return false; }
template <typename T, int N>
bool hasDerivative(const ceres::Jet<T, N>& x) {
  return !x.v.isZero();
}

/// f(x) for a scalar function f whose value and derivative at the value of x are already computed in
/// doubles: for a Jet, the chain rule f'(x) dx in one operation instead of one Jet operation per arithmetic
/// step of f (a series or a spline evaluated in Jets carries every derivative slot through each step).
inline double chainRule(double /*x*/, double f, double /*df*/) { return f; }
template <typename T, int N>
ceres::Jet<T, N> chainRule(const ceres::Jet<T, N>& x, double f, double df) {
  ceres::Jet<T, N> r;
  r.a = f;
  r.v = df * x.v;
  return r;
}

/// Hand-written 3-vector and 3x3 products for the hot loops of the shooting pass. With Jet scalars,
/// Eigen's cross products and matrix-vector products are out-of-line calls that build temporaries; these
/// inline forms do the same operations (Eigen's order of summation, so results are bit-identical). They are
/// forced inline (with quatMultiply and quatToRotation): GCC kept them as calls for Jet scalars. Inlined, a
/// free-space vsnc solve takes 6 % fewer instructions (callgrind, 1.22 M -> 1.15 M); its time is within noise.
template <typename T>
EIGEN_ALWAYS_INLINE Vec3T<T> cross3(const Vec3T<T>& a, const Vec3T<T>& b) {
  return Vec3T<T>(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}
/// R x
template <typename T>
EIGEN_ALWAYS_INLINE Vec3T<T> mulMat(const Mat3T<T>& R, const Vec3T<T>& x) {
  return Vec3T<T>(R(0, 0) * x[0] + R(0, 1) * x[1] + R(0, 2) * x[2], R(1, 0) * x[0] + R(1, 1) * x[1] + R(1, 2) * x[2],
                  R(2, 0) * x[0] + R(2, 1) * x[1] + R(2, 2) * x[2]);
}
/// R^T x
template <typename T>
EIGEN_ALWAYS_INLINE Vec3T<T> mulMatT(const Mat3T<T>& R, const Vec3T<T>& x) {
  return Vec3T<T>(R(0, 0) * x[0] + R(1, 0) * x[1] + R(2, 0) * x[2], R(0, 1) * x[0] + R(1, 1) * x[1] + R(2, 1) * x[2],
                  R(0, 2) * x[0] + R(1, 2) * x[1] + R(2, 2) * x[2]);
}

}  // namespace contactrod
