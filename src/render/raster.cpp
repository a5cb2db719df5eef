#include "render/raster.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace convmotion::render {
namespace {

int font_scale(float size) { return std::max(1, static_cast<int>(std::lround(size / 9.f))); }

class Canvas {
 public:
  explicit Canvas(Image& image) : im_(image) {}

  void blend(int x, int y, Rgb c, float a) {
    if (x < 0 || y < 0 || x >= im_.width || y >= im_.height || a <= 0.f) return;
    a = std::min(a, 1.f);
    uint8_t* p = im_.rgb.data() + (static_cast<size_t>(y) * im_.width + x) * 3;
    const uint8_t src[3] = {c.r, c.g, c.b};
    for (int k = 0; k < 3; ++k) p[k] = static_cast<uint8_t>(std::lround(p[k] + (src[k] - p[k]) * a));
  }

  // A stroke of width w with round caps: coverage falls off over one pixel at the edge.
  void segment(float x1, float y1, float x2, float y2, float w, Rgb c) {
    const float half = std::max(w, 1.f) * 0.5f, fade = std::min(w, 1.f);
    const int x0 = static_cast<int>(std::floor(std::min(x1, x2) - half - 1)),
              xe = static_cast<int>(std::ceil(std::max(x1, x2) + half + 1));
    const int y0 = static_cast<int>(std::floor(std::min(y1, y2) - half - 1)),
              ye = static_cast<int>(std::ceil(std::max(y1, y2) + half + 1));
    const float dx = x2 - x1, dy = y2 - y1, len2 = dx * dx + dy * dy;
    for (int y = std::max(y0, 0); y <= std::min(ye, im_.height - 1); ++y)
      for (int x = std::max(x0, 0); x <= std::min(xe, im_.width - 1); ++x) {
        const float px = x + 0.5f - x1, py = y + 0.5f - y1;
        const float t = len2 > 0 ? std::clamp((px * dx + py * dy) / len2, 0.f, 1.f) : 0.f;
        const float ex = px - t * dx, ey = py - t * dy;
        const float d = std::sqrt(ex * ex + ey * ey);
        blend(x, y, c, std::clamp(half + 0.5f - d, 0.f, 1.f) * fade);
      }
  }

  // Dashes continue across the polyline's corners, as SVG's stroke-dasharray does.
  void polyline(const std::vector<float>& p, float w, float dash, Rgb c) {
    float phase = 0;  // distance into the current dash+gap period
    for (size_t i = 0; i + 3 < p.size(); i += 2) {
      const float x1 = p[i], y1 = p[i + 1], x2 = p[i + 2], y2 = p[i + 3];
      if (dash <= 0) {
        segment(x1, y1, x2, y2, w, c);
        continue;
      }
      const float len = std::hypot(x2 - x1, y2 - y1);
      float s = 0;
      while (s < len) {
        const bool on = phase < dash;
        const float step = std::min(len - s, (on ? dash : 2 * dash) - phase);
        if (on) {
          const float a = s / len, b = (s + step) / len;
          segment(x1 + (x2 - x1) * a, y1 + (y2 - y1) * a, x1 + (x2 - x1) * b, y1 + (y2 - y1) * b, w, c);
        }
        s += step;
        phase += step;
        if (phase >= 2 * dash) phase = 0;
      }
    }
  }

  void disc(float cx, float cy, float r, Rgb c) {
    for (int y = static_cast<int>(std::floor(cy - r - 1)); y <= static_cast<int>(std::ceil(cy + r + 1)); ++y)
      for (int x = static_cast<int>(std::floor(cx - r - 1)); x <= static_cast<int>(std::ceil(cx + r + 1)); ++x) {
        const float d = std::hypot(x + 0.5f - cx, y + 0.5f - cy);
        blend(x, y, c, std::clamp(r + 0.5f - d, 0.f, 1.f));
      }
  }

  void text(float x, float baseline, const std::string& s, float size, Anchor anchor, bool bold, Rgb c) {
    const int k = font_scale(size);
    const float w = text_width(s, size);
    float left = anchor == Anchor::kStart ? x : anchor == Anchor::kMiddle ? x - w / 2 : x - w;
    const int ox = static_cast<int>(std::lround(left)), top = static_cast<int>(std::lround(baseline)) - 7 * k;
    for (size_t i = 0; i < s.size(); ++i) {
      const char* rows = glyph_rows(s[i]);
      const size_t n = rows != nullptr ? std::char_traits<char>::length(rows) : 0;
      const int gx = ox + static_cast<int>(i) * 6 * k;
      for (int row = 0; row < 9; ++row)
        for (int col = 0; col < 5; ++col) {
          bool on;
          if (rows != nullptr) {
            const size_t at = static_cast<size_t>(row) * 6 + col;
            on = at < n && rows[at] == '#';
          } else {  // no glyph: an outlined box, so the gap is visible
            on = row < 7 && (row == 0 || row == 6 || col == 0 || col == 4);
          }
          if (!on) continue;
          for (int yy = 0; yy < k; ++yy)
            for (int xx = 0; xx < k + (bold ? 1 : 0); ++xx) blend(gx + col * k + xx, top + row * k + yy, c, 1.f);
        }
    }
  }

 private:
  Image& im_;
};

}  // namespace

float text_width(const std::string& text, float size) {
  const int k = font_scale(size);
  return text.empty() ? 0.f : static_cast<float>(text.size() * 6 * k - k);
}

Image rasterize(const Scene& scene) {
  Image im;
  im.width = scene.width;
  im.height = scene.height;
  im.rgb.resize(static_cast<size_t>(im.width) * im.height * 3);
  for (size_t i = 0; i < im.rgb.size(); i += 3) {
    im.rgb[i] = scene.background.r;
    im.rgb[i + 1] = scene.background.g;
    im.rgb[i + 2] = scene.background.b;
  }
  Canvas canvas(im);
  for (const Group& g : scene.groups) {
    if (g.hidden) continue;
    for (const Shape& s : g.shapes) {
      switch (s.kind) {
        case Shape::Kind::kLine:
        case Shape::Kind::kPolyline:
          canvas.polyline(s.points, s.width, s.dash, s.color);
          break;
        case Shape::Kind::kCircle:
          canvas.disc(s.points[0], s.points[1], s.radius, s.color);
          break;
        case Shape::Kind::kText:
          canvas.text(s.points[0], s.points[1], s.text, s.size, s.anchor, s.bold, s.color);
          break;
      }
    }
  }
  return im;
}

}  // namespace convmotion::render
