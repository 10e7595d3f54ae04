#pragma once
// Result files of a run (docs/result-format.md): OUTDIR/result.json and OUTDIR/shape.csv, SI units,
// written atomically (temporary files renamed into place) so that a failure never leaves half a result.
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "contactrod/model/robot.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/estimation.hpp"
#include "contactrod/solver/estimator.hpp"
#include "contactrod/solver/solution.hpp"

namespace contactrod {

/// One solved step of a sequence.
struct StepResult {
  std::string label;
  LoadCase loads;
  Solution solution;
  /// An estimate's own report (contactrod estimate): written as the step's `estimate`, `measured_tip`, the
  /// contacts' sigmas and the free loads (docs/result-format.md).
  std::shared_ptr<const StepEstimate> estimate;
};

struct RunInfo {
  std::string command;       ///< e.g. "simulate"
  std::string scene_file;    ///< as given on the command line
  bool include_timing = true;///< false: solve times are written as 0 (byte-identical reruns)
  /// estimate --joint: the joint problem's starts, written as `joint` (docs/result-format.md).
  std::vector<Estimator::JointStart> joint_starts = {};
};

class ResultWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The result document as JSON text.
std::string resultJson(const RunInfo& info, const Scene& scene, const Robot& robot,
                       const std::vector<StepResult>& steps);
/// The centreline of every converged step as CSV text.
std::string shapeCsv(const std::vector<StepResult>& steps);
/// Write result.json and shape.csv into `dir` (created if missing). Throws ResultWriteError.
void writeResultFiles(const std::string& dir, const RunInfo& info, const Scene& scene, const Robot& robot,
                      const std::vector<StepResult>& steps);

/// Write one text file atomically: a temporary beside it, renamed into place; on failure nothing changes
/// (a missing folder of `path` is created first). Throws ResultWriteError.
void writeFileAtomically(const std::string& path, const std::string& text);

/// The same for several files (path, text) as one unit: every temporary is complete before any file is
/// replaced, and a failure puts the previous files back, so that a reader sees all the old files or all
/// the new ones (missing folders are created first). Throws ResultWriteError.
void writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files);

/// Files already written elsewhere (staged, target) moved into place as one unit, as writeFilesAtomically
/// does with its temporaries: a failure puts the previous targets back and removes the staged files. The
/// staged files must be on the targets' filesystem (a folder beside them). Throws ResultWriteError.
void moveFilesIntoPlace(const std::vector<std::pair<std::string, std::string>>& staged);

/// The files writeResultFiles writes into `dir`, as (path, text): shape.csv, then result.json.
std::vector<std::pair<std::string, std::string>> resultFiles(const std::string& dir, const RunInfo& info,
                                                             const Scene& scene, const Robot& robot,
                                                             const std::vector<StepResult>& steps);

/// The result file that a path names: the path itself, or PATH/result.json when PATH is a folder (the
/// OUTDIR that simulate and estimate write, or synth's OUTDIR/truth). Empty for a folder without one.
std::string resultFileAt(const std::string& path);

/// What a run can write, and so what the readers of result files (compare, render) accept, m: the scene
/// loader keeps the robot at most kLongestRobot long, its base within kFarthestBase of the origin and each
/// step's insertion within kFarthestBase (a mesh wall's coordinates within 1000 m too), so every position of a
/// result lies within kFarthestPosition.
/// Beyond such bounds the metrics' squares overflow and the view's framing comes out blank.
inline constexpr double kLongestRobot = 1e3, kFarthestBase = 1e3, kFarthestPosition = 1e4;

/// `text` (an id read from a file) in single quotes for a message: its control characters escaped as \xNN
/// (a NUL cut a message there, an escape sequence coloured the terminal) and cut at 80 characters.
std::string quotedForMessage(const std::string& text);

/// Angle between the base axis and the tip tangent, rad, in [0, pi].
double tipBendAngle(const Solution& solution, const LoadCase& loads);

}  // namespace contactrod
