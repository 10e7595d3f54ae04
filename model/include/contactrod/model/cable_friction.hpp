#pragma once
// Cable friction at a guide (MODEL.md §5): sliding friction at a point where the cable changes direction.
#include <algorithm>

#include "contactrod/model/material.hpp"
#include "contactrod/model/scalar.hpp"

namespace contactrod {

/// tan(dtheta/2) of the angle between two unit directions, = |a x b| / (1 + a.b); zero-safe for Jets.
template <typename T>
T halfAngleTangent(const Vec3T<T>& a, const Vec3T<T>& b) {
  const Vec3T<T> c = a.cross(b);
  const T c2 = c.squaredNorm();
  if (valueOf(c2) < 1e-300) return T(0);
  using std::sqrt;
  return sqrt(c2) / (T(1) + a.dot(b));
}

/// Distal tension over proximal tension at a sliding guide:
///   loading (cable pulled):     T+/T- = (1 - mu tan(dtheta/2)) / (1 + mu tan(dtheta/2))
///   unloading (cable released): T+/T- = (1 + mu tan(dtheta/2)) / (1 - mu tan(dtheta/2))
/// Both from the normal force N = (T- + T+) sin(dtheta/2) and friction F_f = (T- - T+) cos(dtheta/2) = ±mu N.
/// Returns a value <= 0 when friction would lock the cable (mu tan(dtheta/2) >= 1): no sliding
/// equilibrium exists there.
/// `mu` may be a double or a scalar of the same type as the directions (an uncertain friction coefficient
/// that carries derivatives, MODEL.md §8).
template <typename T, typename Mu>
T guideTensionRatio(const Vec3T<T>& t_in, const Vec3T<T>& t_out, const Mu& mu, Branch branch) {
  if (isExactZero(mu)) return T(1);
  const T a = mu * halfAngleTangent(t_in, t_out);
  if (branch == Branch::Loading) return (T(1) - a) / (T(1) + a);
  if (valueOf(a) >= 1.0) return T(-1);
  return (T(1) + a) / (T(1) - a);
}

/// Normal force the cable presses onto a guide, N = (T- + T+) sin(dtheta/2).
inline double guideNormalForce(double t_minus, double t_plus, const Vec3& d_in, const Vec3& d_out) {
  const double half = 0.5 * std::acos(std::clamp(d_in.dot(d_out), -1.0, 1.0));
  return (t_minus + t_plus) * std::sin(half);
}

}  // namespace contactrod
