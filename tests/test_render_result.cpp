// The keys result.json carries for drawing (docs/result-format.md): robot.geometry and environment.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "contactrod/scenes/result_io.hpp"
#include "contactrod/scenes/scene.hpp"

using namespace contactrod;
using nlohmann::json;

namespace {

json resultOf(const Scene& scene) {
  const Robot robot = Robot::build(scene.robot);
  return json::parse(resultJson(RunInfo{"simulate", "scene.yaml", false}, scene, robot, {}));
}

}  // namespace

TEST(ResultGeometry, SectionsCoverTheRobotWithTheirNotchCuts) {
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc_wall.yaml");
  const json doc = resultOf(scene);
  const json& sections = doc.at("robot").at("geometry").at("sections");
  ASSERT_EQ(sections.size(), 4u);
  const double L = doc.at("robot").at("length").get<double>();
  EXPECT_EQ(sections[0].at("name"), "transition");
  EXPECT_EQ(sections[0].at("kind"), "tube");
  EXPECT_DOUBLE_EQ(sections[0].at("s")[0].get<double>(), 0.0);
  EXPECT_NEAR(sections[0].at("s")[1].get<double>(), 13.0e-3, 1e-15);
  EXPECT_TRUE(sections[0].at("notches").empty());
  EXPECT_NEAR(sections.back().at("s")[1].get<double>(), L, 1e-15);
  const double depths[] = {0.0, 1.50e-3, 1.55e-3, 1.60e-3};
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const json& sec = sections[i];
    EXPECT_DOUBLE_EQ(sec.at("outer_radius").get<double>(), 0.9e-3);
    EXPECT_DOUBLE_EQ(sec.at("inner_radius").get<double>(), 0.7e-3);
    EXPECT_EQ(sec.at("cut_side_body"), json::array({1.0, 0.0, 0.0}));
    if (i > 0) {
      EXPECT_NEAR(sec.at("s")[0].get<double>(), sections[i - 1].at("s")[1].get<double>(), 1e-15);
      EXPECT_EQ(sec.at("kind"), "notched");
      ASSERT_EQ(sec.at("notches").size(), 4u);
      double last = sec.at("s")[0].get<double>();
      for (const json& cut : sec.at("notches")) {
        ASSERT_EQ(cut.size(), 3u);
        EXPECT_NEAR(cut[1].get<double>() - cut[0].get<double>(), 0.6e-3, 1e-12);  // height
        EXPECT_DOUBLE_EQ(cut[2].get<double>(), depths[i]);
        EXPECT_GT(cut[0].get<double>(), last);  // c/2 (or c) of uncut tube before each cut
        last = cut[1].get<double>();
      }
      EXPECT_GT(sec.at("s")[1].get<double>(), last);
    }
  }
}

TEST(ResultEnvironment, EveryWallIsEchoedWithItsParameters) {
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc_wall.yaml");
  const json env = resultOf(scene).at("environment");
  ASSERT_EQ(env.size(), 2u);
  EXPECT_EQ(env[0].at("id"), "corner");
  EXPECT_EQ(env[0].at("type"), "point");
  EXPECT_EQ(env[0].at("position"), json::array({3.2e-3, 0.0, 16.2e-3}));
  EXPECT_EQ(env[0].at("region"), json::array({0.013, 0.02608}));
  EXPECT_EQ(env[1].at("type"), "plane");
  EXPECT_EQ(env[1].at("point"), json::array({5.0e-3, 0.0, 0.0}));
  EXPECT_EQ(env[1].at("normal"), json::array({-1.0, 0.0, 0.0}));
}

TEST(ResultEnvironment, MatricesOptionsAndNoRegion) {
  Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  EXPECT_TRUE(resultOf(scene).at("environment").empty());
  ConstraintDescription q;
  q.kind = "quadric";
  q.id = "bend";
  q.matrices["A"] << 1, 0, 0, 0, 2, 0, 0, 0, 0;
  q.scalars["c"] = -1e-4;
  q.scalars["free_side"] = -1;
  q.options["distance"] = "first_order";
  ConstraintDescription s;
  s.kind = "sphere";
  s.id = "ball";
  s.vectors["centre"] = Eigen::Vector3d(0, 0, 0.03);
  s.scalars["radius"] = 2e-3;
  s.options["side"] = "outside";
  scene.environment = {q, s};
  const json env = resultOf(scene).at("environment");
  ASSERT_EQ(env.size(), 2u);
  EXPECT_TRUE(env[0].at("region").is_null());
  EXPECT_EQ(env[0].at("A"), json::parse("[[1.0,0.0,0.0],[0.0,2.0,0.0],[0.0,0.0,0.0]]"));
  EXPECT_DOUBLE_EQ(env[0].at("c").get<double>(), -1e-4);
  EXPECT_DOUBLE_EQ(env[0].at("free_side").get<double>(), -1.0);
  EXPECT_EQ(env[0].at("distance"), "first_order");
  EXPECT_EQ(env[1].at("side"), "outside");
  EXPECT_DOUBLE_EQ(env[1].at("radius").get<double>(), 2e-3);
}
