#pragma once
// A robot discretised into portions of constant cross-section, with its cable routes (MODEL.md §2, §5).
#include <string>
#include <vector>

#include "contactrod/model/constitutive.hpp"
#include "contactrod/model/cross_section.hpp"
#include "contactrod/model/robot_description.hpp"

namespace contactrod {

/// A stretch of the rod with one constant cross-section. A notch is one calculation element of three
/// portions: I (uncut, c/2), II (cut, h), III (uncut, c/2) (MODEL.md §2). Portion III of one notch and
/// portion I of the next share their section, so they are kept as one uncut link of length c (the
/// guides sit at the cut edges either way); `notch` of a link is the notch before it.
struct Portion {
  enum class Kind { Plain, NotchUncut, NotchCut, Generic };
  Kind kind = Kind::Plain;
  int section = 0;     ///< index of the section in the description
  int notch = -1;      ///< notch number within its section, -1 outside notches
  double s0 = 0.0;     ///< reference arc length of its proximal end, m
  double length = 0.0; ///< m
  SectionProperties geometry;
  SectionLaw law;
};

const char* toString(Portion::Kind kind);

/// A cable's route along the robot: discrete guides (where it touches the tube and may change direction)
/// and continuously routed spans. Guide 0 is the entry at the base (s = 0). Each continuous span starts and
/// ends at a guide.
struct CableRoute {
  CableDescription description;
  Vec3 offset = Vec3::Zero();     ///< body-frame offset (x, y, 0) of the cable path
  double anchor_s = 0.0;
  std::vector<double> guides;     ///< guide arc lengths, ascending, guides[0] = 0, all < anchor_s
  std::vector<bool> opens_continuous;  ///< per guide: the cable is routed continuously after it
};

class Robot {
 public:
  /// Discretise a description. Throws std::invalid_argument with a message naming the section or cable.
  static Robot build(const RobotDescription& description);

  const RobotDescription& description() const { return description_; }
  const std::vector<Portion>& portions() const { return portions_; }
  const std::vector<CableRoute>& cables() const { return cables_; }
  double length() const { return length_; }
  /// Harmonic mean of EI_yy over the length, L / ∫ ds/EI: the stiffness that scales residuals (N m^2).
  double referenceBendingStiffness() const { return reference_EI_; }
  /// Index of the portion that contains s (the distal one at a boundary, the last at the tip).
  int portionAt(double s) const;
  double outerRadiusAt(double s) const { return portions_[portionAt(s)].geometry.outer_radius; }

 private:
  RobotDescription description_;
  std::vector<Portion> portions_;
  std::vector<CableRoute> cables_;
  double length_ = 0.0;
  double reference_EI_ = 0.0;
};

}  // namespace contactrod
