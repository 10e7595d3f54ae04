#include "contactrod/meshes/triangle_mesh.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <unordered_map>

namespace contactrod {

MeshError::MeshError(std::string file, std::string reason)
    : std::runtime_error(file + ": " + reason), file_(std::move(file)), reason_(std::move(reason)) {}

std::pair<Eigen::Vector3d, Eigen::Vector3d> TriangleMesh::bounds() const {
  if (vertices.empty()) return {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d lo = vertices.front(), hi = vertices.front();
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return {lo, hi};
}

double TriangleMesh::diagonal() const {
  const auto b = bounds();
  return (b.second - b.first).norm();
}

void TriangleMesh::scale(double factor) {
  for (auto& v : vertices) v *= factor;
}

Eigen::Vector3d TriangleMesh::faceNormal(std::size_t t) const {
  const auto& f = triangles[t];
  const Eigen::Vector3d n = (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]);
  const double len = n.norm();
  return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

double TriangleMesh::signedVolume() const {
  double v = 0.0;
  for (const auto& f : triangles) v += vertices[f[0]].dot(vertices[f[1]].cross(vertices[f[2]]));
  return v / 6.0;
}

double TriangleMesh::area() const {
  double a = 0.0;
  for (const auto& f : triangles) a += (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]).norm();
  return a / 2.0;
}

void TriangleMesh::flip() {
  for (auto& f : triangles) std::swap(f[1], f[2]);
}

std::size_t weldVertices(TriangleMesh& mesh, double tolerance) {
  // Grid hash with cells of size `tolerance`; a vertex is merged into an earlier one in its cell or a neighbour.
  const double h = tolerance > 0.0 ? tolerance : 1e-300;
  struct Key {
    std::int64_t x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      return static_cast<std::size_t>(k.x * 73856093LL ^ k.y * 19349663LL ^ k.z * 83492791LL);
    }
  };
  std::unordered_map<Key, std::vector<int>, Hash> grid;
  grid.reserve(mesh.vertices.size());
  std::vector<int> remap(mesh.vertices.size());
  std::vector<Eigen::Vector3d> kept;
  kept.reserve(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices[i];
    const Key k{static_cast<std::int64_t>(std::floor(p.x() / h)), static_cast<std::int64_t>(std::floor(p.y() / h)),
                static_cast<std::int64_t>(std::floor(p.z() / h))};
    int found = -1;
    for (std::int64_t dx = -1; dx <= 1 && found < 0; ++dx)
      for (std::int64_t dy = -1; dy <= 1 && found < 0; ++dy)
        for (std::int64_t dz = -1; dz <= 1 && found < 0; ++dz) {
          const auto it = grid.find(Key{k.x + dx, k.y + dy, k.z + dz});
          if (it == grid.end()) continue;
          for (int j : it->second)
            if ((kept[static_cast<std::size_t>(j)] - p).norm() <= tolerance) {
              found = j;
              break;
            }
        }
    if (found < 0) {
      found = static_cast<int>(kept.size());
      kept.push_back(p);
      grid[k].push_back(found);
    }
    remap[i] = found;
  }
  const std::size_t removed = mesh.vertices.size() - kept.size();
  mesh.vertices = std::move(kept);
  std::vector<std::array<int, 3>> tris;
  tris.reserve(mesh.triangles.size());
  for (const auto& f : mesh.triangles) {
    const std::array<int, 3> g{remap[f[0]], remap[f[1]], remap[f[2]]};
    if (g[0] != g[1] && g[1] != g[2] && g[0] != g[2]) tris.push_back(g);
  }
  mesh.triangles = std::move(tris);
  return removed;
}

void writeStl(const TriangleMesh& mesh, const std::string& path, bool binary) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw MeshError(path, "cannot open the file for writing");
  if (binary) {
    char header[80] = "contactrod binary STL";
    out.write(header, 80);
    const auto n = static_cast<std::uint32_t>(mesh.triangles.size());
    out.write(reinterpret_cast<const char*>(&n), 4);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      float data[12];
      const Eigen::Vector3d nrm = mesh.faceNormal(t);
      for (int i = 0; i < 3; ++i) data[i] = static_cast<float>(nrm[i]);
      for (int k = 0; k < 3; ++k)
        for (int i = 0; i < 3; ++i) data[3 + 3 * k + i] = static_cast<float>(mesh.vertices[mesh.triangles[t][k]][i]);
      out.write(reinterpret_cast<const char*>(data), sizeof data);
      const std::uint16_t attr = 0;
      out.write(reinterpret_cast<const char*>(&attr), 2);
    }
  } else {
    out.precision(10);
    out << "solid contactrod\n";
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Eigen::Vector3d nrm = mesh.faceNormal(t);
      out << "facet normal " << nrm.x() << ' ' << nrm.y() << ' ' << nrm.z() << "\n outer loop\n";
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d& v = mesh.vertices[mesh.triangles[t][k]];
        out << "  vertex " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
      }
      out << " endloop\nendfacet\n";
    }
    out << "endsolid contactrod\n";
  }
  if (!out) throw MeshError(path, "write failed");
}

void writeObj(const TriangleMesh& mesh, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw MeshError(path, "cannot open the file for writing");
  out.precision(12);
  for (const auto& v : mesh.vertices) out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& f : mesh.triangles) out << "f " << f[0] + 1 << ' ' << f[1] + 1 << ' ' << f[2] + 1 << '\n';
  if (!out) throw MeshError(path, "write failed");
}

}  // namespace contactrod
