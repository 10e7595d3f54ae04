// The renderer (render/): what is drawn lands where it should, images are deterministic and of the requested
// size, malformed result files are refused naming the field, plots and 3-D export (docs/rendering.md).
#include <gtest/gtest.h>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <unistd.h>

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "contactrod/render/export.hpp"
#include "contactrod/render/plot.hpp"
#include "contactrod/render/renderer.hpp"
#include "contactrod/render/result_document.hpp"
#include "contactrod/render/scene_geometry.hpp"
#include "test_render_support.hpp"

using namespace contactrod;
using namespace contactrod::render;
using nlohmann::json;

namespace {

using contactrod::test::solveSceneResult;

/// The free bend of scenes/vsnc.yaml: no environment.
const std::string& freeText() {
  static const std::string text = solveSceneResult("scenes/vsnc.yaml");
  return text;
}

const std::string& wallText() {
  static const std::string text = solveSceneResult("scenes/vsnc_wall.yaml");
  return text;
}

struct Rendered {
  Camera camera;
  Image image;
};

Rendered renderStep(const ResultDocument& doc, std::size_t step, ViewOptions view, const ResultDocument* truth = nullptr,
                    ContentOptions content = {}) {
  const SequenceGeometry geo(doc, truth, content);
  const Camera cam = frameCamera(geo.focusBox(), geo.wallBox(), geo.baseFrame(), view);
  Renderer renderer;
  return {cam, renderer.render(geo.frame(step), cam, view)};
}

ViewOptions idView(int w = 400, int h = 300) {
  ViewOptions v;
  v.width = w;
  v.height = h;
  v.id_image = true;
  return v;
}

Layer layerAt(const Rendered& r, const Eigen::Vector2d& px) {
  const int x = static_cast<int>(px.x()), y = static_cast<int>(px.y());
  if (x < 0 || y < 0 || x >= r.image.width || y >= r.image.height) return Layer::Background;
  return layerOfIdPixel(r.image.pixel(x, y));
}

std::size_t countLayer(const Image& image, Layer layer) {
  std::size_t n = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) n += layerOfIdPixel(image.pixel(x, y)) == layer ? 1 : 0;
  return n;
}

/// The parse error text of a result document (empty when it parses).
std::string errorOf(const json& j, const std::string& file) {
  try {
    parseResultDocument(j.dump(), file);
  } catch (const ResultFormatError& e) {
    return e.what();
  }
  return "";
}

/// Edits the vsnc_wall result document and returns the parse error text.
std::string errorAfter(const std::function<void(json&)>& edit) {
  json j = json::parse(wallText());
  edit(j);
  return errorOf(j, "bad.json");
}

}  // namespace

TEST(RenderDocument, ReadsTheWallScene) {
  const ResultDocument doc = parseResultDocument(wallText(), "wall.json");
  ASSERT_EQ(doc.steps.size(), 8u);
  ASSERT_EQ(doc.sections.size(), 4u);
  EXPECT_EQ(doc.sections[1].notches.size(), 4u);
  ASSERT_EQ(doc.environment.size(), 2u);
  EXPECT_TRUE(doc.environment[0].drawable);
  EXPECT_GT(doc.steps.back().contacts.at(1).magnitude, 0.1);  // the flat wall stops the tip
}

TEST(RenderImage, HasTheRequestedSize) {
  const ResultDocument doc = parseResultDocument(wallText(), "wall.json");
  ViewOptions view;
  view.width = 320;
  view.height = 200;
  view.samples = 3;
  const Rendered r = renderStep(doc, 7, view);
  EXPECT_EQ(r.image.width, 320);
  EXPECT_EQ(r.image.height, 200);
  const std::vector<std::uint8_t> png = encodePng(r.image);
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png[1], 'P');
  const auto be32 = [&](std::size_t o) { return (png[o] << 24) | (png[o + 1] << 16) | (png[o + 2] << 8) | png[o + 3]; };
  EXPECT_EQ(be32(16), 320);  // IHDR width and height
  EXPECT_EQ(be32(20), 200);
}

TEST(RenderImage, RobotPixelsLieOnTheProjectedCentreline) {
  const ResultDocument doc = parseResultDocument(wallText(), "wall.json");
  for (std::size_t step : {0u, 7u}) {
    const Rendered r = renderStep(doc, step, idView());
    const StepFrames& st = doc.steps[step];
    std::size_t on_robot = 0;
    for (const Vec3& p : st.position) {
      // within 2 pixels: at a cut the centreline can lie in the gap of the notch (the cut passes the centre)
      bool hit = false;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const Layer l = layerAt(r, r.camera.project(p) + Eigen::Vector2d(dx, dy));
          hit = hit || l == Layer::Robot || l == Layer::Tip;
        }
      on_robot += hit ? 1 : 0;
    }
    EXPECT_GE(on_robot, st.position.size() * 95 / 100) << "step " << step;
    // and far from the centreline there is no robot: the image corners
    EXPECT_EQ(layerAt(r, {2.0, 2.0}), Layer::Background);
    EXPECT_EQ(layerAt(r, {397.0, 297.0}), Layer::Background);
  }
}

TEST(RenderImage, ArrowPixelsWhereTheContactsAre) {
  const ResultDocument doc = parseResultDocument(wallText(), "wall.json");
  const Rendered r = renderStep(doc, 7, idView());
  const StepFrames& st = doc.steps[7];
  const SequenceGeometry geo(doc, nullptr);
  const Centreline line(st);
  std::size_t arrows = 0;
  for (const ContactForce& c : st.contacts) {
    if (!(c.magnitude > 0.0)) continue;
    ++arrows;
    const Vec3 dir = c.force / c.magnitude;
    const Vec3 head = line.position(*c.location) - doc.outerRadiusAt(*c.location) * dir;
    const Vec3 tail = head - dir * c.magnitude * geo.forceScale();
    for (double t : {0.2, 0.5, 0.8}) EXPECT_EQ(layerAt(r, r.camera.project(tail + t * (head - tail))), Layer::Arrow) << t;
  }
  EXPECT_EQ(arrows, 1u);
  EXPECT_GT(countLayer(r.image, Layer::Arrow), 50u);
  // No contact in the first step of vsnc.yaml's free bend: no arrow pixels at all.
  const ResultDocument free_doc = parseResultDocument(freeText(), "vsnc.json");
  EXPECT_EQ(countLayer(renderStep(free_doc, 0, idView()).image, Layer::Arrow), 0u);
}

TEST(RenderImage, NoRobotPixelsInAnEmptyScene) {
  json j = json::parse(wallText());
  for (json& st : j["steps"]) {  // no converged step: nothing of the robot is known
    for (const char* k : {"shape", "tip", "base", "cables", "cable", "strain", "contacts", "residual"}) st.erase(k);
    st["converged"] = false;
    st["status"] = "not converged: test";
  }
  const ResultDocument doc = parseResultDocument(j.dump(), "empty.json");
  const Rendered r = renderStep(doc, 3, idView());
  EXPECT_EQ(countLayer(r.image, Layer::Robot), 0u);
  EXPECT_EQ(countLayer(r.image, Layer::Tip), 0u);
  EXPECT_EQ(countLayer(r.image, Layer::Arrow), 0u);
  EXPECT_GT(countLayer(r.image, Layer::Constraint), 0u);  // the corner marker is still drawn
  j["environment"] = json::array();
  const Rendered none = renderStep(parseResultDocument(j.dump(), "empty.json"), 0, idView());
  EXPECT_EQ(countLayer(none.image, Layer::Background), 400u * 300u);
}

TEST(RenderImage, TwoRendersOfTheSameInputAreByteIdentical) {
  const ResultDocument doc = parseResultDocument(wallText(), "wall.json");
  ViewOptions view;
  view.width = 512;
  view.height = 384;
  const std::vector<std::uint8_t> a = encodePng(renderStep(doc, 5, view).image);
  const ResultDocument again = parseResultDocument(wallText(), "wall.json");
  const std::vector<std::uint8_t> b = encodePng(renderStep(again, 5, view).image);
  EXPECT_EQ(a, b);
}

TEST(RenderImage, NotchesAndTruthChangeThePicture) {
  const ResultDocument doc = parseResultDocument(wallText(), "wall.json");
  ViewOptions view;
  view.width = 400;
  view.height = 300;
  ContentOptions plain;
  plain.notches = false;
  const Image with = renderStep(doc, 7, view).image;
  EXPECT_NE(with.rgb, renderStep(doc, 7, view, nullptr, plain).image.rgb);
  const ResultDocument truth = parseResultDocument(wallText(), "truth.json");
  EXPECT_NE(with.rgb, renderStep(doc, 7, view, &truth).image.rgb);
  const auto e = shapeError(doc.steps[7], truth.steps[7]);
  ASSERT_TRUE(e);
  EXPECT_LT(e->second, 1e-12);
  EXPECT_GT(shapeError(doc.steps[7], truth.steps[0])->second, 1e-4);
}

// An experiment's measured centreline points (render --measurement, docs/rendering.md) are drawn as beads
// where they are: one off the robot by 2 mm shows its translucent cyan at its projection (over the white
// background: blue and green well above red), where the frame without it shows the background.
TEST(RenderImage, MeasuredPointsAreDrawnWhereTheyAre) {
  ResultDocument doc = parseResultDocument(freeText(), "vsnc.json");
  const StepFrames& st = doc.steps[5];
  const Vec3 off = st.position[st.position.size() / 2] + 2e-3 * Vec3::UnitX();
  json steps = json::array();
  for (std::size_t i = 0; i < doc.steps.size(); ++i)
    steps.push_back(i == 5 ? json{{"shape", {{{"position", {off.x(), off.y(), off.z()}}}}}} : json::object());
  const std::string path = (std::filesystem::temp_directory_path() / "contactrod_render_measurement.json").string();
  std::ofstream(path) << json{{"format", "contactrod-measurement"}, {"format_version", 1}, {"steps", steps}}.dump();
  ViewOptions view = idView();
  view.id_image = false;
  view.labels = false;
  auto colourAt = [](const Rendered& r, const Vec3& p) {
    const Eigen::Vector2d px = r.camera.project(p);
    return r.image.pixel(static_cast<int>(px.x()), static_cast<int>(px.y()));
  };
  const auto before = colourAt(renderStep(doc, 5, view), off);
  attachMeasurement(doc, path);
  ASSERT_EQ(doc.steps[5].measured_shape.size(), 1u);
  EXPECT_TRUE(doc.steps[4].measured_shape.empty());
  const auto after = colourAt(renderStep(doc, 5, view), off);
  EXPECT_EQ(before, (std::array<std::uint8_t, 3>{255, 255, 255}));
  EXPECT_GT(after[1], after[0] + 60);
  EXPECT_GT(after[2], after[0] + 60);
  const FrameGeometry f = SequenceGeometry(doc, nullptr).frame(5);
  EXPECT_TRUE(std::any_of(f.legend.begin(), f.legend.end(), [](const auto& e) { return e.first == "measured shape"; }));
  // A measurement of another step count is refused, naming the file.
  std::ofstream(path) << json{{"format", "contactrod-measurement"}, {"steps", json::array({json::object()})}}.dump();
  try {
    attachMeasurement(doc, path);
    ADD_FAILURE() << "a measurement of one step was attached to " << doc.steps.size();
  } catch (const ResultFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("contactrod_render_measurement.json: steps: has 1 steps"), std::string::npos)
        << e.what();
  }
}

// What compare refuses in a measurement, render refuses too (it drew them, exit 0): an arc length or a
// location off the robot, a wall the step does not have, a point farther than 10 km (a blank picture).
// A dense measurement is drawn as at most 500 beads (100 000 points took 6 GB for one frame).
TEST(RenderImage, MeasurementsAreCheckedAgainstTheResultAndDenseOnesThinned) {
  ResultDocument doc = parseResultDocument(wallText(), "vsnc_wall.json");
  const std::string path = (std::filesystem::temp_directory_path() / "contactrod_render_measurement_bad.json").string();
  auto attach = [&](const json& step0) {
    json steps = json::array();
    for (std::size_t i = 0; i < doc.steps.size(); ++i) steps.push_back(i == 0 ? step0 : json::object());
    std::ofstream(path) << json{{"format", "contactrod-measurement"}, {"steps", steps}}.dump();
    try {
      attachMeasurement(doc, path);
    } catch (const ResultFormatError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"shape", {{{"s", 5.0}, {"position", {0, 0, 0.01}}}}}}, "steps[0].shape[0].s: off the robot"},
      {{{"contacts", {{{"constraint", "wall"}, {"magnitude", 0.1}, {"location", 9.0}}}}},
       "steps[0].contacts[0].location: off the robot"},
      {{{"contacts", {{{"constraint", "nowhere"}, {"magnitude", 0.1}}}}},
       "steps[0].contacts[0].constraint: 'nowhere' is no wall"},
      {{{"shape", {{{"position", {1e308, 0, 0}}}}}}, "steps[0].shape[0].position: farther than 10 km"},
  };
  for (const auto& [step0, expected] : cases) EXPECT_NE(attach(step0).find(expected), std::string::npos) << attach(step0);
  json dense = json::array();
  for (int k = 0; k < 2000; ++k) dense.push_back({{"position", {0.0, 0.0, 1e-5 * k}}});
  dense.back() = {{"position", {5e-3, 0.0, 0.0}}};  // the last point apart from the others
  ASSERT_EQ(attach({{"shape", dense}}), "");
  const FrameGeometry f = SequenceGeometry(doc, nullptr).frame(0);
  const auto beads = std::find_if(f.parts.begin(), f.parts.end(), [](const Part& p) { return p.name == "measured shape"; });
  ASSERT_NE(beads, f.parts.end());
  ASSERT_EQ(attach({{"shape", json::array({dense[0]})}}), "");
  const FrameGeometry one = SequenceGeometry(doc, nullptr).frame(0);
  const auto bead = std::find_if(one.parts.begin(), one.parts.end(), [](const Part& p) { return p.name == "measured shape"; });
  EXPECT_EQ(beads->mesh.triangleCount(), 500 * bead->mesh.triangleCount());
  // The last point (often the tip) is among them.
  const Vec3 last(5e-3, 0.0, 0.0);
  EXPECT_TRUE(std::any_of(beads->mesh.positions.begin(), beads->mesh.positions.end(),
                          [&](const Vec3& v) { return (v - last).norm() < 1.4 * doc.outerRadiusAt(doc.length); }));
  EXPECT_FALSE(std::any_of(bead->mesh.positions.begin(), bead->mesh.positions.end(),
                           [&](const Vec3& v) { return (v - last).norm() < 1.4 * doc.outerRadiusAt(doc.length); }));
}

TEST(RenderImage, CurvedConstraintsAreDrawnAsPatches) {
  json j = json::parse(wallText());
  j["environment"] = json::parse(R"([
    {"id": "vessel", "type": "cylinder", "axis_point": [0, 0, 0], "axis_direction": [0, 0, 1], "radius": 0.012,
     "side": "inside", "region": null},
    {"id": "bulge", "type": "sphere", "centre": [0.008, 0, 0.02], "radius": 0.003, "side": "outside", "region": null},
    {"id": "bend", "type": "quadric", "A": [[1, 0, 0], [0, 1, 0], [0, 0, 0]], "c": -2.0e-4, "free_side": -1,
     "region": null}])");
  const ResultDocument doc = parseResultDocument(j.dump(), "curved.json");
  const SequenceGeometry geo(doc, nullptr);
  const FrameGeometry frame = geo.frame(7);
  std::size_t patches = 0;
  for (const Part& p : frame.parts)
    if (p.layer == Layer::Constraint) {
      ++patches;
      EXPECT_TRUE(p.transparent);
      EXPECT_GT(p.mesh.triangleCount(), 100u) << p.name;
    }
  EXPECT_EQ(patches, 3u);
  // Cylinder patch vertices lie on the cylinder.
  for (const Part& p : frame.parts) {
    if (p.name != "constraint vessel") continue;
    for (const Vec3& v : p.mesh.positions) EXPECT_NEAR(std::hypot(v.x(), v.y()), 0.012, 2e-5);
  }
}

TEST(RenderDocument, MalformedFilesNameTheField) {
  EXPECT_NE(errorAfter([](json& j) { j["steps"][2]["shape"]["position"][3] = {1.0, 2.0}; }).find("bad.json: steps[2].shape.position[3]: expected an array of 3 numbers"), std::string::npos);
  EXPECT_NE(errorAfter([](json& j) { j["robot"].erase("geometry"); }).find("bad.json: robot.geometry: missing"), std::string::npos);
  EXPECT_NE(errorAfter([](json& j) { j["steps"][0]["contacts"][0]["magnitude"] = "big"; }).find("steps[0].contacts[0].magnitude: expected a number"), std::string::npos);
  EXPECT_NE(errorAfter([](json& j) { j["environment"][1]["normal"] = {0, 0, 0}; }).find("environment[1]"), std::string::npos);
  EXPECT_NE(errorAfter([](json& j) { j["format"] = "something"; }).find("format"), std::string::npos);
  EXPECT_NE(errorAfter([](json& j) { j["steps"][1]["shape"]["s"][4] = 0.0; }).find("steps[1].shape.s[4]"), std::string::npos);
  EXPECT_EQ(errorAfter([](json&) {}), "");
  try {
    parseResultDocument("{not json", "x.json");
    FAIL();
  } catch (const ResultFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("x.json: not valid JSON"), std::string::npos);
  }
  // A number beyond double's range was an internal error; a position so far the framing overflows drew a
  // blank picture (session 25's audit).
  try {
    parseResultDocument("{\"format\": \"contactrod-result\", \"x\": 1e400}", "x.json");
    FAIL();
  } catch (const ResultFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("x.json: not valid JSON"), std::string::npos) << e.what();
  }
  EXPECT_NE(errorAfter([](json& j) { j["steps"][2]["shape"]["position"][3] = {1e308, 0.0, 0.0}; })
                .find("steps[2].shape.position[3]: farther than 10 km from the origin"),
            std::string::npos);
  EXPECT_THROW(readResultDocument("/nonexistent/result.json"), ResultFormatError);
}

// A folder stands for its result.json (what simulate and estimate write into -o), and one without it is
// named in the error.
TEST(RenderDocument, AFolderNamesTheResultFileInIt) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("contactrod-doc-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  try {
    readResultDocument(dir.string());
    ADD_FAILURE() << "an empty folder was read";
  } catch (const ResultFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("a folder without result.json"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "result.json") << wallText();
  EXPECT_EQ(readResultDocument(dir.string()).steps.size(), parseResultDocument(wallText(), "wall.json").steps.size());
  std::filesystem::remove_all(dir);
}

TEST(RenderDocument, UnknownWallKindsAreKeptButNotDrawn) {
  json j = json::parse(wallText());
  j["environment"].push_back({{"id", "aorta"}, {"type", "voxels"}, {"file", "aorta.raw"}, {"region", nullptr}});
  const ResultDocument doc = parseResultDocument(j.dump(), "mesh.json");
  ASSERT_EQ(doc.environment.size(), 3u);
  const SequenceGeometry geo(doc, nullptr);
  EXPECT_EQ(geo.undrawnWalls(), std::vector<std::string>{"aorta"});
}

TEST(RenderPlot, ForcesPerConstraintWithTheSigmaBand) {
  json j = json::parse(wallText());
  for (json& st : j["steps"]) st["contacts"][1]["magnitude_std"] = 0.02;
  const ResultDocument doc = parseResultDocument(j.dump(), "est.json");
  const PlotSpec spec = forcePlot(doc);
  ASSERT_EQ(spec.series.size(), 2u);
  EXPECT_EQ(spec.series[0].name, "corner");
  EXPECT_TRUE(spec.series[0].lo.empty());
  ASSERT_EQ(spec.series[1].hi.size(), 8u);
  EXPECT_NEAR(spec.series[1].hi[7] - spec.series[1].y[7], 20.0, 1e-9);  // mN
  const Image img = linePlot(spec);
  EXPECT_EQ(img.width, spec.width);
  EXPECT_EQ(img.height, spec.height);
  const PlotSpec err = shapeErrorPlot(doc, doc);
  ASSERT_EQ(err.series.size(), 2u);
  EXPECT_NEAR(err.series[1].y[4], 0.0, 1e-9);
}

TEST(RenderExport, GltfAndPlyHoldTheRobotTheArrowsAndTheCentreline) {
  const ResultDocument doc = parseResultDocument(wallText(), "wall.json");
  const SequenceGeometry geo(doc, nullptr);
  const FrameGeometry frame = geo.frame(7);
  std::size_t vertices = 0, triangles = 0;
  for (const Part& p : frame.parts)
    if (p.layer == Layer::Robot || p.layer == Layer::Arrow) {
      vertices += p.mesh.positions.size();
      triangles += p.mesh.triangleCount();
    }
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("contactrod-export-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  exportGltf(frame, (dir / "s.glb").string());
  exportPly(frame, (dir / "s.ply").string(), (dir / "c.ply").string());
  Assimp::Importer imp;
  const aiScene* g = imp.ReadFile((dir / "s.glb").string(), 0);
  ASSERT_TRUE(g) << imp.GetErrorString();
  std::size_t gv = 0, lines = 0;
  for (unsigned i = 0; i < g->mNumMeshes; ++i) {
    gv += g->mMeshes[i]->mPrimitiveTypes & aiPrimitiveType_TRIANGLE ? g->mMeshes[i]->mNumFaces : 0;
    lines += g->mMeshes[i]->mPrimitiveTypes & aiPrimitiveType_LINE ? 1 : 0;
  }
  EXPECT_EQ(gv, triangles);
  EXPECT_EQ(lines, 1u);
  std::ifstream ply(dir / "s.ply", std::ios::binary);
  std::string header, line;
  while (std::getline(ply, line) && line != "end_header") header += line + "\n";
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos) << header;
  EXPECT_NE(header.find("element vertex " + std::to_string(vertices) + "\n"), std::string::npos) << header;
  EXPECT_NE(header.find("property uchar red"), std::string::npos) << header;
  Assimp::Importer imp2;
  const aiScene* p = imp2.ReadFile((dir / "s.ply").string(), 0);
  ASSERT_TRUE(p) << imp2.GetErrorString();
  ASSERT_EQ(p->mNumMeshes, 1u);
  EXPECT_TRUE(p->mMeshes[0]->HasVertexColors(0));
  std::ifstream cl(dir / "c.ply");
  std::stringstream cs;
  cs << cl.rdbuf();
  const std::size_t nodes = doc.steps[7].position.size();
  EXPECT_NE(cs.str().find("element vertex " + std::to_string(nodes) + "\n"), std::string::npos) << cs.str().substr(0, 300);
  EXPECT_NE(cs.str().find("element edge " + std::to_string(nodes - 1) + "\n"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// ---- vessel wall meshes (type: mesh) ------------------------------------------------------------------------

namespace {

/// A folder for the test's mesh files, removed when the program ends.
struct MeshFolder {
  std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("contactrod-render-mesh-" + std::to_string(::getpid()));
  MeshFolder() { std::filesystem::create_directories(path); }
  ~MeshFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

const std::filesystem::path& meshFolder() {
  static const MeshFolder folder;
  return folder.path;
}

/// An open tube (ASCII STL, mm) of radius 9 mm about the vertical line x = 3 mm, y = 0, z in [-10, 45] mm: it
/// holds every shape of the free bend of vsnc.yaml (x in [0, 6.2] mm, z in [0, 26] mm) and reaches past the box
/// the walls are cut to at both ends.
std::string tubeStl() {
  const std::filesystem::path path = meshFolder() / "tube.stl";
  if (std::filesystem::exists(path)) return path.string();
  std::ofstream out(path);
  out << "solid tube\n";
  const int sides = 48, rings = 22;
  auto corner = [&](int j, int k) {
    const double a = 2.0 * 3.14159265358979323846 * j / sides;
    return Vec3(3.0 + 9.0 * std::cos(a), 9.0 * std::sin(a), -10.0 + 55.0 * k / rings);
  };
  auto facet = [&](const Vec3& a, const Vec3& b, const Vec3& c) {
    out << "facet normal 0 0 0\nouter loop\n";
    for (const Vec3* v : {&a, &b, &c}) out << "vertex " << v->x() << " " << v->y() << " " << v->z() << "\n";
    out << "endloop\nendfacet\n";
  };
  for (int k = 0; k < rings; ++k)
    for (int j = 0; j < sides; ++j) {
      facet(corner(j, k), corner(j + 1, k), corner(j + 1, k + 1));
      facet(corner(j, k), corner(j + 1, k + 1), corner(j, k + 1));
    }
  out << "endsolid tube\n";
  return path.string();
}

/// The free bend of vsnc.yaml inside the tube, as a result.json with a mesh wall names it: `file` as the run saw
/// it and `resolved.file` absolute.
json tubeResult(const std::string& file, const std::string& resolved) {
  json j = json::parse(freeText());
  json wall = {{"id", "vessel"}, {"type", "mesh"}, {"file", file}, {"scale", 1e-3}, {"region", nullptr}};
  if (!resolved.empty()) wall["resolved"] = {{"file", resolved}};
  j["environment"] = json::array({wall});
  return j;
}

/// Colour render without text (so that only geometry colours the pixels).
Rendered colourStep(const ResultDocument& doc, std::size_t step) {
  ViewOptions view;
  view.width = 400;
  view.height = 300;
  view.samples = 1;
  view.labels = false;
  return renderStep(doc, step, view);
}

}  // namespace

TEST(RenderMeshWall, TheMeshIsReadFromResolvedFileOrFile) {
  const std::string tube = tubeStl();
  // `file` is relative to another working directory: the absolute path of the run finds the mesh.
  const ResultDocument doc = parseResultDocument(tubeResult("elsewhere/tube.stl", tube).dump(), "mesh.json");
  ASSERT_EQ(doc.environment.size(), 1u);
  ASSERT_TRUE(doc.environment[0].mesh);
  EXPECT_EQ(doc.environment[0].mesh->path, tube);
  EXPECT_EQ(doc.environment[0].mesh->triangles.size(), 48u * 22u * 2u);  // the wall, without the caps
  double r_min = 1.0, r_max = 0.0;
  for (const Vec3& v : doc.environment[0].mesh->vertices) {
    r_min = std::min(r_min, std::hypot(v.x() - 3e-3, v.y()));
    r_max = std::max(r_max, std::hypot(v.x() - 3e-3, v.y()));
  }
  EXPECT_NEAR(r_min, 9e-3, 1e-7);  // scaled to metres (the file has 6 digits)
  EXPECT_NEAR(r_max, 9e-3, 1e-7);
  // An older result without `resolved`: `file` as written.
  EXPECT_TRUE(parseResultDocument(tubeResult(tube, "").dump(), "mesh.json").environment[0].mesh);
  // A resolved path that no longer exists: `file` is tried next.
  EXPECT_TRUE(parseResultDocument(tubeResult(tube, "/nonexistent/tube.stl").dump(), "mesh.json").environment[0].mesh);
}

TEST(RenderMeshWall, MissingOrBrokenMeshesNameTheField) {
  EXPECT_NE(errorOf(tubeResult("gone/tube.stl", "/nonexistent/tube.stl"), "mesh.json")
                .find("mesh.json: environment[0].file: the mesh file gone/tube.stl does not exist (nor /nonexistent/tube.stl)"),
            std::string::npos)
      << errorOf(tubeResult("gone/tube.stl", "/nonexistent/tube.stl"), "mesh.json");
  const std::filesystem::path garbage = meshFolder() / "garbage.stl";
  std::ofstream(garbage) << "solid nothing\nthis is not a facet\n";
  EXPECT_NE(errorOf(tubeResult(garbage.string(), ""), "mesh.json").find("mesh.json: environment[0].file: the mesh cannot be used: "),
            std::string::npos)
      << errorOf(tubeResult(garbage.string(), ""), "mesh.json");
  json no_scale = tubeResult(tubeStl(), "");
  no_scale["environment"][0].erase("scale");
  EXPECT_NE(errorOf(no_scale, "mesh.json").find("mesh.json: environment[0].scale: missing"), std::string::npos) << errorOf(no_scale, "mesh.json");
}

TEST(RenderMeshWall, TheWallIsCutToTheWallBox) {
  const ResultDocument doc = parseResultDocument(tubeResult(tubeStl(), "").dump(), "mesh.json");
  const SequenceGeometry geo(doc, nullptr);
  EXPECT_TRUE(geo.undrawnWalls().empty());
  const FrameGeometry frame = geo.frame(0);
  const Part* wall = nullptr;
  for (const Part& p : frame.parts)
    if (p.layer == Layer::Wall) wall = &p;
  ASSERT_NE(wall, nullptr);
  EXPECT_TRUE(wall->transparent);
  EXPECT_EQ(wall->name, "wall vessel");
  const Box& box = geo.wallBox();
  Box seen;
  for (const Vec3& v : wall->mesh.positions) {
    seen.add(v);
    EXPECT_NEAR(std::hypot(v.x() - 3e-3, v.y()), 9e-3, 1e-4);  // on the tube (a cut lies on a chord)
  }
  // The tube reaches past the box at both ends: it is cut exactly at the box's faces.
  EXPECT_NEAR(seen.lo.z(), box.lo.z(), 1e-12);
  EXPECT_NEAR(seen.hi.z(), box.hi.z(), 1e-12);
  EXPECT_GE(seen.lo.x(), box.lo.x() - 1e-12);
  EXPECT_LE(seen.hi.y(), box.hi.y() + 1e-12);
  bool legend = false;
  for (const auto& entry : frame.legend) legend = legend || entry.first == "vessel wall";
  EXPECT_TRUE(legend);
}

TEST(RenderMeshWall, WallPixelsAreBlendedAndTheRobotShowsThrough) {
  const ResultDocument doc = parseResultDocument(tubeResult(tubeStl(), "").dump(), "mesh.json");
  ResultDocument bare = doc;
  bare.environment.clear();
  const Rendered with = colourStep(doc, 0), without = colourStep(bare, 0);
  // Beside the robot, where only the tube projects: the background tinted by the wall.
  const Eigen::Vector3d axis(3e-3, 0.0, 13e-3);
  for (double side : {-1.0, 1.0}) {
    const Eigen::Vector2d px = with.camera.project(axis + side * 6e-3 * with.camera.right());
    const auto c = with.image.pixel(static_cast<int>(px.x()), static_cast<int>(px.y()));
    const auto c0 = without.image.pixel(static_cast<int>(px.x()), static_cast<int>(px.y()));
    EXPECT_EQ(c0, (std::array<std::uint8_t, 3>{255, 255, 255})) << side;
    EXPECT_LT(c[1], 250) << side;         // not the background
    EXPECT_GT(c[0], c[1] + 4) << side;    // pink: the wall colour blended over white
    EXPECT_GT(c[1], 150) << side;         // and still light: semi-transparent
  }
  // Where the robot is (id image), the picture is the robot seen through the front wall: changed by the wall, but
  // much less than an opaque wall would change it.
  const Rendered id = renderStep(doc, 0, idView());
  double diff = 0.0, brightness = 0.0;
  std::size_t n = 0;
  for (int y = 0; y < 300; ++y)
    for (int x = 0; x < 400; ++x) {
      if (layerOfIdPixel(id.image.pixel(x, y)) != Layer::Robot) continue;
      const auto c = with.image.pixel(x, y), c0 = without.image.pixel(x, y);
      for (int k = 0; k < 3; ++k) {
        diff += std::abs(c[static_cast<std::size_t>(k)] - c0[static_cast<std::size_t>(k)]) / 3.0;
        brightness += c[static_cast<std::size_t>(k)] / 3.0;
      }
      ++n;
    }
  ASSERT_GT(n, 300u);
  const double pixels = static_cast<double>(n);
  // Measured: 12 levels and 149; with an opaque wall 49 and 176.
  EXPECT_GT(diff / pixels, 2.0);   // the front wall is drawn over the robot
  EXPECT_LT(diff / pixels, 30.0);  // but the robot shows through
  EXPECT_LT(brightness / pixels, 165.0);
}

TEST(RenderMeshWall, TheSameInputGivesTheSameBytes) {
  const std::string text = tubeResult(tubeStl(), "").dump();
  ViewOptions view;
  view.width = 400;
  view.height = 300;
  const std::vector<std::uint8_t> a = encodePng(renderStep(parseResultDocument(text, "a.json"), 21, view).image);
  const std::vector<std::uint8_t> b = encodePng(renderStep(parseResultDocument(text, "b.json"), 21, view).image);
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, b);
}
