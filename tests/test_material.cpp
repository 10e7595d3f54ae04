// Material laws (MODEL.md §4): the tabulated moment-curvature law against closed forms.
#include <gtest/gtest.h>

#include <cmath>

#include "contactrod/model/material.hpp"

using namespace contactrod;

namespace {
StressStrainCurve linearCurve(double E) { return StressStrainCurve({{0.0, 0.0}, {0.1, 0.1 * E}}); }
}  // namespace

TEST(MomentCurvature, LinearTableGivesEIkappaOnTubesAndNotches) {
  const double E = 40e9;
  for (const SectionProperties& sec :
       {tubeSection(0.9e-3, 0.7e-3), tubeSection(1e-3, 0.0), notchedSection(0.9e-3, 0.7e-3, 1.5e-3),
        notchedSection(0.9e-3, 0.7e-3, 1.6e-3), notchedSection(0.9e-3, 0.2e-3, 0.5e-3)}) {
    const MomentCurvatureTable table(linearCurve(E), sec);
    for (double kappa : {-300.0, -10.0, 1.0, 50.0, 400.0}) {
      EXPECT_NEAR(table.moment(kappa) / (E * sec.I_yy * kappa), 1.0, 2e-5) << kappa;
      EXPECT_NEAR(table.curvature(E * sec.I_yy * kappa) / kappa, 1.0, 2e-5) << kappa;
    }
  }
}

TEST(MomentCurvature, ElasticPerfectlyPlasticRodReachesThePlasticMoment) {
  // Solid circle r with a (nearly) flat plateau sigma_y: M -> M_p = (4/3) sigma_y r^3 as kappa grows.
  const double r = 1e-3, sy = 500e6, E = 50e9;
  const StressStrainCurve curve({{0.0, 0.0}, {sy / E, sy}, {1.0, sy * (1.0 + 1e-9)}});
  const SectionProperties sec = tubeSection(r, 0.0);
  // At kappa = 100 eps_y / r the elastic core is 1 % of the radius: M/M_p = 1 - O(1e-4).
  const double kappa = 100.0 * (sy / E) / r;
  const double Mp = 4.0 / 3.0 * sy * r * r * r;
  EXPECT_NEAR(integrateSectionMoment(sec, curve, kappa) / Mp, 1.0, 2e-4);
}

TEST(MomentCurvature, SuperelasticLoadingAboveUnloading) {
  const StressStrainCurve load({{0, 0}, {0.0125, 500e6}, {0.06, 580e6}, {0.09, 900e6}});
  const StressStrainCurve unload({{0, 0}, {0.005, 200e6}, {0.055, 250e6}, {0.09, 900e6}});
  const SectionProperties sec = notchedSection(0.9e-3, 0.7e-3, 1.5e-3);
  const MomentCurvatureTable ml(load, sec), mu(unload, sec);
  for (double kappa : {100.0, 300.0, 400.0}) EXPECT_GT(ml.moment(kappa), mu.moment(kappa));
  // In the elastic range both start with the same modulus 40 GPa.
  EXPECT_NEAR(ml.moment(1.0) / (40e9 * sec.I_yy), 1.0, 1e-4);
}

TEST(MomentCurvature, JetDerivativeOfTheInverseLawMatchesFiniteDifferences) {
  // curvature(M) evaluates its spline in doubles and gives a Jet the slope by the chain rule (scalar.hpp,
  // chainRule): against central differences of the double law, at curvatures across the superelastic table.
  const StressStrainCurve load({{0, 0}, {0.0125, 500e6}, {0.06, 580e6}, {0.09, 900e6}});
  const SectionProperties sec = notchedSection(0.9e-3, 0.7e-3, 1.5e-3);
  const MomentCurvatureTable table(load, sec);
  using J = ceres::Jet<double, 2>;
  for (double kappa : {-350.0, -20.0, 3.0, 120.0, 260.0, 410.0}) {
    const double m = table.moment(kappa), dm = 1e-6 * std::abs(m);
    const J k = table.curvature(J(m, 0));
    const double fd = (table.curvature(m + dm) - table.curvature(m - dm)) / (2.0 * dm);
    EXPECT_DOUBLE_EQ(k.a, table.curvature(m)) << kappa;
    EXPECT_NEAR(k.v[0] / fd, 1.0, 1e-8) << kappa;  // measured <= 9e-11: the rounding of the differences
    EXPECT_EQ(k.v[1], 0.0);
  }
}

TEST(StressStrain, OddSymmetricAndValidated) {
  const StressStrainCurve c({{0, 0}, {0.01, 1e8}, {0.05, 2e8}});
  EXPECT_DOUBLE_EQ(c.stress(-0.03), -c.stress(0.03));
  EXPECT_NEAR(c.stress(0.03), 1.5e8, 1e-3);
  EXPECT_THROW(StressStrainCurve({{0.01, 0}, {0.02, 1}}), std::invalid_argument);
  EXPECT_THROW(StressStrainCurve({{0, 0}, {0.02, 1}, {0.01, 2}}), std::invalid_argument);
}
