#include "contactrod/model/material.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace contactrod {

StressStrainCurve::StressStrainCurve(std::vector<StressStrainPoint> points) : points_(std::move(points)) {
  if (points_.size() < 2) throw std::invalid_argument("a stress-strain table needs at least two points");
  if (points_.front().strain != 0.0 || points_.front().stress != 0.0)
    throw std::invalid_argument("a stress-strain table must start at (0, 0)");
  for (std::size_t i = 1; i < points_.size(); ++i) {
    if (!(points_[i].strain > points_[i - 1].strain))
      throw std::invalid_argument("stress-strain strains must increase strictly");
    if (!(points_[i].stress > points_[i - 1].stress))
      throw std::invalid_argument("stress-strain stresses must increase strictly (a monotone law)");
  }
}

double StressStrainCurve::stress(double strain) const {
  const double e = std::abs(strain);
  std::size_t i = 1;
  while (i + 1 < points_.size() && e > points_[i].strain) ++i;
  const auto& a = points_[i - 1];
  const auto& b = points_[i];
  const double s = a.stress + (e - a.strain) * (b.stress - a.stress) / (b.strain - a.strain);
  return strain < 0.0 ? -s : s;
}

double StressStrainCurve::initialModulus() const { return points_[1].stress / points_[1].strain; }

// M(kappa) = -∫ sigma(-kappa xi) xi w(x) dx with xi = x - x_c. The substitution x = a + (b-a)(1-cos t)/2
// clusters nodes at the ends, where the chord width has a square-root singularity in its slope.
SectionQuadrature::SectionQuadrature(const SectionProperties& sec, int nodes) {
  const double a = sec.x_min, b = sec.x_max, xc = sec.centroid.x();
  const double dt = M_PI / nodes;
  for (int k = 0; k < nodes; ++k) {
    const double t = (k + 0.5) * dt;
    const double x = a + 0.5 * (b - a) * (1.0 - std::cos(t));
    offset.push_back(x - xc);
    weight.push_back(sectionWidthAt(sec, x) * 0.5 * (b - a) * std::sin(t) * dt);
  }
}

double SectionQuadrature::moment(const StressStrainCurve& curve, double kappa) const {
  double sum = 0.0;
  for (std::size_t k = 0; k < offset.size(); ++k) sum -= curve.stress(-kappa * offset[k]) * offset[k] * weight[k];
  return sum;
}

double integrateSectionMoment(const SectionProperties& sec, const StressStrainCurve& curve, double kappa) {
  return SectionQuadrature(sec).moment(curve, kappa);
}

double NotchClosure::moment(double kappa) const {
  const double width = 0.01 * kappa_c;
  const double x = (kappa - kappa_c) / width;
  const double softplus = x > 30.0 ? x : std::log1p(std::exp(x));
  return EI_closed * width * softplus;
}

MomentCurvatureTable::MomentCurvatureTable(const StressStrainCurve& curve, const SectionProperties& sec,
                                           std::optional<NotchClosure> closure, int samples) {
  // Tabulate to the curvature that takes the outermost fibre to twice the table's last strain (and past
  // the closure), denser near zero curvature where the law bends most sharply (kappa ~ sinh-spaced),
  // plus a fine grid across the closure.
  const double reach = std::max(sec.x_max - sec.centroid.x(), sec.centroid.x() - sec.x_min);
  double kmax = 2.0 * curve.maxStrain() / reach;
  if (closure) kmax = std::max(kmax, 2.0 * closure->kappa_c);
  for (int i = 0; i < samples; ++i) {
    const double x = -1.0 + 2.0 * i / (samples - 1);
    kappas_.push_back(kmax * std::sinh(3.0 * x) / std::sinh(3.0));
  }
  if (closure)
    for (int i = -100; i <= 100; ++i) kappas_.push_back(closure->kappa_c * (1.0 + 0.002 * i));
  std::sort(kappas_.begin(), kappas_.end());
  kappas_.erase(std::unique(kappas_.begin(), kappas_.end(),
                            [&](double a, double b) { return std::abs(a - b) < 1e-9 * kmax; }),
                kappas_.end());
  const SectionQuadrature quadrature(sec);
  for (double k : kappas_) moments_.push_back(quadrature.moment(curve, k) + (closure ? closure->moment(k) : 0.0));
  samples = static_cast<int>(kappas_.size());
  for (int i = 1; i < samples; ++i)
    if (!(moments_[i] > moments_[i - 1])) throw std::logic_error("moment-curvature table is not monotone");
  // Fritsch-Carlson slopes of kappa(M): harmonic mean of the neighbouring secants, one-sided at the ends.
  std::vector<double> secant(samples - 1);
  for (int i = 0; i + 1 < samples; ++i) secant[i] = (kappas_[i + 1] - kappas_[i]) / (moments_[i + 1] - moments_[i]);
  slopes_.resize(samples);
  slopes_.front() = secant.front();
  slopes_.back() = secant.back();
  for (int i = 1; i + 1 < samples; ++i) {
    const double hl = moments_[i] - moments_[i - 1], hr = moments_[i + 1] - moments_[i];
    const double wl = 2 * hr + hl, wr = hr + 2 * hl;  // weights of the three-point formula
    slopes_[i] = (wl + wr) / (wl / secant[i - 1] + wr / secant[i]);
  }
  constexpr std::size_t kBuckets = 2048;
  bucket_scale_ = static_cast<double>(kBuckets) / (moments_.back() - moments_.front());
  bucket_start_.resize(kBuckets);
  std::size_t node = 0;
  for (std::size_t b = 0; b < kBuckets; ++b) {
    const double start = moments_.front() + static_cast<double>(b) / bucket_scale_;
    while (node + 2 < moments_.size() && moments_[node + 1] <= start) ++node;
    bucket_start_[b] = node;
  }
}

double MomentCurvatureTable::moment(double kappa) const {
  std::size_t i = 0;
  while (i + 2 < kappas_.size() && kappa > kappas_[i + 1]) ++i;
  const double slope = (moments_[i + 1] - moments_[i]) / (kappas_[i + 1] - kappas_[i]);
  return moments_[i] + (kappa - kappas_[i]) * slope;
}

}  // namespace contactrod
