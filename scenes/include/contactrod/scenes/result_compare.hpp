#pragma once
// The paper's accuracy metrics (MODEL.md §8) between an estimate and a ground truth, both result files
// (docs/result-format.md): shape error |p_est(s) - p_true(s)| at matched arc lengths (mean and max), force
// magnitude error ||F_est| - |F_true|| and location error |s_est - s_true| per contact, per step and overall;
// and, where the estimate reports its own sigma, the force error in units of it. The truth may also be an
// experiment's measurement (docs/metrics.md): measured centreline points and contact forces.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace contactrod {

/// A result file that cannot be compared. what() names the file and the field.
class ResultReadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ContactComparison {
  std::string constraint;                 ///< wall id (the same in both files)
  double magnitude_estimate = 0.0;        ///< N
  double magnitude_truth = 0.0;           ///< N
  double magnitude_error = 0.0;           ///< ||F_est| - |F_true||, N
  std::optional<double> location_error;   ///< |s_est - s_true|, m; only when both carry force
  std::optional<double> magnitude_std;    ///< the estimate's own 1-sigma of |F| (magnitude_std), N
  std::optional<double> magnitude_z;      ///< (|F_est| - |F_true|) / magnitude_std, when that is > 0
};

struct StepComparison {
  int index = 0;
  bool comparable = false;  ///< false when either step did not converge
  std::string why;          ///< why not comparable
  int shape_points = 0;     ///< the points of the shape error: the estimate's nodes, or the measured points
  double shape_error_mean = 0.0, shape_error_max = 0.0;  ///< m, over those points (0 without any)
  std::vector<ContactComparison> contacts;  ///< walls with force in the estimate or the truth (a measurement's: listed)
};

struct Comparison {
  std::string truth_format = "contactrod-result";  ///< or "contactrod-measurement"
  std::vector<StepComparison> steps;
  int comparable_steps = 0;
  int shape_steps = 0;                ///< comparable steps with shape points
  double shape_error_mean = 0.0;      ///< mean over the shape steps of their mean, m
  double shape_error_max = 0.0;       ///< max over all compared nodes, m
  double force_error_mean = 0.0;      ///< mean over compared contacts, N
  double location_error_mean = 0.0;   ///< mean over contacts with a location in both, m
  int contacts_compared = 0, locations_compared = 0;
  /// Calibration of the estimate's sigmas: the rms of magnitude_z over the contacts that have one (about 1
  /// when the sigmas are the spread of the errors, below 1 when they are wider), and how many those are.
  std::optional<double> force_z_rms;
  int z_compared = 0;
};

/// Compares two result files step by step (the same number of steps, the same robot length and walls), or
/// a result file with a measurement file (format "contactrod-measurement", the same number of steps).
/// Throws ResultReadError.
Comparison compareResultFiles(const std::string& estimate_path, const std::string& truth_path);

/// A fixed-width text table (mm, mN), one row per step and an overall row.
std::string comparisonTable(const Comparison& comparison);
/// JSON (SI units), one line: {"format": "contactrod-comparison", "steps": [...], "overall": {...}}.
std::string comparisonJson(const Comparison& comparison, const std::string& estimate_path,
                           const std::string& truth_path);

}  // namespace contactrod
