// Quadric fitting for curved wall patches that no plane, sphere or cylinder explains (an elliptic vessel section,
// a patch of a bend): Taubin's algebraic fit as the start, then the Sampson (first-order geometric) distance
// minimised with Ceres. The only translation unit of contactrod::meshes that includes Ceres.
#include <ceres/ceres.h>
#include <ceres/sphere_manifold.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "contactrod/geometry/quadric_constraint.hpp"
#include "contactrod/meshes/extraction.hpp"

namespace contactrod {

namespace {

// F(y) = theta . z(y) with the monomials z = [y1^2, y2^2, y3^2, y1 y2, y1 y3, y2 y3, y1, y2, y3, 1]: the ten
// coefficients of a general quadric, in coordinates y centred on the points and scaled to unit rms radius (the
// conditioning of the moment matrices depends on it).
using Coefficients = Eigen::Matrix<double, 10, 1>;

Eigen::Matrix<double, 9, 1> monomials(const Eigen::Vector3d& y) {
  Eigen::Matrix<double, 9, 1> z;
  z << y.x() * y.x(), y.y() * y.y(), y.z() * y.z(), y.x() * y.y(), y.x() * y.z(), y.y() * y.z(), y.x(), y.y(), y.z();
  return z;
}

/// d z / d y (3 x 9): the gradient of each non-constant monomial.
Eigen::Matrix<double, 3, 9> monomialGradients(const Eigen::Vector3d& y) {
  Eigen::Matrix<double, 3, 9> J;
  J << 2 * y.x(), 0, 0, y.y(), y.z(), 0, 1, 0, 0,
       0, 2 * y.y(), 0, y.x(), 0, y.z(), 0, 1, 0,
       0, 0, 2 * y.z(), 0, y.x(), y.y(), 0, 0, 1;
  return J;
}

/// Taubin (1991): minimise sum F(y_i)^2 / sum |grad F(y_i)|^2, the generalised eigenvector of the smallest
/// eigenvalue of M theta = lambda N theta. The constant term drops out by centring the monomials (for the other
/// coefficients it is the mean of -theta . z), which leaves N positive definite for points not on a plane.
std::optional<Coefficients> taubinFit(const std::vector<Eigen::Vector3d>& y) {
  Eigen::Matrix<double, 9, 1> mean = Eigen::Matrix<double, 9, 1>::Zero();
  for (const auto& p : y) mean += monomials(p);
  mean /= static_cast<double>(y.size());
  Eigen::Matrix<double, 9, 9> M = Eigen::Matrix<double, 9, 9>::Zero(), N = M;
  for (const auto& p : y) {
    const Eigen::Matrix<double, 9, 1> z = monomials(p) - mean;
    M += z * z.transpose();
    const Eigen::Matrix<double, 3, 9> J = monomialGradients(p);
    N += J.transpose() * J;
  }
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(M, N);
  // N is singular for points on a plane (or a line): such a patch is no quadric (the planes are RANSAC's),
  // and a RANSAC seed that leaves one to this fit is not an error (`constraints --seed 0` failed on it).
  if (eig.info() != Eigen::Success) return std::nullopt;
  const Eigen::Matrix<double, 9, 1> t = eig.eigenvectors().col(0);
  Coefficients theta;
  theta << t, -t.dot(mean);
  return theta / theta.norm();
}

/// Sampson residual F(y)/|grad F(y)|: the distance from y to the quadric to first order, invariant to the scale
/// of the coefficients (the unit sphere fixes that scale during the refinement).
struct SampsonResidual {
  Eigen::Vector3d y;
  template <class T>
  bool operator()(const T* th, T* residual) const {
    const double x1 = y.x(), x2 = y.y(), x3 = y.z();
    const T F = th[0] * x1 * x1 + th[1] * x2 * x2 + th[2] * x3 * x3 + th[3] * x1 * x2 + th[4] * x1 * x3 +
                th[5] * x2 * x3 + th[6] * x1 + th[7] * x2 + th[8] * x3 + th[9];
    const T g1 = 2.0 * th[0] * x1 + th[3] * x2 + th[4] * x3 + th[6];
    const T g2 = 2.0 * th[1] * x2 + th[3] * x1 + th[5] * x3 + th[7];
    const T g3 = 2.0 * th[2] * x3 + th[4] * x1 + th[5] * x2 + th[8];
    residual[0] = F / sqrt(g1 * g1 + g2 * g2 + g3 * g3 + 1e-300);
    return true;
  }
};

void refineSampson(const std::vector<Eigen::Vector3d>& y, Coefficients& theta) {
  ceres::Problem problem;
  for (const auto& p : y)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SampsonResidual, 1, 10>(new SampsonResidual{p}), nullptr,
                             theta.data());
  problem.SetManifold(theta.data(), new ceres::SphereManifold<10>());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 50;
  options.function_tolerance = 1e-12;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
}

/// Root-mean-square Sampson distance of the points y to theta, in units of y.
double sampsonRms(const std::vector<Eigen::Vector3d>& y, const Coefficients& theta) {
  double sum = 0.0;
  for (const auto& p : y) {
    double r = 0.0;
    SampsonResidual{p}(theta.data(), &r);
    sum += r * r;
  }
  return std::sqrt(sum / static_cast<double>(y.size()));
}

}  // namespace

QuadricFit fitQuadric(const std::vector<Eigen::Vector3d>& points, double refine_below) {
  QuadricFit fit;
  if (points.size() < 10) return fit;
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& p : points) m += p;
  m /= static_cast<double>(points.size());
  double s2 = 0.0;
  for (const auto& p : points) s2 += (p - m).squaredNorm();
  const double s = std::sqrt(s2 / static_cast<double>(points.size()));
  if (!(s > 0.0)) return fit;
  std::vector<Eigen::Vector3d> y;
  y.reserve(points.size());
  for (const auto& p : points) y.push_back((p - m) / s);

  const std::optional<Coefficients> algebraic = taubinFit(y);
  if (!algebraic) return fit;
  Coefficients theta = *algebraic;
  // The geometric refinement improves a fit that is nearly right; a patch the algebraic fit misses by far is no
  // quadric, and refining it would only cost time.
  if (sampsonRms(y, theta) * s < refine_below) refineSampson(y, theta);

  // Back to metres about the origin m: with u = x - m = s y, F = u^T (A'/s^2) u + (b'/s)^T u + c'. Then scale F
  // so that its gradient is 1 on average over the points: near the wall F is then about the signed distance.
  Eigen::Matrix3d A;
  A << theta[0], theta[3] / 2, theta[4] / 2, theta[3] / 2, theta[1], theta[5] / 2, theta[4] / 2, theta[5] / 2, theta[2];
  A /= s * s;
  Eigen::Vector3d b = theta.segment<3>(6) / s;
  double c = theta[9];
  double mean_gradient = 0.0;
  for (const auto& p : points) mean_gradient += (2.0 * A * (p - m) + b).norm();
  mean_gradient /= static_cast<double>(points.size());
  if (!(mean_gradient > 0.0) || !std::isfinite(mean_gradient)) return fit;
  fit.origin = m;
  fit.A = A / mean_gradient;
  fit.b = b / mean_gradient;
  fit.c = c / mean_gradient;
  try {
    const QuadricConstraint surface("fit", fit.origin, fit.A, fit.b, fit.c, 1, QuadricDistance::Exact);
    double sum = 0.0;
    fit.max = 0.0;
    for (const auto& p : points) {
      const double r = std::abs(surface.distance(p));
      sum += r * r;
      fit.max = std::max(fit.max, r);
    }
    fit.rms = std::sqrt(sum / static_cast<double>(points.size()));
    fit.valid = std::isfinite(fit.rms);
  } catch (const std::invalid_argument&) {
    fit.valid = false;  // an empty or degenerate quadric (e.g. collinear or coplanar points)
  }
  return fit;
}

}  // namespace contactrod
