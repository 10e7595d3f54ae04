#pragma once
// Plots of a sequence as images: lines with optional 1-sigma bands, drawn with the built-in rasteriser.
#include <optional>
#include <string>
#include <vector>

#include "contactrod/render/image.hpp"
#include "contactrod/render/result_document.hpp"

namespace contactrod::render {

struct Series {
  std::string name;
  Rgba color;
  std::vector<double> x, y;         ///< NaN in y breaks the line (a step that did not converge)
  std::vector<double> lo, hi;       ///< optional band (same size as y), e.g. y -+ sigma
  bool markers = true;
};

struct PlotSpec {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  int width = 1000, height = 600;
};

Image linePlot(const PlotSpec& spec);

/// Contact force magnitude (mN) of every constraint against the step number, with the 1-sigma band when the
/// contacts carry magnitude_std.
PlotSpec forcePlot(const ResultDocument& doc);
/// Shape error (rms and max over the nodes, mm) against the truth, per step.
PlotSpec shapeErrorPlot(const ResultDocument& doc, const ResultDocument& truth);

}  // namespace contactrod::render
