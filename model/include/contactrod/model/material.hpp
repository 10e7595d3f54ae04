#pragma once
// Constitutive laws of the tube material (MODEL.md §4).
#include <optional>
#include <vector>

#include "contactrod/model/cross_section.hpp"
#include "contactrod/model/robot_description.hpp"
#include "contactrod/model/scalar.hpp"

namespace contactrod {

/// Which branch of a hysteretic law is active in a step: the cable tension rises (loading) or falls.
enum class Branch { Loading, Unloading };

/// Piecewise-linear, odd-symmetric stress-strain curve sigma(eps). Past the last point it continues with
/// the last slope.
class StressStrainCurve {
 public:
  explicit StressStrainCurve(std::vector<StressStrainPoint> points);
  double stress(double strain) const;
  double initialModulus() const;
  double maxStrain() const { return points_.back().strain; }

 private:
  std::vector<StressStrainPoint> points_;
};

/// Bending law of one portion about the body y axis (bending toward the cable, +x), at the centroid:
/// M(kappa) = -∫_A sigma(-kappa (x - x_c)) (x - x_c) dA  (MODEL.md §4; strain eps = kappa (y - ybar)
/// measured from the centroid). Tabulated once per portion type and inverted, because the shooting
/// integrator needs the curvature from the moment. The inverse kappa(M) is a monotone cubic Hermite
/// interpolant (Fritsch-Carlson), so that its derivative is continuous and Newton's method converges
/// quadratically across the stress plateau; beyond the table it continues with the end slope.
/// Closure of a notch (docs/model.md): bending toward the cut shuts the gap at the outer edge of the cut
/// when the portion's curvature reaches kappa_c = 1/(r_o - x_c) (its faces rotate about the neutral axis).
/// The faces in contact then carry compression like the uncut tube: the closed notch adds the tube's
/// bending stiffness EI_closed beyond kappa_c, switched on smoothly over 1 % of kappa_c (softplus) so that
/// the law stays differentiable.
struct NotchClosure {
  double kappa_c = 0.0;
  double EI_closed = 0.0;
  double moment(double kappa) const;
};

class MomentCurvatureTable {
 public:
  MomentCurvatureTable() = default;
  MomentCurvatureTable(const StressStrainCurve& curve, const SectionProperties& section,
                       std::optional<NotchClosure> closure = std::nullopt, int samples = 401);

  double moment(double kappa) const;  ///< forward law, N m

  /// Inverse law kappa(M), written for double and Jet.
  template <typename T>
  T curvature(const T& moment) const {
    const double mv = valueOf(moment);
    const std::size_t n = moments_.size();
    if (mv <= moments_.front()) return T(kappas_.front()) + (moment - T(moments_.front())) * slopes_.front();
    if (mv >= moments_.back()) return T(kappas_.back()) + (moment - T(moments_.back())) * slopes_.back();
    // A uniform bucket grid over M gives a node at or below mv; a short walk finds the interval.
    const std::size_t b = std::min(bucket_start_.size() - 2, static_cast<std::size_t>((mv - moments_.front()) * bucket_scale_));
    std::size_t lo = bucket_start_[b], hi = std::min(n - 1, bucket_start_[b + 1] + 1);
    while (hi - lo > 1) {  // moments_[lo] <= mv < moments_[hi]
      const std::size_t mid = (lo + hi) / 2;
      (moments_[mid] <= mv ? lo : hi) = mid;
    }
    // The cubic Hermite spline and its slope in doubles; a Jet gets the slope by the chain rule.
    const double h = moments_[hi] - moments_[lo];
    const double t = (mv - moments_[lo]) / h;
    const double t2 = t * t, t3 = t2 * t;
    const double kappa = (2.0 * t3 - 3.0 * t2 + 1.0) * kappas_[lo] + (t3 - 2.0 * t2 + t) * (h * slopes_[lo]) +
                         (3.0 * t2 - 2.0 * t3) * kappas_[hi] + (t3 - t2) * (h * slopes_[hi]);
    const double dkappa_dt = (6.0 * t2 - 6.0 * t) * kappas_[lo] + (3.0 * t2 - 4.0 * t + 1.0) * (h * slopes_[lo]) +
                             (6.0 * t - 6.0 * t2) * kappas_[hi] + (3.0 * t2 - 2.0 * t) * (h * slopes_[hi]);
    return chainRule(moment, kappa, dkappa_dt / h);
  }

 private:
  std::vector<double> kappas_;
  std::vector<double> moments_;
  std::vector<double> slopes_;  ///< d kappa / d M at the nodes
  std::vector<std::size_t> bucket_start_;  ///< per uniform M bucket: the last node at or below its start
  double bucket_scale_ = 0.0;             ///< buckets per unit moment
};

/// Quadrature of the section for M(kappa): fibre offsets xi = x - x_c and weights w(x) dx.
struct SectionQuadrature {
  std::vector<double> offset, weight;
  explicit SectionQuadrature(const SectionProperties& section, int nodes = 2000);
  double moment(const StressStrainCurve& curve, double kappa) const;
};

/// M(kappa) of a section by the same quadrature as the table (for tests).
double integrateSectionMoment(const SectionProperties& section, const StressStrainCurve& curve, double kappa);

}  // namespace contactrod
