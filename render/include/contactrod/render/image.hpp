#pragma once
// An 8-bit RGB image (row 0 at the top), the built-in 5x7 bitmap font, a small anti-aliased 2-D rasteriser
// (by supersampling) and PNG writing through libpng (to a temporary name, then renamed).
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "contactrod/render/scene_geometry.hpp"

namespace contactrod::render {

class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  ///< 3 bytes per pixel, row-major, row 0 at the top

  Image() = default;
  Image(int w, int h, const Rgba& fill = Rgba{1, 1, 1, 1});
  std::array<std::uint8_t, 3> pixel(int x, int y) const;
  /// Alpha-blends `c` over pixel (x, y) with coverage `alpha` times c.a; ignores pixels outside the image.
  void blend(int x, int y, const Rgba& c, float alpha = 1.0f);
  void fillRect(int x0, int y0, int x1, int y1, const Rgba& c);  ///< [x0, x1) x [y0, y1)
};

/// Box filter: each output pixel is the mean of an s x s block.
Image downsample(const Image& image, int s);

/// The built-in font: 5 x 7 pixel glyphs in a 6 x 9 cell, ASCII 32..126 (others print as '?').
int textWidth(const std::string& text, int scale);
int textHeight(int scale);
/// Draws text with its top-left corner at (x, y); `halo` paints a white outline first (legible over a scene).
void drawText(Image& image, int x, int y, const std::string& text, int scale, const Rgba& color, bool halo = false);

/// A canvas for plots: drawn at `ss` times the output size and filtered down by finish().
class Canvas {
 public:
  Canvas(int width, int height, int ss = 3);
  int width() const { return width_; }
  int height() const { return height_; }
  /// Coordinates are output pixels (fractions allowed); line widths in output pixels.
  void line(double x0, double y0, double x1, double y1, double width, const Rgba& c);
  void polyline(const std::vector<std::array<double, 2>>& pts, double width, const Rgba& c);
  void polygon(const std::vector<std::array<double, 2>>& pts, const Rgba& c);  ///< filled, even-odd
  void rect(double x0, double y0, double x1, double y1, const Rgba& c);
  void disc(double x, double y, double radius, const Rgba& c);
  /// Text at output pixel (x, y); `align` 0 left, 1 centre, 2 right; vertical: y is the top.
  void text(double x, double y, const std::string& s, int scale, const Rgba& c, int align = 0);
  /// Text turned 90 degrees counter-clockwise, centred at (x, y) (for a y-axis title).
  void textVertical(double x, double y, const std::string& s, int scale, const Rgba& c);
  Image finish() const;

 private:
  int width_, height_, ss_;
  Image hi_;
};

/// PNG bytes of the image (8-bit RGB, no time stamp: the same image gives the same bytes).
std::vector<std::uint8_t> encodePng(const Image& image);
/// Writes `path` through a temporary `path.tmp<PID>` renamed into place. Throws RenderError.
void writeFileAtomic(const std::string& path, const std::vector<std::uint8_t>& bytes);
void writePng(const std::string& path, const Image& image);

}  // namespace contactrod::render
