#pragma once
// Off-screen OpenGL rendering of a FrameGeometry through OSMesa (Mesa llvmpipe, no display, no GPU).
// Fixed-function GL in a compatibility context; supersampling for anti-aliasing; deterministic pixels.
// The OSMesa calls are kept in renderer.cpp so that another context backend (EGL surfaceless) can replace them.
#include <Eigen/Core>
#include <memory>
#include <optional>

#include "contactrod/render/image.hpp"
#include "contactrod/render/scene_geometry.hpp"

namespace contactrod::render {

struct ViewOptions {
  int width = 1024, height = 768;
  int samples = 2;             ///< supersampling factor per axis (1 = no anti-aliasing)
  double azimuth_deg = 35.0;   ///< view direction about the base z axis, from base -y toward base +x
  double elevation_deg = 20.0; ///< above the base x-y plane
  std::optional<Vec3> eye, target;  ///< set both to place the camera yourself (world, m)
  double zoom = 1.0;           ///< > 1 magnifies
  bool labels = true;          ///< title, force labels, legend and scale bar
  /// Paint every layer in a flat colour (idColor), no lighting, no blending, no text, no anti-aliasing:
  /// used by the tests to find which pixels show the robot, the arrows, ... Transparent parts are left out.
  bool id_image = false;
};

/// Flat colour of a layer in an id image.
Rgba idColor(Layer layer);
/// The layer whose id colour a pixel has (Background for anything else).
Layer layerOfIdPixel(const std::array<std::uint8_t, 3>& rgb);

/// An orthographic camera looking from `eye` toward `target`.
struct Camera {
  Vec3 eye = Vec3(0, -1, 0), target = Vec3::Zero(), up = Vec3::UnitZ();
  double half_width = 1.0, half_height = 1.0;  ///< of the view volume, m
  double near_distance = 0.01, far_distance = 2.0;
  int width = 1024, height = 768;  ///< output pixels
  /// Pixel coordinates (x to the right, y down, pixel centres at +0.5) of a world point.
  Eigen::Vector2d project(const Vec3& p) const;
  /// Metres per output pixel.
  double metresPerPixel() const { return 2.0 * half_width / width; }
  Vec3 right() const;
  Vec3 upVector() const;
  Vec3 forward() const { return (target - eye).normalized(); }
};

/// Frames `box` in the view of `options` (or uses its eye and target), with about 6 % margin.
Camera frameCamera(const Box& focus, const Box& everything, const Eigen::Matrix3d& base_frame, const ViewOptions& options);

/// Owns the OSMesa context. One renderer per thread; reuse it for every frame of a sequence.
class Renderer {
 public:
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders one frame at options.width x options.height. Throws RenderError when the context fails.
  Image render(const FrameGeometry& frame, const Camera& camera, const ViewOptions& options);
  /// The GL_RENDERER string of the context (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
  std::string rendererName();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace contactrod::render
