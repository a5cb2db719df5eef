#include <cstdio>

#include "render/scene.hpp"

namespace convmotion::render {
namespace {

// Two decimals are a hundredth of a pixel: plenty, and keeps the files small.
std::string num(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", static_cast<double>(v));
  std::string s(buf);
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0") s = "0";
  return s;
}

void stroke(std::string& out, const Shape& s) {
  out += " stroke=\"" + hex(s.color) + "\" stroke-width=\"" + num(s.width) + "\" stroke-linecap=\"round\"";
  if (s.dash > 0) out += " stroke-dasharray=\"" + num(s.dash) + " " + num(s.dash) + "\"";
}

void shape_svg(std::string& out, const Shape& s) {
  const std::vector<float>& p = s.points;
  switch (s.kind) {
    case Shape::Kind::kLine:
      out +=
          "<line x1=\"" + num(p[0]) + "\" y1=\"" + num(p[1]) + "\" x2=\"" + num(p[2]) + "\" y2=\"" + num(p[3]) + "\"";
      stroke(out, s);
      out += "/>";
      break;
    case Shape::Kind::kPolyline:
      out += "<polyline fill=\"none\" stroke-linejoin=\"round\" points=\"";
      for (size_t i = 0; i + 1 < p.size(); i += 2) out += (i ? " " : "") + num(p[i]) + "," + num(p[i + 1]);
      out += "\"";
      stroke(out, s);
      out += "/>";
      break;
    case Shape::Kind::kCircle:
      out += "<circle cx=\"" + num(p[0]) + "\" cy=\"" + num(p[1]) + "\" r=\"" + num(s.radius) + "\" fill=\"" +
             hex(s.color) + "\"/>";
      break;
    case Shape::Kind::kText: {
      const char* anchor = s.anchor == Anchor::kStart ? "start" : s.anchor == Anchor::kMiddle ? "middle" : "end";
      out += "<text x=\"" + num(p[0]) + "\" y=\"" + num(p[1]) + "\" font-size=\"" + num(s.size) + "\" fill=\"" +
             hex(s.color) + "\" text-anchor=\"" + anchor + "\"" + (s.bold ? " font-weight=\"bold\"" : "") + ">" +
             xml_escape(s.text) + "</text>";
      break;
    }
  }
  out += "\n";
}

}  // namespace

std::string hex(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

namespace {

// Bytes of the well-formed UTF-8 sequence at text[i], or 0 when none starts there (a stray
// continuation byte, an overlong form, a surrogate, past U+10FFFF, or a cut-off sequence).
size_t utf8_sequence(const std::string& text, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b0 = byte(i);
  if (b0 < 0x80) return 1;
  size_t n = 0;
  unsigned lo = 0x80, hi = 0xbf;  // the allowed range of the second byte
  if (b0 >= 0xc2 && b0 <= 0xdf) {
    n = 2;
  } else if (b0 >= 0xe0 && b0 <= 0xef) {
    n = 3;
    if (b0 == 0xe0) lo = 0xa0;  // overlong
    if (b0 == 0xed) hi = 0x9f;  // surrogates
  } else if (b0 >= 0xf0 && b0 <= 0xf4) {
    n = 4;
    if (b0 == 0xf0) lo = 0x90;  // overlong
    if (b0 == 0xf4) hi = 0x8f;  // past U+10FFFF
  } else {
    return 0;
  }
  if (i + n > text.size()) return 0;
  if (byte(i + 1) < lo || byte(i + 1) > hi) return 0;
  for (size_t k = 2; k < n; ++k)
    if (byte(i + k) < 0x80 || byte(i + k) > 0xbf) return 0;
  // U+FFFE and U+FFFF are well-formed UTF-8 but not XML 1.0 characters.
  if (n == 3 && b0 == 0xef && byte(i + 1) == 0xbf && byte(i + 2) >= 0xbe) return 0;
  return n;
}

}  // namespace

std::string printable_utf8(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x80) {
      // A byte that starts no valid sequence (a Latin-1 file name, a cut title) is shown as
      // U+FFFD, the replacement character.
      const size_t n = utf8_sequence(text, i);
      if (n == 0) {
        out += "\xEF\xBF\xBD";
        ++i;
      } else {
        out.append(text, i, n);
        i += n;
      }
      continue;
    }
    // Control characters are not allowed in XML 1.0; they have no business in a label.
    if (c >= 0x20 || c == '\t') out.push_back(static_cast<char>(c));
    ++i;
  }
  return out;
}

std::string xml_escape(const std::string& text) {
  std::string out;
  for (const char c : printable_utf8(text)) {  // an XML file must be well-formed UTF-8
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out.push_back(c);
    }
  }
  return out;
}

void Group::line(float x1, float y1, float x2, float y2, Rgb color, float width, float dash) {
  Shape s;
  s.kind = Shape::Kind::kLine;
  s.points = {x1, y1, x2, y2};
  s.color = color;
  s.width = width;
  s.dash = dash;
  shapes.push_back(std::move(s));
}

void Group::polyline(std::vector<float> xy, Rgb color, float width, float dash) {
  Shape s;
  s.kind = Shape::Kind::kPolyline;
  s.points = std::move(xy);
  s.color = color;
  s.width = width;
  s.dash = dash;
  shapes.push_back(std::move(s));
}

void Group::circle(float cx, float cy, float radius, Rgb color) {
  Shape s;
  s.kind = Shape::Kind::kCircle;
  s.points = {cx, cy};
  s.radius = radius;
  s.color = color;
  shapes.push_back(std::move(s));
}

void Group::text(float x, float y, const std::string& t, float size, Rgb color, Anchor anchor, bool bold) {
  Shape s;
  s.kind = Shape::Kind::kText;
  s.points = {x, y};
  s.text = t;
  s.size = size;
  s.color = color;
  s.anchor = anchor;
  s.bold = bold;
  shapes.push_back(std::move(s));
}

Group& Scene::group(const std::string& cls, std::vector<std::pair<std::string, std::string>> attributes) {
  groups.emplace_back();
  groups.back().cls = cls;
  groups.back().attributes = std::move(attributes);
  return groups.back();
}

std::string svg_element(const Scene& scene, const std::string& id) {
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\"";
  if (!id.empty()) out += " id=\"" + xml_escape(id) + "\"";
  out += " width=\"" + std::to_string(scene.width) + "\" height=\"" + std::to_string(scene.height) +
         "\" viewBox=\"0 0 " + std::to_string(scene.width) + " " + std::to_string(scene.height) +
         "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"" + hex(scene.background) + "\"/>\n";
  for (const Group& g : scene.groups) {
    out += "<g";
    if (!g.cls.empty()) out += " class=\"" + xml_escape(g.cls) + "\"";
    for (const auto& [k, v] : g.attributes) out += " data-" + xml_escape(k) + "=\"" + xml_escape(v) + "\"";
    if (g.hidden) out += " display=\"none\"";
    out += ">\n";
    for (const Shape& s : g.shapes) shape_svg(out, s);
    out += "</g>\n";
  }
  out += "</svg>\n";
  return out;
}

std::string to_svg(const Scene& scene) { return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + svg_element(scene); }

}  // namespace convmotion::render
