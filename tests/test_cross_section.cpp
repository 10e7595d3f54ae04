// Cross-section properties against MODEL.md §2 and closed forms.
#include <gtest/gtest.h>

#include <cmath>

#include "contactrod/model/cross_section.hpp"

using namespace contactrod;

TEST(CircularSegment, MatchesTheCheckValueOfModelSection2) {
  // r = 1, c0 = 0.3 gives A = 0.9799, ybar = 0.5906, I_x0 = 0.3752, I_y = 0.2016 (4 digits).
  const CircularSegment seg = circularSegment(1.0, 0.3);
  EXPECT_NEAR(seg.area, 0.9799, 5e-5);
  EXPECT_NEAR(seg.centroid_distance, 0.5906, 5e-5);
  EXPECT_NEAR(seg.I_chord_parallel, 0.3752, 5e-5);
  EXPECT_NEAR(seg.I_chord_normal, 0.2016, 5e-5);
}

TEST(CircularSegment, FullAndHalfDiscLimits) {
  const CircularSegment full = circularSegment(2.0, -2.0);
  EXPECT_NEAR(full.area, M_PI * 4.0, 1e-12);
  EXPECT_NEAR(full.centroid_distance, 0.0, 1e-12);
  EXPECT_NEAR(full.I_chord_parallel, M_PI * 16.0 / 4.0, 1e-12);
  EXPECT_NEAR(full.I_chord_normal, M_PI * 16.0 / 4.0, 1e-12);
  const CircularSegment half = circularSegment(1.0, 0.0);  // half disc: ybar = 4r/(3 pi)
  EXPECT_NEAR(half.area, M_PI / 2.0, 1e-12);
  EXPECT_NEAR(half.centroid_distance, 4.0 / (3.0 * M_PI), 1e-12);
  EXPECT_NEAR(half.I_chord_parallel, M_PI / 8.0, 1e-12);
}

TEST(TubeSection, AnnulusProperties) {
  const SectionProperties t = tubeSection(0.9e-3, 0.7e-3);
  EXPECT_NEAR(t.area, M_PI * (0.81e-6 - 0.49e-6), 1e-18);
  EXPECT_NEAR(t.I_yy, M_PI / 4.0 * (std::pow(0.9e-3, 4) - std::pow(0.7e-3, 4)), 1e-24);
  EXPECT_DOUBLE_EQ(t.J, 2.0 * t.I_xx);
  EXPECT_EQ(t.centroid.norm(), 0.0);
}

TEST(NotchedSection, OuterMinusInnerSegmentAboutTheCentroid) {
  // VSNC section A: OD 1.8 mm, ID 1.4 mm, depth 1.5 mm: the cut reaches the lumen (c0 = 0.6 < 0.7 mm).
  const double ro = 0.9e-3, ri = 0.7e-3, g = 1.5e-3, c0 = g - ro;
  const SectionProperties n = notchedSection(ro, ri, g);
  const CircularSegment o = circularSegment(ro, c0), i = circularSegment(ri, c0);
  EXPECT_NEAR(n.area, o.area - i.area, 1e-20);
  const double ybar = (o.area * o.centroid_distance - i.area * i.centroid_distance) / n.area;
  EXPECT_NEAR(n.centroid.x(), -ybar, 1e-15);
  EXPECT_NEAR(n.I_yy, o.I_chord_parallel - i.I_chord_parallel - n.area * ybar * ybar, 1e-26);
  EXPECT_NEAR(n.x_max, -c0, 1e-15);
  // A shallow cut that misses the lumen keeps the whole lumen: A = A_outer_segment - pi ri^2.
  const SectionProperties shallow = notchedSection(ro, 0.3e-3, 0.4e-3);
  EXPECT_NEAR(shallow.area, circularSegment(ro, 0.4e-3 - ro).area - M_PI * 0.09e-6, 1e-18);
}

TEST(NotchedSection, WidthIntegratesToTheArea) {
  // ∫ w(x) dx = A is an independent check of sectionWidthAt against the closed-form segment area.
  const SectionProperties n = notchedSection(0.9e-3, 0.7e-3, 1.55e-3);
  const int N = 200000;
  double area = 0.0;
  const double a = n.x_min, b = n.x_max;
  for (int k = 0; k < N; ++k) area += sectionWidthAt(n, a + (k + 0.5) * (b - a) / N) * (b - a) / N;
  EXPECT_NEAR(area / n.area, 1.0, 1e-6);
}

TEST(NotchedSection, RejectsImpossibleCuts) {
  EXPECT_THROW(notchedSection(1e-3, 0.5e-3, 2.0e-3), std::invalid_argument);
  EXPECT_THROW(notchedSection(1e-3, 0.5e-3, 0.0), std::invalid_argument);
  EXPECT_THROW(tubeSection(1e-3, 1e-3), std::invalid_argument);
}

TEST(PeakLinearStrain, IsTheLargestStrainOverTheMaterial) {
  // Reference: at each x of the material, a linear field is extreme at the outer boundary y = +-sqrt(ro^2 - x^2);
  // a fine scan of x over [x_min, x_max] (ends included) finds the largest |e| without the hull argument.
  const SectionProperties sections[] = {tubeSection(0.9e-3, 0.7e-3), notchedSection(0.9e-3, 0.7e-3, 0.5e-3),
                                        notchedSection(0.9e-3, 0.7e-3, 1.55e-3), notchedSection(1e-3, 0.0, 1.2e-3)};
  const Eigen::Vector2d gradients[] = {{40.0, 0.0}, {-40.0, 0.0}, {0.0, 25.0}, {30.0, -12.0}, {-7.0, 31.0}, {0.0, 0.0}};
  for (const SectionProperties& sec : sections)
    for (const Eigen::Vector2d& b : gradients)
      for (double axial : {0.0, 0.01, -0.02}) {
        const int N = 400000;
        double ref = 0.0;
        for (int k = 0; k <= N; ++k) {
          const double x = sec.x_min + (sec.x_max - sec.x_min) * k / N;
          const double y = std::sqrt(std::max(0.0, sec.outer_radius * sec.outer_radius - x * x));
          for (double yy : {y, -y}) ref = std::max(ref, std::abs(axial + b.x() * x + b.y() * yy));
        }
        EXPECT_NEAR(peakLinearStrain(sec, axial, b), ref, 1e-9 * std::max(ref, 1e-3))
            << "x_max " << sec.x_max << " gradient " << b.transpose() << " axial " << axial;
      }
}
