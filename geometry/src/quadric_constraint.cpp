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
  // |z - q|^2 on F = 0 are z_i(lambda) = (q_i - lambda beta_i)/(1 + 2 lambda mu_i) with phi(lambda) = F(z(lambda)) = 0,
  // and phi'(lambda) = -sum g_i^2/(1 + 2 lambda mu_i), g = grad F(z). The global nearest point has
  // I + 2 lambda A >= 0, i.e. lambda in [L, U]; there phi is strictly decreasing, so the root is unique and
  // is bracketed by 0 and L (F(p) < 0) or 0 and U (F(p) > 0).
  const Eigen::Vector3d q = Q_.transpose() * (p - origin_);
  double F0 = c_;
  for (int i = 0; i < 3; ++i) F0 += (mu_[i] * q[i] + beta_[i]) * q[i];
  if (F0 == 0.0) return p;

  double L = -kInf, U = kInf;
  for (int i = 0; i < 3; ++i) {
    if (mu_[i] > 0.0) L = std::max(L, -0.5 / mu_[i]);
    if (mu_[i] < 0.0) U = std::min(U, -0.5 / mu_[i]);
  }
  double lo = F0 > 0.0 ? 0.0 : L;
  double hi = F0 > 0.0 ? U : 0.0;
  const double a_max = mu_.cwiseAbs().maxCoeff();
  const double lambda_scale = a_max > 0.0 ? 1.0 / a_max : 1.0;

  double lambda = 0.0;
  for (int iteration = 0; iteration < 300; ++iteration) {
    double phi = c_, dphi = 0.0;
    bool admissible = true;
    for (int i = 0; i < 3; ++i) {
      const double delta = 1.0 + 2.0 * lambda * mu_[i];
      if (!(delta > 0.0)) {
        admissible = false;
        break;
      }
      const double z = (q[i] - lambda * beta_[i]) / delta;
      const double g = 2.0 * mu_[i] * z + beta_[i];
      phi += (mu_[i] * z + beta_[i]) * z;
      dphi -= g * g / delta;
    }
    if (admissible) {
      if (phi == 0.0) break;
      (phi > 0.0 ? lo : hi) = lambda;
    } else {
      // At or past a pole by round-off: phi -> +inf towards L, -inf towards U.
      (lambda < 0.0 ? lo : hi) = lambda;
    }
    if (std::isfinite(lo) && std::isfinite(hi) && hi - lo <= 4.0 * kEps * std::max(std::abs(lo), std::abs(hi))) break;
    double next = admissible && dphi < 0.0 ? lambda - phi / dphi : std::numeric_limits<double>::quiet_NaN();
    if (!(next > lo && next < hi)) {
      if (std::isfinite(lo) && std::isfinite(hi)) {
        next = 0.5 * (lo + hi);
      } else if (std::isfinite(lo)) {
        next = lo + std::max(std::abs(lo), lambda_scale);
      } else {
        next = hi - std::max(std::abs(hi), lambda_scale);
      }
    }
    if (std::abs(next - lambda) <= 2.0 * kEps * std::abs(lambda)) {
      lambda = next;
      break;
    }
    lambda = next;
  }

  // Assemble z(lambda). Components whose denominator 1 + 2 lambda mu_k is (nearly) zero, i.e. p on or near the
  // medial set of the surface, are rebuilt without dividing: they lie on the circle/sphere of the principal
  // subspace of mu_k centred at -beta/(2 mu_k), on the ray towards q, with the radius fixed by F = 0.
  Eigen::Vector3d delta;
  for (int i = 0; i < 3; ++i) delta[i] = 1.0 + 2.0 * lambda * mu_[i];
  int k = 0;
  delta.minCoeff(&k);
  Eigen::Vector3d z;
  if (delta[k] <= 1e-3 && mu_[k] != 0.0) {
    const double mk = mu_[k];
    bool in_group[3];
    double rest = c_, centre_term = 0.0;
    Eigen::Vector3d ray = Eigen::Vector3d::Zero();
    int first = -1;
    for (int i = 0; i < 3; ++i) {
      in_group[i] = std::abs(mu_[i] - mk) <= 1e-10 * std::abs(mk);
      if (in_group[i]) {
        if (first < 0) first = i;
        z[i] = -beta_[i] / (2.0 * mu_[i]);  // centre of the group's circle
        ray[i] = q[i] - z[i];
        centre_term += beta_[i] * beta_[i] / (4.0 * mk);
      } else {
        z[i] = (q[i] - lambda * beta_[i]) / delta[i];
        rest += (mu_[i] * z[i] + beta_[i]) * z[i];
      }
    }
    const double ray_norm = ray.norm();
    if (ray_norm > 0.0) {
      ray /= ray_norm;
    } else {
      ray[first] = 1.0;  // p exactly on the medial set: any nearest point will do
    }
    const double radius = std::sqrt(std::max(0.0, (centre_term - rest) / mk));
    for (int i = 0; i < 3; ++i) {
      if (in_group[i]) z[i] += radius * ray[i];
    }
  } else {
    for (int i = 0; i < 3; ++i) z[i] = (q[i] - lambda * beta_[i]) / delta[i];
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
