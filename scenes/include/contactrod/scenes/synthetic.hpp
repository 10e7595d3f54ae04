#pragma once
// Synthetic truth for estimation studies (`contactrod synth`, MODEL.md §8): the forward model of a scene
// with "true" values of its uncertain quantities, and the matching estimation scene whose steps carry the
// true tips (and, if asked, the true tensions) plus Gaussian noise.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "contactrod/scenes/scene.hpp"

namespace contactrod {

struct SyntheticTruth {
  std::optional<double> friction;         ///< true friction coefficient of every cable (empty: the scene's)
  std::optional<double> stiffness_scale;  ///< true stiffness scale (empty: 1)
  double tip_noise = 0.0;                 ///< sigma of the Gaussian tip noise per axis, m
  double tension_noise = 0.0;             ///< sigma of the Gaussian noise of each measured tension, N
  /// Set: the steps also carry the measured tip direction (the tip's tangent, as a 5-DOF sensor's axis)
  /// with Gaussian noise of this sigma per component, rad (noisyDirections), and it is the block's
  /// tip_direction_sigma (1e-3 rad for exact directions).
  std::optional<double> tip_direction_noise;
  std::uint64_t seed = 1;
  /// Keep the steps' point loads in the estimation scene as known loads. By default they are dropped when
  /// the estimation block declares free loads: those stand for them.
  bool keep_point_loads = false;
};

/// The scene file `scene_path` with its `estimation` block replaced by the map in `block_path` (a YAML file
/// holding just that block): the scene without its own block, then the block validated on its own. Throws
/// SceneError naming the file it concerns, its line and field.
Scene loadSceneWithEstimation(const std::string& scene_path, const std::string& block_path);

/// The scene's load cases with the true quantities applied.
std::vector<LoadCase> trueLoadCases(const Scene& scene, const SyntheticTruth& truth);

/// truth[i] + n_i, n_i ~ N(0, sigma^2 I), from a 64-bit Mersenne Twister seeded with `seed` (the same
/// seed gives the same tips).
std::vector<Vec3> noisyTips(const std::vector<Vec3>& truth, double sigma, std::uint64_t seed);

/// The steps' tensions as a sensor with Gaussian noise N(0, sigma^2) per cable measures them (clamped at 0),
/// from a Mersenne Twister of its own (seeded with `seed` and a fixed tag), so that the tips of a seed are
/// the same with or without tension noise.
std::vector<std::vector<double>> noisyTensions(const Scene& scene, double sigma, std::uint64_t seed);

/// The unit vectors truth[i] + n_i, n_i ~ N(0, sigma^2 I), normalised, from a Mersenne Twister of their own
/// (seeded with `seed` and a fixed tag): the tips and tensions of a seed stay the same.
std::vector<Vec3> noisyDirections(const std::vector<Vec3>& truth, double sigma, std::uint64_t seed);

/// The estimation scene (YAML text): the scene file `scene.source_path` with explicit steps that carry the
/// measured tips and tip_sigma = the noise sigma (or, without noise, the estimation block's or 0.1 mm), an
/// estimation block (the scene's, or the defaults), mesh files as absolute paths, and a header comment that
/// records the truth. With truth.tension_noise > 0 the steps carry the tensions of noisyTensions(), the
/// block's tension_sigma is that noise, and every step states the hysteresis branch its true tensions give
/// (a noisy held tension that reads lower would otherwise make it unloading); else the true tensions.
/// Throws SceneError when the scene file cannot be read again.
/// `block_path`, when not empty, supplies the estimation block as in loadSceneWithEstimation().
/// `measured_directions`, when not empty (one per step), are written as the steps' tip_direction.
std::string estimationSceneYaml(const Scene& scene, const std::vector<Vec3>& measured_tips, const SyntheticTruth& truth,
                                const std::string& block_path = "",
                                const std::vector<Vec3>& measured_directions = {});

}  // namespace contactrod
