#pragma once
// Triangle meshes of vessel walls: import (STL ascii/binary, OBJ, PLY through assimp; VTK XML PolyData through a
// small tinyxml2 + zlib reader), unit scale, vertex welding, repair, orientation and capping (CGAL PMP, kept in
// meshes/src/mesh_repair.cpp). No CGAL, FCL or assimp type appears in this header.
#include <Eigen/Core>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace contactrod {

/// An indexed triangle mesh. Units are whatever the file uses until a scale is applied (importMesh: metres).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;

  bool empty() const { return triangles.empty(); }
  /// Axis-aligned bounding box (min, max); both zero for an empty mesh.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> bounds() const;
  /// Length of the bounding-box diagonal.
  double diagonal() const;
  /// Multiplies every coordinate by `factor`.
  void scale(double factor);
  /// Unit normal of triangle t by its vertex order (right-hand rule); zero for a degenerate triangle.
  Eigen::Vector3d faceNormal(std::size_t t) const;
  /// Signed enclosed volume (positive when a closed mesh's faces point outward).
  double signedVolume() const;
  /// Surface area.
  double area() const;
  /// Reverses the vertex order of every triangle.
  void flip();
};

/// A mesh file that cannot be used: what() reads "FILE: REASON".
class MeshError : public std::runtime_error {
 public:
  MeshError(std::string file, std::string reason);
  const std::string& file() const { return file_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_, reason_;
};

/// Reads a file as it is (no welding, no repair, no scale): STL, OBJ, PLY, OFF through assimp, VTP through the
/// built-in reader (quads and polygons are split into triangles). Throws MeshError for a missing, empty, unreadable
/// or garbage file and for NaN or infinite coordinates.
TriangleMesh readMeshFile(const std::string& path);

/// Reads a VTK XML PolyData file (.vtp): Points and Polys, ascii, base64 binary or appended raw, with or without
/// zlib compression, UInt32 or UInt64 headers. Throws MeshError.
TriangleMesh readVtp(const std::string& path);

/// Merges vertices closer than `tolerance` (a grid hash; same units as the mesh) and drops triangles that then
/// repeat a vertex. Returns the number of vertices removed.
std::size_t weldVertices(TriangleMesh& mesh, double tolerance);

/// Which side of the wall the robot is on. The lumen of a vessel is the inside of its (capped) surface.
enum class WallSide { Inside, Outside };

struct ImportOptions {
  double scale = 1.0;            ///< file units to metres (1e-3 for a file in mm)
  double weld_tolerance = 1e-7;  ///< relative to the bounding-box diagonal
  bool keep_largest_component = true;
};

/// What the repair did and found.
struct MeshReport {
  std::size_t input_triangles = 0, input_vertices = 0;
  std::size_t welded_vertices = 0;        ///< vertices merged by welding
  std::size_t removed_triangles = 0;      ///< degenerate or duplicate triangles removed
  std::size_t components = 0;             ///< connected components found (before keeping the largest)
  std::size_t non_manifold_vertices = 0;  ///< vertices duplicated to make the surface manifold
  bool was_closed = false;                ///< no boundary edge in the input
  bool flipped = false;                   ///< the input faces pointed inward and were reversed
  /// Open ends found in the input (vessel inlets and outlets): centroid (m) and mean radius (m) of each loop.
  struct Loop {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    double mean_radius = 0.0;
    std::size_t edges = 0;
  };
  std::vector<Loop> boundary_loops;
  double volume = 0.0;  ///< enclosed volume of the closed (capped) surface, m^3
};

/// A repaired wall: `wall` are the triangles of the input surface, `closed` additionally holds the caps of its open
/// ends (the first wall.triangles.size() triangles of `closed` are those of `wall`, same vertex indices). Both are
/// consistently oriented with the faces pointing OUT of the enclosed lumen.
struct RepairedMesh {
  TriangleMesh wall;
  TriangleMesh closed;
  MeshReport report;
};

/// Weld, remove degenerate faces, make the orientation consistent (PMP::orient_polygon_soup), keep the largest
/// component, report and cap the boundary loops (PMP::triangulate_hole), orient outward. Input units are kept
/// (call after scaling). `name` is used in errors. Throws MeshError when the surface cannot be made into a closed
/// orientable manifold.
RepairedMesh repairMesh(const TriangleMesh& input, const std::string& name, double weld_tolerance = 1e-7,
                        bool keep_largest_component = true);

/// readMeshFile + scale + repairMesh.
RepairedMesh importMesh(const std::string& path, const ImportOptions& options = {});

/// Writers (for phantoms and tests): binary or ascii STL, OBJ. Throw MeshError on I/O failure.
void writeStl(const TriangleMesh& mesh, const std::string& path, bool binary = true);
void writeObj(const TriangleMesh& mesh, const std::string& path);

}  // namespace contactrod
