#pragma once
// Plain description of a robot as a user writes it in a scene file (MODEL.md §2, §4, §5).
// SI units throughout. Nothing here is discretised yet: see Robot (robot.hpp) for that.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace contactrod {

/// One point of a piecewise-linear stress-strain table (strain [-], stress [Pa]).
struct StressStrainPoint {
  double strain = 0.0;
  double stress = 0.0;
};

/// Material law (MODEL.md §4). `linear`: sigma = E eps. `superelastic`: piecewise-linear loading and
/// unloading tables, odd-symmetric in strain; the initial slope of the loading table is the elastic modulus.
struct MaterialDescription {
  enum class Kind { Linear, Superelastic };
  Kind kind = Kind::Linear;
  double youngs_modulus = 0.0;  ///< Pa (linear); derived from the loading table for superelastic
  double poisson_ratio = 0.33;
  std::vector<StressStrainPoint> loading;    ///< superelastic only, starts at (0, 0)
  std::vector<StressStrainPoint> unloading;  ///< superelastic only, starts at (0, 0)
};

/// A section of the robot chain, base to tip (MODEL.md §2).
struct SectionDescription {
  enum class Kind { Tube, Notched, Generic };
  std::string name;
  Kind kind = Kind::Tube;
  double length = 0.0;  ///< m; for notched sections it is offset + count*(height+spacing) unless given larger
  // tube and notched
  double outer_diameter = 0.0;  ///< m
  double inner_diameter = 0.0;  ///< m, 0 = solid rod
  // notched (unidirectional asymmetric notches, cut from the body +x side)
  int notch_count = 0;
  double notch_depth = 0.0;    ///< g, cut depth from the outer surface, m
  double notch_height = 0.0;   ///< h, axial height of the cut, m
  double notch_spacing = 0.0;  ///< c, uncut length between notches, m
  double notch_offset = 0.0;   ///< uncut length before the first notch element, m
  // generic: stiffnesses given directly (N m^2 and N). Infinity = rigid in that strain.
  double EI_x = 0.0, EI_y = 0.0, GJ = 0.0, EA = 0.0, GA = 0.0;
  double generic_outer_radius = 0.0;  ///< m, for contact and rendering only
  /// Rest curvature u* in the body frame (rad/m), constant over the section.
  Eigen::Vector3d rest_curvature = Eigen::Vector3d::Zero();
  /// Material of this section; when empty the robot's material applies.
  std::optional<MaterialDescription> material;
  /// Inextensible and unshearable (v = e_z): EA = GA = infinity for tube and notched sections.
  bool inextensible = false;
};

/// How a cable touches the tube (MODEL.md §5).
enum class CableRouting {
  NotchEdges,    ///< guides at both edges of every notch; plain sections use guide_spacing if given, else continuous
  GuideSpacing,  ///< a guide every guide_spacing in every section (notched sections included)
  Continuous     ///< continuously routed everywhere (Rucker-Webster tendon)
};

struct CableDescription {
  std::string name;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();  ///< body-frame (x, y) of the cable path, m
  std::optional<double> anchor_s;                     ///< arc length of the anchor; empty = tip
  double friction = 0.0;                              ///< Coulomb coefficient mu at guides
  CableRouting routing = CableRouting::NotchEdges;
  double guide_spacing = 0.0;                         ///< m, 0 = not given
};

struct RobotDescription {
  std::string name;
  MaterialDescription material;
  std::vector<SectionDescription> sections;
  std::vector<CableDescription> cables;
};

}  // namespace contactrod
