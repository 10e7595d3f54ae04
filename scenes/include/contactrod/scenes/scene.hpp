#pragma once
// A scene: the robot, its base, default loads and the sequence of steps to solve (docs/scene-format.md).
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "contactrod/geometry/constraints.hpp"
#include "contactrod/model/robot_description.hpp"
#include "contactrod/solver/estimation.hpp"
#include "contactrod/solver/load_case.hpp"

namespace contactrod {

/// One step of a navigation or actuation sequence. Unset optionals fall back to the scene defaults.
struct StepDescription {
  std::string label;
  std::vector<double> tensions;  ///< proximal tension per cable, N (one value per cable)
  double insertion = 0.0;        ///< base translation along the base z axis, m
  double rotation = 0.0;         ///< base rotation about the base z axis, rad
  std::optional<Vec3> tip_force, tip_moment;
  std::optional<std::vector<PointLoad>> point_loads;
  std::optional<Branch> branch;  ///< empty: loading when the first cable's tension rises, unloading when it falls
  // Measurements of an estimation scene (docs/scene-format.md, `estimation`):
  std::optional<Vec3> tip;                           ///< measured tip position, world, m
  std::optional<double> tip_sigma;                   ///< m; empty: estimation.tip_sigma
  std::optional<std::vector<double>> tension_sigma;  ///< N per cable; empty: estimation.tension_sigma
  std::optional<Vec3> tip_direction;                 ///< measured tip tangent, world, unit (normalised on load)
  std::optional<double> tip_direction_sigma;         ///< rad; empty: estimation.tip_direction_sigma
  int line = 0, column = 0;                          ///< where the step is in the file (for errors)
};

/// The `estimation` block: what `contactrod estimate` treats as uncertain, and the measurement sigmas
/// the steps default to.
struct EstimationDescription {
  EstimationSetup setup;
  std::optional<double> tip_sigma;  ///< m
  double tension_sigma = 0.05;      ///< N, every cable
  std::optional<double> tip_direction_sigma;  ///< rad, for the steps that give tip_direction
};

/// Numerical settings a scene may set (all optional).
struct SolverSettings {
  double max_step = 0.0;   ///< m, 0 = automatic (L/48)
  double tolerance = 1e-11;
  double contact_spacing = 0.0;  ///< m, candidate contact node spacing, 0 = automatic (L/96)
};

struct Scene {
  std::string name;
  std::string description;
  std::string source_path;  ///< the file it was read from
  RobotDescription robot;
  Vec3 base_position = Vec3::Zero();
  Quat base_orientation = quatIdentity();
  Vec3 tip_force = Vec3::Zero(), tip_moment = Vec3::Zero();
  std::vector<PointLoad> point_loads;
  std::vector<ConstraintDescription> environment;  ///< wall constraints (validated while loading)
  std::vector<StepDescription> steps;
  SolverSettings solver;
  std::optional<EstimationDescription> estimation;
};

/// A scene file that cannot be used. what() reads "FILE:LINE:COLUMN: FIELD: MESSAGE".
class SceneError : public std::runtime_error {
 public:
  SceneError(std::string file, int line, int column, std::string field, std::string message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  int column() const { return column_; }
  const std::string& field() const { return field_; }  ///< dotted path, e.g. robot.sections[1].notch.depth
  const std::string& message() const { return message_; }

 private:
  std::string file_, field_, message_;
  int line_, column_;
};

/// Read and validate a scene file (YAML). Throws SceneError.
Scene loadScene(const std::string& path);
/// The same from text; `name` stands for the file name in errors.
Scene parseScene(const std::string& yaml_text, const std::string& name);
/// The scene file at `path` without its estimation block (not read, not validated): the scene of
/// `synth --estimation`, whose block replaces it.
Scene loadSceneWithoutEstimation(const std::string& path);
/// The estimation block of the YAML file at `path` (the block's keys at its top level, docs/scene-format.md)
/// for `scene`'s robot and steps: `synth --estimation`. Throws SceneError naming `path`, its line and
/// the field (estimation.free_loads[0].interval, ...).
EstimationDescription loadEstimationBlock(const std::string& path, const Scene& scene);

/// The load case of every step: base pose moved by the step's insertion and rotation, the step's loads
/// or the defaults, and the branch (explicit, or from the change of the first cable's tension: rising or
/// equal = loading, falling = unloading; the first step is loading).
std::vector<LoadCase> loadCases(const Scene& scene);

/// The measurements of every step of an estimation scene: the load cases of loadCases() with the
/// measured tip and the sigmas. Throws SceneError naming the step when the scene has no `estimation`
/// block or a step has no `tip`, or no tip sigma is given.
std::vector<StepMeasurement> loadMeasurements(const Scene& scene);

}  // namespace contactrod
