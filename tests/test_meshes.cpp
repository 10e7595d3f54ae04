// Vessel meshes (meshes/): import and repair, rejection of unusable files, the mesh wall constraint against
// analytic references, candidate regions from the capsule chain against brute force, constraint extraction on
// synthetic meshes with known parameters, and `type: mesh` in scenes.
#include <gtest/gtest.h>
#include <malloc.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "contactrod/geometry/constraints.hpp"
#include "contactrod/meshes/extraction.hpp"
#include "contactrod/meshes/mesh_wall.hpp"
#include "contactrod/meshes/phantoms.hpp"
#include "contactrod/meshes/triangle_mesh.hpp"
#include "contactrod/scenes/scene.hpp"
#include "contactrod/solver/contact.hpp"
#include "contactrod/solver/navigation_solver.hpp"

using namespace contactrod;
using Eigen::Vector3d;
namespace fs = std::filesystem;

namespace {

const std::string kData = std::string(CONTACTROD_SOURCE_DIR) + "/meshes/data/";

/// A fresh folder under the temporary directory, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = fs::temp_directory_path() / ("contactrod_meshes_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::string path() const { return path_.string(); }

 private:
  fs::path path_;
};

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// Runs f, expects a MeshError whose message contains `part`.
template <class F>
void expectMeshError(F f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no MeshError; expected one mentioning '" << part << "'";
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    EXPECT_FALSE(e.reason().empty());
  }
}

TriangleMesh toMetres(TriangleMesh m) {
  m.scale(1e-3);
  return m;
}

/// While alive, glibc fills every block that malloc hands out with the byte 0x7F (mallopt M_PERTURB; blocks from
/// the small per-thread caches excepted), so that memory read before it is written reads 1.4e306 instead of
/// zeros or whatever an earlier test left there: a deterministic stand-in for stale heap contents.
class StaleHeapContents {
 public:
  StaleHeapContents() { mallopt(M_PERTURB, 0x80); }  // allocated blocks get the complement, 0x7F
  ~StaleHeapContents() { mallopt(M_PERTURB, 0); }
  StaleHeapContents(const StaleHeapContents&) = delete;
  StaleHeapContents& operator=(const StaleHeapContents&) = delete;
};

const FittedConstraint* findKind(const std::vector<FittedConstraint>& all, const std::string& kind, std::size_t n = 0) {
  for (const auto& f : all)
    if (f.description.kind == kind && n-- == 0) return &f;
  return nullptr;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// Import and repair
// ---------------------------------------------------------------------------------------------------------------

TEST(MeshImport, StlBinaryAsciiAndObjRoundTripAndWeld) {
  TempDir dir;
  const TriangleMesh cyl = tessellatedCylinder(2.0, 10.0, 32, 1.0);
  writeStl(cyl, dir.file("c.stl"), true);
  writeStl(cyl, dir.file("a.stl"), false);
  writeObj(cyl, dir.file("c.obj"));
  for (const std::string name : {"c.stl", "a.stl", "c.obj"}) {
    const RepairedMesh m = importMesh(dir.file(name), ImportOptions{1e-3});
    EXPECT_EQ(m.wall.triangles.size(), cyl.triangles.size()) << name;
    EXPECT_EQ(m.wall.vertices.size(), cyl.vertices.size()) << name;  // STL facets welded back together
    EXPECT_TRUE(m.report.was_closed) << name;
    EXPECT_TRUE(m.report.boundary_loops.empty());
    // Volume of the 32-gon prism, in m^3.
    const double volume = 0.5 * 32 * 4.0 * std::sin(2 * M_PI / 32) * 10.0 * 1e-9;
    EXPECT_NEAR(m.report.volume, volume, 1e-6 * volume) << name;
  }
}

TEST(MeshImport, PlyWithQuads) {
  TempDir dir;
  // A unit cube as 6 quads (ascii PLY): triangulated, closed, outward.
  writeText(dir.file("cube.ply"),
            "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 6\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
            "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n");
  const RepairedMesh m = importMesh(dir.file("cube.ply"), ImportOptions{1.0});
  EXPECT_EQ(m.wall.triangles.size(), 12u);
  EXPECT_EQ(m.wall.vertices.size(), 8u);
  EXPECT_NEAR(m.report.volume, 1.0, 1e-12);
}

TEST(MeshImport, RealMeshesFromTheirProvenanceNotes) {
  // Figures from meshes/README.md (computed upstream of this code with assimp and CGAL).
  const RepairedMesh carotid = importMesh(kData + "carotid_bifurcation_sphinxsys.stl", ImportOptions{1e-3});
  EXPECT_EQ(carotid.wall.triangles.size(), 15068u);
  EXPECT_EQ(carotid.wall.vertices.size(), 7536u);
  EXPECT_TRUE(carotid.report.was_closed);
  EXPECT_FALSE(carotid.report.flipped);
  EXPECT_NEAR(carotid.report.volume, 1866.8e-9, 0.1e-9);

  const RepairedMesh aorta = importMesh(kData + "aortoiliac_vmtk.stl", ImportOptions{1e-3});
  EXPECT_EQ(aorta.wall.triangles.size(), 12932u);
  EXPECT_TRUE(aorta.report.flipped);  // the file's faces point inward
  EXPECT_NEAR(aorta.report.volume, 13184e-9, 1e-9);

  const RepairedMesh gmsh = importMesh(kData + "carotid_like_bifurcation_gmsh.stl", ImportOptions{1.0});
  EXPECT_EQ(gmsh.wall.triangles.size(), 11594u);
  ASSERT_EQ(gmsh.report.boundary_loops.size(), 3u);
  EXPECT_FALSE(gmsh.report.was_closed);
  double largest = 0.0;
  for (const auto& l : gmsh.report.boundary_loops) largest = std::max(largest, l.mean_radius);
  EXPECT_NEAR(largest, 0.0025, 0.0002);
  EXPECT_GT(gmsh.closed.triangles.size(), gmsh.wall.triangles.size());

  const RepairedMesh ica = importMesh(kData + "ica_aneurysm_aneurisk_c0015_vampy.vtp", ImportOptions{1e-3});
  EXPECT_EQ(ica.report.input_vertices, 3862u);
  EXPECT_EQ(ica.report.input_triangles, 7485u);  // 7329 triangles + 78 quads split in two
  ASSERT_EQ(ica.report.boundary_loops.size(), 3u);
  double inlet = 0.0;
  for (const auto& l : ica.report.boundary_loops) inlet = std::max(inlet, l.mean_radius);
  EXPECT_NEAR(inlet, 1.56e-3, 0.05e-3);
}

/// The triangles that cap the open ends of `file` (mm), as imported.
std::vector<std::array<int, 3>> capsOf(const std::string& file) {
  const RepairedMesh m = importMesh(kData + file, ImportOptions{1e-3});
  return {m.closed.triangles.begin() + static_cast<long>(m.wall.triangles.size()), m.closed.triangles.end()};
}

TEST(MeshImport, CapsDoNotDependOnTheHeapLayout) {
  // Regression: CGAL's triangulate_hole (defaults) searched the triangles of a 3D Delaunay triangulation of the
  // boundary loop, trying the candidates of each edge in an order that follows the heap addresses of its cells
  // (CGAL lists an edge or facet through the cell of lowest address), and it keeps the first of equally good
  // candidates. On a near-planar end of the Aneurisk vessel two diagonals of a quad weigh exactly the same, so the
  // cap depended on what the process had allocated and freed before. Here the caps are computed with the heap
  // left in different states (blocks of varied sizes allocated, two in three freed, the rest held).
  for (const std::string file : {"ica_aneurysm_aneurisk_c0015_vampy.vtp", "carotid_like_bifurcation_gmsh.stl"}) {
    const auto reference = capsOf(file);
    ASSERT_FALSE(reference.empty()) << file;
    for (const auto& [seed, largest] : std::vector<std::pair<int, int>>{{1, 200}, {2, 200}, {3, 600}, {4, 60}}) {
      std::mt19937 rng(static_cast<unsigned>(seed));
      std::vector<std::unique_ptr<char[]>> held, blocks;
      for (int i = 0; i < 50000; ++i) blocks.emplace_back(new char[8 + rng() % static_cast<unsigned>(largest)]);
      for (std::size_t i = 0; i < blocks.size(); i += 3) held.push_back(std::move(blocks[i]));
      blocks.clear();
      EXPECT_EQ(capsOf(file), reference) << file << ", heap state " << seed;
    }
  }
}

TEST(MeshImport, EveryBrokenInputGivesAClearError) {
  TempDir dir;
  expectMeshError([&] { readMeshFile(dir.file("missing.stl")); }, "no such file");
  writeText(dir.file("empty.stl"), "");
  expectMeshError([&] { readMeshFile(dir.file("empty.stl")); }, "empty");
  std::string garbage(3000, '\0');
  std::mt19937 rng(3);
  for (auto& c : garbage) c = static_cast<char>(rng() & 0x7F);
  writeText(dir.file("garbage.obj"), "this is not a mesh\n" + garbage);
  expectMeshError([&] { readMeshFile(dir.file("garbage.obj")); }, "garbage.obj");
  writeText(dir.file("garbage.stl"), "solid x\nfacet normal what\n");
  expectMeshError([&] { readMeshFile(dir.file("garbage.stl")); }, "garbage.stl");
  writeText(dir.file("nan.stl"),
            "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
            "endsolid x\n");
  expectMeshError([&] { readMeshFile(dir.file("nan.stl")); }, "NaN");
  writeText(dir.file("mesh.xyz"), "1 2 3\n");
  expectMeshError([&] { readMeshFile(dir.file("mesh.xyz")); }, "unsupported");
  expectMeshError([&] { readMeshFile(dir.path()); }, "directory");

  // VTP: truncated appended data, corrupt compressed blocks, not XML at all.
  std::ifstream in(kData + "ica_aneurysm_aneurisk_c0015_vampy.vtp", std::ios::binary);
  const std::string vtp((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  writeText(dir.file("cut.vtp"), vtp.substr(0, vtp.size() / 2));
  expectMeshError([&] { readMeshFile(dir.file("cut.vtp")); }, "VTP");
  std::string corrupt = vtp;
  for (std::size_t i = corrupt.size() - 20000; i < corrupt.size() - 19000; ++i) corrupt[i] = 'x';
  writeText(dir.file("corrupt.vtp"), corrupt);
  expectMeshError([&] { readMeshFile(dir.file("corrupt.vtp")); }, "VTP");
  writeText(dir.file("text.vtp"), "hello");
  expectMeshError([&] { readMeshFile(dir.file("text.vtp")); }, "VTP");
  // An ASCII array: a word where a number should be is named (it read "too few values"), and a short
  // array says how short.
  const std::string ascii_vtp =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "<PolyData><Piece NumberOfPoints=\"3\" NumberOfPolys=\"1\">\n"
      "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">POINTS</DataArray></Points>\n"
      "<Polys><DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">0 1 2</DataArray>"
      "<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">3</DataArray></Polys>\n"
      "</Piece></PolyData></VTKFile>\n";
  auto withPoints = [&](const std::string& points) {
    std::string text = ascii_vtp;
    return text.replace(text.find("POINTS"), 6, points);
  };
  writeText(dir.file("ascii.vtp"), withPoints("0 0 0 1 0 0 0 1 0"));
  EXPECT_EQ(readMeshFile(dir.file("ascii.vtp")).triangles.size(), 1u);
  writeText(dir.file("nan.vtp"), withPoints("0 0 0 nan 0 0 0 1 0"));
  expectMeshError([&] { readMeshFile(dir.file("nan.vtp")); }, "array 'Points': value 4 ('nan') is not a finite number");
  writeText(dir.file("huge.vtp"), withPoints("0 0 0 1e400 7 0 0 1 0"));
  expectMeshError([&] { readMeshFile(dir.file("huge.vtp")); }, "value 4 ('1e400') is not a finite number");
  writeText(dir.file("part.vtp"), withPoints("0 0 0 -x 0 0 0 1 0"));
  expectMeshError([&] { readMeshFile(dir.file("part.vtp")); }, "value 4 ('-x') is not a finite number");
  writeText(dir.file("short.vtp"), withPoints("0 0 0 1 0"));
  expectMeshError([&] { readMeshFile(dir.file("short.vtp")); }, "too few values (5 of 9)");

  // Surfaces that enclose no lumen or whose triangles are all degenerate.
  TriangleMesh flat = box(Vector3d::Zero(), Vector3d(1, 1, 1), 0.25);
  std::vector<std::array<int, 3>> bottom;
  for (std::size_t t = 0; t < flat.triangles.size(); ++t) {
    bool on = true;
    for (int v : flat.triangles[t]) on = on && flat.vertices[static_cast<std::size_t>(v)].z() == 0.0;
    if (on) bottom.push_back(flat.triangles[t]);
  }
  flat.triangles = bottom;
  expectMeshError([&] { repairMesh(flat, "flat"); }, "volume");
  TriangleMesh needles;
  needles.vertices = {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(2, 0, 0), Vector3d(0, 0, 0)};
  needles.triangles = {{0, 1, 3}, {0, 3, 1}};
  expectMeshError([&] { repairMesh(needles, "needles"); }, "needles");
  TriangleMesh nan = flat;
  nan.vertices[0].x() = std::nan("");
  expectMeshError([&] { repairMesh(nan, "nan"); }, "NaN");
  // One vertex thrown far away (a flipped exponent byte in a binary STL): without the check the weld tolerance,
  // a fraction of the bounding box, welds the whole vessel into a point ("every triangle is degenerate").
  TriangleMesh stray = toMetres(tessellatedCylinder(2.0, 20.0, 24, 0.5));
  ASSERT_GT(stray.vertices.size(), 100u);
  EXPECT_NO_THROW(repairMesh(stray, "cylinder"));
  stray.vertices[17].z() = 5e20;
  expectMeshError([&] { repairMesh(stray, "stray"); }, "vertex 17 at");
}

// PLY and OFF files that assimp 5.2 crashed on, hung on or accepted (a fuzzing audit). Each gives a MeshError naming
// the file and the reason, from a check run before assimp sees the file (meshes/src/ply_off_check.cpp).
namespace {

const std::string kTetVertices = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";

std::string asciiPlyHeader(long long vertices, long long faces) {
  return "ply\nformat ascii 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(faces) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

/// The tetrahedron as a binary little-endian PLY, face list cut to `face_bytes` (-1: whole) and the last index of
/// the last face replaced by `last_index`.
std::string binaryTetPly(int last_index = 3, long face_bytes = -1) {
  std::string out = "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
  auto put32 = [&](std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
  };
  const float one = 1.0f;
  std::uint32_t one_bits;
  std::memcpy(&one_bits, &one, 4);
  const std::uint32_t v[4][3] = {{0, 0, 0}, {one_bits, 0, 0}, {0, one_bits, 0}, {0, 0, one_bits}};
  for (const auto& p : v)
    for (std::uint32_t c : p) put32(c);
  const std::size_t face_list = out.size();
  const int f[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, last_index}};
  for (const auto& t : f) {
    out.push_back(3);
    for (int i : t) put32(static_cast<std::uint32_t>(i));
  }
  if (face_bytes >= 0) out.resize(face_list + static_cast<std::size_t>(face_bytes));
  return out;
}

/// Runs readMeshFile(path), expects a MeshError for that file whose reason contains `reason`.
void expectRejected(const std::string& path, const std::string& reason) {
  SCOPED_TRACE(path);
  try {
    readMeshFile(path);
    ADD_FAILURE() << "no MeshError; expected one mentioning '" << reason << "'";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find(fs::path(path).filename().string()), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find(reason), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(MeshImport, PlyFaceIndexOutOfRangeOrCutShortIsAClearErrorNotASegfault) {
  TempDir dir;
  writeText(dir.file("neg.ply"), asciiPlyHeader(4, 4) + kTetVertices + "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 -5\n");
  expectRejected(dir.file("neg.ply"), "face 3 refers to vertex -5 (the file has 4 vertices");
  writeText(dir.file("big.ply"), asciiPlyHeader(4, 4) + kTetVertices + "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 300\n");
  expectRejected(dir.file("big.ply"), "face 3 refers to vertex 300 (the file has 4 vertices");
  writeText(dir.file("bin_big.ply"), binaryTetPly(1000000));
  expectRejected(dir.file("bin_big.ply"), "face 3 refers to vertex 1000000 (the file has 4 vertices)");
  writeText(dir.file("bin_cut.ply"), binaryTetPly(3, 20));  // 1 face and 7 bytes of the second
  expectRejected(dir.file("bin_cut.ply"), "the file ends inside face 1 of 4");
  // The same file whole loads.
  writeText(dir.file("bin.ply"), binaryTetPly());
  EXPECT_EQ(readMeshFile(dir.file("bin.ply")).triangles.size(), 4u);
}

TEST(MeshImport, PlyOrOffCountsThatDoNotMatchTheBodyAreAClearErrorNotAnAbort) {
  TempDir dir;
  const std::string faces = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  writeText(dir.file("counts.off"), "OFF\n400 4 0\n" + kTetVertices + faces);
  expectRejected(dir.file("counts.off"), "the header declares 400 vertices and 4 faces but only 8 lines follow");
  writeText(dir.file("fewer_faces.off"), "OFF\n4 5 0\n" + kTetVertices + faces);
  expectRejected(dir.file("fewer_faces.off"), "the header declares 4 vertices and 5 faces but only 8 lines follow");
  // element vertex 2, the faces use vertex 3: the 4 vertex lines shift the faces (the first ones list 0 vertices)...
  writeText(dir.file("lessv.ply"), asciiPlyHeader(2, 4) + kTetVertices + faces);
  expectRejected(dir.file("lessv.ply"), "face 0 (line 12) has no vertices but its line holds 2 more values");
  // ... and with only 2 vertex lines the index is out of range.
  writeText(dir.file("two.ply"), asciiPlyHeader(2, 1) + "0 0 0\n1 0 0\n3 0 1 3\n");
  expectRejected(dir.file("two.ply"), "face 0 refers to vertex 3 (the file has 2 vertices");
  writeText(dir.file("more_faces.ply"), asciiPlyHeader(4, 1000) + kTetVertices + faces);
  expectRejected(dir.file("more_faces.ply"), "the header declares 1000 faces but the file holds at most 4");
}

TEST(MeshImport, PlyWithoutEndHeaderOrWithHugeCountsIsAClearErrorNotAHang) {
  TempDir dir;
  writeText(dir.file("noend.ply"), "ply\nformat ascii 1.0\nelement vertex 4\n");
  expectRejected(dir.file("noend.ply"), "the PLY header has no end_header");
  writeText(dir.file("huge.ply"), asciiPlyHeader(2000000000, 2000000000) + kTetVertices +
                                      "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  expectRejected(dir.file("huge.ply"), "the header declares 2000000000 vertices but the file holds at most 8");
  std::string bin = binaryTetPly();
  bin.replace(bin.find("vertex 4"), 8, "vertex 2000000000");
  writeText(dir.file("huge_bin.ply"), bin);
  expectRejected(dir.file("huge_bin.ply"), "the header declares 2000000000 vertices but the file holds at most 8");
}

TEST(MeshImport, OffFaceIndexOutOfRangeIsAClearErrorNotAccepted) {
  TempDir dir;
  writeText(dir.file("oor.off"), "OFF\n4 4 0\n" + kTetVertices + "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 9\n");
  expectRejected(dir.file("oor.off"), "face 3 refers to vertex 9 (the file has 4 vertices; line 10)");
  writeText(dir.file("neg.off"), "OFF\n4 4 0\n" + kTetVertices + "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 -1\n");
  expectRejected(dir.file("neg.off"), "face 3 refers to vertex -1");
}

TEST(MeshImport, PlyAndOffVariantsStillLoad) {
  TempDir dir;
  // ascii PLY with CRLF line ends, comments, normals, colours, an extra face property and a trailing blank line.
  std::string crlf =
      "ply\nformat ascii 1.0\ncomment made by hand\nobj_info none\nelement vertex 4\nproperty float x\n"
      "property float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 4\n"
      "property list uint8 int32 vertex_indices\nproperty int flags\nend_header\n"
      "0 0 0 0 0 1 255 0 0\n1 0 0 0 0 1 255 0 0\n0 1 0 0 0 1 255 0 0\n0 0 1 0 0 1 255 0 0\n"
      "3 0 2 1 7\n3 0 1 3 7\n3 0 3 2 7\n3 1 2 3 7\n\n";
  for (std::size_t at = crlf.find('\n'); at != std::string::npos; at = crlf.find('\n', at + 2)) crlf.insert(at, "\r");
  writeText(dir.file("crlf.ply"), crlf);
  EXPECT_EQ(readMeshFile(dir.file("crlf.ply")).triangles.size(), 4u);
  // Big-endian binary PLY, double coordinates, ushort list lengths, uint indices.
  std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
                   "property double z\nelement face 4\nproperty list ushort uint vertex_indices\nend_header\n";
  auto putBig = [&](std::uint64_t v, int bytes) {
    for (int k = bytes - 1; k >= 0; --k) be.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
  };
  const double one = 1.0;
  std::uint64_t one_bits;
  std::memcpy(&one_bits, &one, 8);
  for (int v = 0; v < 4; ++v)
    for (int c = 0; c < 3; ++c) putBig(v == c + 1 ? one_bits : 0, 8);
  const int tet_faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const auto& f : tet_faces) {
    putBig(3, 2);
    for (int i : f) putBig(static_cast<std::uint64_t>(i), 4);
  }
  writeText(dir.file("be.ply"), be);
  EXPECT_EQ(readMeshFile(dir.file("be.ply")).triangles.size(), 4u);
  // OFF with colours, comments and blank lines, and with the counts on the keyword's line.
  writeText(dir.file("coff.off"), "# a comment\nCOFF\n# another\n4 4 6\n\n0 0 0 255 0 0 255\n1 0 0 255 0 0 255\n"
                                  "0 1 0 255 0 0 255\n0 0 1 255 0 0 255\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n\n");
  EXPECT_EQ(readMeshFile(dir.file("coff.off")).triangles.size(), 4u);
  writeText(dir.file("one_line.off"), "OFF 4 4 0\n" + kTetVertices + "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  EXPECT_EQ(readMeshFile(dir.file("one_line.off")).triangles.size(), 4u);
}

TEST(MeshImport, InwardAndOutwardFilesGiveTheSameSurface) {
  TempDir dir;
  TriangleMesh b = vesselB();
  writeStl(b, dir.file("out.stl"));
  b.flip();
  writeStl(b, dir.file("in.stl"));
  const RepairedMesh out = importMesh(dir.file("out.stl"), ImportOptions{1e-3});
  const RepairedMesh in = importMesh(dir.file("in.stl"), ImportOptions{1e-3});
  EXPECT_FALSE(out.report.flipped);
  EXPECT_TRUE(in.report.flipped);
  ASSERT_EQ(in.wall.triangles.size(), out.wall.triangles.size());
  EXPECT_NEAR(in.report.volume, out.report.volume, 1e-12 * out.report.volume);
  for (std::size_t t = 0; t < out.wall.triangles.size(); t += 97)
    EXPECT_LT((in.wall.faceNormal(t) - out.wall.faceNormal(t)).norm(), 1e-9);
}

// ---------------------------------------------------------------------------------------------------------------
// The mesh wall constraint
// ---------------------------------------------------------------------------------------------------------------

TEST(MeshWall, GapAgreesWithTheAnalyticCylinderWithinTheTessellationError) {
  const double R = 2e-3;
  const int sides = 64;
  const RepairedMesh mesh = repairMesh(toMetres(tessellatedCylinder(2.0, 20.0, sides, 0.5)), "cylinder");
  // The exact distance to the facets (no smoothing; the smoothed gap is tested below).
  const MeshWallConstraint wall("vessel", mesh, WallSide::Inside, std::nullopt, false, MeshSmoothing{false});
  EXPECT_TRUE(wall.isExactDistance());
  const CylinderConstraint exact("exact", Vector3d::Zero(), Vector3d::UnitZ(), R, RobotSide::Inside);
  // The facets lie inside the circle by at most R (1 - cos(pi / sides)).
  const double tessellation = R * (1.0 - std::cos(M_PI / sides));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> radial(0.0, 2.6e-3), angle(0.0, 2 * M_PI), axial(4e-3, 16e-3);
  int inside = 0, outside = 0;
  for (int i = 0; i < 2000; ++i) {
    const double rho = radial(rng), t = angle(rng);
    const Vector3d p(rho * std::cos(t), rho * std::sin(t), axial(rng));
    const SurfaceQuery q = wall.query(p);
    const SurfaceQuery e = exact.query(p);
    ASSERT_LE(std::abs(q.distance - e.distance), tessellation + 1e-12) << "at " << p.transpose();
    (q.distance > 0 ? inside : outside)++;
    EXPECT_EQ(q.distance > 0, rho < R * std::cos(M_PI / sides) - 1e-9 || (rho < R && q.distance > 0));
    EXPECT_NEAR(q.normal.norm(), 1.0, 1e-12);
    EXPECT_NEAR((q.closest - p).norm(), std::abs(q.distance), 1e-12);
    // normal = gradient of the distance (finite differences, away from the facet edges)
    // (The distance is not differentiable on the medial planes of the facets: skip the axis and the bisectors.)
    const double facet = t / (2 * M_PI / sides);
    if (rho > 0.5 * R && std::abs(facet - std::round(facet)) > 1e-3 && std::abs(q.distance) > 1e-5) {
      Vector3d fd;
      for (int k = 0; k < 3; ++k) {
        Vector3d a = p, b = p;
        a[k] += 1e-8;
        b[k] -= 1e-8;
        fd[k] = (wall.distance(a) - wall.distance(b)) / 2e-8;
      }
      EXPECT_LT((fd - q.normal).norm(), 1e-5) << "at " << p.transpose();
    }
  }
  EXPECT_GT(inside, 100);
  EXPECT_GT(outside, 100);
  // The robot inside: the normal points toward the axis on the free side.
  const SurfaceQuery q = wall.query(Vector3d(1.5e-3, 0, 10e-3));
  EXPECT_GT(q.distance, 0.0);
  EXPECT_LT(q.normal.x(), -0.99);
  // Outside an obstacle of the same shape the signs flip.
  const MeshWallConstraint obstacle("pillar", mesh, WallSide::Outside, std::nullopt, false, MeshSmoothing{false});
  EXPECT_NEAR(obstacle.distance(Vector3d(1.5e-3, 0, 10e-3)), -q.distance, 1e-15);
  EXPECT_EQ(wall.kind(), "mesh");
  const auto copy = wall.clone();
  EXPECT_EQ(copy->distance(Vector3d(0, 1e-3, 5e-3)), wall.distance(Vector3d(0, 1e-3, 5e-3)));
}

namespace {
/// Largest change of the normal (rad) and of the gap (m) between neighbouring points of an arc at radius `rho`
/// about the z axis (height z) over the angles [0, span], in `steps` steps.
std::pair<double, double> largestStepChange(const WallConstraint& wall, double rho, double z, double span, int steps) {
  double turn = 0.0, jump = 0.0;
  SurfaceQuery before = wall.query(Vector3d(rho, 0, z));
  for (int i = 1; i <= steps; ++i) {
    const double t = span * i / steps;
    const SurfaceQuery q = wall.query(Vector3d(rho * std::cos(t), rho * std::sin(t), z));
    turn = std::max(turn, std::acos(std::clamp(q.normal.normalized().dot(before.normal.normalized()), -1.0, 1.0)));
    jump = std::max(jump, std::abs(q.distance - before.distance));
    before = q;
  }
  return {turn, jump};
}
}  // namespace

TEST(MeshWall, SmoothedGapAndNormalAreContinuousAcrossFacetEdges) {
  const double R = 2e-3, rod = 0.9e-3;
  const int sides = 64;
  const double dihedral = 2 * M_PI / sides, tessellation = R * (1.0 - std::cos(M_PI / sides));
  const RepairedMesh mesh = repairMesh(toMetres(tessellatedCylinder(2.0, 20.0, sides, 0.5)), "cylinder");
  const MeshWallConstraint smooth("vessel", mesh);  // smooth_normals is the default
  const MeshWallConstraint faceted("vessel", mesh, WallSide::Inside, std::nullopt, false, MeshSmoothing{false});
  EXPECT_FALSE(smooth.isExactDistance());
  // The automatic smoothing length: an eighth of the chord error of the facets.
  EXPECT_NEAR(smooth.smoothingLength(), 0.125 * tessellation, 0.01 * tessellation);

  // Where a robot centreline touches (rod radius from the wall), walking across two facet edges: the faceted
  // normal jumps by the dihedral angle, the smoothed one turns in steps far below it; both gaps are continuous.
  const double span = 2 * dihedral;
  const int steps = 4000;
  const auto [faceted_turn, faceted_jump] = largestStepChange(faceted, R - rod, 10e-3, span, steps);
  const auto [smooth_turn, smooth_jump] = largestStepChange(smooth, R - rod, 10e-3, span, steps);
  const double step_length = (R - rod) * span / steps;
  EXPECT_GT(faceted_turn, 0.9 * dihedral);
  EXPECT_LT(smooth_turn, 0.02 * dihedral);
  EXPECT_LT(faceted_jump, 1.0001 * step_length);
  EXPECT_LT(smooth_jump, 1.0001 * step_length);
  std::printf("largest normal turn per %.2g m step at the contact offset: faceted %.3g rad, smoothed %.3g rad "
              "(dihedral %.3g rad, tau %.3g m)\n", step_length, faceted_turn, smooth_turn, dihedral, smooth.smoothingLength());

  // Within R/2 of the wall (where the nearest wall is unique) the smoothed gap agrees with the analytic cylinder
  // within the tessellation error, and the normal is its exact gradient, across the facet edges too.
  const CylinderConstraint exact("exact", Vector3d::Zero(), Vector3d::UnitZ(), R, RobotSide::Inside);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> radial(0.5 * R, 1.3 * R), angle(0.0, 2 * M_PI), axial(4e-3, 16e-3);
  double worst = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double rho = radial(rng), t = angle(rng);
    const Vector3d p(rho * std::cos(t), rho * std::sin(t), axial(rng));
    const SurfaceQuery q = smooth.query(p);
    worst = std::max(worst, std::abs(q.distance - exact.distance(p)));
    ASSERT_LE(std::abs(q.distance - exact.distance(p)), tessellation + 1e-12) << "at " << p.transpose();
    EXPECT_EQ(q.distance > 0, faceted.distance(p) > 0) << "at " << p.transpose();
    Vector3d fd;
    for (int k = 0; k < 3; ++k) {
      Vector3d a = p, b = p;
      a[k] += 1e-9;
      b[k] -= 1e-9;
      fd[k] = (smooth.distance(a) - smooth.distance(b)) / 2e-9;
    }
    if (std::abs(q.distance) > 1e-7) {
      EXPECT_LT((fd - q.normal).norm(), 1e-5) << "at " << p.transpose();
    }
  }
  std::printf("smoothed gap vs. the analytic cylinder: largest difference %.3g m (tessellation error %.3g m)\n", worst,
              tessellation);
  // The robot inside: the normal points toward the axis; the clone keeps the smoothing.
  EXPECT_LT(smooth.query(Vector3d(1.5e-3, 0, 10e-3)).normal.x(), -0.99);
  EXPECT_EQ(smooth.clone()->distance(Vector3d(0, 1.1e-3, 5e-3)), smooth.distance(Vector3d(0, 1.1e-3, 5e-3)));
}

TEST(MeshWall, EdgePseudoNormalsDoNotDependOnWhatTheHeapHeld) {
  // Regression: the per-edge pseudo-normals were summed into unordered_map::operator[], whose new Eigen::Vector3d
  // is not zeroed; each edge normal started from whatever the reused heap block held, so the side of a point
  // nearest to an edge (and the sign of its gap) depended on what ran before in the process. Just outside each
  // edge midpoint of a box (robot inside), along the mean of the two face normals, the nearest feature is that
  // edge and the gap is exactly minus the offset.
  const RepairedMesh mesh = repairMesh(toMetres(box(Vector3d(0, 0, 0), Vector3d(4, 6, 8), 1.0)), "box");
  const auto wall = [&] {
    const StaleHeapContents stale;
    return std::make_unique<MeshWallConstraint>("box", mesh);
  }();
  ASSERT_EQ(wall->smoothingLength(), 0.0);  // no curved edges: the exact distance
  std::map<std::pair<int, int>, Vector3d> normal_sum;
  for (std::size_t f = 0; f < mesh.closed.triangles.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.closed.triangles[f][k], b = mesh.closed.triangles[f][(k + 1) % 3];
      normal_sum.try_emplace({std::min(a, b), std::max(a, b)}, Vector3d::Zero()).first->second += mesh.closed.faceNormal(f);
    }
  const double offset = 1e-4;
  int wrong = 0;
  for (const auto& [edge, n] : normal_sum) {
    const Vector3d mid = 0.5 * (mesh.closed.vertices[edge.first] + mesh.closed.vertices[edge.second]);
    const double d = wall->distance(mid + offset * n.normalized());
    if (!(std::abs(d + offset) < 1e-12)) ++wrong;
  }
  EXPECT_GT(normal_sum.size(), 600u);
  EXPECT_EQ(wrong, 0) << "points just outside the box, nearest to an edge, not past the wall by the offset";
}

namespace {

/// Distance from p to triangle (a, b, c), written independently of the library's (Ericson's) formula: the
/// projection onto the plane when it falls inside, else the nearest of the three edges.
double bruteTriangleDistance(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const auto segment = [&](const Vector3d& u, const Vector3d& v) {
    const double t = std::clamp((p - u).dot(v - u) / (v - u).squaredNorm(), 0.0, 1.0);
    return (p - (u + t * (v - u))).norm();
  };
  const Vector3d n = (b - a).cross(c - a);
  const Vector3d q = p - n * (n.dot(p - a) / n.squaredNorm());
  if (n.dot((b - a).cross(q - a)) >= 0 && n.dot((c - b).cross(q - b)) >= 0 && n.dot((a - c).cross(q - c)) >= 0)
    return std::abs(n.dot(p - a)) / n.norm();
  return std::min({segment(a, b), segment(b, c), segment(c, a)});
}

/// Points in and around the real carotid (m): in the lumen around the axis of the common carotid, on and near the
/// wall on both sides (at vertices, edge midpoints and centroids), and anywhere in a box around the vessel.
std::vector<Vector3d> carotidProbePoints(const RepairedMesh& mesh) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Vector3d> points;
  const Vector3d base(1.766034e-3, 5.909120e-3, -29e-3);  // the fitted axis (bench/bench_meshes.cpp)
  const Vector3d axis = Eigen::Quaterniond(0.997902982, 0.050316390, 0.040717316, 0.0).normalized() * Vector3d::UnitZ();
  const Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  for (int i = 0; i < 300; ++i) {
    const double r = 2e-3 * std::sqrt(unit(rng)), t = 2 * M_PI * unit(rng);
    points.push_back(base + 25e-3 * unit(rng) * axis + r * (std::cos(t) * e1 + std::sin(t) * e2));
  }
  const auto& v = mesh.closed.vertices;
  for (int i = 0; i < 300; ++i) {
    const auto& t = mesh.wall.triangles[static_cast<std::size_t>(unit(rng) * static_cast<double>(mesh.wall.triangles.size()))];
    const Vector3d n = mesh.wall.faceNormal(&t - mesh.wall.triangles.data());
    const Vector3d at = i % 3 == 0   ? v[t[0]]
                        : i % 3 == 1 ? Vector3d(0.5 * (v[t[0]] + v[t[1]]))
                                     : Vector3d((v[t[0]] + v[t[1]] + v[t[2]]) / 3.0);
    points.push_back(at + (i % 4 == 0 ? 0.0 : 0.3e-3 * (2 * unit(rng) - 1)) * n);
  }
  const auto [lo, hi] = mesh.closed.bounds();
  for (int i = 0; i < 200; ++i) {
    const Vector3d u(unit(rng), unit(rng), unit(rng));
    points.push_back(lo - 2e-3 * Vector3d::Ones() + u.cwiseProduct(hi - lo + 4e-3 * Vector3d::Ones()));
  }
  return points;
}

}  // namespace

TEST(MeshWall, GapIsTheDistanceToTheNearestTriangleOfTheRealCarotid) {
  // The faceted gap against the smallest distance over all 15,068 triangles (brute force), on points in the
  // lumen, near and on the wall, and around the vessel: the same to rounding, and positive in the lumen.
  const RepairedMesh mesh = importMesh(kData + "carotid_bifurcation_sphinxsys.stl", ImportOptions{1e-3});
  const MeshWallConstraint wall("carotid", mesh, WallSide::Inside, std::nullopt, false, MeshSmoothing{false});
  const std::vector<Vector3d> points = carotidProbePoints(mesh);
  double worst = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vector3d& p = points[i];
    double brute = INFINITY;
    for (const auto& t : mesh.wall.triangles)
      brute = std::min(brute, bruteTriangleDistance(p, mesh.wall.vertices[t[0]], mesh.wall.vertices[t[1]], mesh.wall.vertices[t[2]]));
    const double gap = wall.distance(p);
    worst = std::max(worst, std::abs(std::abs(gap) - brute));
    EXPECT_NEAR(std::abs(gap), brute, 1e-15) << "at " << p.transpose();
    if (i < 300) {
      EXPECT_GT(gap, 0.0) << "a lumen point at " << p.transpose();
    }
  }
  std::printf("%zu points: largest difference from the brute-force distance %.3g m\n", points.size(), worst);
}

TEST(MeshWall, GapDoesNotDependOnTheOrderOfQueries) {
  // Regression: the nearest-triangle search was seeded with the thread's previous answer when the previous point
  // was near. Where several triangles are equally near (the nearest feature a vertex or an edge), the seed decided
  // which one the gap used, and with it which triangles the smoothed gap blends: the gap changed with what had been
  // asked just before (before the fix 362 of the smoothed answers here changed, by up to about 1e-7 m). Near
  // the vertices of the real carotid, on both sides of the wall, each point is asked after a far-away point and
  // again just after a point nudged toward each of the triangles around its vertex: the answers must be identical.
  const RepairedMesh mesh = importMesh(kData + "carotid_bifurcation_sphinxsys.stl", ImportOptions{1e-3});
  const auto& v = mesh.wall.vertices;
  const auto& triangles = mesh.wall.triangles;
  std::vector<std::vector<std::size_t>> around(v.size());
  for (std::size_t f = 0; f < triangles.size(); ++f)
    for (int k : triangles[f]) around[static_cast<std::size_t>(k)].push_back(f);
  const Vector3d far_away(0.05, 0.05, 0.05);
  const double tau = MeshWallConstraint("carotid", mesh).smoothingLength();
  ASSERT_GT(tau, 0.0);
  for (const bool smooth : {true, false}) {
    const MeshWallConstraint wall("carotid", mesh, WallSide::Inside, std::nullopt, false, MeshSmoothing{smooth});
    int asked = 0, changed = 0;
    for (const double offset : {-20 * tau, -2 * tau, 0.5 * tau, 2 * tau, 20 * tau, 200 * tau, 2000 * tau}) {
      for (std::size_t i = 0; i < v.size(); i += 5) {
        Vector3d n = Vector3d::Zero();
        for (std::size_t f : around[i]) n += mesh.wall.faceNormal(f);
        const Vector3d p = v[i] + offset * n.normalized();  // offset < 0: in the lumen
        (void)wall.query(far_away);
        const SurfaceQuery fresh = wall.query(p);
        for (std::size_t f : around[i]) {
          const Vector3d centroid = (v[triangles[f][0]] + v[triangles[f][1]] + v[triangles[f][2]]) / 3.0;
          (void)wall.query(p + 0.3 * std::abs(offset) * (centroid - v[i]).normalized());
          const SurfaceQuery after = wall.query(p);
          ++asked;
          if (after.distance != fresh.distance || after.normal != fresh.normal) ++changed;
        }
      }
    }
    EXPECT_GT(asked, 40000);
    EXPECT_EQ(changed, 0) << (smooth ? "smoothed" : "faceted") << ": answers that changed with the query before them";
  }
}

namespace {
/// The cylinder of radius 2 mm about the z axis, z in [0, 20] mm, without its end faces (two open ends).
RepairedMesh openCylinder() {
  TriangleMesh open = toMetres(tessellatedCylinder(2.0, 20.0, 48, 0.5));
  std::vector<std::array<int, 3>> side;
  for (const auto& t : open.triangles) {
    const double z0 = open.vertices[t[0]].z(), z1 = open.vertices[t[1]].z(), z2 = open.vertices[t[2]].z();
    if (!(z0 == z1 && z1 == z2)) side.push_back(t);
  }
  open.triangles = side;
  return repairMesh(open, "open cylinder");
}
}  // namespace

TEST(MeshWall, OpenEndsDecideTheSideButDoNotPush) {
  // A cylinder without its end faces: the caps close it for the side test only (caps: open).
  const RepairedMesh mesh = openCylinder();
  ASSERT_EQ(mesh.report.boundary_loops.size(), 2u);
  const MeshWallConstraint wall("vessel", mesh);
  // Near the open end on the axis: the nearest wall is the side wall (about R away), not the cap.
  const Vector3d near_end(0, 0, 19.9e-3);
  EXPECT_NEAR(wall.distance(near_end), 2e-3 * std::cos(M_PI / 48), 2e-3 * (1 - std::cos(M_PI / 48)) + 1e-9);
  // Past the open end the point is outside the (capped) lumen.
  EXPECT_LT(wall.distance(Vector3d(0, 0, 21e-3)), 0.0);
  // With caps: walls the cap pushes.
  const MeshWallConstraint capped("vessel", mesh, WallSide::Inside, std::nullopt, true);
  EXPECT_NEAR(capped.distance(near_end), 0.1e-3, 1e-9);
}

TEST(MeshWall, FreeSideDistanceIsTheDistanceToTheCappedSurface) {
  const RepairedMesh mesh = openCylinder();
  const MeshWallConstraint wall("vessel", mesh, WallSide::Inside, std::nullopt, false, MeshSmoothing{false, 0.0});
  const double inner = 2e-3 * std::cos(M_PI / 48);  // the 48-gon's inner radius
  // Near the open end on the axis the cap is nearer than the side wall; past it, the cap too.
  EXPECT_NEAR(*wall.freeSideDistance(Vector3d(0, 0, 19.9e-3)), 0.1e-3, 1e-12);
  EXPECT_NEAR(*wall.freeSideDistance(Vector3d(0, 0, 21e-3)), -1e-3, 1e-12);
  EXPECT_NEAR(*wall.freeSideDistance(Vector3d(0, 0, 10e-3)), inner, 1e-12);
  EXPECT_NEAR(*wall.freeSideDistance(Vector3d(0.05, 0, 10e-3)), -(0.05 - 2e-3), 1e-9);
  // Along the axis through the open end the wall's own distance jumps from about +R to -R, the free side's
  // distance is continuous and 1-Lipschitz (the property the infeasible-start test rests on); both have
  // the same sign everywhere. Smoothing does not change it.
  const MeshWallConstraint smooth("vessel", mesh, WallSide::Inside, std::nullopt, false, MeshSmoothing{true, 0.1e-3});
  for (const WallConstraint* w : {static_cast<const WallConstraint*>(&wall), static_cast<const WallConstraint*>(&smooth)}) {
    double jump = 0.0, steepest = 0.0;
    const double h = 1e-5;
    for (double z = 15e-3; z < 25e-3; z += h) {
      const Vector3d a(0.3e-3, 0, z), b(0.3e-3, 0, z + h);
      jump = std::max(jump, std::abs(w->distance(b) - w->distance(a)));
      steepest = std::max(steepest, std::abs(*w->freeSideDistance(b) - *w->freeSideDistance(a)) / h);
      EXPECT_EQ(*w->freeSideDistance(a) > 0.0, w->distance(a) > 0.0) << z;
    }
    EXPECT_GT(jump, 3e-3);
    EXPECT_LE(steepest, 1.0 + 1e-9);
  }
  // With the caps as walls, the wall is the closed surface itself.
  const MeshWallConstraint capped("vessel", mesh, WallSide::Inside, std::nullopt, true);
  EXPECT_NEAR(*capped.freeSideDistance(Vector3d(0, 0, 21e-3)), capped.distance(Vector3d(0, 0, 21e-3)), 1e-15);
}

// The solver leaves far candidate nodes with a lower bound of their gap (FarGaps, shooting.hpp): a point p
// certifies that every x with freeSideDistance(p) - |x - p| - freeSideSlack() > 0 has distance(x) at least that
// large. Checked on a coarse cylinder (its soft minimum lies far below the faceted distance along the facet
// edges) and on the open one (past its open end the wall's own distance jumps), with pairs of points up to
// 3 mm apart; the slack is needed: without it the bound fails.
TEST(MeshWall, TheFreeSideDistanceLessItsSlackBoundsTheGapNearby) {
  const RepairedMesh coarse = repairMesh(toMetres(tessellatedCylinder(2.0, 20.0, 12, 0.5)), "cylinder");
  const RepairedMesh open = openCylinder();
  const MeshWallConstraint smooth("coarse", coarse, WallSide::Inside, std::nullopt, false, MeshSmoothing{true, 0.1e-3});
  const MeshWallConstraint faceted("coarse", coarse, WallSide::Inside, std::nullopt, false, MeshSmoothing{false});
  const MeshWallConstraint ends("open", open, WallSide::Inside, std::nullopt, false, MeshSmoothing{true, 0.05e-3});
  EXPECT_NEAR(smooth.freeSideSlack(), 0.1e-3 * std::log(64.0), 1e-15);
  EXPECT_EQ(faceted.freeSideSlack(), 0.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> radial(0.0, 1.95e-3), angle(0.0, 2 * M_PI), axial(2e-3, 23e-3), step(-1.0, 1.0);
  for (const MeshWallConstraint* wall : {&smooth, &faceted, &ends}) {
    int certified = 0, failed = 0, failed_without_slack = 0;
    for (int i = 0; i < 20000; ++i) {
      const double rho = radial(rng), t = angle(rng);
      const Vector3d p(rho * std::cos(t), rho * std::sin(t), axial(rng));
      const Vector3d x = p + 1.5e-3 * Vector3d(step(rng), step(rng), step(rng));
      const std::optional<double> side = wall->freeSideDistance(p);
      ASSERT_TRUE(side.has_value());
      const double d = wall->distance(x), bound = *side - (x - p).norm();
      if (bound - wall->freeSideSlack() > 0.0) {
        ++certified;
        failed += d < bound - wall->freeSideSlack() - 1e-15;
      }
      failed_without_slack += bound > 0.0 && d < bound - 1e-15;
    }
    std::printf("  %s (slack %.3g m): %d certified pairs, %d below the bound; without the slack %d\n",
                wall->id().c_str(), wall->freeSideSlack(), certified, failed, failed_without_slack);
    EXPECT_GT(certified, 1000);
    EXPECT_EQ(failed, 0);
    if (wall != &faceted) {
      EXPECT_GT(failed_without_slack, 0);
    }
  }
}

// A mesh wall acting from s1 on, placed so that the base lies farther outside the capped lumen than s1: no
// shape brings the region into the lumen. The solve refuses the start at once (case 1's mesh scene offset
// by 50 mm searched for 72 s, 10 s per step, before failing). Within reach, past the open end by less
// than s1, the start is taken up.
TEST(MeshWall, ARegionThatCannotReachTheLumenIsAClearError) {
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  const RepairedMesh mesh = openCylinder();
  LoadCase lc = loadCases(scene).front();
  lc.tensions.assign(lc.tensions.size(), 0.0);  // straight along the tube's axis
  auto solveWith = [&](const Vector3d& offset) {
    RepairedMesh moved = mesh;
    for (auto* m : {&moved.wall, &moved.closed})
      for (Vector3d& v : m->vertices) v += offset;
    const MeshWallConstraint wall("vessel", moved, WallSide::Inside, ArcLengthRegion{0.013, 0.02});
    const ContactSet contacts(robot, {&wall});
    WarmStart warm;
    return ForwardSolver(robot).solve(lc, warm, &contacts);
  };
  const Solution far = solveWith(Vector3d(0.05, 0, 0));
  EXPECT_EQ(far.status, SolveStatus::InvalidInput);
  EXPECT_NE(far.message.find("wall 'vessel' lies farther from the robot base than its first candidate node"),
            std::string::npos)
      << far.message;
  // The tube over z in [5, 25] mm: the base lies 5 mm outside its capped end, the region's nodes inside it.
  const Solution near = solveWith(Vector3d(0, 0, 5e-3));
  EXPECT_TRUE(near.converged()) << near.message;
}

// The far-node bounds of the contact solve's passes (FarGaps, shooting.hpp) on a mesh wall certify through
// its capped surface's distance: the wall's own distance jumps from about +R to -R across an open end, and a
// certificate from a node inside the tube near its end would have bounded the nodes past it above zero (the
// rod leaving the open end then read as free: review of session 28). The straight VSNC robot along the open
// 2 mm tube, z in [0, 20] mm, its candidate nodes from 13 mm to the tip at 26.08 mm: every bound lies below
// the exact gap, with and without smoothing, and the nodes past the end keep their (negative) gaps.
TEST(MeshWall, FarNodeBoundsHoldPastAnOpenEnd) {
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  LoadCase lc = loadCases(scene).front();
  lc.tensions.assign(lc.tensions.size(), 0.0);
  const ForwardSolver solver(robot);
  WarmStart free;
  ASSERT_TRUE(solver.solve(lc, free).converged());
  const RepairedMesh mesh = openCylinder();
  for (const MeshSmoothing smoothing : {MeshSmoothing{false}, MeshSmoothing{true, 0.02e-3}}) {
    const MeshWallConstraint wall("vessel", mesh, WallSide::Inside, ArcLengthRegion{0.013, robot.length()}, false,
                                  smoothing);
    EXPECT_FALSE(wall.distanceIsFreeSideDistance());
    const ContactSet contacts(robot, {&wall}, 0.2e-3);
    const int n = static_cast<int>(contacts.nodes().size());
    const std::vector<char> none(n, 0);
    const ShootingGrid grid = ShootingGrid::build(robot, lc, robot.length() / 48.0, &contacts, &none);
    using V = ceres::Jet<double, 2>;
    auto pass = [&](FarGaps far) {
      std::vector<V> forces(n, V(0.0)), gaps;
      Vec3T<V> E0 = free.E0.cast<V>(), M0 = free.M0.cast<V>(), EL, ML;
      const PassOutput out = shootWithContacts<0, 2>(robot, grid, lc, free.directions, contacts, forces, gaps, E0, M0,
                                                     EL, ML, nullptr, ForwardOptions{}.piece_tolerance, nullptr,
                                                     nullptr, nullptr, nullptr, nullptr, far);
      EXPECT_TRUE(out.ok) << out.message;
      return gaps;
    };
    const std::vector<V> exact = pass(FarGaps::Exact), bounded = pass(FarGaps::Bounded);
    int past = 0, bounds = 0;
    for (int i = 0; i < n; ++i) {
      past += exact[i].a < 0.0;
      bounds += bounded[i].a != exact[i].a;
      EXPECT_LE(bounded[i].a, exact[i].a) << "node " << i << " at s = " << contacts.nodes()[i].s;
    }
    std::printf("  smoothing %s: %d of %d nodes past the open end, %d bounded\n", smoothing.enabled ? "on" : "off",
                past, n, bounds);
    EXPECT_GT(past, 10);
  }
}

// Misplaced within reach (the tube 8 mm to the side: the base 6 mm outside it, less than s1 = 13 mm): an
// equilibrium may exist, so the start is not refused, but the rod starts inside the wall, as deep at 1/8 of
// the load as at 1/4, and the load continuation cannot start from there. It ends after its first stage
// failed twice (it halved that stage down to 1/4096 of the load: 11 failures, 9 s a step of case 1's mesh
// scene), naming the wall and the depth.
TEST(MeshWall, AWallMisplacedWithinReachFailsSoonNamingTheWall) {
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  RepairedMesh moved = openCylinder();
  for (auto* m : {&moved.wall, &moved.closed})
    for (Vector3d& v : m->vertices) v += Vector3d(8e-3, 0, 0);
  const MeshWallConstraint wall("vessel", moved, WallSide::Inside, ArcLengthRegion{0.013, 0.02});
  const ContactSet contacts(robot, {&wall});
  WarmStart warm;
  const ForwardOptions options;
  const Solution sol = ForwardSolver(robot, options).solve(loadCases(scene).front(), warm, &contacts);
  EXPECT_FALSE(sol.converged());
  EXPECT_NE(sol.message.find("starts with the rod inside wall 'vessel' (its centreline"), std::string::npos)
      << sol.message;
  EXPECT_NE(sol.message.find("is the wall placed and scaled right?"), std::string::npos) << sol.message;
  // The contact-free start refused, then the first stage at 1/4 and 1/8 of the load.
  EXPECT_LE(sol.iterations, 3 * options.max_iterations) << sol.message;
}

TEST(MeshWall, ASceneWithTypeMeshLoadsAndBuildsTheWall) {
  TempDir dir;
  writeStl(vesselB(), dir.file("vessel_b.stl"));
  std::ifstream in(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const std::string vsnc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  writeText(dir.file("scene.yaml"), vsnc + "environment:\n  - {id: vessel, type: mesh, file: vessel_b.stl, scale: 1.0e-3, "
                                           "offset: [0, 0, -0.005]}\n");
  const Scene scene = loadScene(dir.file("scene.yaml"));
  ASSERT_EQ(scene.environment.size(), 1u);
  const auto walls = makeConstraints(scene.environment);
  EXPECT_EQ(walls[0]->kind(), "mesh");
  // The D-tube's flat wall is at x = 2 mm, its round wall of 4 mm about the z axis; shifted by -5 mm in z.
  EXPECT_NEAR(walls[0]->distance(Vector3d(0, 0, 0.01)), 2e-3, 1e-9);
  EXPECT_NEAR(walls[0]->query(Vector3d(0, 0, 0.01)).normal.x(), -1.0, 1e-9);

  // Errors name the file, line and parameter.
  writeText(dir.file("missing.yaml"), vsnc + "environment:\n  - {id: vessel, type: mesh, file: nowhere.stl, scale: 1.0e-3}\n");
  try {
    loadScene(dir.file("missing.yaml"));
    ADD_FAILURE() << "no SceneError";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("nowhere.stl"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos) << e.what();
    EXPECT_GT(e.line(), 0);
  }
  writeText(dir.file("noscale.yaml"), vsnc + "environment:\n  - {id: vessel, type: mesh, file: vessel_b.stl}\n");
  EXPECT_THROW(loadScene(dir.file("noscale.yaml")), SceneError);
  writeText(dir.file("typo.yaml"), vsnc + "environment:\n  - {id: vessel, type: mesh, file: vessel_b.stl, scale: 1e-3, sied: inside}\n");
  EXPECT_THROW(loadScene(dir.file("typo.yaml")), SceneError);
}

// ---------------------------------------------------------------------------------------------------------------
// Candidate regions: the capsule chain
// ---------------------------------------------------------------------------------------------------------------

namespace {
/// Smallest distance from the segment [a, b] to the wall, sampled densely (a reference independent of FCL).
double sampledSegmentDistance(const WallConstraint& wall, const Vector3d& a, const Vector3d& b) {
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 400; ++k) best = std::min(best, std::abs(wall.distance(a + (b - a) * (k / 400.0))));
  return best;
}
}  // namespace

TEST(MeshWall, CapsuleChainAgreesWithBruteForce) {
  const RepairedMesh mesh = repairMesh(toMetres(vesselA()), "vessel A");
  const MeshWallConstraint wall("vessel", mesh);
  // A bent shape inside vessel A: up the vertical arm, then toward the inner corner at (2, 0, 14) mm.
  std::vector<Vector3d> p;
  std::vector<double> s, r;
  for (int i = 0; i <= 40; ++i) {
    const double t = i / 40.0;
    p.emplace_back(1e-3 * (-0.5 + 2.3 * t * t), 0.0, 1e-3 * (1.0 + 14.0 * t));
    s.push_back(i == 0 ? 0.0 : s.back() + (p[static_cast<std::size_t>(i)] - p[static_cast<std::size_t>(i - 1)]).norm());
    r.push_back(0.9e-3);
  }
  const auto clearances = wall.capsuleClearances(p, s, r, 1e9);  // every segment through FCL
  ASSERT_EQ(clearances.size(), p.size() - 1);
  for (std::size_t i = 0; i < clearances.size(); ++i) {
    const double ref = sampledSegmentDistance(wall, p[i], p[i + 1]) - r[i];
    if (ref > 1e-6) {
      EXPECT_TRUE(clearances[i].exact);
      // Sampling overestimates by at most (h/800)^2 / (2 d); FCL is accurate to ~1e-6 relative.
      EXPECT_NEAR(clearances[i].clearance, ref, 1e-8) << "segment " << i;
    } else {
      EXPECT_LT(clearances[i].clearance, 1e-6) << "segment " << i;
    }
  }
  const double margin = 1.8e-3;
  const auto regions = wall.candidateRegions(p, s, r, margin);
  // Reference: the segments whose sampled clearance is below the margin.
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    const double ref = sampledSegmentDistance(wall, p[i], p[i + 1]) - r[i];
    if (std::abs(ref - margin) < 1e-6) continue;
    const double mid = 0.5 * (s[i] + s[i + 1]);
    bool covered = false;
    for (const auto& reg : regions) covered = covered || (mid >= reg.first && mid <= reg.second);
    EXPECT_EQ(covered, ref < margin) << "segment " << i << " clearance " << ref;
  }
  ASSERT_FALSE(regions.empty());
  for (std::size_t k = 1; k < regions.size(); ++k) EXPECT_GT(regions[k].first, regions[k - 1].second);
}

TEST(MeshWall, CandidateRegionsOfAnalyticAndMeshWalls) {
  // Analytic walls keep the node test; a mesh wall is asked through candidateRegions (same interface).
  const RepairedMesh mesh = repairMesh(toMetres(tessellatedCylinder(3.0, 40.0, 64, 1.0)), "tube");
  const MeshWallConstraint wall("vessel", mesh);
  const PlaneConstraint plane("plane", Vector3d(0, 0, 0.0275), Vector3d(0, 0, -1));
  std::vector<Vector3d> p;
  std::vector<double> s, r;
  for (int i = 0; i <= 20; ++i) {
    p.emplace_back(0.1e-3 * i, 0.0, 1e-3 * (i + 5));  // drifts toward the wall at x = 3 mm
    s.push_back(i == 0 ? 0.0 : s.back() + (p[static_cast<std::size_t>(i)] - p[static_cast<std::size_t>(i - 1)]).norm());
    r.push_back(0.5e-3);
  }
  const auto plane_regions = plane.candidateRegions(p, s, r, 1e-3);
  ASSERT_TRUE(plane_regions.empty());  // the plane at z = 30 mm is out of reach (tip at z = 25 mm)
  const auto regions = wall.candidateRegions(p, s, r, 1e-3);
  ASSERT_EQ(regions.size(), 1u);
  // Clearance (3 mm - x) cos(pi/64) - 0.5 mm < 1 mm from node 15 (x = 1.5 mm) onward, widened by the segment
  // before it.
  EXPECT_NEAR(regions[0].first, s[14], 1e-12);
  EXPECT_NEAR(regions[0].second, s[20], 1e-12);
}

// ---------------------------------------------------------------------------------------------------------------
// Constraint extraction
// ---------------------------------------------------------------------------------------------------------------

// Points on a plane make Taubin's gradient moments singular (their z^2 column is zero when the plane's
// coordinate is exactly its mean, as on vessel A's flat walls): no quadric, and no exception (it was one,
// an internal error of `constraints` for some RANSAC seeds).
TEST(MeshExtraction, AFlatPatchIsNoQuadric) {
  std::vector<Vector3d> flat;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) flat.emplace_back(1e-4 * i, 2e-4 * j, 0.0);
  QuadricFit fit;
  EXPECT_NO_THROW(fit = fitQuadric(flat));
  EXPECT_FALSE(fit.valid);
}

TEST(MeshExtraction, PlanesOfABoxWithinOnePercent) {
  const Vector3d lo(-3e-3, -2e-3, 0.0), hi(3e-3, 2e-3, 10e-3);
  const RepairedMesh mesh = repairMesh(box(lo, hi, 0.5e-3), "box");
  ExtractionOptions o;
  o.spheres = o.cylinders = false;
  const auto fitted = extractConstraints(mesh, o);
  int planes = 0;
  for (const auto& f : fitted) {
    if (f.description.kind != "plane") continue;
    ++planes;
    const Vector3d n = f.description.vectors.at("normal").normalized();
    const Vector3d pt = f.description.vectors.at("point");
    // Normals point into the box (the free side of a lumen); each plane is one of the six faces.
    int axis;
    n.cwiseAbs().maxCoeff(&axis);
    EXPECT_GT(std::abs(n[axis]), 0.9999) << f.description.id;
    const double expected = n[axis] > 0 ? lo[axis] : hi[axis];
    EXPECT_NEAR(pt[axis], expected, 0.01 * (hi[axis] - lo[axis])) << f.description.id;
    EXPECT_LT(f.rms_residual, 1e-9);
  }
  EXPECT_EQ(planes, 6);
}

TEST(MeshExtraction, SphereWithinOnePercent) {
  const RepairedMesh mesh = repairMesh(toMetres(icoSphere(5.0, 4)), "sphere");
  ExtractionOptions o;
  o.planes = o.cylinders = false;
  const auto fitted = extractConstraints(mesh, o);
  const FittedConstraint* s = findKind(fitted, "sphere");
  ASSERT_NE(s, nullptr);
  EXPECT_NEAR(s->description.scalars.at("radius"), 5e-3, 0.01 * 5e-3);
  EXPECT_LT(s->description.vectors.at("centre").norm(), 0.01 * 5e-3);
  EXPECT_EQ(s->description.options.at("side"), "inside");
  EXPECT_LT(s->rms_residual, 0.01 * 5e-3);
  // The fitted sphere is a valid scene constraint.
  EXPECT_NO_THROW(makeConstraint(s->description));
}

TEST(MeshExtraction, CylinderAndPlaneOfVesselBWithinOnePercent) {
  const VesselBParameters b;
  const RepairedMesh mesh = repairMesh(toMetres(vesselB(b)), "vessel B");
  ExtractionOptions o;
  o.spheres = false;
  // Leave out the end faces: the region of interest is the middle of the tube.
  o.roi = std::make_pair(Vector3d(-1, -1, 2e-3), Vector3d(1, 1, 28e-3));
  const auto fitted = extractConstraints(mesh, o);
  const FittedConstraint* c = findKind(fitted, "cylinder");
  ASSERT_NE(c, nullptr);
  EXPECT_NEAR(c->description.scalars.at("radius"), 4e-3, 0.01 * 4e-3);
  EXPECT_GT(std::abs(c->description.vectors.at("axis_direction").normalized().z()), 0.9999);
  const Vector3d ap = c->description.vectors.at("axis_point");
  EXPECT_LT(std::hypot(ap.x(), ap.y()), 0.01 * 4e-3);
  EXPECT_EQ(c->description.options.at("side"), "inside");
  const FittedConstraint* p = findKind(fitted, "plane");
  ASSERT_NE(p, nullptr);
  EXPECT_NEAR(p->description.vectors.at("point").x(), 2e-3, 0.01 * 2e-3);
  EXPECT_LT(p->description.vectors.at("normal").normalized().x(), -0.9999);  // into the lumen (x < 2 mm)
  EXPECT_EQ(findKind(fitted, "cylinder", 1), nullptr);
  EXPECT_EQ(findKind(fitted, "point"), nullptr);  // the D-tube has no ridge that protrudes into the lumen
}

TEST(MeshExtraction, SharpInnerCornerOfVesselAWithinATenthOfAMillimetre) {
  const VesselAParameters a;
  const RepairedMesh mesh = repairMesh(toMetres(vesselA(a)), "vessel A");
  const auto fitted = extractConstraints(mesh);
  const FittedConstraint* corner = findKind(fitted, "point");
  ASSERT_NE(corner, nullptr);
  EXPECT_EQ(findKind(fitted, "point", 1), nullptr);  // the other corners of the L point away from the lumen
  const Vector3d expected = 1e-3 * vesselACorner(a);
  EXPECT_LT((corner->description.vectors.at("position") - expected).norm(), 0.1e-3)
      << corner->description.vectors.at("position").transpose();
  // The flat walls: the outer wall x = -2 mm and the roof z = 18 mm are among the planes.
  bool outer = false, roof = false;
  for (const auto& f : fitted) {
    if (f.description.kind != "plane") continue;
    const Vector3d n = f.description.vectors.at("normal").normalized(), pt = f.description.vectors.at("point");
    outer = outer || (n.x() > 0.9999 && std::abs(pt.x() + 2e-3) < 0.02e-3);
    roof = roof || (n.z() < -0.9999 && std::abs(pt.z() - 18e-3) < 0.18e-3);
  }
  EXPECT_TRUE(outer);
  EXPECT_TRUE(roof);
}

TEST(MeshExtraction, InwardAndOutwardFilesGiveTheSameConstraints) {
  TempDir dir;
  TriangleMesh b = vesselB();
  writeStl(b, dir.file("out.stl"));
  b.flip();
  writeStl(b, dir.file("in.stl"));
  const auto out = extractConstraints(importMesh(dir.file("out.stl"), ImportOptions{1e-3}));
  const auto in = extractConstraints(importMesh(dir.file("in.stl"), ImportOptions{1e-3}));
  ASSERT_EQ(out.size(), in.size());
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(environmentYaml(out, {}), environmentYaml(in, {}));
}

TEST(MeshExtraction, EnvironmentBlockLoadsInAScene) {
  const RepairedMesh mesh = repairMesh(toMetres(vesselA()), "vessel A");
  const std::string yaml = environmentYaml(extractConstraints(mesh), {"test"});
  EXPECT_NE(yaml.find("residual rms"), std::string::npos);
  std::ifstream in(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const std::string vsnc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const Scene scene = parseScene(vsnc + yaml, "with_constraints.yaml");
  EXPECT_GE(scene.environment.size(), 4u);
}

namespace {
/// The mesh `m` (mm) with its vertices scaled per axis, in metres: a circle becomes an ellipse, a sphere an
/// ellipsoid (the faces keep their orientation for positive factors).
TriangleMesh stretchedToMetres(TriangleMesh m, const Vector3d& factors) {
  for (auto& v : m.vertices) v = 1e-3 * v.cwiseProduct(factors);
  return m;
}

/// Largest difference of the exact distances of two walls over points between the wall and `depth` inside it,
/// sampled on rays from `centre` through the wall points of `mesh` inside the region `roi`.
double largestGapDifference(const WallConstraint& fitted, const WallConstraint& truth, const TriangleMesh& mesh,
                            const Vector3d& centre, const std::pair<Vector3d, Vector3d>& roi, double depth) {
  double worst = 0.0;
  int used = 0;
  for (std::size_t i = 0; i < mesh.vertices.size(); i += 7) {
    const Vector3d& w = mesh.vertices[i];
    if ((w.array() < roi.first.array()).any() || (w.array() > roi.second.array()).any()) continue;
    for (const double t : {0.0, 0.5, 1.0}) {
      const Vector3d p = w + t * depth * (centre - w).normalized();
      worst = std::max(worst, std::abs(fitted.distance(p) - truth.distance(p)));
    }
    ++used;
  }
  EXPECT_GT(used, 100);
  return worst;
}
}  // namespace

TEST(MeshExtraction, EllipticCylinderIsRecoveredAsOneQuadric) {
  // Semi-axes 4 mm (x) and 2.5 mm (y), 20 mm along z; RANSAC alone cuts such a wall into strips of cylinders.
  const double a1 = 4e-3, a2 = 2.5e-3;
  const TriangleMesh m = stretchedToMetres(tessellatedCylinder(1.0, 20.0, 160, 0.2), Vector3d(4, 2.5, 1));
  const RepairedMesh mesh = repairMesh(m, "elliptic cylinder");
  ExtractionOptions o;
  o.roi = std::make_pair(Vector3d(-1, -1, 2e-3), Vector3d(1, 1, 18e-3));  // leave out the end faces
  const auto fitted = extractConstraints(mesh, o);
  const FittedConstraint* q = findKind(fitted, "quadric");
  ASSERT_NE(q, nullptr) << environmentYaml(fitted, {});
  EXPECT_EQ(findKind(fitted, "quadric", 1), nullptr);
  EXPECT_EQ(findKind(fitted, "cylinder"), nullptr) << "the strips RANSAC found are replaced by the quadric";
  EXPECT_FALSE(q->cutsLumen());
  EXPECT_LT(q->rms_residual, 0.001 * a2);
  EXPECT_GT(q->support, 10000u);
  const auto wall = makeConstraint(q->description);
  const QuadricConstraint truth = QuadricConstraint::ellipticCylinder("truth", Vector3d::Zero(), Vector3d::UnitZ(), a1, a2,
                                                                      Vector3d::UnitX(), QuadricDistance::Exact);
  // The robot is inside: positive on the axis, and the gap agrees with the true wall within 1 % of the semi-axes
  // from the wall to 1 mm into the lumen.
  EXPECT_NEAR(wall->distance(Vector3d(0, 0, 10e-3)), a2, 0.01 * a2);
  const double worst = largestGapDifference(*wall, truth, mesh.wall, Vector3d(0, 0, 10e-3),
                                            {Vector3d(-1, -1, 3e-3), Vector3d(1, 1, 17e-3)}, 1e-3);
  EXPECT_LT(worst, 0.01 * a2);
  std::printf("elliptic cylinder: quadric rms %.3g m, max %.3g m; largest gap difference %.3g m (%.3g %% of a2)\n",
              q->rms_residual, q->max_residual, worst, 100 * worst / a2);
  // Without quadrics RANSAC explains the wall by pieces only.
  o.quadrics = false;
  EXPECT_EQ(findKind(extractConstraints(mesh, o), "quadric"), nullptr);
}

TEST(MeshExtraction, EllipsoidPatchIsRecoveredAsAQuadric) {
  // The upper half (z > 0.5 mm) of an ellipsoid of semi-axes 6, 4 and 3 mm.
  const Vector3d semi(6e-3, 4e-3, 3e-3);
  const RepairedMesh mesh = repairMesh(stretchedToMetres(icoSphere(1.0, 5), 1e3 * semi), "ellipsoid");
  ExtractionOptions o;
  o.roi = std::make_pair(Vector3d(-1, -1, 0.5e-3), Vector3d(1, 1, 1));
  const auto fitted = extractConstraints(mesh, o);
  const FittedConstraint* q = findKind(fitted, "quadric");
  ASSERT_NE(q, nullptr) << environmentYaml(fitted, {});
  EXPECT_EQ(findKind(fitted, "sphere"), nullptr);
  EXPECT_FALSE(q->cutsLumen());
  EXPECT_LT(q->region_min.z(), 0.6e-3);
  const Eigen::Matrix3d A = Eigen::Vector3d(1 / (semi.x() * semi.x()), 1 / (semi.y() * semi.y()), 1 / (semi.z() * semi.z()))
                                .asDiagonal();
  const QuadricConstraint truth("truth", A, Vector3d::Zero(), -1.0, -1, QuadricDistance::Exact);
  const auto wall = makeConstraint(q->description);
  EXPECT_GT(wall->distance(Vector3d(0, 0, 1e-3)), 0.0);
  const double worst = largestGapDifference(*wall, truth, mesh.wall, Vector3d(0, 0, 0),
                                            {Vector3d(-1, -1, 0.8e-3), Vector3d(1, 1, 1)}, 1e-3);
  EXPECT_LT(worst, 0.01 * semi.minCoeff());
  std::printf("ellipsoid patch: quadric rms %.3g m, max %.3g m; largest gap difference %.3g m (%.3g %% of 3 mm)\n",
              q->rms_residual, q->max_residual, worst, 100 * worst / semi.minCoeff());
}

TEST(MeshExtraction, QuadricEnvironmentBlockLoadsInAScene) {
  const RepairedMesh mesh = repairMesh(stretchedToMetres(tessellatedCylinder(1.0, 20.0, 160, 0.2), Vector3d(4, 2.5, 1)),
                                       "elliptic cylinder");
  const std::string yaml = environmentYaml(extractConstraints(mesh), {"test"});
  ASSERT_NE(yaml.find("type: quadric"), std::string::npos) << yaml;
  std::ifstream in(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const std::string vsnc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const Scene scene = parseScene(vsnc + yaml, "with_quadric.yaml");
  const auto walls = makeConstraints(scene.environment);
  int quadrics = 0;
  for (const auto& w : walls) quadrics += w->kind() == "quadric";
  EXPECT_EQ(quadrics, 1);
}

TEST(MeshExtraction, EmptyRegionOfInterestIsAnError) {
  const RepairedMesh mesh = repairMesh(toMetres(vesselA()), "vessel A");
  ExtractionOptions o;
  o.roi = std::make_pair(Vector3d(1, 1, 1), Vector3d(2, 2, 2));
  EXPECT_THROW(extractConstraints(mesh, o), MeshError);
}

// ---------------------------------------------------------------------------------------------------------------
// Contact on a mesh wall against the same wall as an analytic plane
// ---------------------------------------------------------------------------------------------------------------

TEST(MeshContact, VsncOnTheFlatWallOfVesselBMatchesThePlane) {
  // The vsnc robot bends toward +x onto the flat wall x = 2 mm of vessel B. The wall's triangles there are exactly
  // planar, so the raw mesh and the analytic plane must give the same equilibrium and the same contact force.
  const Scene scene = loadScene(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/vsnc.yaml");
  const Robot robot = Robot::build(scene.robot);
  VesselBParameters b;
  b.length = 40.0;
  const MeshWallConstraint mesh("vessel", repairMesh(toMetres(vesselB(b)), "vessel B"));
  const PlaneConstraint plane("vessel", Vector3d(2e-3, 0, 0), Vector3d(-1, 0, 0));
  LoadCase lc = loadCases(scene).front();
  lc.base_position = Vector3d(0, 0, 2e-3);
  lc.tensions.assign(lc.tensions.size(), 2.5);
  NavigationSolver on_mesh(robot, ForwardOptions{}, {&mesh});
  NavigationSolver on_plane(robot, ForwardOptions{}, {&plane});
  const Solution a = on_mesh.step(lc);
  const Solution p = on_plane.step(lc);
  ASSERT_TRUE(a.converged()) << a.message;
  ASSERT_TRUE(p.converged()) << p.message;
  ASSERT_EQ(a.contacts.size(), 1u);
  ASSERT_GT(p.contacts[0].magnitude, 1e-3) << "the robot should touch the flat wall";
  EXPECT_NEAR(a.contacts[0].magnitude, p.contacts[0].magnitude, 1e-6 * p.contacts[0].magnitude + 1e-9);
  EXPECT_NEAR(a.contacts[0].location, p.contacts[0].location, 1e-6);
  EXPECT_LT((a.nodes.back().position - p.nodes.back().position).norm(), 1e-8);
  EXPECT_GE(a.contacts[0].min_gap, -1e-6);
}

TEST(MeshPhantoms, CommittedFilesMatchTheGenerator) {
  // meshes/data/phantom_vessel_{a,b}.stl are written by meshes/tools/write_phantoms.cpp (binary STL, mm).
  const std::pair<std::string, TriangleMesh> phantoms[] = {{"phantom_vessel_a.stl", vesselA()},
                                                           {"phantom_vessel_b.stl", vesselB()},
                                                           {"phantom_case1.stl", case1Vessel()},
                                                           {"phantom_case2.stl", case2Vessel()}};
  for (const auto& [name, generated] : phantoms) {
    const TriangleMesh file = readMeshFile(kData + name);
    ASSERT_EQ(file.triangles.size(), generated.triangles.size()) << name;
    for (std::size_t t = 0; t < file.triangles.size(); t += 7)
      for (int k = 0; k < 3; ++k)
        EXPECT_LT((file.vertices[file.triangles[t][k]] - generated.vertices[generated.triangles[t][k]]).norm(), 1e-5)
            << name << " triangle " << t;
  }
  // Vessel A: the corner and the flat walls where phantoms.hpp says they are.
  const auto box = vesselA().bounds();
  EXPECT_NEAR(box.first.x(), -2.0, 1e-12);
  EXPECT_NEAR(box.second.z(), 18.0, 1e-12);
  EXPECT_NEAR(vesselACorner().x(), 2.0, 1e-12);
  EXPECT_NEAR(vesselACorner().z(), 14.0, 1e-12);
}

// ---------------------------------------------------------------------------------------------------------------
// The paper's case scenes on the raw mesh of their vessel (meshes/scenes/case*_mesh.yaml)
// ---------------------------------------------------------------------------------------------------------------

namespace {
/// Solves every step of two scenes with the same robot and steps; returns per step the tip distance and the
/// difference of the total wall force (vector sum over all walls).
void compareScenes(const std::string& analytic_path, const std::string& mesh_path, double tip_tol, double force_tol) {
  const Scene analytic = loadScene(analytic_path);
  const Scene mesh = loadScene(mesh_path);
  const Robot robot = Robot::build(analytic.robot);
  const auto walls_a = makeConstraints(analytic.environment);
  const auto walls_m = makeConstraints(mesh.environment);
  std::vector<const WallConstraint*> wa, wm;
  for (const auto& w : walls_a) wa.push_back(w.get());
  for (const auto& w : walls_m) wm.push_back(w.get());
  ForwardOptions options;
  options.tolerance = analytic.solver.tolerance;
  ContactOptions contact;
  contact.spacing = analytic.solver.contact_spacing;
  NavigationSolver sa(robot, options, wa, contact), sm(robot, options, wm, contact);
  const auto cases = loadCases(analytic);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Solution a = sa.step(cases[i]);
    const Solution m = sm.step(cases[i]);
    ASSERT_TRUE(a.converged()) << analytic.steps[i].label << ": " << a.message;
    ASSERT_TRUE(m.converged()) << mesh.steps[i].label << ": " << m.message;
    Vector3d fa = Vector3d::Zero(), fm = Vector3d::Zero();
    for (const auto& c : a.contacts) fa += c.force;
    for (const auto& c : m.contacts) fm += c.force;
    EXPECT_LT((a.nodes.back().position - m.nodes.back().position).norm(), tip_tol) << analytic.steps[i].label;
    EXPECT_LT((fa - fm).norm(), force_tol) << analytic.steps[i].label << ": analytic " << fa.transpose()
                                           << " N, mesh " << fm.transpose() << " N";
    std::printf("%-18s |F| analytic %.4f N, mesh %.4f N, |dF| %.2e N, tip %.2e m\n", analytic.steps[i].label.c_str(),
                fa.norm(), fm.norm(), (fa - fm).norm(), (a.nodes.back().position - m.nodes.back().position).norm());
  }
}
}  // namespace

TEST(MeshScenes, Case1OnTheMeshAgreesWithThePointAndPlane) {
  compareScenes(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/case1_point_plane.yaml",
                std::string(CONTACTROD_SOURCE_DIR) + "/meshes/scenes/case1_mesh.yaml", 1e-5, 1e-3);
}

TEST(MeshScenes, Case2OnTheMeshAgreesWithTheQuadricAndPlane) {
  compareScenes(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/case2_curved_plane.yaml",
                std::string(CONTACTROD_SOURCE_DIR) + "/meshes/scenes/case2_mesh.yaml", 1e-4, 1e-2);
}

namespace {
/// meshes/scenes/carotid_navigation.yaml step by step on `wall` (the scene's carotid): every step converges with
/// one contact, no node leaves the lumen, and the bent tip ends pressing on the wall.
void navigateInsideTheCarotid(const Scene& scene, const WallConstraint& wall) {
  const Robot robot = Robot::build(scene.robot);
  ForwardOptions options;
  options.tolerance = scene.solver.tolerance;
  NavigationSolver solver(robot, options, {&wall});
  double last = 0.0;
  for (const LoadCase& lc : loadCases(scene)) {
    const Solution sol = solver.step(lc);
    ASSERT_TRUE(sol.converged()) << sol.message;
    ASSERT_EQ(sol.contacts.size(), 1u);
    EXPECT_GE(sol.contacts[0].min_gap, -1e-6);  // MODEL.md §6: penetration below 1 um
    // Every node of the robot stays in the lumen (checked on the solution's own nodes, not only the candidates).
    for (const RodNode& n : sol.nodes)
      EXPECT_GT(wall.distance(n.position), robot.outerRadiusAt(n.s) - 1e-6) << "T " << lc.tensions.front() << " s " << n.s << " at " << n.position.transpose();
    last = sol.contacts[0].magnitude;
  }
  EXPECT_GT(last, 0.8);  // the bent tip presses on the wall (0.86 N at 4.4 N; the faceted wall stalls at 3.5 N)
}
const std::string kCarotidScene = std::string(CONTACTROD_SOURCE_DIR) + "/meshes/scenes/carotid_navigation.yaml";
}  // namespace

TEST(MeshScenes, NavigationInsideTheRealCarotidConvergesWithoutPenetration) {
  const Scene scene = loadScene(kCarotidScene);
  const auto walls = makeConstraints(scene.environment);
  navigateInsideTheCarotid(scene, *walls[0]);
}

TEST(MeshScenes, NavigationInsideTheCarotidAfterOtherScenesInOneProcess) {
  // Regression: the navigation used to converge with nodes 2.9 mm past the wall (at 1.1 N or 2.9 N, depending
  // on the build) when the case scenes had run before it in the same process; ctest runs each test alone, so only
  // a direct run of the binary showed it. The carotid's edge pseudo-normals were built on uninitialised heap
  // memory, i.e. on what the earlier scenes had freed. Here the case-1 scene on its mesh runs first, then the
  // carotid wall is built as the scene builds it (but not from the mesh cache, which an earlier test may have
  // filled) on deliberately stale heap contents, so that the test does not depend on what happens to be left there.
  const Scene scene = loadScene(kCarotidScene);
  ASSERT_EQ(scene.environment.size(), 1u);
  const RepairedMesh carotid = importMesh(kData + "carotid_bifurcation_sphinxsys.stl", ImportOptions{1e-3});
  compareScenes(std::string(CONTACTROD_SOURCE_DIR) + "/scenes/case1_point_plane.yaml",
                std::string(CONTACTROD_SOURCE_DIR) + "/meshes/scenes/case1_mesh.yaml", 1e-5, 1e-3);
  const auto wall = [&] {
    const StaleHeapContents stale;
    return std::make_unique<MeshWallConstraint>("carotid", carotid);  // the scene's wall: inside, caps open, smoothed
  }();
  navigateInsideTheCarotid(scene, *wall);
}
