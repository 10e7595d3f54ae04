#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "contactrod/render/image.hpp"
#include "contactrod/scenes/result_io.hpp"

namespace contactrod::render {
namespace {

std::uint8_t toByte(float v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }

}  // namespace

Image::Image(int w, int h, const Rgba& fill) : width(w), height(h), rgb(static_cast<std::size_t>(w) * h * 3) {
  const std::uint8_t c[3] = {toByte(fill.r), toByte(fill.g), toByte(fill.b)};
  for (std::size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = c[0];
    rgb[i + 1] = c[1];
    rgb[i + 2] = c[2];
  }
}

std::array<std::uint8_t, 3> Image::pixel(int x, int y) const {
  const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

void Image::blend(int x, int y, const Rgba& c, float alpha) {
  if (x < 0 || y < 0 || x >= width || y >= height) return;
  const float a = std::clamp(alpha * c.a, 0.0f, 1.0f);
  const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
  const float src[3] = {c.r, c.g, c.b};
  for (int k = 0; k < 3; ++k) {
    const float dst = rgb[i + k] / 255.0f;
    rgb[i + k] = toByte(dst + (src[k] - dst) * a);
  }
}

void Image::fillRect(int x0, int y0, int x1, int y1, const Rgba& c) {
  for (int y = std::max(0, y0); y < std::min(height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(width, x1); ++x) blend(x, y, c);
}

Image downsample(const Image& in, int s) {
  if (s <= 1) return in;
  Image out(in.width / s, in.height / s);
  const int n = s * s;
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      int sum[3] = {0, 0, 0};
      for (int yy = 0; yy < s; ++yy) {
        const std::uint8_t* row = &in.rgb[(static_cast<std::size_t>(y * s + yy) * in.width + x * s) * 3];
        for (int xx = 0; xx < s * 3; xx += 3) {
          sum[0] += row[xx];
          sum[1] += row[xx + 1];
          sum[2] += row[xx + 2];
        }
      }
      std::uint8_t* o = &out.rgb[(static_cast<std::size_t>(y) * out.width + x) * 3];
      for (int k = 0; k < 3; ++k) o[k] = static_cast<std::uint8_t>((sum[k] + n / 2) / n);
    }
  return out;
}

// ---- canvas ------------------------------------------------------------------------------------------

Canvas::Canvas(int width, int height, int ss) : width_(width), height_(height), ss_(std::max(1, ss)), hi_(width * ss_, height * ss_) {}

void Canvas::polygon(const std::vector<std::array<double, 2>>& pts, const Rgba& c) {
  if (pts.size() < 3) return;
  double ymin = 1e300, ymax = -1e300;
  for (const auto& p : pts) {
    ymin = std::min(ymin, p[1] * ss_);
    ymax = std::max(ymax, p[1] * ss_);
  }
  const int y0 = std::max(0, static_cast<int>(std::floor(ymin))), y1 = std::min(hi_.height - 1, static_cast<int>(std::ceil(ymax)));
  std::vector<double> xs;
  for (int y = y0; y <= y1; ++y) {
    const double yc = y + 0.5;
    xs.clear();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const auto& a = pts[i];
      const auto& b = pts[(i + 1) % pts.size()];
      const double ay = a[1] * ss_, by = b[1] * ss_;
      if ((ay <= yc && by > yc) || (by <= yc && ay > yc)) xs.push_back(a[0] * ss_ + (yc - ay) / (by - ay) * (b[0] - a[0]) * ss_);
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      const int xa = std::max(0, static_cast<int>(std::ceil(xs[k] - 0.5)));
      const int xb = std::min(hi_.width - 1, static_cast<int>(std::floor(xs[k + 1] - 0.5)));
      for (int x = xa; x <= xb; ++x) hi_.blend(x, y, c);
    }
  }
}

void Canvas::disc(double x, double y, double radius, const Rgba& c) {
  std::vector<std::array<double, 2>> pts;
  const int n = 24;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    pts.push_back({x + radius * std::cos(a), y + radius * std::sin(a)});
  }
  polygon(pts, c);
}

void Canvas::line(double x0, double y0, double x1, double y1, double width, const Rgba& c) {
  const double dx = x1 - x0, dy = y1 - y0, len = std::hypot(dx, dy);
  if (len < 1e-9) return;
  const double nx = -dy / len * width / 2, ny = dx / len * width / 2;
  polygon({{x0 + nx, y0 + ny}, {x1 + nx, y1 + ny}, {x1 - nx, y1 - ny}, {x0 - nx, y0 - ny}}, c);
}

void Canvas::polyline(const std::vector<std::array<double, 2>>& pts, double width, const Rgba& c) {
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) line(pts[i][0], pts[i][1], pts[i + 1][0], pts[i + 1][1], width, c);
  for (std::size_t i = 1; i + 1 < pts.size(); ++i) disc(pts[i][0], pts[i][1], width / 2, c);  // round joints
}

void Canvas::rect(double x0, double y0, double x1, double y1, const Rgba& c) {
  polygon({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}, c);
}

void Canvas::text(double x, double y, const std::string& s, int scale, const Rgba& c, int align) {
  const int w = textWidth(s, scale * ss_);
  int px = static_cast<int>(std::lround(x * ss_));
  if (align == 1) px -= w / 2;
  if (align == 2) px -= w;
  drawText(hi_, px, static_cast<int>(std::lround(y * ss_)), s, scale * ss_, c);
}

void Canvas::textVertical(double x, double y, const std::string& s, int scale, const Rgba& c) {
  const int k = scale * ss_;
  Image tmp(textWidth(s, k) + 2, textHeight(k), Rgba{1, 1, 1, 1});
  drawText(tmp, 0, 0, s, k, Rgba{0, 0, 0, 1});
  const int cx = static_cast<int>(std::lround(x * ss_)), cy = static_cast<int>(std::lround(y * ss_));
  for (int ty = 0; ty < tmp.height; ++ty)
    for (int tx = 0; tx < tmp.width; ++tx) {
      const float cover = 1.0f - tmp.pixel(tx, ty)[0] / 255.0f;
      if (cover <= 0.0f) continue;
      // rotate 90 degrees counter-clockwise: text runs bottom to top
      hi_.blend(cx - tmp.height / 2 + ty, cy + tmp.width / 2 - tx, c, cover);
    }
}

Image Canvas::finish() const { return downsample(hi_, ss_); }

// ---- PNG ---------------------------------------------------------------------------------------------

namespace {
void pngWrite(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + length);
}
void pngFlush(png_structp) {}
}  // namespace

std::vector<std::uint8_t> encodePng(const Image& image) {
  std::vector<std::uint8_t> out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (!png) throw RenderError("libpng: cannot create a write struct");
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    throw RenderError("libpng: cannot create an info struct");
  }
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y)
    rows[static_cast<std::size_t>(y)] = const_cast<png_bytep>(&image.rgb[static_cast<std::size_t>(y) * image.width * 3]);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw RenderError("libpng: encoding failed");
  }
  png_set_write_fn(png, &out, pngWrite, pngFlush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width), static_cast<png_uint_32>(image.height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 3);  // speed over the last few per cent of size
  png_set_filter(png, 0, PNG_FILTER_SUB | PNG_FILTER_UP);
  png_write_info(png, info);
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

void writeFileAtomic(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  // The project's one atomic writer (result files use it too); its failure is an I/O error of the render.
  try {
    writeFileAtomically(path, std::string(bytes.begin(), bytes.end()));
  } catch (const ResultWriteError& e) {
    throw RenderError(e.what());
  }
}

void writePng(const std::string& path, const Image& image) { writeFileAtomic(path, encodePng(image)); }

}  // namespace contactrod::render
