// OSMesa context and the fixed-function GL drawing of a frame. Link only libOSMesa (never libGL as well:
// GEOMETRY-NOTES §4 - with both, glGetString returns NULL and nothing is drawn, silently).
#include "contactrod/render/renderer.hpp"

#include <GL/osmesa.h>
// osmesa.h includes GL/gl.h
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>

namespace contactrod::render {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// A nice round length near `x` (1, 2 or 5 times a power of ten).
double niceLength(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  const double m = x / p;
  return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}

std::string lengthText(double metres) {
  char buf[32];
  if (metres >= 1e-3)
    std::snprintf(buf, sizeof buf, "%g mm", metres * 1e3);
  else
    std::snprintf(buf, sizeof buf, "%g um", metres * 1e6);
  return buf;
}

struct GlBuffers {
  std::vector<float> pos, nrm, col;
  std::vector<GLuint> idx;
};

void fill(GlBuffers& b, const Mesh& m, const Vec3& origin) {
  b.pos.resize(m.positions.size() * 3);
  b.nrm.resize(m.positions.size() * 3);
  b.col.resize(m.positions.size() * 4);
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3 p = m.positions[i] - origin;
    for (int k = 0; k < 3; ++k) {
      b.pos[3 * i + k] = static_cast<float>(p[k]);
      b.nrm[3 * i + k] = static_cast<float>(m.normals[i][k]);
    }
    const Rgba& c = m.colors[i];
    b.col[4 * i] = c.r;
    b.col[4 * i + 1] = c.g;
    b.col[4 * i + 2] = c.b;
    b.col[4 * i + 3] = c.a;
  }
}

void draw(const GlBuffers& b, const std::vector<GLuint>& idx, bool use_colors) {
  if (idx.empty()) return;
  glVertexPointer(3, GL_FLOAT, 0, b.pos.data());
  glNormalPointer(GL_FLOAT, 0, b.nrm.data());
  if (use_colors) {
    glEnableClientState(GL_COLOR_ARRAY);
    glColorPointer(4, GL_FLOAT, 0, b.col.data());
  } else {
    glDisableClientState(GL_COLOR_ARRAY);
  }
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(idx.size()), GL_UNSIGNED_INT, idx.data());
}

/// Vessel walls seen edge-on are more opaque (a rim, as glass looks): it shows the shape of the lumen, which a
/// uniform 20 % film hides. alpha = a (1 + 2 (1 - |n.f|)^2), at most 0.75.
void rimAlpha(GlBuffers& b, const Mesh& m, std::size_t first, const Vec3& forward) {
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const double grazing = 1.0 - std::abs(m.normals[i].dot(forward));
    const double a = m.colors[i].a * (1.0 + 2.0 * grazing * grazing);
    b.col[4 * (first + i) + 3] = static_cast<float>(std::min(a, 0.75));
  }
}

/// Transparent surfaces last, triangle by triangle from far to near (by centroid depth; a stable sort, so the
/// order and the pixels are reproducible), depth-tested against the opaque parts but not writing depth.
void drawTransparent(const FrameGeometry& frame, const Camera& cam, GlBuffers& buf) {
  Mesh all;
  std::vector<std::pair<std::size_t, const Mesh*>> walls;  // first vertex in `all` of each vessel wall
  for (const Part& p : frame.parts)
    if (p.transparent) {
      if (p.layer == Layer::Wall) walls.emplace_back(all.positions.size(), &p.mesh);
      all.append(p.mesh);
    }
  if (all.empty()) return;
  const Vec3 f = cam.forward();
  fill(buf, all, cam.target);
  for (const auto& [first, mesh] : walls) rimAlpha(buf, *mesh, first, f);
  const std::size_t n = all.triangleCount();
  std::vector<double> depth(n);
  for (std::size_t t = 0; t < n; ++t)
    depth[t] = (all.positions[all.triangles[3 * t]] + all.positions[all.triangles[3 * t + 1]] +
                all.positions[all.triangles[3 * t + 2]] - 3.0 * cam.eye)
                   .dot(f);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return depth[a] > depth[b]; });
  std::vector<GLuint> idx;
  idx.reserve(3 * n);
  for (std::size_t t : order)
    for (int k = 0; k < 3; ++k) idx.push_back(all.triangles[3 * t + static_cast<std::size_t>(k)]);
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_FALSE);
  const GLfloat low_spec[] = {0.15f, 0.15f, 0.15f, 1.0f};
  glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, low_spec);
  draw(buf, idx, true);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
}

}  // namespace

Rgba idColor(Layer layer) {
  switch (layer) {
    case Layer::Background: return Rgba{1, 1, 1, 1};
    case Layer::Wall: return Rgba{0.5f, 0.5f, 0.5f, 1};
    case Layer::Constraint: return Rgba{0, 0, 1, 1};
    case Layer::Robot: return Rgba{1, 0, 0, 1};
    case Layer::Truth: return Rgba{0, 1, 0, 1};
    case Layer::Tip: return Rgba{1, 0, 1, 1};
    case Layer::Arrow: return Rgba{1, 1, 0, 1};
  }
  return Rgba{1, 1, 1, 1};
}

Layer layerOfIdPixel(const std::array<std::uint8_t, 3>& rgb) {
  for (Layer l : {Layer::Wall, Layer::Constraint, Layer::Robot, Layer::Truth, Layer::Tip, Layer::Arrow}) {
    const Rgba c = idColor(l);
    if (rgb[0] == std::lround(c.r * 255) && rgb[1] == std::lround(c.g * 255) && rgb[2] == std::lround(c.b * 255)) return l;
  }
  return Layer::Background;
}

Vec3 Camera::right() const { return forward().cross(up).normalized(); }
Vec3 Camera::upVector() const { return right().cross(forward()); }

Eigen::Vector2d Camera::project(const Vec3& p) const {
  const Vec3 v = p - target;
  const double x = v.dot(right()), y = v.dot(upVector());
  return {(x / half_width + 1.0) * 0.5 * width, (1.0 - y / half_height) * 0.5 * height};
}

Camera frameCamera(const Box& focus, const Box& everything, const Eigen::Matrix3d& base, const ViewOptions& o) {
  Camera cam;
  cam.width = o.width;
  cam.height = o.height;
  const Vec3 ex = base.col(0), ey = base.col(1), ez = base.col(2);
  Vec3 dir;
  if (o.eye && o.target) {
    cam.target = *o.target;
    dir = (*o.eye - *o.target).normalized();
  } else {
    const double az = o.azimuth_deg * kDeg, el = o.elevation_deg * kDeg;
    dir = std::cos(el) * (std::sin(az) * ex - std::cos(az) * ey) + std::sin(el) * ez;
    cam.target = focus.centre();
  }
  cam.up = std::abs(dir.dot(ez)) > 0.999 ? Vec3(ex) : Vec3(ez);
  const double reach = std::max(everything.diagonal(), focus.diagonal()) + 1e-6;
  cam.eye = cam.target + dir * 2.0 * reach;
  cam.near_distance = 0.5 * reach;
  cam.far_distance = 3.5 * reach;
  // Fit the focus box (its corners) into the view, centred, with a margin.
  const Vec3 r = cam.right(), u = cam.upVector();
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (int c = 0; c < 8; ++c) {
    const Vec3 p((c & 1) ? focus.hi.x() : focus.lo.x(), (c & 2) ? focus.hi.y() : focus.lo.y(),
                 (c & 4) ? focus.hi.z() : focus.lo.z());
    const Vec3 v = p - cam.target;
    x0 = std::min(x0, v.dot(r));
    x1 = std::max(x1, v.dot(r));
    y0 = std::min(y0, v.dot(u));
    y1 = std::max(y1, v.dot(u));
  }
  if (!(o.eye && o.target)) {
    cam.target += r * 0.5 * (x0 + x1) + u * 0.5 * (y0 + y1);
    cam.eye = cam.target + dir * 2.0 * reach;
  }
  const double aspect = static_cast<double>(o.width) / o.height;
  const double margin = o.labels ? 1.12 : 1.06;  // room for the title and the legend
  double hw = 0.5 * (x1 - x0) * margin, hh = 0.5 * (y1 - y0) * margin;
  if (o.eye && o.target) {
    hw = std::max(std::abs(x0), std::abs(x1)) * margin;
    hh = std::max(std::abs(y0), std::abs(y1)) * margin;
  }
  hw = std::max({hw, hh * aspect, 1e-6});
  cam.half_width = hw / std::max(o.zoom, 1e-6);
  cam.half_height = cam.half_width / aspect;
  return cam;
}

struct Renderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;
  int w = 0, h = 0;

  void makeCurrent(int width, int height) {
    if (width != w || height != h || buffer.empty()) {
      buffer.assign(static_cast<std::size_t>(width) * height * 4, 0);
      w = width;
      h = height;
    }
    if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, w, h))
      throw RenderError("OSMesa: cannot bind a " + std::to_string(w) + "x" + std::to_string(h) + " buffer");
  }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {
  // One llvmpipe thread unless the user chose otherwise: one core, and the same pixels on every machine.
  ::setenv("LP_NUM_THREADS", "1", 0);
  impl_->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!impl_->ctx) throw RenderError("OSMesa: cannot create a context (is libOSMesa installed?)");
}

Renderer::~Renderer() {
  if (impl_ && impl_->ctx) OSMesaDestroyContext(impl_->ctx);
}

std::string Renderer::rendererName() {
  impl_->makeCurrent(std::max(impl_->w, 16), std::max(impl_->h, 16));
  const GLubyte* s = glGetString(GL_RENDERER);
  return s ? reinterpret_cast<const char*>(s) : "";
}

namespace {

/// Fixed-function GL state of a frame: depth test, the orthographic projection of `cam`, and (for a
/// colour image) a key and a fill light, both directional, set in eye space.
void setUpScene(int W, int H, const Camera& cam, bool id_image) {
  glViewport(0, 0, W, H);
  glClearColor(1, 1, 1, 1);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDisable(GL_CULL_FACE);
  glDisable(GL_DITHER);
  glShadeModel(GL_SMOOTH);
  glEnable(GL_NORMALIZE);

  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glOrtho(-cam.half_width, cam.half_width, -cam.half_height, cam.half_height, cam.near_distance, cam.far_distance);
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();

  if (id_image) {
    glDisable(GL_LIGHTING);
    return;
  }
  const GLfloat ambient[] = {0.30f, 0.30f, 0.32f, 1.0f};
  glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
  glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
  const GLfloat key_pos[] = {-0.45f, 0.65f, 1.0f, 0.0f}, key_dif[] = {0.72f, 0.72f, 0.70f, 1.0f},
                key_spec[] = {0.55f, 0.55f, 0.55f, 1.0f};
  const GLfloat fill_pos[] = {0.7f, -0.35f, 0.5f, 0.0f}, fill_dif[] = {0.28f, 0.29f, 0.32f, 1.0f},
                none[] = {0.0f, 0.0f, 0.0f, 1.0f};
  glLightfv(GL_LIGHT0, GL_POSITION, key_pos);  // eye space: set with the identity modelview
  glLightfv(GL_LIGHT0, GL_DIFFUSE, key_dif);
  glLightfv(GL_LIGHT0, GL_SPECULAR, key_spec);
  glLightfv(GL_LIGHT0, GL_AMBIENT, none);
  glLightfv(GL_LIGHT1, GL_POSITION, fill_pos);
  glLightfv(GL_LIGHT1, GL_DIFFUSE, fill_dif);
  glLightfv(GL_LIGHT1, GL_SPECULAR, none);
  glLightfv(GL_LIGHT1, GL_AMBIENT, none);
  glEnable(GL_LIGHT0);
  glEnable(GL_LIGHT1);
  glEnable(GL_LIGHTING);
  glEnable(GL_COLOR_MATERIAL);
  glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
  const GLfloat spec[] = {0.5f, 0.5f, 0.5f, 1.0f};
  glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, spec);
  glMaterialf(GL_FRONT_AND_BACK, GL_SHININESS, 40.0f);
}

/// The view matrix of `cam`. Positions are sent relative to the target (float precision), so the eye is
/// at eye - target.
void loadView(const Camera& cam) {
  const Vec3 f = cam.forward(), r = cam.right(), u = cam.upVector();
  const Vec3 e = cam.eye - cam.target;
  const GLdouble view[16] = {r.x(), u.x(), -f.x(), 0, r.y(), u.y(), -f.y(), 0, r.z(), u.z(), -f.z(), 0,
                             -r.dot(e), -u.dot(e), f.dot(e), 1};
  glLoadMatrixd(view);
}

/// The opaque parts (in an id image each in its layer's flat colour).
void drawOpaque(const FrameGeometry& frame, const Camera& cam, bool id_image, GlBuffers& buf) {
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  for (const Part& p : frame.parts) {
    if (p.transparent || p.mesh.empty()) continue;
    fill(buf, p.mesh, cam.target);
    if (id_image) {
      const Rgba c = idColor(p.layer);
      glColor4f(c.r, c.g, c.b, 1.0f);
    }
    draw(buf, p.mesh.triangles, !id_image);
  }
}

/// The truth's centrelines as lines without lighting: visible where no surface hides them (e.g. inside
/// the truth's tube). `S` is the supersampling factor, which scales the line width.
void drawTruthLines(const FrameGeometry& frame, const Camera& cam, int S) {
  glDisable(GL_LIGHTING);
  glDisableClientState(GL_NORMAL_ARRAY);
  glDisableClientState(GL_COLOR_ARRAY);
  glLineWidth(static_cast<GLfloat>(1.5 * S));
  for (const Polyline& l : frame.lines) {
    if (l.layer != Layer::Truth || l.points.size() < 2) continue;
    std::vector<float> pts;
    for (const Vec3& p : l.points)
      for (int k = 0; k < 3; ++k) pts.push_back(static_cast<float>((p - cam.target)[k]));
    glColor4f(l.color.r, l.color.g, l.color.b, 1.0f);
    glVertexPointer(3, GL_FLOAT, 0, pts.data());
    glDrawArrays(GL_LINE_STRIP, 0, static_cast<GLsizei>(l.points.size()));
  }
  glEnableClientState(GL_NORMAL_ARRAY);
  glEnable(GL_LIGHTING);
}

/// The RGBA client buffer as an RGB image with row 0 at the top (OSMesa's row 0 is at the bottom when
/// OSMESA_Y_UP is set, its default).
Image readBuffer(const std::vector<unsigned char>& buffer, int W, int H) {
  GLint y_up = 1;
  OSMesaGetIntegerv(OSMESA_Y_UP, &y_up);
  Image hi(W, H);
  for (int y = 0; y < H; ++y) {
    const int src_row = y_up ? H - 1 - y : y;
    const unsigned char* src = &buffer[static_cast<std::size_t>(src_row) * W * 4];
    std::uint8_t* dst = &hi.rgb[static_cast<std::size_t>(y) * W * 3];
    for (int x = 0; x < W; ++x) {
      dst[3 * x] = src[4 * x];
      dst[3 * x + 1] = src[4 * x + 1];
      dst[3 * x + 2] = src[4 * x + 2];
    }
  }
  return hi;
}

/// Text sizes of the overlays at the supersampled size: `ts` the text scale, `pad` the margin.
struct OverlayUnits {
  int ts, pad;
};

/// The title lines (top left) and the labels next to their anchors, kept inside the image.
void drawTitleAndLabels(Image& hi, const FrameGeometry& frame, const Camera& cam, int S, OverlayUnits u) {
  int y = u.pad;
  for (const std::string& line : frame.title) {
    drawText(hi, u.pad, y, line, u.ts, colors::kText, true);
    y += textHeight(u.ts) + 3 * u.ts;
  }
  for (const Label& l : frame.labels) {
    const Eigen::Vector2d px = cam.project(l.anchor) * S;
    const int tw = textWidth(l.text, u.ts);
    int lx = static_cast<int>(px.x()) + 4 * u.ts, ly = static_cast<int>(px.y()) - textHeight(u.ts) - 2 * u.ts;
    lx = std::clamp(lx, u.pad / 2, hi.width - tw - u.pad / 2);
    ly = std::clamp(ly, u.pad / 2, hi.height - textHeight(u.ts) - u.pad / 2);
    drawText(hi, lx, ly, l.text, u.ts, l.color, true);
  }
}

/// The legend, bottom right: a colour swatch and its text per entry.
void drawLegend(Image& hi, const FrameGeometry& frame, OverlayUnits u) {
  const int ts = u.ts;
  int ly = hi.height - u.pad - static_cast<int>(frame.legend.size()) * (textHeight(ts) + 3 * ts);
  int maxw = 0;
  for (const auto& entry : frame.legend) maxw = std::max(maxw, textWidth(entry.first, ts));
  const int lx = hi.width - u.pad - maxw - 12 * ts;
  for (const auto& entry : frame.legend) {
    Rgba c = entry.second;
    c.a = 1.0f;
    hi.fillRect(lx, ly + ts, lx + 8 * ts, ly + 7 * ts, c);
    drawText(hi, lx + 12 * ts, ly, entry.first, ts, colors::kText, true);
    ly += textHeight(ts) + 3 * ts;
  }
}

/// The scale bar, bottom left: a round length near 15 % of the width (orthographic: exact everywhere in
/// the image plane).
void drawScaleBar(Image& hi, const Camera& cam, int S, OverlayUnits u) {
  const int ts = u.ts, pad = u.pad;
  const double mpp = cam.metresPerPixel() / S;
  const double bar = niceLength(0.15 * hi.width * mpp);
  const int bar_px = static_cast<int>(std::lround(bar / mpp));
  const int by = hi.height - pad - textHeight(ts) - 4 * ts;
  hi.fillRect(pad, by, pad + bar_px, by + 2 * ts, colors::kText);
  hi.fillRect(pad, by - 3 * ts, pad + ts, by + 2 * ts, colors::kText);
  hi.fillRect(pad + bar_px - ts, by - 3 * ts, pad + bar_px, by + 2 * ts, colors::kText);
  drawText(hi, pad, by + 4 * ts, lengthText(bar), ts, colors::kText, true);
}

}  // namespace

// A frame is drawn at S times its size (S = samples, 1 for an id image) and filtered down (downsample):
// the GL state, the opaque parts, the truth's lines and the transparent parts (back to front), then the
// overlays in pixels, so that they are filtered with the rest.
Image Renderer::render(const FrameGeometry& frame, const Camera& cam, const ViewOptions& o) {
  if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192)
    throw RenderError("image size must be between 16 and 8192 pixels");
  const int S = o.id_image ? 1 : std::clamp(o.samples, 1, 4);
  const int W = o.width * S, H = o.height * S;
  GLint max_dims[2] = {0, 0};
  impl_->makeCurrent(W, H);
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_dims);
  if (W > max_dims[0] || H > max_dims[1])
    throw RenderError("the supersampled image (" + std::to_string(W) + "x" + std::to_string(H) +
                      ") exceeds the GL viewport limit; use fewer --samples");
  if (!glGetString(GL_RENDERER)) throw RenderError("OSMesa: no GL context (libGL linked as well?)");

  setUpScene(W, H, cam, o.id_image);
  loadView(cam);
  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_NORMAL_ARRAY);
  GlBuffers buf;
  drawOpaque(frame, cam, o.id_image, buf);
  if (!o.id_image) {
    drawTruthLines(frame, cam, S);
    drawTransparent(frame, cam, buf);
  }
  glFinish();

  Image hi = readBuffer(impl_->buffer, W, H);
  if (o.id_image || !o.labels) return downsample(hi, S);
  const int unit = std::max(1, static_cast<int>(std::lround(o.height / 384.0)));
  const OverlayUnits units{unit * S, 10 * unit * S};
  drawTitleAndLabels(hi, frame, cam, S, units);
  drawLegend(hi, frame, units);
  drawScaleBar(hi, cam, S, units);
  return downsample(hi, S);
}

}  // namespace contactrod::render
