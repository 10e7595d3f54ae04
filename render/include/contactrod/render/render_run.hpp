#pragma once
// Everything `contactrod render` writes for one result file: a PNG per step, the plots, and the 3-D export.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "contactrod/render/renderer.hpp"
#include "contactrod/render/result_document.hpp"
#include "contactrod/render/scene_geometry.hpp"

namespace contactrod::render {

struct RunOptions {
  ViewOptions view;
  ContentOptions content;
  bool plots = true;
  bool exports = true;
  std::vector<std::size_t> steps;  ///< step indices to draw; empty = all
};

struct RunReport {
  std::vector<std::string> files;  ///< every file written, in order
  std::vector<std::string> notes;  ///< things the user should know (e.g. walls that cannot be drawn)
  double seconds_per_frame = 0.0;  ///< mean wall-clock time of the PNG frames (render + encode + write)
};

/// Renders `doc` (and the optional ground truth, matched step by step by index) into `out_dir` (created if
/// missing). Names: step_NNN.png, forces.png, shape_error.png (with truth), step_NNN.glb, step_NNN.ply and
/// step_NNN_centreline.ply. Each file is written to a temporary name and renamed. `progress` is called after each
/// step. Throws RenderError (I/O, context) and std::out_of_range for a step index the document does not have.
RunReport renderResult(const ResultDocument& doc, const ResultDocument* truth, const RunOptions& options,
                       const std::string& out_dir, const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace contactrod::render
