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
    reject(kKind, "free_side", "must be +1 or -1 (got " + formatValue(free_side) + ")");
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
                 " is " + formatValue(extreme) + ")");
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
             "must be finite and > 0 (got " + formatValue(semi[k]) + ")");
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

namespace {

/// Safeguarded Newton iteration on f(x) with f(pos) > 0 > f(neg); `evaluate` returns f, f' and the size of the
/// terms of f (for a round-off stopping test).
template <class Evaluate>
double safeguardedNewton(double x, double pos, double neg, double step_scale, const Evaluate& evaluate) {
  for (int iteration = 0; iteration < 200; ++iteration) {
    double f = 0.0, df = 0.0, f_scale = 0.0;
    evaluate(x, f, df, f_scale);
    if (std::abs(f) <= 2.0 * kEps * f_scale) break;
    (f > 0.0 ? pos : neg) = x;
    const double lo = std::min(pos, neg), hi = std::max(pos, neg);
    if (std::isfinite(lo) && std::isfinite(hi) && hi - lo <= 4.0 * kEps * std::max(std::abs(lo), std::abs(hi))) {
      break;
    }
    double next = df != 0.0 ? x - f / df : std::numeric_limits<double>::quiet_NaN();
    if (!(next > lo && next < hi)) {
      if (std::isfinite(lo) && std::isfinite(hi)) {
        next = 0.5 * (lo + hi);
      } else if (std::isfinite(lo)) {
        next = x + std::max(std::abs(x), step_scale);
      } else {
        next = x - std::max(std::abs(x), step_scale);
      }
    }
    const bool converged = std::abs(next - x) <= 2.0 * kEps * std::abs(x);
    x = next;
    if (converged) break;
  }
  return x;
}

/// The nearest point on F(z) = sum mu_i z_i^2 + beta_i z_i + c = 0 to q, in principal coordinates z (F0 = F(q),
/// not zero). The stationary points of |z - q|^2 on F = 0 satisfy z_i(lambda) = (q_i - lambda beta_i)/delta_i,
/// delta_i = 1 + 2 lambda mu_i, with phi(lambda) = F(z(lambda)) = 0, phi'(lambda) = -sum g_i^2/delta_i
/// (g = grad F(z)). The global nearest point has I + 2 lambda A >= 0 (all delta_i >= 0), where phi is strictly
/// decreasing: the root is unique and lies between lambda = 0 and the pole of the largest (F(q) < 0) or most
/// negative (F(q) > 0) eigenvalue mu_k, the pivot.
struct PrincipalFoot {
  const Eigen::Vector3d& mu;
  const Eigen::Vector3d& beta;
  double c;
  const Eigen::Vector3d& q;
  double F0;

  /// The pivot eigenvalue's index, or -1 when there is no pole on the search side. Round-off eigenvalues (the
  /// axis of a cylinder) have their poles far beyond any relevant multiplier and are not candidates.
  int pivot() const {
    const double a_max = mu.cwiseAbs().maxCoeff();
    int k = 0;
    if (F0 < 0.0) {
      mu.maxCoeff(&k);
      return mu[k] > 1e-10 * a_max ? k : -1;
    }
    mu.minCoeff(&k);
    return mu[k] < -1e-10 * a_max ? k : -1;
  }

  /// No pole on the search side: every delta_i >= 1, iterate on lambda itself.
  Eigen::Vector3d withoutPole() const {
    const double a_max = mu.cwiseAbs().maxCoeff();
    const auto evaluate = [&](double lambda, double& f, double& df, double& f_scale) {
      f = c;
      f_scale = std::abs(c);
      df = 0.0;
      for (int i = 0; i < 3; ++i) {
        const double delta = 1.0 + 2.0 * lambda * mu[i];
        const double z = (q[i] - lambda * beta[i]) / delta;
        const double g = 2.0 * mu[i] * z + beta[i];
        f += (mu[i] * z + beta[i]) * z;
        f_scale += std::abs(mu[i] * z * z) + std::abs(beta[i] * z);
        df -= g * g / delta;
      }
    };
    const double scale = a_max > 0.0 ? 1.0 / a_max : 1.0;
    const double lambda = F0 > 0.0 ? safeguardedNewton(0.0, 0.0, kInf, scale, evaluate)
                                   : safeguardedNewton(0.0, -kInf, 0.0, scale, evaluate);
    Eigen::Vector3d z;
    for (int i = 0; i < 3; ++i) z[i] = (q[i] - lambda * beta[i]) / (1.0 + 2.0 * lambda * mu[i]);
    return z;
  }

  /// With a pole (mu_k = mu[k]), the unknown is t = delta_k in (0, 1] (t = 1 is lambda = 0, t = 0 the pole), which
  /// keeps the small denominators near the pole at full relative precision, and the function is G(t) = t^2 phi:
  /// smooth at t = 0 (G(0) = mu_k |q_K - centre_K|^2 over the pivot eigenspace K, centre = -beta/(2 mu_k)) and
  /// nearly quadratic in t, so that Newton from t = 1 converges in a few steps (for a sphere G is a concave
  /// quadratic in t and Newton from t = 1 converges monotonically).
  Eigen::Vector3d nearPole(int k) const {
    const double mk = mu[k];
    Pole pole(*this, mk);
    const auto evaluate = [&](double t, double& G, double& dG, double& G_scale) { scaledPhi(pole, mk, t, G, dG, G_scale); };
    const auto evaluateReduced = [&](double t, double& f, double& df, double& f_scale) {
      reducedPhi(pole, mk, t, f, df, f_scale);
    };
    // q on the pivot-eigenspace line/plane through the centre (ray = 0, e.g. p on the axis of a cylinder or on a
    // principal axis of an ellipse): the pivot components stay at the centre for every t, and phi itself is
    // smooth. If phi(0+) still has the sign of F(p) there is no root before the pole: the hard case, where the
    // multiplier is the pole itself (t = 0) and the nearest point is not unique. Otherwise iterate on phi.
    const bool on_centre_line = pole.ray.squaredNorm() <= pole.ray_noise;
    bool hard = false;
    double t = 0.0;
    if (on_centre_line) {
      double f0 = 0.0, df0 = 0.0, s0 = 0.0;
      evaluateReduced(0.0, f0, df0, s0);
      hard = std::abs(f0) <= 4.0 * kEps * s0 || (f0 > 0.0) == (F0 > 0.0);
      if (!hard)
        t = F0 > 0.0 ? safeguardedNewton(1.0, 1.0, 0.0, 1.0, evaluateReduced)
                     : safeguardedNewton(1.0, 0.0, 1.0, 1.0, evaluateReduced);
    } else {
      t = F0 > 0.0 ? safeguardedNewton(1.0, 1.0, 0.0, 1.0, evaluate) : safeguardedNewton(1.0, 0.0, 1.0, 1.0, evaluate);
    }
    const double lambda = lambdaOf(mk, t);
    Eigen::Vector3d z;
    for (int i = 0; i < 3; ++i) {
      const double delta = pole.group[i] ? t : 1.0 + (t - 1.0) * (mu[i] / mk);
      z[i] = pole.group[i] && (on_centre_line || !(t > 0.0)) ? pole.centre[i] : (q[i] - lambda * beta[i]) / delta;
    }
    rebuildOnPivotSphere(pole, mk, t, lambda, hard, on_centre_line, z);
    return z;
  }

  /// The multiplier of t = delta_k = 1 + 2 lambda mu_k.
  static double lambdaOf(double mk, double t) { return (t - 1.0) / (2.0 * mk); }

  struct Pole;
  /// G(t) = t^2 phi(lambda(t)) and dG/dt, with the size of its terms (nearPole).
  void scaledPhi(const Pole& pole, double mk, double t, double& G, double& dG, double& G_scale) const {
    const double lambda = lambdaOf(mk, t);
    const double dlambda = 1.0 / (2.0 * mk);
    G = c * t * t;
    dG = 2.0 * c * t;
    G_scale = std::abs(G);
    for (int i = 0; i < 3; ++i) {
      const double num = q[i] - lambda * beta[i], dnum = -beta[i] * dlambda;
      if (pole.group[i]) {  // t^2 (mu z^2 + beta z) with z = num/t
        G += mk * num * num + beta[i] * num * t;
        dG += 2.0 * mk * num * dnum + beta[i] * (dnum * t + num);
        G_scale += std::abs(mk * num * num) + std::abs(beta[i] * num * t);
      } else {
        const double r = mu[i] / mk, delta = 1.0 + (t - 1.0) * r;
        const double z = num / delta, dz = (dnum * delta - num * r) / (delta * delta);
        const double term = (mu[i] * z + beta[i]) * z;
        G += t * t * term;
        dG += 2.0 * t * term + t * t * (2.0 * mu[i] * z + beta[i]) * dz;
        G_scale += t * t * (std::abs(mu[i] * z * z) + std::abs(beta[i] * z));
      }
    }
  }

  /// phi(lambda(t)) and d phi/dt with the pivot components at the centre (q on the centre line; nearPole).
  void reducedPhi(const Pole& pole, double mk, double t, double& f, double& df, double& f_scale) const {
    const double lambda = lambdaOf(mk, t);
    const double dlambda = 1.0 / (2.0 * mk);
    f = c;
    df = 0.0;
    f_scale = std::abs(c);
    for (int i = 0; i < 3; ++i) {
      if (pole.group[i]) {  // z = centre, independent of t
        f += (mk * pole.centre[i] + beta[i]) * pole.centre[i];
        f_scale += std::abs(mk * pole.centre[i] * pole.centre[i]) + std::abs(beta[i] * pole.centre[i]);
      } else {
        const double num = q[i] - lambda * beta[i], dnum = -beta[i] * dlambda;
        const double r = mu[i] / mk, delta = 1.0 + (t - 1.0) * r;
        const double z = num / delta, dz = (dnum * delta - num * r) / (delta * delta);
        f += (mu[i] * z + beta[i]) * z;
        df += (2.0 * mu[i] * z + beta[i]) * dz;
        f_scale += std::abs(mu[i] * z * z) + std::abs(beta[i] * z);
      }
    }
  }

  /// The pivot eigenspace K (eigenvalues equal to mu_k, denominators exactly t), its centre and q's ray from it.
  struct Pole {
    bool group[3];
    double ray_noise = 0.0;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero(), ray = Eigen::Vector3d::Zero();
    Pole(const PrincipalFoot& f, double mk) {
      for (int i = 0; i < 3; ++i) {
        group[i] = std::abs(f.mu[i] - mk) <= 1e-10 * std::abs(mk);
        if (group[i]) {
          centre[i] = -f.beta[i] / (2.0 * mk);
          ray[i] = f.q[i] - centre[i];
          ray_noise += std::pow(4.0 * kEps * (std::abs(f.q[i]) + std::abs(centre[i])), 2);
        }
      }
    }
  };

  /// Near the pole the pivot components can also be rebuilt without dividing by t: they lie on the circle
  /// (sphere) of K centred at `centre`, on the ray towards q, with the radius fixed by F = 0. Use whichever
  /// estimate is more precise (always the rebuilt one in the hard case).
  void rebuildOnPivotSphere(Pole& pole, double mk, double t, double lambda, bool hard, bool on_centre_line,
                            Eigen::Vector3d& z) const {
    double rest = c, rest_abs = std::abs(c), centre_term = 0.0, numerator = 0.0;
    int first = -1;
    for (int i = 0; i < 3; ++i) {
      if (pole.group[i]) {
        if (first < 0) first = i;
        centre_term += beta[i] * beta[i] / (4.0 * mk);
        numerator += std::pow(std::abs(q[i]) + std::abs(lambda * beta[i]), 2);
      } else {
        rest += (mu[i] * z[i] + beta[i]) * z[i];
        rest_abs += std::abs(mu[i] * z[i] * z[i]) + std::abs(beta[i] * z[i]);
      }
    }
    const double radius = std::sqrt(std::max(0.0, (centre_term - rest) / mk));
    const double noise = (std::abs(centre_term) + rest_abs) / std::abs(mk);
    const double error_rebuilt = kEps * noise / std::max(radius, std::sqrt(kEps * noise));
    const double error_formula = t > 0.0 ? kEps * std::sqrt(numerator) / t : kInf;
    if (!(hard || (!on_centre_line && error_rebuilt < error_formula))) return;
    Eigen::Vector3d& ray = pole.ray;
    const double ray_norm = ray.norm();
    if (ray_norm > 0.0 && !hard) {
      ray /= ray_norm;
    } else {
      ray = Eigen::Vector3d::Zero();
      ray[first] = 1.0;  // p on the medial set: any of the nearest points will do
    }
    for (int i = 0; i < 3; ++i) {
      if (pole.group[i]) z[i] = pole.centre[i] + radius * ray[i];
    }
  }
};

}  // namespace

Eigen::Vector3d QuadricConstraint::footPoint(const Eigen::Vector3d& p) const {
  // Principal coordinates z = Q^T (x - origin): F = sum mu_i z_i^2 + beta_i z_i + c (PrincipalFoot).
  const Eigen::Vector3d q = Q_.transpose() * (p - origin_);
  double F0 = c_;
  for (int i = 0; i < 3; ++i) F0 += (mu_[i] * q[i] + beta_[i]) * q[i];
  if (F0 == 0.0) return p;
  const PrincipalFoot foot{mu_, beta_, c_, q, F0};
  const int pivot = foot.pivot();
  return origin_ + Q_ * (pivot < 0 ? foot.withoutPole() : foot.nearPole(pivot));
}

double QuadricConstraint::distance(const Eigen::Vector3d& p) const {
  if (mode_ == QuadricDistance::Exact) return query(p).distance;
  const Eigen::Vector3d y = p - origin_;
  const Eigen::Vector3d Ay = A_ * y;
  const double F = y.dot(Ay) + b_.dot(y) + c_;
  const double G = (2.0 * Ay + b_).norm();
  if (G > 0.0) return free_side_ * F / G;
  return F == 0.0 ? 0.0 : free_side_ * (F > 0.0 ? kInf : -kInf);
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
