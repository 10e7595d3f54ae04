#include "contactrod/geometry/quadric_constraint.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace contactrod {

namespace {
constexpr const char* kKind = "quadric";
constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

QuadricConstraint::QuadricConstraint(std::string id, const Eigen::Matrix3d& A, const Eigen::Vector3d& b, double c,
                                     int free_side, QuadricDistance mode, std::optional<ArcLengthRegion> region)
    : QuadricConstraint(std::move(id), Eigen::Vector3d::Zero(), A, b, c, free_side, mode, region) {}

QuadricConstraint::QuadricConstraint(std::string id, const Eigen::Vector3d& origin, const Eigen::Matrix3d& A,
                                     const Eigen::Vector3d& b, double c, int free_side, QuadricDistance mode,
                                     std::optional<ArcLengthRegion> region)
    : WallConstraint(std::move(id), region, kKind), origin_(origin), mode_(mode) {
  validate(A, b, c, free_side);
}

void QuadricConstraint::validate(const Eigen::Matrix3d& A_given, const Eigen::Vector3d& b_given, double c_given,
                                 int free_side) {
  requireFinite(kKind, "origin", origin_);
  if (!A_given.allFinite()) reject(kKind, "A", "must be finite (NaN or infinite entry)");
  requireFinite(kKind, "b", b_given);
  requireFinite(kKind, "c", c_given);
  if (free_side != 1 && free_side != -1) {
    reject(kKind, "free_side", "must be +1 or -1 (got " + std::to_string(free_side) + ")");
  }
  A_ = 0.5 * (A_given + A_given.transpose());
  b_ = b_given;
  c_ = c_given;
  free_side_ = free_side;

  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A_);
  Q_ = eig.eigenvectors();
  mu_ = eig.eigenvalues();
  beta_ = Q_.transpose() * b_;

  const double a_max = mu_.cwiseAbs().maxCoeff();
  const double b_norm = b_.norm();
  if (a_max == 0.0 && b_norm == 0.0) reject(kKind, "A", "and 'b' are both zero: F is constant, there is no surface");

  // Classify: if F is bounded on one side (A semi-definite and b without a component along the null space of A),
  // its extreme value c - sum beta_i^2/(4 mu_i) decides whether the zero set is empty or degenerate.
  const double mu_tol = 1e-12 * a_max;
  bool has_positive = false, has_negative = false, unbounded_linear = false;
  double extreme = c_, scale = std::abs(c_);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(mu_[i]) <= mu_tol) {
      if (std::abs(beta_[i]) > 1e-12 * b_norm) unbounded_linear = true;
      continue;
    }
    (mu_[i] > 0.0 ? has_positive : has_negative) = true;
    extreme -= beta_[i] * beta_[i] / (4.0 * mu_[i]);
    scale += beta_[i] * beta_[i] / (4.0 * std::abs(mu_[i]));
  }
  if (!(has_positive && has_negative) && !unbounded_linear) {
    const double sign = has_positive ? 1.0 : -1.0;  // minimum (A >= 0) or maximum (A <= 0) of F
    if (std::abs(extreme) <= 1e-12 * scale) {
      reject(kKind, "c",
             "gives a degenerate surface: F = 0 only where grad F = 0 (a single point, line or double plane)");
    }
    if (sign * extreme > 0.0) {
      reject(kKind, "c",
             std::string("gives an empty surface: F never vanishes (its ") + (has_positive ? "minimum" : "maximum") +
                 " is " + std::to_string(extreme) + ")");
    }
  }
}

QuadricConstraint QuadricConstraint::ellipticCylinder(std::string id, const Eigen::Vector3d& axis_point,
                                                      const Eigen::Vector3d& axis_direction, double semi_axis_1,
                                                      double semi_axis_2,
                                                      const Eigen::Vector3d& first_semi_axis_direction,
                                                      QuadricDistance mode, std::optional<ArcLengthRegion> region) {
  if (!axis_point.allFinite()) reject(id, kKind, "axis_point", "must be finite (NaN or infinite component)");
  if (!axis_direction.allFinite() || !(axis_direction.norm() > 0.0)) {
    reject(id, kKind, "axis_direction", "must be a finite non-zero direction");
  }
  const double semi[2] = {semi_axis_1, semi_axis_2};
  for (int k = 0; k < 2; ++k) {
    if (!std::isfinite(semi[k]) || !(semi[k] > 0.0)) {
      reject(id, kKind, k == 0 ? "semi_axis_1" : "semi_axis_2",
             "must be finite and > 0 (got " + std::to_string(semi[k]) + ")");
    }
  }
  if (!first_semi_axis_direction.allFinite()) {
    reject(id, kKind, "first_semi_axis_direction", "must be finite (NaN or infinite component)");
  }
  const Eigen::Vector3d e = axis_direction.normalized();
  const Eigen::Vector3d u_raw = first_semi_axis_direction - first_semi_axis_direction.dot(e) * e;
  if (!(u_raw.norm() > 1e-9 * first_semi_axis_direction.norm())) {
    reject(id, kKind, "first_semi_axis_direction", "must be non-zero and not parallel to axis_direction");
  }
  const Eigen::Vector3d u = u_raw.normalized();
  const Eigen::Vector3d v = e.cross(u);
  const Eigen::Matrix3d A =
      u * u.transpose() / (semi_axis_1 * semi_axis_1) + v * v.transpose() / (semi_axis_2 * semi_axis_2);
  return QuadricConstraint(std::move(id), axis_point, A, Eigen::Vector3d::Zero(), -1.0, -1, mode, region);
}

double QuadricConstraint::implicitValue(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d y = x - origin_;
  return y.dot(A_ * y) + b_.dot(y) + c_;
}

Eigen::Vector3d QuadricConstraint::implicitGradient(const Eigen::Vector3d& x) const {
  return 2.0 * A_ * (x - origin_) + b_;
}

Eigen::Vector3d QuadricConstraint::footPoint(const Eigen::Vector3d& p) const {
  // Principal coordinates z = Q^T (x - origin): F = sum mu_i z_i^2 + beta_i z_i + c. The stationary points of
  // |z - q|^2 on F = 0 satisfy z_i(lambda) = (q_i - lambda beta_i)/delta_i, delta_i = 1 + 2 lambda mu_i, with
  // phi(lambda) = F(z(lambda)) = 0 and phi'(lambda) = -sum g_i^2/delta_i (g = grad F(z)). The global nearest
  // point has I + 2 lambda A >= 0 (all delta_i >= 0), where phi is strictly decreasing: its root is unique and lies
  // between lambda = 0 and the pole of the largest (F(p) < 0) or most negative (F(p) > 0) eigenvalue mu_k.
  // When that pole exists the unknown is t = delta_k in (0, 1) instead of lambda, so that the small denominators
  // near the pole keep their full relative precision.
  const Eigen::Vector3d q = Q_.transpose() * (p - origin_);
  double F0 = c_;
  for (int i = 0; i < 3; ++i) F0 += (mu_[i] * q[i] + beta_[i]) * q[i];
  if (F0 == 0.0) return p;

  // Eigenvalues at round-off level (the axis of a cylinder) have their poles far beyond any relevant multiplier
  // and must not become the pivot.
  const double a_max = mu_.cwiseAbs().maxCoeff();
  int pivot = -1;
  {
    int k = 0;
    if (F0 < 0.0) {
      mu_.maxCoeff(&k);
      if (mu_[k] > 1e-10 * a_max) pivot = k;
    } else {
      mu_.minCoeff(&k);
      if (mu_[k] < -1e-10 * a_max) pivot = k;
    }
  }
  const double mk = pivot >= 0 ? mu_[pivot] : 0.0;
  bool group[3];  // eigenvalues equal to the pivot: their denominators are exactly t
  for (int i = 0; i < 3; ++i) group[i] = pivot >= 0 && std::abs(mu_[i] - mk) <= 1e-12 * std::abs(mk);

  const auto lambdaOf = [&](double x) { return pivot >= 0 ? (x - 1.0) / (2.0 * mk) : x; };
  const auto denominators = [&](double x) {
    Eigen::Vector3d d;
    for (int i = 0; i < 3; ++i) {
      d[i] = pivot < 0 ? 1.0 + 2.0 * x * mu_[i] : (group[i] ? x : 1.0 + (x - 1.0) * (mu_[i] / mk));
    }
    return d;
  };
  const auto evaluate = [&](double x, double& f, double& df) {
    const double lambda = lambdaOf(x);
    const Eigen::Vector3d d = denominators(x);
    f = c_;
    double dlambda = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double z = (q[i] - lambda * beta_[i]) / d[i];
      const double g = 2.0 * mu_[i] * z + beta_[i];
      f += (mu_[i] * z + beta_[i]) * z;
      dlambda -= g * g / d[i];
    }
    df = pivot >= 0 ? dlambda / (2.0 * mk) : dlambda;
  };

  // Safeguarded Newton: f(pos) > 0 > f(neg). In t, the pole is t = 0 and lambda = 0 is t = 1.
  double x, pos, neg;
  if (pivot >= 0) {
    x = 1.0;
    pos = F0 > 0.0 ? 1.0 : 0.0;
    neg = F0 > 0.0 ? 0.0 : 1.0;
  } else {
    x = 0.0;
    pos = F0 > 0.0 ? 0.0 : -kInf;
    neg = F0 > 0.0 ? kInf : 0.0;
  }
  const double lambda_scale = a_max > 0.0 ? 1.0 / a_max : 1.0;
  int iteration = 0;
  for (; iteration < 300; ++iteration) {
    double f = 0.0, df = 0.0;
    evaluate(x, f, df);
    if (f == 0.0) break;
    (f > 0.0 ? pos : neg) = x;
    const double lo = std::min(pos, neg), hi = std::max(pos, neg);
    if (std::isfinite(lo) && std::isfinite(hi) && hi - lo <= 4.0 * kEps * std::max(std::abs(lo), std::abs(hi))) break;
    if (pivot >= 0 && hi <= 1e-14) break;  // (near-)hard case: resolved below without dividing by t
    double next = df != 0.0 ? x - f / df : std::numeric_limits<double>::quiet_NaN();
    if (!(next > lo && next < hi)) {
      if (std::isfinite(lo) && std::isfinite(hi)) {
        next = 0.5 * (lo + hi);
      } else if (std::isfinite(lo)) {
        next = x + std::max(std::abs(x), lambda_scale);
      } else {
        next = x - std::max(std::abs(x), lambda_scale);
      }
    }
    if (std::abs(next - x) <= 2.0 * kEps * std::abs(x)) {
      x = next;
      break;
    }
    x = next;
  }
#ifdef CONTACTROD_FOOT_DEBUG
  extern int g_foot_iterations; g_foot_iterations += iteration;
#endif

  const auto zAt = [&](double xx) {
    const double lambda = lambdaOf(xx);
    const Eigen::Vector3d d = denominators(xx);
    Eigen::Vector3d zz;
    for (int i = 0; i < 3; ++i) zz[i] = (q[i] - lambda * beta_[i]) / d[i];
    return zz;
  };
  Eigen::Vector3d z = zAt(x);
  if (pivot < 0) return origin_ + Q_ * z;

  // Near the pole (p on or near the medial set, e.g. the axis of a cylinder) the pivot components are better
  // rebuilt without dividing by t: they lie on the circle (sphere) of the pivot eigenspace centred at
  // -beta/(2 mu_k), on the ray towards q, with the radius fixed by F = 0.
  // Hard case: phi has no root before the pole (the iteration stopped at t ~ 0 with F(z) still far from 0); the
  // multiplier is then the pole itself, t = 0.
  double f_end = c_, f_scale = std::abs(c_);
  for (int i = 0; i < 3; ++i) {
    f_end += (mu_[i] * z[i] + beta_[i]) * z[i];
    f_scale += std::abs(mu_[i] * z[i] * z[i]) + std::abs(beta_[i] * z[i]);
  }
  const bool no_root = !(std::abs(f_end) <= 1e3 * kEps * f_scale);
  if (no_root) {
    x = 0.0;
    for (int i = 0; i < 3; ++i) {
      if (!group[i]) z[i] = zAt(0.0)[i];
    }
  }
  const double lambda = lambdaOf(x);
  double rest = c_, rest_abs = std::abs(c_), centre_term = 0.0, numerator = 0.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), ray = Eigen::Vector3d::Zero();
  int first = -1;
  for (int i = 0; i < 3; ++i) {
    if (group[i]) {
      if (first < 0) first = i;
      centre[i] = -beta_[i] / (2.0 * mu_[i]);
      ray[i] = q[i] - centre[i];
      centre_term += beta_[i] * beta_[i] / (4.0 * mk);
      numerator += std::pow(std::abs(q[i]) + std::abs(lambda * beta_[i]), 2);
    } else {
      rest += (mu_[i] * z[i] + beta_[i]) * z[i];
      rest_abs += std::abs(mu_[i] * z[i] * z[i]) + std::abs(beta_[i] * z[i]);
    }
  }
  // Use whichever estimate of the pivot components is more precise (or the rebuilt one in the hard case).
  const double radius = std::sqrt(std::max(0.0, (centre_term - rest) / mk));
  const double noise = (std::abs(centre_term) + rest_abs) / std::abs(mk);
  const double error_construct = kEps * noise / std::max(radius, std::sqrt(kEps * noise));
  const double error_formula = x > 0.0 ? kEps * std::sqrt(numerator) / x : kInf;
  if (no_root || error_construct < error_formula) {
    const double ray_norm = ray.norm();
    if (ray_norm > 0.0) {
      ray /= ray_norm;
    } else {
      ray[first] = 1.0;  // p exactly on the medial set: any of the nearest points will do
    }
    for (int i = 0; i < 3; ++i) {
      if (group[i]) z[i] = centre[i] + radius * ray[i];
    }
  }
  return origin_ + Q_ * z;
}

SurfaceQuery QuadricConstraint::query(const Eigen::Vector3d& p) const {
  SurfaceQuery out;
  out.closest = footPoint(p);
  const double s = free_side_;
  if (mode_ == QuadricDistance::Exact) {
    const Eigen::Vector3d g = implicitGradient(out.closest);
    const double G = g.norm();
    if (G > 0.0) {
      out.normal = s * g / G;
    } else {  // the nearest point is a singular point of the surface (the apex of a cone)
      const Eigen::Vector3d r = p - out.closest;
      const double rn = r.norm();
      const double side = s * (implicitValue(p) >= 0.0 ? 1.0 : -1.0);
      out.normal = rn > 0.0 ? Eigen::Vector3d(side * r / rn) : Eigen::Vector3d::UnitX();
    }
    out.distance = out.normal.dot(p - out.closest);
    return out;
  }
  // First order: d = s F/|g|, g = grad F = 2 A y + b, grad |g| = 2 A g/|g|,
  // grad d = s (g/|g| - F grad|g| / |g|^2) = s (g/|g| - 2 F A g/|g|^3).
  const Eigen::Vector3d y = p - origin_;
  const Eigen::Vector3d Ay = A_ * y;
  const double F = y.dot(Ay) + b_.dot(y) + c_;
  const Eigen::Vector3d g = 2.0 * Ay + b_;
  const double G = g.norm();
  if (G > 0.0) {
    out.distance = s * F / G;
    out.normal = s * (g / G - (2.0 * F / (G * G * G)) * (A_ * g));
  } else {  // critical point of F: on the surface (singular point) or where the estimate is unbounded
    out.distance = F == 0.0 ? 0.0 : s * (F > 0.0 ? kInf : -kInf);
    out.normal = Eigen::Vector3d::Zero();
  }
  return out;
}

}  // namespace contactrod
