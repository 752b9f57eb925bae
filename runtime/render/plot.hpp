#pragma once
// A small line chart (the per-frame transition jerk curve of FlowMDM's Fig. 4: GT vs variants).
#include <limits>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/render/image.hpp"

namespace anim::render {

struct Series {
  std::string name;
  std::vector<double> y;
  Rgb colour;
};

struct PlotOptions {
  std::string title;
  std::string x_label = "FRAME";
  std::string y_label;
  double h_line = std::numeric_limits<double>::quiet_NaN();  // dashed reference level (e.g. j_avg)
  int width = 760;
  int height = 440;
};

// A distinct colour for series i.
Rgb series_colour(int i);

Result<Image> line_plot(const std::vector<Series>& series, const PlotOptions& opt);

}  // namespace anim::render
