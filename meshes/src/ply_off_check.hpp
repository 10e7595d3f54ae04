// Pre-checks of PLY and OFF files before they reach assimp (private to contactrod_meshes).
//
// assimp 5.2's PLY and OFF loaders trust the file: a PLY face index that is negative or beyond the vertex count is
// written through unchecked (segfault), header counts larger than the body leave faces without indices
// (ai_assert in TriangulateProcess, an abort), a header without end_header or a huge element count loops forever
// on the last line read, and an OFF index beyond the vertex count is silently clamped to the last vertex. These
// functions walk the file once, the way those loaders read it (PLY ascii: one element instance per line; PLY
// binary: records packed back to back; OFF: one vertex or face per line), and say what is wrong.
#pragma once

#include <string>

namespace contactrod::detail {

/// The first problem of a PLY file's contents (header bounded and complete, format known, every element's records
/// present in the body, every face or triangle-strip index in [0, vertex count), no face without vertices), or ""
/// when there is none. Files that do not start with "ply" are left to assimp (which reports the magic number).
std::string plyProblem(const std::string& bytes);

/// The first problem of an OFF file's contents (as many body lines as the header declares vertices plus faces,
/// every index of every face that assimp keeps in [0, vertex count)), or "". A header that assimp itself rejects
/// (no vertices, no faces, more than 3 coordinates) is left to assimp.
std::string offProblem(const std::string& bytes);

/// Reads `path` and throws MeshError(path, problem) if plyProblem (extension ".ply") or offProblem (".off") finds
/// one; other extensions are not checked.
void checkPlyOrOffFile(const std::string& path, const std::string& lower_extension);

}  // namespace contactrod::detail
