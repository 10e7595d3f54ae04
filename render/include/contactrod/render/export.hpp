#pragma once
// 3-D export of a step through assimp: the robot surface, its centreline and the force arrows, in metres
// (world frame), for ParaView, Blender or MeshLab.
#include <string>

#include "contactrod/render/scene_geometry.hpp"

namespace contactrod::render {

/// Binary glTF 2.0 (.glb): one mesh per part (robot, arrows) with its material colour and vertex colours, and
/// the centreline as a line mesh. Written through a temporary name. Throws RenderError.
void exportGltf(const FrameGeometry& frame, const std::string& path);
/// PLY (binary little endian): the robot surface and the arrows merged into one triangle mesh with vertex
/// colours. PLY holds one mesh, so the centreline goes to its own ASCII PLY file (`centreline_path`, vertices and
/// edge elements)
/// unless that is empty. Written through temporary names. Throws RenderError.
void exportPly(const FrameGeometry& frame, const std::string& path, const std::string& centreline_path);

}  // namespace contactrod::render
