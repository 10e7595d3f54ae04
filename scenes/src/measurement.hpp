#pragma once
// An experiment's measurement as the truth of `contactrod compare` (docs/metrics.md, "Comparing with an
// experiment"): per step, measured centreline points (an FBG fibre's, with their arc length; or a camera's
// or a tracker's, without) and measured contact forces (a force gauge's magnitude, and the contact's arc
// length where it was located).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "json_file_reader.hpp"

namespace contactrod::detail {

struct MeasuredPoint {
  std::optional<double> s;  ///< arc length from the base, m; without it the point is matched to the nearest
  Eigen::Vector3d position;  ///< world frame of the scene, m
};

struct MeasuredContact {
  std::string constraint;         ///< the id of the wall (or free load) in the estimate
  double magnitude = 0.0;         ///< N (0: measured without contact)
  std::optional<double> location;  ///< arc length, m
};

struct MeasuredStep {
  std::vector<MeasuredPoint> shape;
  std::vector<MeasuredContact> contacts;
};

constexpr const char* kMeasurementFormat = "contactrod-measurement";

/// The steps of a measurement file (format "contactrod-measurement"); throws ResultReadError naming the
/// file and the field.
std::vector<MeasuredStep> readMeasurementSteps(const JsonFileReader& file);

}  // namespace contactrod::detail
