#pragma once
// Unit quaternions, scalar first (w, x, y, z), for double and Jet. Orientation along the rod is always
// advanced by the exact exponential map q <- q ⊗ exp(Omega), so |q| = 1 holds by construction (MODEL.md §3).
#include "contactrod/model/scalar.hpp"

namespace contactrod {

template <typename T>
using QuatT = Eigen::Matrix<T, 4, 1>;  // (w, x, y, z)
using Quat = QuatT<double>;

template <typename T>
EIGEN_ALWAYS_INLINE QuatT<T> quatMultiply(const QuatT<T>& a, const QuatT<T>& b) {
  QuatT<T> r;
  r[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  r[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  r[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  r[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
  return r;
}

/// cos(th/2) and sin(th/2)/th of a rotation by th = |Omega|, from th^2: quatExp's scalar part and the
/// factor of its vector part (the planar step of shooting_pass.hpp uses them alone).
template <typename T>
void halfAngleCosSinc(const T& th2, T& cos_half, T& half_sinc) {
  if (valueOf(th2) < 0.36) {
    const double x2 = valueOf(th2) / 4.0;  // (th/2)^2 < 0.09
    // cos x = sum (-1)^k x^2k/(2k)!, sin x / x = sum (-1)^k x^2k/(2k+1)!, Horner in x^2 to k = K, in
    // doubles with the derivatives d/d(x^2) alongside; the Jet gets them by the chain rule
    // (d(x^2)/d(th^2) = 1/4). K grows with x^2 so that the first omitted term of cos, x^2(K+1)/(2K+2)!,
    // and its derivative stay below 1e-17 (bounds of x^2 computed for K = 3 .. 7; K = 7 holds to 0.2).
    // Most steps turn by less than 0.23 rad (x^2 < 0.013), for which K = 5 suffices.
    static constexpr double kCos[8] = {-1.0 / 87178291200.0, 1.0 / 479001600.0, -1.0 / 3628800.0, 1.0 / 40320.0,
                                       -1.0 / 720.0,         1.0 / 24.0,        -1.0 / 2.0,       1.0};
    static constexpr double kSinc[8] = {-1.0 / 1307674368000.0, 1.0 / 6227020800.0, -1.0 / 39916800.0,
                                        1.0 / 362880.0,         -1.0 / 5040.0,      1.0 / 120.0,
                                        -1.0 / 6.0,             1.0};  // index i: the coefficient of x^2(7 - i)
    const int K = x2 < 3.69e-5 ? 3 : x2 < 1.38e-3 ? 4 : x2 < 1.318e-2 ? 5 : x2 < 6.29e-2 ? 6 : 7;
    double c = kCos[7 - K], sc = kSinc[7 - K], dc = 0.0, dsc = 0.0;
    for (int i = 8 - K; i < 8; ++i) {
      dc = dc * x2 + c;
      dsc = dsc * x2 + sc;
      c = c * x2 + kCos[i];
      sc = sc * x2 + kSinc[i];
    }
    cos_half = chainRule(th2, c, dc / 4.0);
    half_sinc = chainRule(th2, sc / 2.0, dsc / 8.0);
  } else {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T th = sqrt(th2);
    cos_half = cos(th / T(2));
    half_sinc = sin(th / T(2)) / th;
  }
}

/// exp of a rotation vector Omega (rad): (cos(|Omega|/2), sin(|Omega|/2) Omega/|Omega|). Integration steps
/// turn by well under 0.6 rad, where a Taylor series is exact to rounding and needs no square root or
/// trigonometric call (and has no singular derivative at zero).
template <typename T>
QuatT<T> quatExp(const Vec3T<T>& omega) {
  QuatT<T> q;
  T half_sinc;  // sin(th/2)/th
  halfAngleCosSinc(T(omega.squaredNorm()), q[0], half_sinc);
  q.template tail<3>() = half_sinc * omega;
  return q;
}

/// Rotation matrix R(q) of a unit quaternion.
template <typename T>
EIGEN_ALWAYS_INLINE Mat3T<T> quatToRotation(const QuatT<T>& q) {
  const T w = q[0], x = q[1], y = q[2], z = q[3];
  Mat3T<T> R;
  R << T(1) - T(2) * (y * y + z * z), T(2) * (x * y - w * z), T(2) * (x * z + w * y),  //
      T(2) * (x * y + w * z), T(1) - T(2) * (x * x + z * z), T(2) * (y * z - w * x),   //
      T(2) * (x * z - w * y), T(2) * (y * z + w * x), T(1) - T(2) * (x * x + y * y);
  return R;
}

inline Quat quatIdentity() { return Quat(1, 0, 0, 0); }

/// Quaternion of a rotation by `angle` about the unit `axis`.
inline Quat quatFromAxisAngle(const Vec3& axis, double angle) { return quatExp<double>(axis.normalized() * angle); }

}  // namespace contactrod
