#include "contactrod/scenes/scene.hpp"

namespace contactrod {

SceneError::SceneError(std::string file, int line, int column, std::string field, std::string message)
    : std::runtime_error(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + field + ": " +
                         message),
      file_(std::move(file)),
      field_(std::move(field)),
      message_(std::move(message)),
      line_(line),
      column_(column) {}

std::vector<LoadCase> loadCases(const Scene& scene) {
  std::vector<LoadCase> cases;
  double previous_tension = 0.0;
  const Mat3 R0 = quatToRotation(scene.base_orientation);
  for (std::size_t i = 0; i < scene.steps.size(); ++i) {
    const StepDescription& st = scene.steps[i];
    LoadCase lc;
    // Insertion moves the base along its own axis; rotation turns it about that axis.
    lc.base_position = scene.base_position + st.insertion * R0.col(2);
    lc.base_orientation = quatMultiply(scene.base_orientation, quatFromAxisAngle(Vec3::UnitZ(), st.rotation));
    lc.tensions = st.tensions;
    lc.tip_force = st.tip_force.value_or(scene.tip_force);
    lc.tip_moment = st.tip_moment.value_or(scene.tip_moment);
    lc.point_loads = st.point_loads.value_or(scene.point_loads);
    const double tension = st.tensions.empty() ? 0.0 : st.tensions.front();
    if (st.branch) {
      lc.branch = *st.branch;
    } else {
      lc.branch = (i == 0 || tension >= previous_tension) ? Branch::Loading : Branch::Unloading;
    }
    previous_tension = tension;
    cases.push_back(lc);
  }
  return cases;
}

std::vector<StepMeasurement> loadMeasurements(const Scene& scene) {
  const std::string& file = scene.source_path;
  if (!scene.estimation)
    throw SceneError(file, 0, 0, "estimation", "missing: an estimate needs the scene's estimation block");
  const std::vector<LoadCase> cases = loadCases(scene);
  std::vector<StepMeasurement> out;
  for (std::size_t i = 0; i < scene.steps.size(); ++i) {
    const StepDescription& st = scene.steps[i];
    const std::string field = "steps[" + std::to_string(i) + "]";
    if (!st.tip) throw SceneError(file, st.line, st.column, field + ".tip", "missing: the measured tip position of this step");
    StepMeasurement m;
    m.loads = cases[i];
    m.tip = *st.tip;
    const std::optional<double> sigma = st.tip_sigma ? st.tip_sigma : scene.estimation->tip_sigma;
    if (!sigma)
      throw SceneError(file, st.line, st.column, field + ".tip_sigma",
                       "missing: give tip_sigma in the step or in the estimation block");
    m.tip_sigma = *sigma;
    m.tension_sigma = st.tension_sigma.value_or(std::vector<double>(st.tensions.size(), scene.estimation->tension_sigma));
    if (st.tip_direction) {
      const std::optional<double> dsigma =
          st.tip_direction_sigma ? st.tip_direction_sigma : scene.estimation->tip_direction_sigma;
      if (!dsigma)
        throw SceneError(file, st.line, st.column, field + ".tip_direction_sigma",
                         "missing: give tip_direction_sigma (rad) in the step or in the estimation block");
      m.tip_direction = st.tip_direction;
      m.tip_direction_sigma = *dsigma;
    }
    out.push_back(m);
  }
  return out;
}

}  // namespace contactrod
