#pragma once
// The measurement file's steps from a file already open (result_compare.cpp reads the truth's format first).
#include <vector>

#include "contactrod/scenes/measurement.hpp"
#include "json_file_reader.hpp"

namespace contactrod::detail {

/// The steps of a measurement file (format "contactrod-measurement"); throws ResultReadError naming the
/// file and the field.
std::vector<MeasuredStep> readMeasurementSteps(const JsonFileReader& file);

}  // namespace contactrod::detail
