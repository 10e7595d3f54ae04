#pragma once
// An experiment's measurement (docs/metrics.md, "Comparing with an experiment"): per step, measured
// centreline points (an FBG fibre's, with their arc length; or a camera's or a tracker's, without) and
// measured contact forces (a force gauge's magnitude, and the contact's arc length where it was located).
// `contactrod compare` takes it as the truth of an estimate, `contactrod render --measurement` draws it.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace contactrod {

struct MeasuredPoint {
  std::optional<double> s;   ///< arc length from the base, m; without it the point is matched to the nearest
  Eigen::Vector3d position;  ///< world frame of the scene, m
};

struct MeasuredContact {
  std::string constraint;          ///< the id of the wall (or free load) in the estimate
  double magnitude = 0.0;          ///< N (0: measured without contact)
  std::optional<double> location;  ///< arc length, m
};

struct MeasuredStep {
  std::vector<MeasuredPoint> shape;
  std::vector<MeasuredContact> contacts;
};

/// The "format" of a measurement file.
inline constexpr const char* kMeasurementFormat = "contactrod-measurement";

/// The steps of a measurement file; throws ResultReadError (result_compare.hpp) naming the file and the field.
std::vector<MeasuredStep> readMeasurement(const std::string& path);

/// Whether measured step `index` of `file` fits the result step it is matched with (compare and render
/// both ask): throws ResultReadError naming the file and the field for an arc length or a contact location
/// off a robot of `length` (m), and, given `walls` (the ids of the step's walls and free loads: a converged
/// step's), for a contact of a wall the step does not have.
void checkMeasuredStep(const MeasuredStep& step, std::size_t index, double length,
                       const std::vector<std::string>* walls, const std::string& file);

}  // namespace contactrod
