#include "contactrod/render/export.hpp"

#include <assimp/Exporter.hpp>
#include <assimp/material.h>
#include <assimp/scene.h>
#include <cstdio>
#include <cstdint>
#include <memory>

#include "contactrod/render/image.hpp"

namespace contactrod::render {
namespace {

bool exported(const Part& p) { return p.layer == Layer::Robot || p.layer == Layer::Arrow; }

aiMesh* triangleMesh(const Mesh& m, unsigned material, const std::string& name) {
  auto* out = new aiMesh;
  out->mName = aiString(name);
  out->mMaterialIndex = material;
  out->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out->mNumVertices = static_cast<unsigned>(m.positions.size());
  out->mVertices = new aiVector3D[out->mNumVertices];
  out->mNormals = new aiVector3D[out->mNumVertices];
  out->mColors[0] = new aiColor4D[out->mNumVertices];
  for (unsigned i = 0; i < out->mNumVertices; ++i) {
    const Vec3& p = m.positions[i];
    const Vec3& n = m.normals[i];
    out->mVertices[i] = aiVector3D(static_cast<ai_real>(p.x()), static_cast<ai_real>(p.y()), static_cast<ai_real>(p.z()));
    out->mNormals[i] = aiVector3D(static_cast<ai_real>(n.x()), static_cast<ai_real>(n.y()), static_cast<ai_real>(n.z()));
    const Rgba& c = m.colors[i];
    out->mColors[0][i] = aiColor4D(c.r, c.g, c.b, c.a);
  }
  out->mNumFaces = static_cast<unsigned>(m.triangleCount());
  out->mFaces = new aiFace[out->mNumFaces];
  for (unsigned f = 0; f < out->mNumFaces; ++f) {
    out->mFaces[f].mNumIndices = 3;
    out->mFaces[f].mIndices = new unsigned[3];
    for (unsigned k = 0; k < 3; ++k) out->mFaces[f].mIndices[k] = m.triangles[3 * f + k];
  }
  return out;
}

aiMesh* lineMesh(const std::vector<Vec3>& pts, unsigned material, const std::string& name) {
  auto* out = new aiMesh;
  out->mName = aiString(name);
  out->mMaterialIndex = material;
  out->mPrimitiveTypes = aiPrimitiveType_LINE;
  out->mNumVertices = static_cast<unsigned>(pts.size());
  out->mVertices = new aiVector3D[out->mNumVertices];
  for (unsigned i = 0; i < out->mNumVertices; ++i)
    out->mVertices[i] = aiVector3D(static_cast<ai_real>(pts[i].x()), static_cast<ai_real>(pts[i].y()),
                                   static_cast<ai_real>(pts[i].z()));
  out->mNumFaces = pts.size() < 2 ? 0 : static_cast<unsigned>(pts.size() - 1);
  out->mFaces = new aiFace[std::max(1u, out->mNumFaces)];
  for (unsigned f = 0; f < out->mNumFaces; ++f) {
    out->mFaces[f].mNumIndices = 2;
    out->mFaces[f].mIndices = new unsigned[2]{f, f + 1};
  }
  return out;
}

aiMaterial* material(const std::string& name, const Rgba& c) {
  auto* m = new aiMaterial;
  const aiString n(name);
  m->AddProperty(&n, AI_MATKEY_NAME);
  const aiColor4D col(c.r, c.g, c.b, 1.0f);
  m->AddProperty(&col, 1, AI_MATKEY_COLOR_DIFFUSE);
  m->AddProperty(&col, 1, AI_MATKEY_BASE_COLOR);
  return m;
}

/// A scene whose meshes are all attached to the root node. Takes ownership of the meshes and materials.
std::unique_ptr<aiScene> makeScene(std::vector<aiMesh*> meshes, std::vector<aiMaterial*> materials) {
  auto scene = std::make_unique<aiScene>();
  scene->mRootNode = new aiNode("contactrod");
  scene->mNumMeshes = static_cast<unsigned>(meshes.size());
  scene->mMeshes = new aiMesh*[meshes.size()];
  scene->mRootNode->mNumMeshes = scene->mNumMeshes;
  scene->mRootNode->mMeshes = new unsigned[meshes.size()];
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    scene->mMeshes[i] = meshes[i];
    scene->mRootNode->mMeshes[i] = i;
  }
  scene->mNumMaterials = static_cast<unsigned>(materials.size());
  scene->mMaterials = new aiMaterial*[materials.size()];
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) scene->mMaterials[i] = materials[i];
  return scene;
}

/// Exports to memory and writes through writeFileAtomic, like every other file of a render run (one place that
/// knows about temporary names and renaming).
void write(const aiScene& scene, const char* format, const std::string& path) {
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, format);
  if (!blob) throw RenderError("cannot export " + path + ": " + exporter.GetErrorString());
  if (blob->next) throw RenderError("cannot export " + path + ": the " + format + " writer made more than one file");
  const auto* data = static_cast<const std::uint8_t*>(blob->data);
  writeFileAtomic(path, std::vector<std::uint8_t>(data, data + blob->size));
}

}  // namespace

void exportGltf(const FrameGeometry& frame, const std::string& path) {
  std::vector<aiMesh*> meshes;
  std::vector<aiMaterial*> materials;
  for (const Part& p : frame.parts) {
    if (!exported(p) || p.mesh.empty()) continue;
    materials.push_back(material(p.name, p.mesh.colors.front()));
    meshes.push_back(triangleMesh(p.mesh, static_cast<unsigned>(materials.size() - 1), p.name));
  }
  for (const Polyline& l : frame.lines) {
    if (l.layer != Layer::Robot || l.points.size() < 2) continue;
    materials.push_back(material(l.name, l.color));
    meshes.push_back(lineMesh(l.points, static_cast<unsigned>(materials.size() - 1), l.name));
  }
  if (meshes.empty()) throw RenderError("nothing to export to " + path + " (the step did not converge)");
  const auto scene = makeScene(meshes, materials);
  write(*scene, "glb2", path);
}

void exportPly(const FrameGeometry& frame, const std::string& path, const std::string& centreline_path) {
  Mesh all;
  for (const Part& p : frame.parts)
    if (exported(p)) all.append(p.mesh);
  if (all.empty()) throw RenderError("nothing to export to " + path + " (the step did not converge)");
  {
    const auto scene = makeScene({triangleMesh(all, 0, "robot and forces")}, {material("robot", colors::kRobot)});
    write(*scene, "plyb", path);
  }
  if (centreline_path.empty()) return;
  // The centreline as vertices and PLY edges (assimp's PLY writer has faces only), ASCII, metres.
  for (const Polyline& l : frame.lines) {
    if (l.layer != Layer::Robot || l.points.size() < 2) continue;
    std::string text = "ply\nformat ascii 1.0\ncomment contactrod centreline, world frame, m\nelement vertex " +
                       std::to_string(l.points.size()) + "\nproperty double x\nproperty double y\nproperty double z\n" +
                       "element edge " + std::to_string(l.points.size() - 1) +
                       "\nproperty int vertex1\nproperty int vertex2\nend_header\n";
    char buf[96];
    for (const Vec3& p : l.points) {
      std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", p.x(), p.y(), p.z());
      text += buf;
    }
    for (std::size_t i = 0; i + 1 < l.points.size(); ++i) text += std::to_string(i) + " " + std::to_string(i + 1) + "\n";
    writeFileAtomic(centreline_path, std::vector<std::uint8_t>(text.begin(), text.end()));
    break;
  }
}

}  // namespace contactrod::render
