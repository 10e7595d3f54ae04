#pragma once
// Cross-section properties of plain and notched tubes (MODEL.md §2; York et al. 2015, Swaney et al. 2017).
#include <Eigen/Core>

namespace contactrod {

/// Properties of a circular segment of radius r beyond a chord at signed distance c0 from the centre
/// (the part x <= -c0 when the chord is normal to x). MODEL.md §2:
///   alpha = arccos(c0/r), A = r^2 (alpha - sin cos), ybar = (2r/3) sin^3 / (alpha - sin cos),
///   I_x0 = r^4/4 (alpha - sin cos + 2 sin^3 cos)   (about the centre, axis parallel to the chord),
///   I_y  = r^4/12 (3 alpha - 3 sin cos - 2 sin^3 cos) (axis normal to the chord, through the centre).
struct CircularSegment {
  double area = 0.0;
  double centroid_distance = 0.0;  ///< ybar, distance of the centroid from the circle centre
  double I_chord_parallel = 0.0;   ///< I_x0
  double I_chord_normal = 0.0;     ///< I_y
};
CircularSegment circularSegment(double radius, double chord_distance);

/// Constant cross-section of one portion of the robot, in the body frame (z along the tube axis).
/// The reference line of the rod is the tube axis; the centroid may sit off it (cut portions).
struct SectionProperties {
  double area = 0.0;                                 ///< m^2
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  ///< centroid (x, y) relative to the tube axis, m
  double I_xx = 0.0;  ///< second moment about the body x axis through the centroid (bending in y-z), m^4
  double I_yy = 0.0;  ///< second moment about the body y axis through the centroid (bending toward +x), m^4
  double J = 0.0;     ///< torsion constant, m^4
  double outer_radius = 0.0;  ///< m, the envelope used for contact
  /// Extent of the material along body x relative to the tube axis: [x_min, x_max] (for strains).
  double x_min = 0.0, x_max = 0.0;
  double y_extent = 0.0;  ///< max |y| of the material, m
  double inner_radius = 0.0;
  /// Cut plane x = -chord (material kept for x <= -chord); +infinity when uncut.
  double cut_chord = 0.0;
  bool cut = false;
};

/// Plain tube (inner_radius 0 = solid rod).
SectionProperties tubeSection(double outer_radius, double inner_radius);

/// Tube with a notch cut from the +x side to depth g from the outer surface: the remaining material is
/// the annulus part x <= -(g - r_o). Outer segment minus inner segment (MODEL.md §2); the torsion constant
/// is taken as the polar moment about the centroid (an upper bound for this open section; it only matters
/// out of the bending plane).
SectionProperties notchedSection(double outer_radius, double inner_radius, double cut_depth);

/// Width of the material of `section` at body coordinate x (chord length along y), m. Used by the
/// moment-curvature integral of superelastic portions.
double sectionWidthAt(const SectionProperties& section, double x);

/// Largest |e| of a linear axial strain field e(x, y) = axial + gradient . (x, y) over the material of
/// `section` (coordinates relative to the tube axis). A linear field takes its extremes on the convex
/// hull of the material: the outer circle where it is kept (x <= x_max) and the two ends of the cut chord.
double peakLinearStrain(const SectionProperties& section, double axial, const Eigen::Vector2d& gradient);

}  // namespace contactrod
