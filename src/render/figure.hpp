// Which file format a figure's output name asks for, and a still figure's bytes in it.
// Library-internal.
#pragma once

#include <string>

#include "render/scene.hpp"

namespace convmotion::render {

enum class FigureFormat { kSvg, kPng, kGif, kHtml };

// From the name's extension (case-insensitive): .svg, .png, and with `animation` also .gif
// and .html/.htm. Throws Error naming the file and the types accepted.
FigureFormat figure_format(const std::string& path, bool animation);

// A still figure as an SVG document or a PNG file.
std::string figure_file(const Scene& scene, FigureFormat format);

}  // namespace convmotion::render
