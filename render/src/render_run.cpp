#include "contactrod/render/render_run.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "contactrod/render/export.hpp"
#include "contactrod/render/plot.hpp"

namespace contactrod::render {

RunReport renderResult(const ResultDocument& doc, const ResultDocument* truth, const RunOptions& options,
                       const std::string& out_dir, const std::function<void(std::size_t, std::size_t)>& progress) {
  RunReport report;
  std::vector<std::size_t> steps = options.steps;
  if (steps.empty())
    for (std::size_t i = 0; i < doc.steps.size(); ++i) steps.push_back(i);
  for (std::size_t i : steps)
    if (i >= doc.steps.size())
      throw std::out_of_range("step " + std::to_string(i) + " is not in " + doc.file + " (it has " +
                              std::to_string(doc.steps.size()) + " steps, from 0)");
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir)) throw RenderError("cannot create the output folder " + out_dir);

  const SequenceGeometry geometry(doc, truth, options.content);
  for (const std::string& id : geometry.undrawnWalls())
    report.notes.push_back("wall '" + id + "' is of a kind this program cannot draw; it is left out");
  if (truth && truth->steps.size() != doc.steps.size())
    report.notes.push_back("the truth has " + std::to_string(truth->steps.size()) + " steps and the result " +
                           std::to_string(doc.steps.size()) + "; steps are matched by index");
  const Camera camera = frameCamera(geometry.focusBox(), geometry.wallBox(), geometry.baseFrame(), options.view);
  Renderer renderer;
  const std::filesystem::path dir(out_dir);
  double total = 0.0;
  std::size_t frames = 0;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const std::size_t i = steps[k];
    char name[32];
    std::snprintf(name, sizeof name, "step_%03zu", i);
    const auto t0 = std::chrono::steady_clock::now();
    const FrameGeometry frame = geometry.frame(i);
    const Image image = renderer.render(frame, camera, options.view);
    const std::string png = (dir / (std::string(name) + ".png")).string();
    writePng(png, image);
    total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++frames;
    report.files.push_back(png);
    if (options.exports && doc.steps[i].converged) {
      const std::string glb = (dir / (std::string(name) + ".glb")).string();
      const std::string ply = (dir / (std::string(name) + ".ply")).string();
      const std::string line = (dir / (std::string(name) + "_centreline.ply")).string();
      exportGltf(frame, glb);
      exportPly(frame, ply, line);
      report.files.insert(report.files.end(), {glb, ply, line});
    }
    if (progress) progress(k, steps.size());
  }
  report.seconds_per_frame = frames ? total / static_cast<double>(frames) : 0.0;
  if (options.plots && !doc.steps.empty()) {
    if (!doc.environment.empty()) {
      const std::string p = (dir / "forces.png").string();
      writePng(p, linePlot(forcePlot(doc)));
      report.files.push_back(p);
    }
    if (truth) {
      const std::string p = (dir / "shape_error.png").string();
      writePng(p, linePlot(shapeErrorPlot(doc, *truth)));
      report.files.push_back(p);
    }
  }
  return report;
}

}  // namespace contactrod::render
