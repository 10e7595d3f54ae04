#pragma once
// A result.json as the renderer needs it (docs/result-format.md): robot geometry, environment and, per step,
// the centreline frames, the tip and the contact forces. Read and checked in full before anything is drawn.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "contactrod/geometry/constraints.hpp"

namespace contactrod::render {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Vector4d;  ///< w, x, y, z

/// One section of robot.geometry.sections.
struct SectionGeometry {
  std::string name;
  std::string kind;  ///< "tube", "notched" or "generic"
  double s0 = 0.0, s1 = 0.0;
  double outer_radius = 0.0, inner_radius = 0.0;
  std::vector<std::array<double, 3>> notches;  ///< [s_start, s_end, depth], m
};

/// One entry of a step's contacts[].
struct ContactForce {
  std::string constraint;
  Vec3 force = Vec3::Zero();  ///< N, wall on robot, world frame
  double magnitude = 0.0;     ///< N
  std::optional<double> location;        ///< m, force-weighted arc length; empty without contact
  std::optional<double> magnitude_std;   ///< N, 1-sigma of an estimate (absent for simulate results)
};

/// One step of steps[].
struct StepFrames {
  std::size_t index = 0;
  std::string label;
  bool converged = false;
  std::string status;
  std::vector<double> tension;  ///< input.tension, N
  Vec3 base_position = Vec3::Zero();
  Quat base_quaternion = Quat(1, 0, 0, 0);
  // converged steps only
  std::vector<double> s;
  std::vector<Vec3> position;
  std::vector<Quat> quaternion;
  Vec3 tip = Vec3::Zero();
  std::optional<Vec3> measured_tip;  ///< step key `measured_tip` when present (estimation input)
  std::vector<ContactForce> contacts;
  std::vector<Vec3> measured_shape;  ///< an experiment's measured centreline points (attachMeasurement)
};

/// The triangles of a `type: mesh` wall as the solver saw them: imported and repaired like the scene loader does
/// (contactrod::importMesh), scaled to metres and offset, world frame, faces pointing out of the lumen.
struct WallMesh {
  std::string path;  ///< the file it was read from
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// A wall of the top-level environment: its description as in the scene, and whether it can be drawn.
struct WallEntry {
  ConstraintDescription description;
  bool drawable = true;  ///< false for a kind this build cannot construct (drawn as nothing, with a note)
  std::shared_ptr<const WallMesh> mesh;  ///< set for `type: mesh` (shared: documents are copied cheaply)
};

struct ResultDocument {
  std::string file;
  std::string command;
  std::string scene_name;
  double length = 0.0;
  std::vector<SectionGeometry> sections;
  std::vector<WallEntry> environment;
  std::vector<StepFrames> steps;

  /// The outer radius at arc length s (the section that contains it; the last one at the tip).
  double outerRadiusAt(double s) const;
};

/// A result file that cannot be rendered. what() reads "FILE: FIELD: MESSAGE".
class ResultFormatError : public std::runtime_error {
 public:
  ResultFormatError(const std::string& file, const std::string& field, const std::string& message);
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

/// Parses and checks a result document. `file` names it in errors. The mesh file of a `type: mesh` wall is read
/// too: from its `resolved.file` (absolute) when that exists, else from `file` (relative to the working
/// directory); a missing or unusable mesh is a ResultFormatError on `environment[i].file`. Throws
/// ResultFormatError.
ResultDocument parseResultDocument(const std::string& text, const std::string& file);
/// Reads and parses a result file. Throws ResultFormatError (also when the file cannot be read).
ResultDocument readResultDocument(const std::string& path);
/// Gives every step of `doc` the centreline points of the same step of a measurement file (format
/// contactrod-measurement, docs/metrics.md). Throws ResultFormatError when the file cannot be read or its
/// step count differs from the document's.
void attachMeasurement(ResultDocument& doc, const std::string& path);

}  // namespace contactrod::render
