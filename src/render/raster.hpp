// Scene -> pixels with cairo (cairo.cpp), and the raster file formats: PNG through cairo,
// animated GIF through giflib (gif.cpp). Library-internal.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "render/scene.hpp"

namespace convmotion::render {

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // width * height * 3, row-major, top row first
  Rgb at(int x, int y) const {
    const size_t i = (static_cast<size_t>(y) * width + x) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

// The scene as the SVG draws it: anti-aliased strokes with round caps and joins, filled
// circles, text in DejaVu Sans (found through fontconfig) at the shapes' pixel sizes.
// Hidden groups are skipped. Throws Error when cairo cannot draw (out of memory).
Image rasterize(const Scene& scene);

// Advance width in pixels of `text` as rasterize() draws it at `size`; for layout.
float text_width(const std::string& text, float size, bool bold = false);

// PNG, 8-bit RGB.
std::string encode_png(const Image& image);

// A GIF palette for frames drawn in `colours` over `background`: each colour blended over
// the background at evenly spaced strengths (gif.cpp says why). At most 256 entries; the
// background and every colour itself are among them.
std::vector<Rgb> blend_palette(Rgb background, const std::vector<Rgb>& colours);

// Animated GIF89a that loops forever: every frame the same size, one global `palette` (at
// most 256 colours), each pixel the nearest entry. delays_cs[i]: how long frame i shows,
// in hundredths of a second.
std::string encode_gif(const std::vector<Image>& frames, const std::vector<int>& delays_cs,
                       const std::vector<Rgb>& palette);

}  // namespace convmotion::render
