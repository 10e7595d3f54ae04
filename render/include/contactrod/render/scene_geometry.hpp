#pragma once
// What is drawn, as triangle meshes in world coordinates (m): built once per sequence (walls) and once per step
// (robot, truth, tip, force arrows). The same meshes feed the OSMesa renderer and the glTF/PLY export.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "contactrod/render/result_document.hpp"

namespace contactrod {
class WallConstraint;
}

namespace contactrod::render {

struct Rgba {
  float r = 0, g = 0, b = 0, a = 1;
};

/// What a piece of geometry is; the id render (RenderOptions::id_image) paints each kind in its own flat colour.
enum class Layer : std::uint8_t { Background = 0, Wall = 1, Constraint = 2, Robot = 3, Truth = 4, Tip = 5, Arrow = 6 };
const char* toString(Layer layer);

/// An indexed triangle mesh with per-vertex normals and colours.
struct Mesh {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;
  std::vector<Rgba> colors;
  std::vector<std::uint32_t> triangles;  ///< 3 indices per triangle, counter-clockwise seen from the normal side

  std::uint32_t addVertex(const Vec3& p, const Vec3& n, const Rgba& c);
  void addTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c);
  void append(const Mesh& other);
  std::size_t triangleCount() const { return triangles.size() / 3; }
  bool empty() const { return triangles.empty(); }
};

struct Part {
  std::string name;  ///< e.g. "robot", "force wall", "wall floor"
  Layer layer = Layer::Robot;
  bool transparent = false;
  Mesh mesh;
};

struct Polyline {
  std::string name;
  Layer layer = Layer::Robot;
  std::vector<Vec3> points;
  Rgba color;
};

/// A text label anchored at a world point (drawn in the image plane next to its projection).
struct Label {
  Vec3 anchor = Vec3::Zero();
  std::string text;
  Rgba color;
};

/// Everything of one frame.
struct FrameGeometry {
  std::vector<Part> parts;
  std::vector<Polyline> lines;
  std::vector<Label> labels;
  std::vector<std::string> title;   ///< lines of text at the top left
  std::vector<std::pair<std::string, Rgba>> legend;  ///< bottom right
};

/// The colours of docs/rendering.md.
namespace colors {
inline constexpr Rgba kRobot{0.70f, 0.72f, 0.76f, 1.0f};
inline constexpr Rgba kRobotInner{0.36f, 0.37f, 0.41f, 1.0f};
inline constexpr Rgba kNotchFace{0.93f, 0.62f, 0.20f, 1.0f};
inline constexpr Rgba kTruth{0.15f, 0.65f, 0.30f, 0.40f};
inline constexpr Rgba kTip{0.80f, 0.10f, 0.55f, 1.0f};
inline constexpr Rgba kArrow{0.85f, 0.12f, 0.10f, 1.0f};
inline constexpr Rgba kWall{0.95f, 0.70f, 0.70f, 0.22f};        ///< vessel wall (mesh)
inline constexpr Rgba kConstraint{0.35f, 0.55f, 0.90f, 0.30f};  ///< fitted / analytic constraint patch
inline constexpr Rgba kPointMarker{0.15f, 0.30f, 0.75f, 1.0f};
inline constexpr Rgba kMeasured{0.05f, 0.72f, 0.85f, 0.55f};     ///< an experiment's measured points
inline constexpr Rgba kText{0.10f, 0.10f, 0.12f, 1.0f};
}  // namespace colors

/// The centreline of a converged step as a smooth frame field: cubic Hermite positions, normalised-lerp
/// quaternions between the nodes.
class Centreline {
 public:
  explicit Centreline(const StepFrames& step);
  Vec3 position(double s) const;
  Eigen::Matrix3d rotation(double s) const;  ///< columns: body x, y, z in world coordinates
  double s0() const { return s_.front(); }
  double s1() const { return s_.back(); }

 private:
  std::size_t segment(double s) const;
  std::vector<double> s_;
  std::vector<Vec3> p_;
  std::vector<Quat> q_;
};

Eigen::Matrix3d quaternionToRotation(const Quat& wxyz);

struct TubeStyle {
  bool notches = true;   ///< cut the notches (false: a plain tube, e.g. the ground truth)
  int sides = 40;        ///< facets around the circumference
  Rgba outer = colors::kRobot, inner = colors::kRobotInner, cut = colors::kNotchFace;
  double radius_scale = 1.0;
};

/// The tube of a converged step with its notch pattern (the cut removes x > r_o - g in the body frame).
Mesh tubeMesh(const ResultDocument& doc, const StepFrames& step, const TubeStyle& style = {});
Mesh sphereMesh(const Vec3& centre, double radius, const Rgba& color, int rings = 16);
/// An arrow from `tail` to `head` (the head cone ends at `head`).
Mesh arrowMesh(const Vec3& tail, const Vec3& head, double shaft_radius, const Rgba& color);

/// Axis-aligned box.
struct Box {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  void add(const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void add(const Box& b) {
    if (b.valid()) {
      add(b.lo);
      add(b.hi);
    }
  }
  bool valid() const { return (lo.array() <= hi.array()).all(); }
  Vec3 centre() const { return 0.5 * (lo + hi); }
  double diagonal() const { return valid() ? (hi - lo).norm() : 0.0; }
};

/// The zero set of a wall's signed distance inside `box` (marching tetrahedra on a grid of about `cells` cells
/// along the longest side), its normals pointing into the free side.
Mesh wallSurface(const WallConstraint& wall, const Box& box, int cells, const Rgba& color);

/// The triangles of a vessel wall mesh inside `box`, those crossing its faces cut exactly along them (so the
/// wall ends in clean straight edges), with smooth (area-weighted) normals pointing out of the lumen.
Mesh wallMeshSurface(const WallMesh& wall, const Box& box, const Rgba& color);

/// Options that change what is drawn (not how).
struct ContentOptions {
  double force_scale = 0.0;  ///< m per N for the arrows; 0 = automatic (largest force = 35 % of the robot length)
  bool notches = true;
  int tube_sides = 40;
  int wall_cells = 56;
};

/// The geometry of a whole sequence: the static walls once, then per step the robot and its forces.
class SequenceGeometry {
 public:
  SequenceGeometry(const ResultDocument& doc, const ResultDocument* truth, const ContentOptions& options = {});
  /// The frame of step `i`: walls, constraints, robot, truth, tip and arrows, labels, title and legend.
  FrameGeometry frame(std::size_t i) const;
  /// Box around every robot shape, contact arrow and point marker of the sequence (what the camera frames).
  const Box& focusBox() const { return focus_; }
  /// The box the wall patches and vessel wall meshes are cut to.
  const Box& wallBox() const { return wall_box_; }
  double forceScale() const { return force_scale_; }
  /// Base frame of the first step (its z axis is "up" in the auto camera).
  const Eigen::Matrix3d& baseFrame() const { return base_frame_; }
  /// Walls that cannot be drawn in this build (unknown kinds), by id.
  const std::vector<std::string>& undrawnWalls() const { return undrawn_; }

 private:
  double focusOnShapes(double r_max);
  void focusOnArrows();
  std::vector<std::unique_ptr<WallConstraint>> drawableWalls();
  void addWallParts(const std::vector<std::unique_ptr<WallConstraint>>& walls, double r_max);

  const ResultDocument& doc_;
  const ResultDocument* truth_;
  ContentOptions options_;
  std::vector<Part> walls_;
  Box focus_, wall_box_;
  double force_scale_ = 0.0;
  Eigen::Matrix3d base_frame_ = Eigen::Matrix3d::Identity();
  std::vector<std::string> undrawn_;
};

/// Shape error of a step against the truth step with the same index: {rms, max} of |p(s) - p_truth(s)| over the
/// nodes of the step (m). Empty when either step did not converge.
std::optional<std::pair<double, double>> shapeError(const StepFrames& step, const StepFrames& truth);

}  // namespace contactrod::render
