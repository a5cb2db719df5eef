// Scene -> pixels, and the image file formats. Library-internal.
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

// Anti-aliased strokes and discs (coverage from the distance to the shape); text in a
// built-in 5x7 pixel font scaled to whole pixels, so labels are crisp and need no font files.
Image rasterize(const Scene& scene);

// Width in pixels of `text` as rasterize() draws it at `size`; for layout.
float text_width(const std::string& text, float size);

// PNG, 8-bit RGB, zlib-compressed.
std::string encode_png(const Image& image);

// Animated GIF89a that loops forever: every frame the same size, one global palette of at
// most 256 colours built from the frames (anti-aliased edges snap to the nearest entry).
// delays_cs[i]: how long frame i shows, in hundredths of a second.
std::string encode_gif(const std::vector<Image>& frames, const std::vector<int>& delays_cs);

// The 5x7 font's glyph for `c` as rows of '#'/'.', 7 rows (9 with a descender); nullptr
// when the font has no glyph (rasterize() draws a box there).
const char* glyph_rows(char c);

}  // namespace convmotion::render
