// File reading: assimp for STL, OBJ, PLY and OFF; the built-in reader for VTP (vtp_reader.cpp).
// PLY and OFF files are checked first (ply_off_check.cpp): assimp 5.2 writes bad PLY face indices through unchecked
// (segfault), aborts in aiProcess_Triangulate when header counts exceed the body, loops forever on a PLY header
// without end_header or a huge element count, and clamps out-of-range OFF indices.
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "contactrod/meshes/triangle_mesh.hpp"
#include "ply_off_check.hpp"

namespace contactrod {

namespace {

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

TriangleMesh readMeshFile(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path p(path);
  if (!std::filesystem::exists(p, ec)) throw MeshError(path, "no such file");
  if (std::filesystem::is_directory(p, ec)) throw MeshError(path, "is a directory, not a mesh file");
  const auto size = std::filesystem::file_size(p, ec);
  if (ec) throw MeshError(path, "cannot read the file size: " + ec.message());
  if (size == 0) throw MeshError(path, "the file is empty");

  const std::string ext = lowerExtension(path);
  TriangleMesh mesh;
  if (ext == ".vtp") {
    mesh = readVtp(path);
  } else {
    if (ext != ".stl" && ext != ".obj" && ext != ".ply" && ext != ".off")
      throw MeshError(path, "unsupported file type '" + ext + "' (supported: .stl, .obj, .ply, .off, .vtp)");
    detail::checkPlyOrOffFile(path, ext);  // throws MeshError before assimp can crash or hang on the file
    Assimp::Importer importer;
    // Each STL facet carries its own normal; with normals removed identical positions can be joined.
    importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS | aiComponent_TEXCOORDS | aiComponent_COLORS);
    const aiScene* scene = importer.ReadFile(
        path, aiProcess_RemoveComponent | aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
    if (!scene) {
      const std::string why = importer.GetErrorString();
      throw MeshError(path, "not a readable mesh file" + (why.empty() ? std::string() : " (" + why + ")"));
    }
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
      const aiMesh* am = scene->mMeshes[m];
      const int base = static_cast<int>(mesh.vertices.size());
      for (unsigned i = 0; i < am->mNumVertices; ++i) {
        const aiVector3D& v = am->mVertices[i];
        mesh.vertices.emplace_back(static_cast<double>(v.x), static_cast<double>(v.y), static_cast<double>(v.z));
      }
      for (unsigned f = 0; f < am->mNumFaces; ++f) {
        const aiFace& face = am->mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines are not walls
        mesh.triangles.push_back({base + static_cast<int>(face.mIndices[0]), base + static_cast<int>(face.mIndices[1]),
                                  base + static_cast<int>(face.mIndices[2])});
      }
    }
  }
  if (mesh.triangles.empty()) throw MeshError(path, "the file holds no triangles");
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    if (!mesh.vertices[i].allFinite())
      throw MeshError(path, "vertex " + std::to_string(i) + " has a NaN or infinite coordinate");
  for (const auto& f : mesh.triangles)
    for (int k : f)
      if (k < 0 || static_cast<std::size_t>(k) >= mesh.vertices.size())
        throw MeshError(path, "a face refers to vertex " + std::to_string(k) + ", which does not exist");
  return mesh;
}

RepairedMesh importMesh(const std::string& path, const ImportOptions& options) {
  if (!(std::isfinite(options.scale) && options.scale > 0.0))
    throw MeshError(path, "the scale must be a finite number > 0");
  TriangleMesh mesh = readMeshFile(path);
  mesh.scale(options.scale);
  return repairMesh(mesh, path, options.weld_tolerance, options.keep_largest_component);
}

}  // namespace contactrod
