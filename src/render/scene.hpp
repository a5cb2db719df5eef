// A 2D drawing as a list of shapes in pixel coordinates (y down), with two back ends: SVG
// text (svg.cpp) and pixels drawn with cairo (cairo.cpp, raster.hpp: PNG and GIF). Figures
// (skeleton strips, animations, error plots) build a Scene and never touch a back end.
// Library-internal.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace convmotion::render {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
  bool operator!=(const Rgb& o) const { return !(*this == o); }
};
std::string hex(Rgb c);  // "#rrggbb"

enum class Anchor { kStart, kMiddle, kEnd };

struct Shape {
  enum class Kind { kLine, kPolyline, kCircle, kText };
  Kind kind = Kind::kLine;
  std::vector<float> points;  // x0, y0, x1, y1, ...: line 2 points, polyline >= 2, circle/text 1
  Rgb color;
  float width = 1.f;   // stroke width (lines, polylines)
  float dash = 0.f;    // dash and gap length, 0 = solid (lines, polylines)
  float radius = 0.f;  // circle, filled
  float size = 12.f;   // text: font size in px (the em size, as SVG's font-size)
  Anchor anchor = Anchor::kStart;
  bool bold = false;
  std::string text;
};

// Shapes in drawing order. `cls` and `attributes` become the SVG <g>'s class and data
// attributes (tests and scripts find frames by them); the raster ignores them.
struct Group {
  std::string cls;
  std::vector<std::pair<std::string, std::string>> attributes;
  bool hidden = false;  // SVG: display="none" (animation frames the player shows one by one)
  std::vector<Shape> shapes;

  void line(float x1, float y1, float x2, float y2, Rgb color, float width, float dash = 0.f);
  void polyline(std::vector<float> xy, Rgb color, float width, float dash = 0.f);
  void circle(float cx, float cy, float radius, Rgb color);
  void text(float x, float y, const std::string& text, float size, Rgb color, Anchor anchor = Anchor::kStart,
            bool bold = false);
};

struct Scene {
  int width = 0, height = 0;
  Rgb background{255, 255, 255};
  std::vector<Group> groups;
  Group& group(const std::string& cls, std::vector<std::pair<std::string, std::string>> attributes = {});
};

// A standalone SVG document (XML declaration, svg root with viewBox, one <g> per group).
std::string to_svg(const Scene& scene);
// The same drawing as an <svg> element only, for embedding in HTML.
std::string svg_element(const Scene& scene, const std::string& id = "");
std::string xml_escape(const std::string& text);
// `text` as well-formed UTF-8 without control characters (tab kept): each byte that starts
// no valid sequence becomes U+FFFD. What both back ends draw.
std::string printable_utf8(const std::string& text);

}  // namespace convmotion::render
