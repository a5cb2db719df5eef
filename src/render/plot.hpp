// Line plots as a grid of small panels sharing their axes, and the evaluation's error plot
// (the paper's Figure 4, left: error against horizon per action, zero-velocity dashed).
// Library-internal.
#pragma once

#include <string>
#include <vector>

#include "eval/evaluation.hpp"
#include "render/scene.hpp"

namespace convmotion::render {

struct Series {
  std::string label;
  std::vector<double> x, y;
  Rgb colour;
  bool dashed = false;
};

struct Panel {
  std::string title;
  std::vector<Series> series;
};

struct PlotGrid {
  std::string title, x_label, y_label;
  int columns = 3;
  float panel_width = 280.f, panel_height = 190.f;
};

// One <g class="panel" data-title=...> per panel: its frame, ticks, tick labels and one
// polyline per series (dashed ones with stroke-dasharray). All panels share the x and y
// ranges (from 0 to a rounded maximum over every series), so they compare at a glance; the
// legend comes from the first panel's series.
Scene plot_grid(const std::vector<Panel>& panels, const PlotGrid& options);

// The evaluation's error against horizon (every forecast frame, in ms) for metric
// `metric` of `report` (an index into report.metrics): a panel per present action, then
// one for the average over them; the model solid, zero-velocity dashed.
Scene error_plot(const eval::Report& report, size_t metric);

}  // namespace convmotion::render
