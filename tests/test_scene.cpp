// Scene files: the parsed values, the ramp form, the load cases built from steps, and above all that every
// bad input is rejected with a SceneError naming the right field and line (docs/scene-format.md).
#include <gtest/gtest.h>

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "contactrod/scenes/scene.hpp"

namespace contactrod {
namespace {

// A small valid scene that the rejection tests mutate one line at a time. L = 0.01 + 4*(0.6+0.49) mm.
const std::string kMinimal = R"yaml(name: minimal
robot:
  material: {type: linear, youngs_modulus: 60e9}
  sections:
    - {type: tube, length: 0.01, outer_diameter: 1.8e-3, inner_diameter: 1.4e-3}
    - type: notched
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
      notch: {count: 4, depth: 1.5e-3, height: 0.6e-3, spacing: 0.49e-3}
  cables:
    - offset: [0.7e-3, 0]
steps:
  - tension: 1.0
)yaml";
constexpr double kMinimalLength = 0.01 + 4 * (0.6e-3 + 0.49e-3);

// 1-based line of the first line of `text` that contains `needle`: expected error lines are derived
// from the literal itself so that editing a literal cannot silently desynchronise a test.
int lineOf(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << "test literal lacks: " << needle;
  if (at == std::string::npos) return -1;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test literal lacks: " << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The SceneError that parsing `yaml` must throw (a default one, after a test failure, when none is thrown).
SceneError errorOf(const std::string& yaml) {
  try {
    parseScene(yaml, "bad.yaml");
  } catch (const SceneError& e) {
    return e;
  }
  ADD_FAILURE() << "expected a SceneError for:\n" << yaml;
  return SceneError("", -1, -1, "", "");
}

// Parsing `yaml` fails at `field`, on the line holding `line_marker`, with `message_part` in the message.
void expectRejected(const std::string& yaml, const std::string& field, const std::string& line_marker,
                    const std::string& message_part = "") {
  SCOPED_TRACE("field " + field);
  const SceneError e = errorOf(yaml);
  EXPECT_EQ(e.field(), field) << e.what();
  EXPECT_EQ(e.line(), lineOf(yaml, line_marker)) << e.what();
  EXPECT_GE(e.column(), 1) << e.what();
  EXPECT_EQ(e.file(), "bad.yaml");
  EXPECT_EQ(std::string(e.what()).rfind("bad.yaml:", 0), 0u) << e.what();
  EXPECT_NE(e.message().find(message_part), std::string::npos) << e.what();
}

// ---- valid scenes ------------------------------------------------------------------------------------

const std::string kFull = R"yaml(name: full
description: every section kind, both materials, all optional blocks
robot:
  name: test robot
  material:
    type: superelastic
    poisson_ratio: 0.3
    loading: [[0, 0], [0.0125, 500e6], [0.06, 580e6], [0.09, 900e6]]
    unloading: [[0, 0], [0.005, 200e6], [0.055, 250e6], [0.09, 900e6]]
  sections:
    - name: shaft
      type: generic
      length: 0.05
      stiffness: {EI_x: 1.5, EI_y: 2.5, GJ: 1.0, EA: .inf, GA: 3e4}
      outer_radius: 1e-3
    - name: transition
      type: tube
      length: 0.013
      outer_diameter: 1.8e-3
      inner_diameter: 1.4e-3
      rest_curvature: [0, 1.5, 0]
      inextensible: true
      material: {type: linear, youngs_modulus: 41e9, poisson_ratio: 0.25}
    - name: A
      type: notched
      length: 5e-3
      outer_diameter: 1.8e-3
      inner_diameter: 0
      notch: {count: 4, depth: 1.5e-3, height: 0.6e-3, spacing: 0.49e-3, offset: 0.2e-3}
  cables:
    - name: main
      offset: [0.7e-3, 0]
      anchor: 0.06
      friction: 0.15
      routing: guide_spacing
      guide_spacing: 2e-3
    - offset: [-0.7e-3, 0.1e-3]
      routing: continuous
base:
  position: [0.1, -0.2, 0.3]
  quaternion_wxyz: [0.7071068, 0.7071068, 0, 0]
loads:
  tip_force: [0, 0, -0.01]
  tip_moment: [0.001, 0, 0]
  point_loads:
    - {s: 0.03, force: [0, -0.02, 0]}
solver: {max_step: 1e-4, tolerance: 1e-9}
steps:
  - label: rest
    tension: [0, 0]
  - tension: [1.5, 0.5]
    insertion: 0.002
    rotation: 0.5
    tip_force: [1, 2, 3]
    tip_moment: [4, 5, 6]
    point_loads: []
    branch: unloading
)yaml";

TEST(Scene, FullSceneParsesEveryField) {
  const Scene scene = parseScene(kFull, "full.yaml");
  EXPECT_EQ(scene.name, "full");
  EXPECT_EQ(scene.source_path, "full.yaml");
  EXPECT_NE(scene.description.find("every section kind"), std::string::npos);

  const RobotDescription& r = scene.robot;
  EXPECT_EQ(r.name, "test robot");
  EXPECT_EQ(r.material.kind, MaterialDescription::Kind::Superelastic);
  EXPECT_EQ(r.material.youngs_modulus, 0.0);
  EXPECT_DOUBLE_EQ(r.material.poisson_ratio, 0.3);
  ASSERT_EQ(r.material.loading.size(), 4u);
  EXPECT_DOUBLE_EQ(r.material.loading[1].strain, 0.0125);
  EXPECT_DOUBLE_EQ(r.material.loading[1].stress, 500e6);
  ASSERT_EQ(r.material.unloading.size(), 4u);
  EXPECT_DOUBLE_EQ(r.material.unloading[2].stress, 250e6);

  ASSERT_EQ(r.sections.size(), 3u);
  const SectionDescription& g = r.sections[0];
  EXPECT_EQ(g.kind, SectionDescription::Kind::Generic);
  EXPECT_EQ(g.name, "shaft");
  EXPECT_DOUBLE_EQ(g.length, 0.05);
  EXPECT_DOUBLE_EQ(g.EI_x, 1.5);
  EXPECT_DOUBLE_EQ(g.EI_y, 2.5);
  EXPECT_DOUBLE_EQ(g.GJ, 1.0);
  EXPECT_TRUE(std::isinf(g.EA));
  EXPECT_DOUBLE_EQ(g.GA, 3e4);
  EXPECT_DOUBLE_EQ(g.generic_outer_radius, 1e-3);
  EXPECT_FALSE(g.material.has_value());

  const SectionDescription& t = r.sections[1];
  EXPECT_EQ(t.kind, SectionDescription::Kind::Tube);
  EXPECT_DOUBLE_EQ(t.outer_diameter, 1.8e-3);
  EXPECT_DOUBLE_EQ(t.inner_diameter, 1.4e-3);
  EXPECT_TRUE(t.inextensible);
  EXPECT_EQ(t.rest_curvature, Eigen::Vector3d(0, 1.5, 0));
  ASSERT_TRUE(t.material.has_value());
  EXPECT_EQ(t.material->kind, MaterialDescription::Kind::Linear);
  EXPECT_DOUBLE_EQ(t.material->youngs_modulus, 41e9);
  EXPECT_DOUBLE_EQ(t.material->poisson_ratio, 0.25);

  const SectionDescription& n = r.sections[2];
  EXPECT_EQ(n.kind, SectionDescription::Kind::Notched);
  EXPECT_DOUBLE_EQ(n.length, 5e-3);
  EXPECT_EQ(n.inner_diameter, 0.0);
  EXPECT_EQ(n.notch_count, 4);
  EXPECT_DOUBLE_EQ(n.notch_depth, 1.5e-3);
  EXPECT_DOUBLE_EQ(n.notch_height, 0.6e-3);
  EXPECT_DOUBLE_EQ(n.notch_spacing, 0.49e-3);
  EXPECT_DOUBLE_EQ(n.notch_offset, 0.2e-3);
  EXPECT_FALSE(n.inextensible);

  ASSERT_EQ(r.cables.size(), 2u);
  EXPECT_EQ(r.cables[0].name, "main");
  EXPECT_EQ(r.cables[0].offset, Eigen::Vector2d(0.7e-3, 0));
  ASSERT_TRUE(r.cables[0].anchor_s.has_value());
  EXPECT_DOUBLE_EQ(*r.cables[0].anchor_s, 0.06);
  EXPECT_DOUBLE_EQ(r.cables[0].friction, 0.15);
  EXPECT_EQ(r.cables[0].routing, CableRouting::GuideSpacing);
  EXPECT_DOUBLE_EQ(r.cables[0].guide_spacing, 2e-3);
  EXPECT_FALSE(r.cables[1].anchor_s.has_value());
  EXPECT_EQ(r.cables[1].friction, 0.0);
  EXPECT_EQ(r.cables[1].routing, CableRouting::Continuous);

  EXPECT_EQ(scene.base_position, Vec3(0.1, -0.2, 0.3));
  EXPECT_NEAR(scene.base_orientation.norm(), 1.0, 1e-15);  // normalised exactly
  EXPECT_NEAR(scene.base_orientation[0], std::sqrt(0.5), 1e-15);
  EXPECT_EQ(scene.tip_force, Vec3(0, 0, -0.01));
  EXPECT_EQ(scene.tip_moment, Vec3(0.001, 0, 0));
  ASSERT_EQ(scene.point_loads.size(), 1u);
  EXPECT_DOUBLE_EQ(scene.point_loads[0].s, 0.03);
  EXPECT_EQ(scene.point_loads[0].force, Vec3(0, -0.02, 0));
  EXPECT_DOUBLE_EQ(scene.solver.max_step, 1e-4);
  EXPECT_DOUBLE_EQ(scene.solver.tolerance, 1e-9);

  ASSERT_EQ(scene.steps.size(), 2u);
  const StepDescription& s0 = scene.steps[0];
  EXPECT_EQ(s0.label, "rest");
  EXPECT_EQ(s0.tensions, (std::vector<double>{0, 0}));
  EXPECT_EQ(s0.insertion, 0.0);
  EXPECT_FALSE(s0.tip_force || s0.tip_moment || s0.point_loads || s0.branch);
  const StepDescription& s1 = scene.steps[1];
  EXPECT_EQ(s1.label, "step 2");
  EXPECT_EQ(s1.tensions, (std::vector<double>{1.5, 0.5}));
  EXPECT_DOUBLE_EQ(s1.insertion, 0.002);
  EXPECT_DOUBLE_EQ(s1.rotation, 0.5);
  EXPECT_EQ(s1.tip_force, Vec3(1, 2, 3));
  EXPECT_EQ(s1.tip_moment, Vec3(4, 5, 6));
  ASSERT_TRUE(s1.point_loads.has_value());
  EXPECT_TRUE(s1.point_loads->empty());
  EXPECT_EQ(s1.branch, Branch::Unloading);
}

TEST(Scene, MinimalSceneUsesDefaults) {
  const Scene scene = parseScene(kMinimal, "minimal.yaml");
  ASSERT_EQ(scene.robot.sections.size(), 2u);
  // The notched length follows from the notch layout when it is not given.
  EXPECT_NEAR(scene.robot.sections[1].length, 4 * (0.6e-3 + 0.49e-3), 1e-15);
  EXPECT_EQ(scene.robot.sections[1].notch_offset, 0.0);
  EXPECT_DOUBLE_EQ(scene.robot.material.poisson_ratio, 0.33);
  const CableDescription& c = scene.robot.cables.at(0);
  EXPECT_FALSE(c.anchor_s.has_value());
  EXPECT_EQ(c.routing, CableRouting::NotchEdges);
  EXPECT_EQ(c.guide_spacing, 0.0);
  EXPECT_EQ(scene.base_position, Vec3::Zero());
  EXPECT_EQ(scene.base_orientation, quatIdentity());
  EXPECT_TRUE(scene.point_loads.empty());
  EXPECT_EQ(scene.solver.max_step, 0.0);
  ASSERT_EQ(scene.steps.size(), 1u);
  EXPECT_EQ(scene.steps[0].tensions, std::vector<double>{1.0});
  EXPECT_EQ(scene.steps[0].label, "step 1");
}

TEST(Scene, PointLoadAtTheTipAndAnchorAtTheTipAreAccepted) {
  std::string yaml = replaced(kMinimal, "- offset: [0.7e-3, 0]", "- {offset: [0.7e-3, 0], anchor: tip}");
  yaml += "loads:\n  point_loads: [{s: 0.01436, force: [0, 0, 1]}]\n";
  const Scene scene = parseScene(yaml, "tip.yaml");
  EXPECT_FALSE(scene.robot.cables[0].anchor_s.has_value());
  ASSERT_EQ(scene.point_loads.size(), 1u);
  EXPECT_LE(scene.point_loads[0].s, kMinimalLength);
}

TEST(Scene, RobotWithoutCablesTakesStepsWithoutTension) {
  std::string yaml = replaced(kMinimal, "  cables:\n    - offset: [0.7e-3, 0]\n", "");
  yaml = replaced(yaml, "  - tension: 1.0\n", "  - {insertion: 0.001}\n  - {tension: []}\n");
  const Scene scene = parseScene(yaml, "nocable.yaml");
  EXPECT_TRUE(scene.robot.cables.empty());
  ASSERT_EQ(scene.steps.size(), 2u);
  EXPECT_TRUE(scene.steps[1].tensions.empty());
}

// ---- ramp ----------------------------------------------------------------------------------------

TEST(Scene, RampGeneratesLinearlySpacedTensions) {
  const std::string yaml = replaced(kMinimal, "  - tension: 1.0\n", "  ramp: {from: 0, to: 3, count: 4}\n");
  const Scene scene = parseScene(yaml, "ramp.yaml");
  ASSERT_EQ(scene.steps.size(), 4u);
  const double expected[] = {0, 1, 2, 3};
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(scene.steps[i].label, "ramp " + std::to_string(i + 1));
    ASSERT_EQ(scene.steps[i].tensions.size(), 1u);
    EXPECT_NEAR(scene.steps[i].tensions[0], expected[i], 1e-15);
    EXPECT_FALSE(scene.steps[i].branch.has_value());
  }
  EXPECT_EQ(scene.steps.back().tensions[0], 3.0);  // the peak is exact
}

TEST(Scene, RampWithReturnGoesBackDownWithoutRepeatingThePeak) {
  std::string yaml = replaced(kMinimal, "    - offset: [0.7e-3, 0]\n",
                              "    - offset: [0.7e-3, 0]\n    - offset: [-0.7e-3, 0]\n");
  yaml = replaced(yaml, "  - tension: 1.0\n", "  ramp: {from: 0.5, to: 1.5, count: 3, cable: 1, return: true}\n");
  const Scene scene = parseScene(yaml, "ramp.yaml");
  const double expected[] = {0.5, 1.0, 1.5, 1.0, 0.5};
  ASSERT_EQ(scene.steps.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(scene.steps[i].label, "ramp " + std::to_string(i + 1));
    ASSERT_EQ(scene.steps[i].tensions.size(), 2u);
    EXPECT_EQ(scene.steps[i].tensions[0], 0.0);  // cables other than the ramped one stay slack
    EXPECT_NEAR(scene.steps[i].tensions[1], expected[i], 1e-15);
  }
}

// ---- load cases ------------------------------------------------------------------------------------

TEST(Scene, LoadCaseBranchFollowsTheFirstCableTension) {
  const std::string yaml = replaced(kMinimal, "  - tension: 1.0\n",
                                    "  - tension: 1.0\n  - tension: 2.0\n  - tension: 2.0\n"
                                    "  - tension: 1.0\n  - {tension: 0.5, branch: loading}\n"
                                    "  - {tension: 3.0, branch: unloading}\n");
  const std::vector<LoadCase> cases = loadCases(parseScene(yaml, "branch.yaml"));
  const Branch L = Branch::Loading, U = Branch::Unloading;
  const std::vector<Branch> expected = {L, L, L, U, L, U};  // rising/equal, falling, then explicit wins
  ASSERT_EQ(cases.size(), expected.size());
  for (std::size_t i = 0; i < cases.size(); ++i) EXPECT_EQ(cases[i].branch, expected[i]) << "step " << i;
  EXPECT_EQ(cases[4].tensions, std::vector<double>{0.5});
}

TEST(Scene, LoadCaseStartsLoadingEvenFromAHighTension) {
  const std::string yaml = replaced(kMinimal, "tension: 1.0", "tension: 9.0");
  EXPECT_EQ(loadCases(parseScene(yaml, "first.yaml")).at(0).branch, Branch::Loading);
}

TEST(Scene, LoadCaseMovesAndTurnsTheBaseAboutItsOwnAxis) {
  // Base turned 90 deg about world x: its z axis points along world -y.
  std::string yaml = kMinimal +
                     "base:\n  position: [1, 2, 3]\n"
                     "  quaternion_wxyz: [0.70710678118654752, 0.70710678118654752, 0, 0]\n";
  yaml = replaced(yaml, "  - tension: 1.0\n",
                  "  - tension: 1.0\n  - {tension: 1.0, insertion: 0.5, rotation: 1.5707963267948966,"
                  " tip_force: [0, 0, 2]}\n");
  yaml += "loads: {tip_force: [1, 0, 0], point_loads: [{s: 0.005, force: [0, 1, 0]}]}\n";
  const Scene scene = parseScene(yaml, "base.yaml");
  const std::vector<LoadCase> cases = loadCases(scene);
  ASSERT_EQ(cases.size(), 2u);

  EXPECT_TRUE(cases[0].base_position.isApprox(Vec3(1, 2, 3)));
  EXPECT_TRUE(cases[0].tip_force.isApprox(Vec3(1, 0, 0)));  // scene default
  ASSERT_EQ(cases[0].point_loads.size(), 1u);

  const Mat3 R = quatToRotation(cases[1].base_orientation);
  EXPECT_TRUE((cases[1].base_position - Vec3(1, 2 - 0.5, 3)).isZero(1e-12));
  EXPECT_TRUE((R.col(2) - Vec3(0, -1, 0)).isZero(1e-12));  // the axis is unchanged by the rotation
  EXPECT_TRUE((R.col(0) - Vec3(0, 0, 1)).isZero(1e-12));   // base x turned onto base y = world z
  EXPECT_TRUE(cases[1].tip_force.isApprox(Vec3(0, 0, 2)));  // step override
  EXPECT_EQ(cases[1].point_loads.size(), 1u);
}

// ---- rejections --------------------------------------------------------------------------------

TEST(SceneRejects, MissingRequiredField) {
  const std::string yaml = replaced(kMinimal, "length: 0.01, ", "");
  // Reported at the map that lacks the key.
  expectRejected(yaml, "robot.sections[0].length", "{type: tube", "missing required key 'length'");
  expectRejected(replaced(kMinimal, "steps:\n  - tension: 1.0\n", ""), "steps", "name: minimal", "missing");
  expectRejected(replaced(kMinimal, "name: minimal\n", "description: x\n"), "name", "description: x");
}

TEST(SceneRejects, MissingTensionWhenTheRobotHasCables) {
  const std::string yaml = replaced(kMinimal, "  - tension: 1.0\n", "  - tension: 1.0\n  - {insertion: 0.01}\n");
  expectRejected(yaml, "steps[1].tension", "{insertion: 0.01}", "missing required key 'tension'");
}

TEST(SceneRejects, WrongType) {
  expectRejected(replaced(kMinimal, "length: 0.01", "length: ten"), "robot.sections[0].length", "length: ten",
                 "expected a number, got 'ten'");
  const std::string map_for_list =
      replaced(kMinimal, "  cables:\n    - offset: [0.7e-3, 0]\n", "  cables: {offset: [0.7e-3, 0]}\n");
  expectRejected(map_for_list, "robot.cables", "cables: {", "expected a list, got a map");
  expectRejected(replaced(kMinimal, "offset: [0.7e-3, 0]", "offset: 0.7e-3"), "robot.cables[0].offset",
                 "offset: 0.7e-3", "expected a list");
  expectRejected(replaced(kMinimal, "count: 4", "count: 2.5"), "robot.sections[1].notch.count", "count: 2.5",
                 "expected an integer");
  expectRejected(replaced(kMinimal, "name: minimal", "name: [a, b]"), "name", "name: [a, b]", "expected a string");
  // Quoted, a number is a string in YAML.
  expectRejected(replaced(kMinimal, "tension: 1.0", "tension: \"1.0\""), "steps[0].tension", "tension: \"1.0\"",
                 "quoted string");
}

TEST(SceneRejects, UnknownKeyIsNamedWithTheAllowedOnes) {
  const std::string yaml = replaced(kMinimal, "  cables:", "  colour: red\n  cables:");
  expectRejected(yaml, "robot.colour", "colour: red", "unknown key 'colour'");
  EXPECT_NE(errorOf(yaml).message().find("allowed: name, material, sections, cables"), std::string::npos);
  // A key that belongs to another section kind is unknown here too.
  expectRejected(replaced(kMinimal, "inner_diameter: 1.4e-3}", "inner_diameter: 1.4e-3, notch: {count: 1}}"),
                 "robot.sections[0].notch", "{type: tube", "unknown key 'notch'");
  expectRejected(replaced(kMinimal, "name: minimal", "name: minimal\nextra: 1"), "extra", "extra: 1");
}

TEST(SceneRejects, DuplicateKey) {
  expectRejected(replaced(kMinimal, "name: minimal", "name: minimal\nname: again"), "name", "name: again",
                 "duplicate key");
}

TEST(SceneRejects, NonPositiveLength) {
  expectRejected(replaced(kMinimal, "length: 0.01", "length: -0.01"), "robot.sections[0].length", "length: -0.01",
                 "must be > 0");
  expectRejected(replaced(kMinimal, "height: 0.6e-3", "height: 0"), "robot.sections[1].notch.height", "height: 0",
                 "must be > 0");
  expectRejected(replaced(kMinimal, "spacing: 0.49e-3", "spacing: -1e-4"), "robot.sections[1].notch.spacing",
                 "spacing: -1e-4", ">= 0");
}

TEST(SceneRejects, NotchedLengthShorterThanItsNotches) {
  const std::string yaml = replaced(kMinimal, "    - type: notched\n", "    - type: notched\n      length: 4e-3\n");
  expectRejected(yaml, "robot.sections[1].length", "length: 4e-3", "offset + count*(height+spacing)");
}

TEST(SceneRejects, NotchDeeperThanTheTube) {
  expectRejected(replaced(kMinimal, "depth: 1.5e-3", "depth: 1.8e-3"), "robot.sections[1].notch.depth",
                 "depth: 1.8e-3", "outer_diameter");
}

TEST(SceneRejects, InnerDiameterNotBelowOuter) {
  expectRejected(replaced(kMinimal, "inner_diameter: 1.4e-3}", "inner_diameter: 1.8e-3}"),
                 "robot.sections[0].inner_diameter", "{type: tube", "smaller than outer_diameter");
}

TEST(SceneRejects, NaNAndInfinity) {
  expectRejected(replaced(kMinimal, "youngs_modulus: 60e9", "youngs_modulus: .nan"),
                 "robot.material.youngs_modulus", "youngs_modulus: .nan", "NaN");
  expectRejected(replaced(kMinimal, "offset: [0.7e-3, 0]", "offset: [0.7e-3, .NaN]"), "robot.cables[0].offset[1]",
                 "offset: [0.7e-3, .NaN]", "NaN");
  expectRejected(replaced(kMinimal, "length: 0.01", "length: .inf"), "robot.sections[0].length", "length: .inf",
                 "infinity");
  expectRejected(replaced(kMinimal, "tension: 1.0", "tension: .nan"), "steps[0].tension", "tension: .nan", "NaN");
}

TEST(SceneRejects, WrongVectorSize) {
  const std::string yaml = kMinimal + "loads:\n  tip_force: [0, 1]\n";
  expectRejected(yaml, "loads.tip_force", "tip_force: [0, 1]", "expected a list of 3 values, got 2");
}

TEST(SceneRejects, TensionCountNotMatchingTheCables) {
  const std::string two =
      replaced(kMinimal, "    - offset: [0.7e-3, 0]\n", "    - offset: [0.7e-3, 0]\n    - offset: [0, 0.7e-3]\n");
  expectRejected(replaced(two, "tension: 1.0", "tension: [1.0]"), "steps[0].tension", "tension: [1.0]",
                 "expected 2 tension value(s)");
  expectRejected(two, "steps[0].tension", "tension: 1.0", "exactly one cable");
  expectRejected(replaced(kMinimal, "tension: 1.0", "tension: [1.0, -2]"), "steps[0].tension",
                 "tension: [1.0, -2]");
  expectRejected(replaced(kMinimal, "tension: 1.0", "tension: -1.0"), "steps[0].tension", "tension: -1.0", ">= 0");
}

TEST(SceneRejects, BadEnumListsTheAllowedValues) {
  const std::string yaml = replaced(kMinimal, "- offset: [0.7e-3, 0]", "- {offset: [0.7e-3, 0], routing: zigzag}");
  expectRejected(yaml, "robot.cables[0].routing", "routing: zigzag", "notch_edges, guide_spacing, continuous");
  expectRejected(replaced(kMinimal, "type: linear", "type: plastic"), "robot.material.type", "type: plastic",
                 "linear, superelastic");
  expectRejected(replaced(kMinimal, "tension: 1.0", "{tension: 1.0, branch: up}"), "steps[0].branch",
                 "branch: up", "loading, unloading");
}

TEST(SceneRejects, PointLoadOutsideTheRobot) {
  const std::string beyond = kMinimal + "loads:\n  point_loads:\n    - {s: 0.0144, force: [0, 0, 1]}\n";
  expectRejected(beyond, "loads.point_loads[0].s", "{s: 0.0144", "(0, L]");
  const std::string at_base = kMinimal + "loads:\n  point_loads:\n    - {s: 0, force: [0, 0, 1]}\n";
  expectRejected(at_base, "loads.point_loads[0].s", "{s: 0,", "(0, L]");
  const std::string in_step =
      replaced(kMinimal, "tension: 1.0", "{tension: 1.0, point_loads: [{s: 1, force: [0, 0, 1]}]}");
  expectRejected(in_step, "steps[0].point_loads[0].s", "point_loads: [{s: 1");
}

TEST(SceneRejects, CableAnchorBeyondTheTip) {
  expectRejected(replaced(kMinimal, "- offset: [0.7e-3, 0]", "- {offset: [0.7e-3, 0], anchor: 0.5}"),
                 "robot.cables[0].anchor", "anchor: 0.5", "(0, L]");
  expectRejected(replaced(kMinimal, "- offset: [0.7e-3, 0]", "- {offset: [0.7e-3, 0], anchor: base}"),
                 "robot.cables[0].anchor", "anchor: base", "expected a number");
}

TEST(SceneRejects, GuideSpacingRules) {
  expectRejected(replaced(kMinimal, "- offset: [0.7e-3, 0]", "- {offset: [0.7e-3, 0], routing: guide_spacing}"),
                 "robot.cables[0].guide_spacing", "routing: guide_spacing", "missing required key");
  expectRejected(replaced(kMinimal, "- offset: [0.7e-3, 0]",
                          "- {offset: [0.7e-3, 0], routing: continuous, guide_spacing: 1e-3}"),
                 "robot.cables[0].guide_spacing", "routing: continuous", "no effect");
}

// A spacing of guides or candidate contact nodes below L/2000 is a typo, not a model: 1e-9 m hung the
// solve or exhausted the memory (bad_alloc, an internal error), and 1e-12 m dropped a wall silently.
TEST(SceneRejects, SpacingsThatWouldPlaceMillionsOfGuidesOrNodes) {
  expectRejected(replaced(kMinimal, "- offset: [0.7e-3, 0]",
                          "- {offset: [0.7e-3, 0], routing: guide_spacing, guide_spacing: 1e-9}"),
                 "robot.cables[0].guide_spacing", "routing: guide_spacing", "more than 2000 guides");
  expectRejected(kMinimal + "solver: {contact_spacing: 1e-9}\n", "solver.contact_spacing", "contact_spacing",
                 "more than 2000 candidate nodes");
  // Just above L/2000 is allowed.
  char spacing[64];
  std::snprintf(spacing, sizeof spacing, "%.17g", kMinimalLength / 2000.0 * 1.0001);
  EXPECT_NO_THROW(parseScene(kMinimal + "solver: {contact_spacing: " + spacing + "}\n", "ok.yaml"));
}

TEST(SceneRejects, NonUnitQuaternion) {
  const std::string yaml = kMinimal + "base:\n  quaternion_wxyz: [1, 0, 0, 0.1]\n";
  expectRejected(yaml, "base.quaternion_wxyz", "quaternion_wxyz:", "unit quaternion");
}

TEST(SceneRejects, BadMaterials) {
  const std::string superelastic_with_e =
      replaced(kMinimal, "{type: linear, youngs_modulus: 60e9}",
               "{type: superelastic, youngs_modulus: 60e9, loading: [[0, 0], [0.01, 1e8]], "
               "unloading: [[0, 0], [0.01, 1e8]]}");
  expectRejected(superelastic_with_e, "robot.material.youngs_modulus", "type: superelastic", "unknown key");
  const std::string not_from_zero =
      replaced(kMinimal, "{type: linear, youngs_modulus: 60e9}",
               "\n    type: superelastic\n    loading: [[0, 0], [0.01, 1e8]]\n"
               "    unloading: [[0.001, 0], [0.01, 1e8]]");
  expectRejected(not_from_zero, "robot.material.unloading[0]", "unloading:", "exactly [0, 0]");
  const std::string decreasing =
      replaced(not_from_zero, "[[0.001, 0], [0.01, 1e8]]", "[[0, 0], [0.01, 1e8], [0.02, 9e7]]");
  expectRejected(decreasing, "robot.material.unloading[2]", "unloading:", "stresses must be strictly increasing");
  expectRejected(replaced(kMinimal, "youngs_modulus: 60e9}", "youngs_modulus: 60e9, poisson_ratio: 0.5}"),
                 "robot.material.poisson_ratio", "poisson_ratio: 0.5", "(-1, 0.5)");
}

TEST(SceneRejects, BadRamp) {
  expectRejected(replaced(kMinimal, "  - tension: 1.0\n", "  ramp: {from: 0, to: 1, count: 1}\n"),
                 "steps.ramp.count", "ramp:", "[2, ");
  expectRejected(replaced(kMinimal, "  - tension: 1.0\n", "  ramp: {from: 0, to: 1, count: 3, cable: 1}\n"),
                 "steps.ramp.cable", "ramp:", "cable index");
  expectRejected(replaced(kMinimal, "  - tension: 1.0\n", "  ramp: {from: 0, to: 1, count: 3, up: 1}\n"),
                 "steps.ramp.up", "ramp:", "unknown key 'up'");
  expectRejected(replaced(kMinimal, "  - tension: 1.0\n", "  []\n"), "steps", "  []", "at least one step");
}

TEST(SceneRejects, UnopenableFile) {
  const std::string path = "/nonexistent-dir/no-such-scene.yaml";
  try {
    loadScene(path);
    FAIL() << "expected a SceneError";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), 0);
    EXPECT_EQ(e.column(), 0);
    EXPECT_EQ(e.field(), "(file)");
    EXPECT_EQ(std::string(e.what()).rfind(path + ":0:0: (file): ", 0), 0u) << e.what();
  }
}

TEST(SceneRejects, YamlSyntaxError) {
  const std::string yaml = replaced(kMinimal, "  cables:", "  cables: [\n  oops:");
  const SceneError e = errorOf(yaml);
  EXPECT_EQ(e.field(), "(syntax)");
  EXPECT_GE(e.line(), lineOf(yaml, "cables: ["));
  EXPECT_EQ(std::string(e.what()).rfind("bad.yaml:", 0), 0u);
  // An indentation error is located exactly.
  expectRejected("name: x\n  bad: 1\n", "(syntax)", "bad: 1");
}

TEST(SceneRejects, TopLevelThatIsNotAMap) {
  expectRejected("- a\n- b\n", "(document)", "- a", "must be a map");
  expectRejected("just a string\n", "(document)", "just a string", "must be a map");
  EXPECT_EQ(errorOf("").field(), "(document)");
  EXPECT_EQ(errorOf("# nothing but a comment\n").field(), "(document)");
  EXPECT_EQ(errorOf("a: 1\n---\nb: 2\n").field(), "(document)");
}

// Every line of a valid scene removed, and every value replaced by junk: the loader must answer each with
// a SceneError (or a valid scene), never with another exception or a crash.
TEST(SceneRejects, MutatedScenesNeverEscapeAsOtherErrors) {
  const std::vector<std::string> junk = {"", "[]", "{}", ".nan", "-.inf", "abc", "[1, [2]]", "{a: 1}", "~", "1e999",
                                         "-1", "0", "!!binary aGk=", "&x 1", "*undefined"};
  std::istringstream in(kFull);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  auto join = [&](std::size_t skip, const std::string& replacement) {
    std::string out;
    for (std::size_t i = 0; i < lines.size(); ++i) out += (i == skip ? replacement : lines[i]) + "\n";
    return out;
  };
  int rejected = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::vector<std::string> variants = {join(i, "")};
    const std::size_t colon = lines[i].find(": ");
    for (const std::string& j : junk) {
      if (colon != std::string::npos) variants.push_back(join(i, lines[i].substr(0, colon + 2) + j));
    }
    for (const std::string& yaml : variants) {
      try {
        parseScene(yaml, "mutated.yaml");
      } catch (const SceneError&) {
        ++rejected;
      } catch (const std::exception& e) {
        ADD_FAILURE() << "escaped: " << e.what() << "\n" << yaml;
      }
    }
  }
  EXPECT_GT(rejected, 100);
}

// ---- files in the source tree ------------------------------------------------------------------

TEST(SceneFiles, VsncSceneParses) {
  const std::string path = CONTACTROD_SOURCE_DIR "/scenes/vsnc.yaml";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not written yet";
  const Scene scene = loadScene(path);
  EXPECT_FALSE(scene.robot.sections.empty());
  EXPECT_FALSE(scene.steps.empty());
  EXPECT_EQ(scene.source_path, path);
}

// The example in the user documentation must stay a valid scene.
TEST(SceneFiles, DocumentationExampleParses) {
  std::ifstream in(CONTACTROD_SOURCE_DIR "/docs/scene-format.md");
  ASSERT_TRUE(in) << "docs/scene-format.md is missing";
  std::stringstream text;
  text << in.rdbuf();
  const std::string doc = text.str();
  const std::size_t open = doc.find("```yaml\n");
  ASSERT_NE(open, std::string::npos) << "no ```yaml block";
  const std::size_t start = open + 8;
  const std::size_t close = doc.find("\n```", start);
  ASSERT_NE(close, std::string::npos);
  const Scene scene = parseScene(doc.substr(start, close - start + 1), "scene-format.md");

  ASSERT_EQ(scene.robot.sections.size(), 4u);
  EXPECT_EQ(scene.robot.material.kind, MaterialDescription::Kind::Superelastic);
  EXPECT_DOUBLE_EQ(scene.robot.sections[0].length, 0.013);
  const double depths[] = {1.50e-3, 1.55e-3, 1.60e-3};
  for (std::size_t i = 1; i < 4; ++i) {
    EXPECT_EQ(scene.robot.sections[i].kind, SectionDescription::Kind::Notched);
    EXPECT_EQ(scene.robot.sections[i].notch_count, 4);
    EXPECT_DOUBLE_EQ(scene.robot.sections[i].notch_depth, depths[i - 1]);
  }
  ASSERT_EQ(scene.robot.cables.size(), 1u);
  EXPECT_DOUBLE_EQ(scene.robot.cables[0].friction, 0.15);
  EXPECT_GE(scene.steps.size(), 2u);
}

}  // namespace
}  // namespace contactrod

namespace contactrod {
namespace {

const std::string kEnvironment = R"yaml(environment:
  - {id: corner, type: point, position: [1.0e-3, 0, 0.012], region: [0.005, 0.012]}
  - {id: floor, type: plane, point: [0, 0, 0.02], normal: [0, 0, -1]}
  - {id: sac, type: sphere, centre: [0, 0, 0.01], radius: 5.0e-3, side: inside}
  - id: vessel
    type: cylinder
    axis_point: [0, 0, 0]
    axis_direction: [0, 0, 1]
    radius: 3.0e-3
    side: inside
  - id: bend
    type: quadric
    A: [[1, 0, 0], [0, 1, 0], [0, 0, 0]]
    c: -9.0e-6
    free_side: -1
)yaml";

TEST(Environment, EveryConstraintKindParses) {
  const Scene s = parseScene(kMinimal + kEnvironment, "env.yaml");
  ASSERT_EQ(s.environment.size(), 5u);
  EXPECT_EQ(s.environment[0].kind, "point");
  EXPECT_EQ(s.environment[0].id, "corner");
  ASSERT_TRUE(s.environment[0].region.has_value());
  EXPECT_DOUBLE_EQ(s.environment[0].region->second, 0.012);
  EXPECT_EQ(s.environment[2].options.at("side"), "inside");
  EXPECT_DOUBLE_EQ(s.environment[3].scalars.at("radius"), 3.0e-3);
  EXPECT_DOUBLE_EQ(s.environment[4].matrices.at("A")(1, 1), 1.0);
  for (const auto& d : s.environment) EXPECT_NO_THROW(makeConstraint(d)) << d.id;
}

TEST(Environment, BadConstraintsNameTheirLine) {
  const std::string base = kMinimal + kEnvironment;
  expectRejected(replaced(base, "radius: 5.0e-3", "radius: -5.0e-3"), "environment[2]", "id: sac");
  expectRejected(replaced(base, "side: inside}", "side: sideways}"), "environment[2]", "id: sac");
  expectRejected(replaced(base, "type: plane", "type: wormhole"), "environment[1]", "id: floor");
  expectRejected(replaced(base, "region: [0.005, 0.012]", "region: [0.005, 0.5]"), "environment[0].region",
                 "region: [0.005, 0.5]");
  expectRejected(replaced(base, "normal: [0, 0, -1]", "normal: [0, 0, .nan]"), "environment[1].normal[2]",
                 "normal: [0, 0, .nan]");
  expectRejected(replaced(base, "id: floor", "id: corner"), "environment[1].id", "id: corner, type: plane");
  // A parameter of the wrong form was ignored (a scalar b where the quadric reads a vector ran as b = 0),
  // and a repeated key in an entry kept its first value (fuzz audit F5).
  EXPECT_NE(errorOf(replaced(base, "c: -9.0e-6", "b: 1.0e6\n    c: -9.0e-6")).message().find(
                "parameter 'b' must be a vector (got a scalar)"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(base, "c: -9.0e-6", "b: abc\n    c: -9.0e-6")).message().find(
                "parameter 'b' must be a vector (got an option)"),
            std::string::npos);
  expectRejected(replaced(base, "normal: [0, 0, -1]}", "normal: [0, 0, -1], normal: [0, 0, 1]}"),
                 "environment[1].normal", "normal: [0, 0, -1], normal", "duplicate key 'normal'");
  // A number written as a list of one was reported as a vector of the wrong length (session 24's audit):
  // the form the kind reads is named, and a vector of the wrong length is still a length error.
  expectRejected(replaced(base, "radius: 5.0e-3", "radius: [5.0e-3]"), "environment[2].radius", "id: sac",
                 "parameter 'radius' must be a scalar (got a list of 1 value)");
  expectRejected(replaced(base, "normal: [0, 0, -1]", "normal: [0, -1]"), "environment[1].normal", "id: floor",
                 "expected a list of 3 values, got a list of 2 values");
  // Whatever the order of the keys: the form is named when every other parameter is read (a radius before
  // the centre gave the length message), and an optional parameter in another form is named too (the
  // corner's half angle as a list read "is required with solid_axis").
  expectRejected(replaced(base, "{id: sac, type: sphere, centre: [0, 0, 0.01], radius: 5.0e-3, side: inside}",
                          "{id: sac, type: sphere, radius: [5.0e-3], centre: [0, 0, 0.01], side: inside}"),
                 "environment[2].radius", "id: sac", "parameter 'radius' must be a scalar (got a list of 1 value)");
  expectRejected(replaced(base, "{id: corner, type: point, position: [1.0e-3, 0, 0.012],",
                          "{id: corner, type: point, position: [1.0e-3, 0, 0.012], solid_axis: [0, 0, -1], "
                          "solid_half_angle: [0.17],"),
                 "environment[0].solid_half_angle", "id: corner",
                 "parameter 'solid_half_angle' must be a scalar (got a list of 1 value)");
}

// What a run writes must be readable by compare and render (positions within 10 km): a base farther than
// 1000 m from the origin or a robot longer than 1000 m is refused (a base at 1500 m ran, and its results
// were refused by compare; session 25's review).
TEST(SceneBounds, TheBaseAndTheRobotStayWithinReach) {
  expectRejected(kMinimal + "base: {position: [1500, 0, 0]}\n", "base.position", "position: [1500",
                 "the base lies farther than 1000 m from the origin");
  EXPECT_NO_THROW(parseScene(kMinimal + "base: {position: [999, 0, 0]}\n", "ok.yaml"));
  expectRejected(replaced(kMinimal, "length: 0.01,", "length: 1000.0,"), "robot.sections", "length: 1000.0,",
                 "at most 1000 m");
}

// Free loads are named in results by their id: an empty or repeated one is refused (it was accepted).
TEST(Environment, FreeLoadIdsAreNonEmptyAndUnique) {
  const std::string block = kMinimal + R"yaml(estimation:
  free_loads:
    - {id: w1, interval: [0.002, 0.01]}
    - {id: w2, interval: [0.003, 0.012]}
)yaml";
  EXPECT_NO_THROW(parseScene(block, "ok.yaml"));
  expectRejected(replaced(block, "id: w2", "id: w1"), "estimation.free_loads[1].id", "id: w1, interval: [0.003",
                 "duplicate free load id 'w1'");
  expectRejected(replaced(block, "id: w2", "id: ''"), "estimation.free_loads[1].id", "id: '', interval",
                 "must not be empty");
}

}  // namespace
}  // namespace contactrod
