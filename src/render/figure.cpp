#include "render/figure.hpp"

#include <cctype>

#include "convmotion/convmotion.hpp"
#include "render/raster.hpp"

namespace convmotion::render {

FigureFormat figure_format(const std::string& path, bool animation) {
  const size_t slash = path.find_last_of('/'), dot = path.find_last_of('.');
  std::string ext = dot == std::string::npos || (slash != std::string::npos && dot < slash) ? "" : path.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".svg") return FigureFormat::kSvg;
  if (ext == ".png") return FigureFormat::kPng;
  if (animation && ext == ".gif") return FigureFormat::kGif;
  if (animation && (ext == ".html" || ext == ".htm")) return FigureFormat::kHtml;
  throw Error(path + ": unknown output type \"" + ext + "\" (" +
              (animation ? "a strip: .svg or .png; an animation: .gif or .html" : ".png or .svg") + ")");
}

std::string figure_file(const Scene& scene, FigureFormat format) {
  if (format == FigureFormat::kSvg) return to_svg(scene);
  if (format == FigureFormat::kPng) return encode_png(rasterize(scene));
  throw Error("figure_file: a still figure is .svg or .png");
}

}  // namespace convmotion::render
