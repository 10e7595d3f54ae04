// The renderer (render/): what is drawn lands where it should, images are deterministic and of the requested
// size, malformed result files are refused naming the field, plots and 3-D export (docs/rendering.md).
#include <gtest/gtest.h>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "contactrod/render/export.hpp"
#include "contactrod/render/plot.hpp"
#include "contactrod/render/renderer.hpp"
#include "contactrod/render/result_document.hpp"
#include "contactrod/render/scene_geometry.hpp"
#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/navigation_solver.hpp"

using namespace contactrod;
using namespace contactrod::render;
using nlohmann::json;

namespace {

/// result.json text of a scene file, solved here (no timing: deterministic).
std::string solveScene(const std::string& name) {
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/" + name);
  const Robot robot = Robot::build(scene.robot);
  const auto walls = makeConstraints(scene.environment);
  std::vector<const WallConstraint*> list;
  for (const auto& w : walls) list.push_back(w.get());
  ForwardOptions options;
  options.max_step = scene.solver.max_step;
  options.tolerance = scene.solver.tolerance;
  ContactOptions contact;
  contact.spacing = scene.solver.contact_spacing;
  NavigationSolver solver(robot, options, list, contact);
  std::vector<StepResult> steps;
  const std::vector<LoadCase> cases = loadCases(scene);
  for (std::size_t i = 0; i < cases.size(); ++i) steps.push_back({scene.steps[i].label, cases[i], solver.step(cases[i])});
  return resultJson(RunInfo{"simulate", name, false}, scene, robot, steps);
}

const std::string& wallText() {
  static const std::string text = solveScene("vsnc_wall.yaml");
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

/// Edits a result document and returns the parse error text (empty when it parses).
std::string errorAfter(const std::function<void(json&)>& edit) {
  json j = json::parse(wallText());
  edit(j);
  try {
    parseResultDocument(j.dump(), "bad.json");
  } catch (const ResultFormatError& e) {
    return e.what();
  }
  return "";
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
  const ResultDocument free_doc = parseResultDocument(solveScene("vsnc.yaml"), "vsnc.json");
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
  EXPECT_THROW(readResultDocument("/nonexistent/result.json"), ResultFormatError);
}

TEST(RenderDocument, UnknownWallKindsAreKeptButNotDrawn) {
  json j = json::parse(wallText());
  j["environment"].push_back({{"id", "aorta"}, {"type", "mesh"}, {"file", "aorta.stl"}, {"region", nullptr}});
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
