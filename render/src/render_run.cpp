#include "contactrod/render/render_run.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include "contactrod/render/export.hpp"
#include "contactrod/render/plot.hpp"
#include "contactrod/scenes/result_io.hpp"

namespace contactrod::render {

namespace {

constexpr const char* kStagingPrefix = ".contactrod-render.tmp";

/// The staging folders of renders into `dir` that were killed (no process of their PID runs): removed, so
/// that a killed run's leftovers do not stay. A folder whose process still runs (a render into the same
/// folder at the same time, or a PID reused since) is left alone.
void removeStaleStaging(const std::filesystem::path& dir) {
  const std::string prefix = kStagingPrefix;
  std::error_code ec;
  std::vector<std::filesystem::path> stale;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    stale.push_back(entry.path());
  }
  for (const auto& p : stale) std::filesystem::remove_all(p, ec);
}

/// The frames, exports and plots of the run, each into the path `file(name)` gives.
void renderFrames(const ResultDocument& doc, const ResultDocument* truth, const RunOptions& options,
                  const std::vector<std::size_t>& steps, const std::function<std::string(const std::string&)>& file,
                  const std::function<void(std::size_t, std::size_t)>& progress, RunReport& report) {
  const SequenceGeometry geometry(doc, truth, options.content);
  for (const std::string& id : geometry.undrawnWalls())
    report.notes.push_back("wall '" + id + "' is of a kind this program cannot draw; it is left out");
  if (truth && truth->steps.size() != doc.steps.size())
    report.notes.push_back("the truth has " + std::to_string(truth->steps.size()) + " steps and the result " +
                           std::to_string(doc.steps.size()) + "; steps are matched by index");
  const Camera camera = frameCamera(geometry.focusBox(), geometry.wallBox(), geometry.baseFrame(), options.view);
  Renderer renderer;
  double total = 0.0;
  std::size_t frames = 0;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const std::size_t i = steps[k];
    char name[32];
    std::snprintf(name, sizeof name, "step_%03zu", i);
    const auto t0 = std::chrono::steady_clock::now();
    const FrameGeometry frame = geometry.frame(i);
    const Image image = renderer.render(frame, camera, options.view);
    writePng(file(std::string(name) + ".png"), image);
    total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++frames;
    if (options.exports && doc.steps[i].converged) {
      const std::string glb = file(std::string(name) + ".glb");
      const std::string ply = file(std::string(name) + ".ply");
      exportPly(frame, ply, file(std::string(name) + "_centreline.ply"));
      exportGltf(frame, glb);
    }
    if (progress) progress(k, steps.size());
  }
  report.seconds_per_frame = frames ? total / static_cast<double>(frames) : 0.0;
  if (options.plots && !doc.steps.empty()) {
    if (!doc.environment.empty()) writePng(file("forces.png"), linePlot(forcePlot(doc)));
    if (truth) writePng(file("shape_error.png"), linePlot(shapeErrorPlot(doc, *truth)));
  }
}

}  // namespace

RunReport renderResult(const ResultDocument& doc, const ResultDocument* truth, const RunOptions& options,
                       const std::string& out_dir, const std::function<void(std::size_t, std::size_t)>& progress) {
  RunReport report;
  std::vector<std::size_t> steps;  // each once, in the order given (a repeated --step is drawn once)
  for (std::size_t i : options.steps)
    if (std::find(steps.begin(), steps.end(), i) == steps.end()) steps.push_back(i);
  if (steps.empty())
    for (std::size_t i = 0; i < doc.steps.size(); ++i) steps.push_back(i);
  for (std::size_t i : steps)
    if (i >= doc.steps.size())
      throw std::out_of_range("step " + std::to_string(i) + " is not in " + doc.file + " (it has " +
                              std::to_string(doc.steps.size()) + " steps, from 0)");
  std::error_code ec;
  const bool existed = std::filesystem::is_directory(out_dir, ec);
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir))
    throw RenderError("cannot create the output folder " + out_dir + ": " +
                      (ec ? ec.message() : std::string("a file of that name is in the way")));
  // Every file of the run is written into a staging folder inside out_dir and moved into place as one
  // unit at the end (moveFilesIntoPlace): a run that fails leaves the folder as it was.
  const std::filesystem::path dir(out_dir);
  const std::filesystem::path staging = dir / (kStagingPrefix + std::to_string(::getpid()));
  removeStaleStaging(dir);
  std::vector<std::pair<std::string, std::string>> moves;  // (staged, final)
  auto discard = [&] {  // after a failure: the staged files, and the folder if this run made it
    std::error_code ignored;
    std::filesystem::remove_all(staging, ignored);
    if (!existed) std::filesystem::remove(dir, ignored);  // only if empty
  };
  try {
    std::filesystem::create_directory(staging, ec);
    if (ec) throw RenderError("cannot create the staging folder " + staging.string() + ": " + ec.message());
    auto file = [&](const std::string& name) {
      moves.emplace_back((staging / name).string(), (dir / name).string());
      report.files.push_back(moves.back().second);
      return moves.back().first;
    };
    renderFrames(doc, truth, options, steps, file, progress, report);
    moveFilesIntoPlace(moves);
  } catch (const ResultWriteError& e) {
    discard();
    throw RenderError(e.what());
  } catch (...) {
    discard();
    throw;
  }
  std::filesystem::remove_all(staging, ec);
  return report;
}

}  // namespace contactrod::render
