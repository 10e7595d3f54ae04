// `contactrod constraints`: fit point, plane, sphere, cylinder and quadric constraints to a vessel mesh and write them as a
// scene `environment:` block (docs/meshes.md).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>

#include "cli_common.hpp"
#include "contactrod/meshes/extraction.hpp"
#include "contactrod/meshes/triangle_mesh.hpp"
#include "contactrod/scenes/result_io.hpp"

namespace contactrod::cli {
namespace {

struct ConstraintsArgs {
  std::string mesh;
  std::string out;
  double scale = 1e-3;
  std::string roi;
  std::string side = "inside";
  double sharp_angle = 45.0;
  double epsilon = 0.005;
  unsigned seed = 1;
  bool no_planes = false, no_spheres = false, no_cylinders = false, no_quadrics = false, no_corners = false;
  bool quiet = false;
};

/// "x0,y0,z0,x1,y1,z1" -> box (any order of corners); false when it is not six finite numbers.
bool parseRoi(const std::string& text, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
  std::stringstream in(text);
  std::string item;
  double v[6];
  int n = 0;
  while (std::getline(in, item, ',')) {
    if (n == 6) return false;
    char* end = nullptr;
    v[n] = std::strtod(item.c_str(), &end);
    if (end == item.c_str() || *end != '\0' || !std::isfinite(v[n])) return false;
    ++n;
  }
  if (n != 6) return false;
  const Eigen::Vector3d a(v[0], v[1], v[2]), b(v[3], v[4], v[5]);
  lo = a.cwiseMin(b);
  hi = a.cwiseMax(b);
  return true;
}

std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

/// The extraction options of the arguments; false (with a message) for a malformed --roi.
bool extractionOptions(const ConstraintsArgs& args, ExtractionOptions& options) {
  if (!args.roi.empty()) {
    Eigen::Vector3d lo, hi;
    if (!parseRoi(args.roi, lo, hi)) {
      std::fprintf(stderr, "contactrod: --roi must be six numbers x0,y0,z0,x1,y1,z1 (mesh file units), got '%s'\n",
                   args.roi.c_str());
      return false;
    }
    options.roi = std::make_pair(Eigen::Vector3d(lo * args.scale), Eigen::Vector3d(hi * args.scale));
  }
  options.side = args.side == "outside" ? WallSide::Outside : WallSide::Inside;
  options.sharp_angle_deg = args.sharp_angle;
  options.epsilon = args.epsilon;
  options.seed = args.seed;
  options.planes = !args.no_planes;
  options.spheres = !args.no_spheres;
  options.cylinders = !args.no_cylinders;
  options.quadrics = !args.no_quadrics;
  options.corners = !args.no_corners;
  return true;
}

/// The comment lines above the environment block: the command, the mesh repair report, the side, how
/// to use the block, and the open ends that were capped.
std::vector<std::string> headerLines(const ConstraintsArgs& args, const RepairedMesh& mesh) {
  const MeshReport& r = mesh.report;
  std::vector<std::string> header = {
      "contactrod constraints " + std::filesystem::path(args.mesh).filename().string() + " --scale " + g(args.scale) +
          (args.roi.empty() ? "" : " --roi " + args.roi) + " (SI: metres, world frame = mesh frame x scale)",
      "mesh: " + std::to_string(r.input_triangles) + " triangles in the file, " +
          std::to_string(mesh.wall.triangles.size()) + " after repair, " + std::to_string(r.welded_vertices) +
          " vertices welded, " + std::to_string(r.removed_triangles) + " degenerate triangles removed, " +
          std::to_string(r.boundary_loops.size()) + " open end(s) capped" + (r.flipped ? ", faces turned outward" : "") +
          ", enclosed volume " + g(r.volume) + " m^3",
      "the robot is " + args.side + "; each entry below: method, source points, fit residual (rms, max), source region",
      "paste this block into a scene (docs/scene-format.md#environment); add `region: [s_min, s_max]` as needed"};
  for (std::size_t i = 0; i < r.boundary_loops.size(); ++i) {
    const auto& loop = r.boundary_loops[i];
    header.push_back("open end " + std::to_string(i + 1) + ": centre [" + g(loop.centroid.x()) + ", " +
                     g(loop.centroid.y()) + ", " + g(loop.centroid.z()) + "] m, mean radius " + g(loop.mean_radius) + " m");
  }
  return header;
}

int runConstraints(const ConstraintsArgs& args) {
  ExtractionOptions options;
  if (!extractionOptions(args, options)) return kExitBadInput;
  RepairedMesh mesh;
  std::vector<FittedConstraint> fitted;
  try {
    mesh = importMesh(args.mesh, ImportOptions{args.scale});
    fitted = extractConstraints(mesh, options);
  } catch (const MeshError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitBadInput;
  }
  try {
    writeFileAtomically(args.out, environmentYaml(fitted, headerLines(args, mesh)));
  } catch (const ResultWriteError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitInternal;
  }
  if (!args.quiet) {
    std::size_t counts[5] = {0, 0, 0, 0, 0};
    for (const auto& f : fitted) {
      const std::string& k = f.description.kind;
      ++counts[k == "plane" ? 0 : k == "cylinder" ? 1 : k == "sphere" ? 2 : k == "quadric" ? 3 : 4];
    }
    std::fprintf(stderr, "contactrod: %zu planes, %zu cylinders, %zu spheres, %zu quadrics, %zu corners; wrote %s\n",
                 counts[0], counts[1], counts[2], counts[3], counts[4], args.out.c_str());
  }
  return kExitOk;
}

}  // namespace

Command addConstraintsCommand(CLI::App& app) {
  auto args = std::make_shared<ConstraintsArgs>();
  CLI::App* cmd = app.add_subcommand(
      "constraints",
      "Turn a vessel mesh into wall constraints: import it (STL ascii/binary, OBJ, PLY, OFF, VTP), weld, repair,\n"
      "orient and cap it, then fit planes, cylinders and spheres (Efficient RANSAC + least squares), quadrics\n"
      "to smooth curved patches none of them explains (Taubin + Sampson refinement), and put points on\n"
      "sharp ridges that protrude into the lumen (inner corners of bends and bifurcations). Writes\n"
      "an `environment:` block (SI) for a scene; each entry has a comment with its fit residual and source\n"
      "region. See docs/meshes.md. Exit status 2 for a mesh that cannot be used (the reason is printed).");
  cmd->add_option("mesh", args->mesh, "Mesh file: .stl, .obj, .ply, .off or .vtp")->required();
  cmd->add_option("-o,--out", args->out, "Output YAML file (written atomically; its folder is created if missing)")
      ->required()
      ->check(nonEmptyPath());
  cmd->add_option("--scale", args->scale, "File units to metres (default 0.001: the file is in mm)")->capture_default_str()
      ->check(finitePositive());
  cmd->add_option("--roi", args->roi,
                  "Region of interest: only wall inside the box x0,y0,z0,x1,y1,z1 (file units) is fitted;\n"
                  "a ridge point is placed nearest the box centre");
  cmd->add_option("--side", args->side, "Robot side of the wall: inside (in the lumen, default) or outside")->capture_default_str()
      ->check(CLI::IsMember({"inside", "outside"}));
  cmd->add_option("--sharp-angle", args->sharp_angle, "Edges whose faces turn by more than this (deg, 1 to 179) are sharp")->capture_default_str()
      ->check(finiteIn(1.0, 179.0));
  cmd->add_option("--epsilon", args->epsilon, "RANSAC inlier distance, relative to the bounding-box diagonal (1e-6 to 0.5)")->capture_default_str()
      ->check(finiteIn(1e-6, 0.5));
  cmd->add_option("--seed", args->seed, "Seed of RANSAC and sampling, 0 to 4294967295 (the output is reproducible)")->capture_default_str()
      ->check(nonNegativeInteger())->check(CLI::Range(0.0, 4294967295.0));
  cmd->add_flag("--no-planes", args->no_planes, "Do not fit planes");
  cmd->add_flag("--no-cylinders", args->no_cylinders, "Do not fit cylinders");
  cmd->add_flag("--no-spheres", args->no_spheres, "Do not fit spheres");
  cmd->add_flag("--no-quadrics", args->no_quadrics, "Do not fit quadrics to smooth patches");
  cmd->add_flag("--no-corners", args->no_corners, "Do not look for sharp ridges");
  cmd->add_flag("-q,--quiet", args->quiet, "No summary line");
  return {cmd, [args] { return runConstraints(*args); }};
}

}  // namespace contactrod::cli
