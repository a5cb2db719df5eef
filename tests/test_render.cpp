// The figures of motionpred render: SVG strips (parsed with expat), the PNG and GIF encoders
// (decoded here independently), the HTML animation and the command's errors.
#include <expat.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>

#include "convmotion/convmotion.hpp"
#include "convmotion/kinematics.hpp"
#include "io/csv.hpp"
#include "render/figure.hpp"
#include "render/motion.hpp"
#include "render/plot.hpp"
#include "render/raster.hpp"
#include "render/scene.hpp"
#include "testing.hpp"

namespace convmotion {
namespace {

using render::Image;
using render::MotionClip;
using render::Scene;

// ---- a small DOM from expat ----

struct Node {
  std::string name;
  std::map<std::string, std::string> attrs;
  std::string text;
  std::vector<std::unique_ptr<Node>> children;
  const Node* parent = nullptr;

  std::vector<const Node*> all(const std::string& tag) const {
    std::vector<const Node*> out;
    for (const auto& c : children) {
      if (c->name == tag) out.push_back(c.get());
      for (const Node* d : c->all(tag)) out.push_back(d);
    }
    return out;
  }
  std::string attr(const std::string& k) const {
    const auto it = attrs.find(k);
    return it == attrs.end() ? "" : it->second;
  }
};

struct ParseState {
  Node root;
  Node* cur = &root;
};

// Parses `xml` strictly; fails the test with expat's message and line when it is not
// well-formed XML.
std::unique_ptr<ParseState> parse_xml(const std::string& xml) {
  auto st = std::make_unique<ParseState>();
  XML_Parser p = XML_ParserCreate("UTF-8");
  XML_SetUserData(p, st.get());
  XML_SetElementHandler(
      p,
      [](void* u, const XML_Char* name, const XML_Char** atts) {
        auto* s = static_cast<ParseState*>(u);
        auto n = std::make_unique<Node>();
        n->name = name;
        for (int i = 0; atts[i] != nullptr; i += 2) n->attrs[atts[i]] = atts[i + 1];
        n->parent = s->cur;
        Node* raw = n.get();
        s->cur->children.push_back(std::move(n));
        s->cur = raw;
      },
      [](void* u, const XML_Char*) {
        auto* s = static_cast<ParseState*>(u);
        s->cur = const_cast<Node*>(s->cur->parent);
      });
  XML_SetCharacterDataHandler(p, [](void* u, const XML_Char* t, int len) {
    static_cast<ParseState*>(u)->cur->text.append(t, static_cast<size_t>(len));
  });
  const bool ok = XML_Parse(p, xml.data(), static_cast<int>(xml.size()), 1) == XML_STATUS_OK;
  if (!ok)
    ADD_FAILURE() << "not well-formed XML: " << XML_ErrorString(XML_GetErrorCode(p)) << " at line "
                  << XML_GetCurrentLineNumber(p);
  XML_ParserFree(p);
  return ok ? std::move(st) : nullptr;
}

std::vector<const Node*> frames_of(const Node& root) {
  std::vector<const Node*> out;
  for (const Node* g : root.all("g"))
    if (g->attr("class") == "frame") out.push_back(g);
  return out;
}

// ---- clips ----

// Small random joint angles (and a real-looking upright root), `frames` frames.
std::vector<float> random_poses(const Skeleton& sk, int frames, uint32_t seed, float amplitude = 0.3f) {
  std::vector<float> v = testing::random_floats(static_cast<size_t>(frames) * sk.raw_dim, seed, -amplitude, amplitude);
  for (int f = 0; f < frames; ++f)
    for (int c = 0; c < 3; ++c) v[static_cast<size_t>(f) * sk.raw_dim + c] *= 50;  // root position: ignored
  return v;
}

MotionClip clip_for(const Skeleton& sk, int horizon, bool truth) {
  MotionClip c;
  c.skeleton = &sk;
  c.frame_ms = 40;
  c.seed = random_poses(sk, 50, 1);
  c.forecast = random_poses(sk, horizon, 2);
  if (truth) c.truth = random_poses(sk, horizon, 3);
  c.title = "test & <clip>";
  return c;
}

std::vector<std::string> labels(const std::vector<const Node*>& frames) {
  std::vector<std::string> out;
  for (const Node* f : frames) {
    const auto texts = f->all("text");
    out.push_back(texts.size() == 1 ? texts[0]->text : "<" + std::to_string(texts.size()) + " texts>");
  }
  return out;
}

// ---- strips ----

TEST(RenderStrip, SvgHasAGroupPerFrameAndALinePerBone) {
  for (const Skeleton* sk : {&skeleton(SkeletonKind::kCmu), &skeleton(SkeletonKind::kH36m)}) {
    const Scene scene = render::strip_scene(clip_for(*sk, 25, true));  // 4 seed frames, every 5th
    const std::string svg = render::to_svg(scene);
    const auto doc = parse_xml(svg);
    ASSERT_TRUE(doc);
    ASSERT_EQ(doc->root.children.size(), 1u);
    const Node& root = *doc->root.children[0];
    EXPECT_EQ(root.name, "svg");
    EXPECT_EQ(root.attr("width"), std::to_string(scene.width));
    EXPECT_EQ(root.attr("height"), std::to_string(scene.height));
    const auto frames = frames_of(root);
    ASSERT_EQ(frames.size(), 4u + 5u + 5u) << sk->name;
    for (const Node* f : frames) EXPECT_EQ(f->all("line").size(), sk->bones.size()) << sk->name;
    const std::vector<std::string> want = {"-600", "-400", "-200", "0",   "200", "200",  "400",
                                           "400",  "600",  "600",  "800", "800", "1000", "1000"};
    EXPECT_EQ(labels(frames), want) << sk->name;
    std::map<std::string, int> parts;
    for (const Node* f : frames) {
      ++parts[f->attr("data-part")];
      EXPECT_EQ(f->attr("data-ms"), f->all("text")[0]->text);
      EXPECT_EQ(f->attr("data-row"), f->attr("data-part") == "truth" ? "truth" : "forecast");
    }
    EXPECT_EQ(parts, (std::map<std::string, int>{{"seed", 4}, {"forecast", 5}, {"truth", 5}}));
    // The title is escaped, not broken markup.
    EXPECT_NE(svg.find("test &amp; &lt;clip&gt;"), std::string::npos);
  }
}

TEST(RenderStrip, FramesShownFollowStepFramesAndHorizon) {
  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  render::StripOptions o;
  o.seed_frames = 3;
  o.step = 3;
  const auto doc = parse_xml(render::to_svg(render::strip_scene(clip_for(sk, 10, false), o)));
  ASSERT_TRUE(doc);
  const auto frames = frames_of(*doc->root.children[0]);
  EXPECT_EQ(labels(frames), (std::vector<std::string>{"-240", "-120", "0", "120", "240", "360"}));
  for (const Node* f : frames) EXPECT_NE(f->attr("data-part"), "truth");

  // More seed frames asked for than the seed holds at this step: as many as fit.
  o.seed_frames = 100;
  o.step = 20;
  const auto doc2 = parse_xml(render::to_svg(render::strip_scene(clip_for(sk, 10, false), o)));
  ASSERT_TRUE(doc2);
  EXPECT_EQ(labels(frames_of(*doc2->root.children[0])), (std::vector<std::string>{"-1600", "-800", "0", "400"}));
}

TEST(RenderStrip, SeedAndForecastColoursDifferAndFollowTheSides) {
  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  const auto doc = parse_xml(render::to_svg(render::strip_scene(clip_for(sk, 25, true))));
  ASSERT_TRUE(doc);
  std::map<std::string, std::set<std::string>> colours;  // part -> stroke colours
  std::map<Side, int> bones_per_side;
  for (const Bone& b : sk.bones) ++bones_per_side[b.side];
  for (const Node* f : frames_of(*doc->root.children[0])) {
    std::map<std::string, int> per_colour;
    for (const Node* l : f->all("line")) {
      colours[f->attr("data-part")].insert(l->attr("stroke"));
      ++per_colour[l->attr("stroke")];
    }
    // Three colours, one per side, used as often as the skeleton has bones on that side.
    std::multiset<int> got, want;
    for (const auto& [c, n] : per_colour) got.insert(n);
    for (const auto& [s, n] : bones_per_side) want.insert(n);
    EXPECT_EQ(got, want);
  }
  ASSERT_EQ(colours["seed"].size(), 3u);
  ASSERT_EQ(colours["forecast"].size(), 3u);
  for (const std::string& c : colours["seed"]) EXPECT_EQ(colours["forecast"].count(c), 0u) << c;
}

double line_length(const Node* l) {
  return std::hypot(std::stod(l->attr("x2")) - std::stod(l->attr("x1")),
                    std::stod(l->attr("y2")) - std::stod(l->attr("y1")));
}

TEST(RenderStrip, OneScaleForAllFramesAndTheFigureStandsUpright) {
  const Skeleton& sk = skeleton(SkeletonKind::kCmu);
  MotionClip c;
  c.skeleton = &sk;
  c.seed.assign(50 * 117, 0.f);
  c.forecast.assign(25 * 117, 0.f);
  c.truth.assign(25 * 117, 0.f);
  for (int f = 0; f < 50; ++f) c.seed[f * 117 + 1] = static_cast<float>(f);  // root travel: not drawn
  const auto doc = parse_xml(render::to_svg(render::strip_scene(c)));
  ASSERT_TRUE(doc);
  const auto frames = frames_of(*doc->root.children[0]);
  ASSERT_FALSE(frames.empty());
  auto lengths_of = [](const Node* f) {
    std::vector<double> out;
    for (const Node* l : f->all("line")) out.push_back(line_length(l));
    std::sort(out.begin(), out.end());
    return out;
  };
  const std::vector<double> first = lengths_of(frames[0]);
  for (const Node* f : frames) {
    const std::vector<double> lengths = lengths_of(f);
    ASSERT_EQ(lengths.size(), first.size());
    for (size_t i = 0; i < first.size(); ++i)
      EXPECT_NEAR(lengths[i], first[i], 0.02) << "frame at " << f->attr("data-ms") << " ms";
    double low = -1e9;
    for (const Node* l : f->all("line")) low = std::max({low, std::stod(l->attr("y1")), std::stod(l->attr("y2"))});
    const auto head = f->all("circle");
    ASSERT_EQ(head.size(), 1u);
    // The head is at the top, the feet (the lowest line ends) a full body height below it.
    EXPECT_LT(std::stod(head[0]->attr("cy")) + 150, low);
  }
}

// An SVG is XML, which must be well-formed UTF-8: a title or file name that is not (a
// Latin-1 name, a cut sequence) is shown with U+FFFD, never copied byte for byte.
TEST(RenderSvg, TextIsEscapedIntoWellFormedUtf8) {
  using render::xml_escape;
  EXPECT_EQ(xml_escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
  EXPECT_EQ(xml_escape("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x8f\x83"), "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x8f\x83");
  const std::string fffd = "\xef\xbf\xbd";
  EXPECT_EQ(xml_escape("a\xff"
                       "b"),
            "a" + fffd + "b");
  EXPECT_EQ(xml_escape("caf\xe9"), "caf" + fffd);                        // Latin-1
  EXPECT_EQ(xml_escape("\xe2\x82"), fffd + fffd);                        // cut off
  EXPECT_EQ(xml_escape("\xc0\xaf"), fffd + fffd);                        // overlong '/'
  EXPECT_EQ(xml_escape("\xed\xa0\x80"), fffd + fffd + fffd);             // a surrogate
  EXPECT_EQ(xml_escape("\xf4\x90\x80\x80"), fffd + fffd + fffd + fffd);  // past U+10FFFF
  EXPECT_EQ(xml_escape("tab\tok\x01\x1f"), "tab\tok");
  EXPECT_EQ(xml_escape("\xef\xbf\xbe\xef\xbf\xbf\xef\xbf\xbd"),
            fffd + fffd + fffd + fffd + fffd + fffd + fffd);  // U+FFFE, U+FFFF
}

TEST(RenderStrip, RejectsMismatchedClips) {
  MotionClip c = clip_for(skeleton(SkeletonKind::kCmu), 10, true);
  c.truth.resize(c.truth.size() - 117);
  EXPECT_THROW(render::strip_scene(c), Error);
  c = clip_for(skeleton(SkeletonKind::kCmu), 10, false);
  c.seed.push_back(0.f);
  EXPECT_THROW(render::strip_scene(c), Error);
}

// ---- PNG ----

uint32_t be32(const std::string& s, size_t at) {
  return (uint32_t{static_cast<uint8_t>(s[at])} << 24) | (uint32_t{static_cast<uint8_t>(s[at + 1])} << 16) |
         (uint32_t{static_cast<uint8_t>(s[at + 2])} << 8) | static_cast<uint8_t>(s[at + 3]);
}

// Decodes what encode_png writes (8-bit RGB, one IDAT or several, filters None/Sub/Up).
Image decode_png(const std::string& png) {
  Image im;
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  std::string idat;
  size_t at = 8;
  bool ended = false;
  while (at + 12 <= png.size()) {
    const uint32_t len = be32(png, at);
    const std::string type = png.substr(at + 4, 4);
    const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(png.data() + at + 4), len + 4);
    EXPECT_EQ(be32(png, at + 8 + len), static_cast<uint32_t>(crc)) << type << " CRC";
    if (type == "IHDR") {
      im.width = static_cast<int>(be32(png, at + 8));
      im.height = static_cast<int>(be32(png, at + 12));
      EXPECT_EQ(png[at + 16], 8);  // bit depth
      EXPECT_EQ(png[at + 17], 2);  // RGB
    } else if (type == "IDAT") {
      idat += png.substr(at + 8, len);
    } else if (type == "IEND") {
      ended = true;
    }
    at += 12 + len;
  }
  EXPECT_TRUE(ended);
  EXPECT_EQ(at, png.size());
  const size_t stride = static_cast<size_t>(im.width) * 3;
  std::vector<uint8_t> raw((stride + 1) * im.height);
  uLongf raw_len = static_cast<uLongf>(raw.size());
  EXPECT_EQ(uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), idat.size()), Z_OK);
  EXPECT_EQ(raw_len, raw.size());
  im.rgb.resize(stride * im.height);
  for (int y = 0; y < im.height; ++y) {
    const uint8_t filter = raw[y * (stride + 1)];
    const uint8_t* in = raw.data() + y * (stride + 1) + 1;
    uint8_t* out = im.rgb.data() + y * stride;
    for (size_t i = 0; i < stride; ++i) {
      const uint8_t left = i >= 3 ? out[i - 3] : 0, up = y > 0 ? out[i - stride] : 0;
      out[i] = static_cast<uint8_t>(in[i] + (filter == 1 ? left : filter == 2 ? up : 0));
    }
    EXPECT_LE(filter, 2);
  }
  return im;
}

TEST(RenderPng, DecodesToTheRasterizedImage) {
  const Scene scene = render::strip_scene(clip_for(skeleton(SkeletonKind::kCmu), 25, true));
  const Image im = render::rasterize(scene);
  ASSERT_EQ(im.width, scene.width);
  ASSERT_EQ(im.height, scene.height);
  const Image back = decode_png(render::encode_png(im));
  EXPECT_EQ(back.width, im.width);
  EXPECT_EQ(back.height, im.height);
  EXPECT_TRUE(back.rgb == im.rgb);
  // Something was drawn: white background, and dark ink in more than a few pixels.
  EXPECT_EQ(im.at(0, 0), (render::Rgb{255, 255, 255}));
  size_t inked = 0;
  for (size_t i = 0; i < im.rgb.size(); i += 3) inked += im.rgb[i] + im.rgb[i + 1] + im.rgb[i + 2] < 300;
  EXPECT_GT(inked, 2000u);
}

TEST(RenderRaster, FontHasEveryPrintableCharacter) {
  for (char c = ' '; c <= '~'; ++c) {
    const char* rows = render::glyph_rows(c);
    ASSERT_NE(rows, nullptr) << c;
    const size_t n = std::strlen(rows);
    EXPECT_TRUE(n == 7 * 6 - 1 || n == 9 * 6 - 1) << c;
    for (size_t i = 0; i < n; ++i) EXPECT_TRUE(i % 6 == 5 ? rows[i] == ' ' : rows[i] == '#' || rows[i] == '.') << c;
  }
  EXPECT_EQ(render::glyph_rows('\x7f'), nullptr);
  EXPECT_EQ(render::text_width("-600", 14), 4 * 12 - 2);
}

// ---- GIF ----

struct GifFile {
  int width = 0, height = 0;
  std::vector<render::Rgb> palette;
  std::vector<std::vector<uint8_t>> frames;  // palette indices
  std::vector<int> delays;
  bool loops = false;
};

uint16_t le16(const std::string& s, size_t at) {
  return static_cast<uint16_t>(static_cast<uint8_t>(s[at]) | (static_cast<uint8_t>(s[at + 1]) << 8));
}

// An LZW decoder written from the GIF89a specification, independent of the encoder.
std::vector<uint8_t> lzw_decode(const std::string& data, int min_size) {
  const int clear = 1 << min_size, end = clear + 1;
  std::vector<std::vector<uint8_t>> table;
  auto reset = [&] {
    table.assign(static_cast<size_t>(end + 1), {});
    for (int i = 0; i < clear; ++i) table[static_cast<size_t>(i)] = {static_cast<uint8_t>(i)};
  };
  reset();
  int width = min_size + 1, prev = -1;
  size_t bitpos = 0;
  std::vector<uint8_t> out;
  while (bitpos + static_cast<size_t>(width) <= data.size() * 8) {
    int code = 0;
    for (int b = 0; b < width; ++b, ++bitpos)
      code |= ((static_cast<uint8_t>(data[bitpos / 8]) >> (bitpos % 8)) & 1) << b;
    if (code == clear) {
      reset();
      width = min_size + 1;
      prev = -1;
      continue;
    }
    if (code == end) return out;
    std::vector<uint8_t> entry;
    if (code < static_cast<int>(table.size())) {
      entry = table[static_cast<size_t>(code)];
    } else if (code == static_cast<int>(table.size()) && prev >= 0) {
      entry = table[static_cast<size_t>(prev)];
      entry.push_back(entry[0]);
    } else {
      ADD_FAILURE() << "LZW code " << code << " out of range";
      return out;
    }
    out.insert(out.end(), entry.begin(), entry.end());
    if (prev >= 0 && table.size() < 4096) {
      std::vector<uint8_t> added = table[static_cast<size_t>(prev)];
      added.push_back(entry[0]);
      table.push_back(std::move(added));
    }
    if (static_cast<int>(table.size()) == (1 << width) && width < 12) ++width;
    prev = code;
  }
  ADD_FAILURE() << "LZW data ended without an end code";
  return out;
}

GifFile decode_gif(const std::string& gif) {
  GifFile g;
  EXPECT_EQ(gif.substr(0, 6), "GIF89a");
  g.width = le16(gif, 6);
  g.height = le16(gif, 8);
  const uint8_t packed = static_cast<uint8_t>(gif[10]);
  size_t at = 13;
  if (packed & 0x80) {
    const int n = 2 << (packed & 7);
    for (int i = 0; i < n; ++i, at += 3)
      g.palette.push_back(
          {static_cast<uint8_t>(gif[at]), static_cast<uint8_t>(gif[at + 1]), static_cast<uint8_t>(gif[at + 2])});
  }
  auto sub_blocks = [&]() {
    std::string data;
    while (at < gif.size()) {
      const uint8_t n = static_cast<uint8_t>(gif[at++]);
      if (n == 0) break;
      data += gif.substr(at, n);
      at += n;
    }
    return data;
  };
  while (at < gif.size()) {
    const uint8_t kind = static_cast<uint8_t>(gif[at++]);
    if (kind == 0x3B) {
      EXPECT_EQ(at, gif.size()) << "bytes after the trailer";
      return g;
    }
    if (kind == 0x21) {
      const uint8_t label = static_cast<uint8_t>(gif[at++]);
      const std::string data = sub_blocks();
      if (label == 0xF9) g.delays.push_back(le16(data, 1));
      if (label == 0xFF && data.substr(0, 11) == "NETSCAPE2.0") g.loops = le16(data, 12) == 0;
    } else if (kind == 0x2C) {
      EXPECT_EQ(le16(gif, at + 4), g.width);
      EXPECT_EQ(le16(gif, at + 6), g.height);
      EXPECT_EQ(gif[at + 8] & 0x80, 0) << "local colour table";
      at += 9;
      const int min_size = gif[at++];
      g.frames.push_back(lzw_decode(sub_blocks(), min_size));
      EXPECT_EQ(g.frames.back().size(), static_cast<size_t>(g.width) * g.height);
    } else {
      ADD_FAILURE() << "unknown GIF block " << int{kind};
      return g;
    }
  }
  ADD_FAILURE() << "no GIF trailer";
  return g;
}

TEST(RenderGif, ExactColoursRoundTripAndTheTableResets) {
  // Noise in 200 colours: more than 4096 LZW codes, so the encoder must clear its table.
  std::mt19937 rng(3);
  std::vector<Image> frames(2);
  for (Image& im : frames) {
    im.width = 150;
    im.height = 101;
    for (int i = 0; i < im.width * im.height; ++i) {
      const int c = static_cast<int>(rng() % 200);
      im.rgb.insert(im.rgb.end(),
                    {static_cast<uint8_t>(c), static_cast<uint8_t>(255 - c), static_cast<uint8_t>(c / 2)});
    }
  }
  const GifFile g = decode_gif(render::encode_gif(frames, {7, 9}));
  EXPECT_EQ(g.width, 150);
  EXPECT_EQ(g.height, 101);
  EXPECT_TRUE(g.loops);
  EXPECT_EQ(g.delays, (std::vector<int>{7, 9}));
  ASSERT_EQ(g.frames.size(), 2u);
  for (size_t f = 0; f < 2; ++f)
    for (size_t i = 0; i < g.frames[f].size(); ++i) {
      const render::Rgb c = g.palette[g.frames[f][i]];
      ASSERT_EQ(c, frames[f].at(static_cast<int>(i % 150), static_cast<int>(i / 150)))
          << "frame " << f << " pixel " << i;
    }
}

TEST(RenderGif, AnimationHasAFramePerTimeStep) {
  const MotionClip clip = clip_for(skeleton(SkeletonKind::kCmu), 12, true);
  const render::Animation anim = render::make_animation(clip, 5);
  ASSERT_EQ(anim.frames.size(), 5u + 12u);
  EXPECT_EQ(anim.frames.front().attributes,
            (std::vector<std::pair<std::string, std::string>>{{"part", "seed"}, {"ms", "-160"}}));
  EXPECT_EQ(anim.frames.back().attributes,
            (std::vector<std::pair<std::string, std::string>>{{"part", "forecast"}, {"ms", "480"}}));
  const GifFile g = decode_gif(render::animation_gif(anim));
  EXPECT_EQ(g.width, anim.base.width);
  EXPECT_EQ(g.height, anim.base.height);
  ASSERT_EQ(g.frames.size(), 17u);
  EXPECT_EQ(g.delays.front(), 4);  // 40 ms frames
  EXPECT_EQ(g.delays.back(), 100);
  EXPECT_TRUE(g.loops);
  // The palette quantizes anti-aliased edges only: most pixels come back exact.
  Scene s = anim.base;
  s.groups.push_back(anim.frames[7]);
  const Image want = render::rasterize(s);
  size_t exact = 0, far = 0;
  for (size_t i = 0; i < g.frames[7].size(); ++i) {
    const render::Rgb a = g.palette[g.frames[7][i]],
                      b = want.at(static_cast<int>(i % g.width), static_cast<int>(i / g.width));
    exact += a == b;
    far += std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b) > 60;
  }
  EXPECT_GT(exact, g.frames[7].size() * 97 / 100);
  EXPECT_LT(far, g.frames[7].size() / 500);
  // Consecutive frames differ (the figures move).
  EXPECT_NE(g.frames[5], g.frames[16]);
}

// ---- HTML ----

TEST(RenderHtml, SelfContainedWithEveryFrameHiddenButOne) {
  const render::Animation anim = render::make_animation(clip_for(skeleton(SkeletonKind::kH36m), 8, false), 3);
  const std::string html = render::animation_html(anim, "a <title>");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("<title>a &lt;title&gt;</title>"), std::string::npos);
  const size_t a = html.find("<svg"), b = html.find("</svg>");
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  const auto doc = parse_xml(html.substr(a, b + 6 - a));
  ASSERT_TRUE(doc);
  const auto frames = frames_of(*doc->root.children[0]);
  ASSERT_EQ(frames.size(), 3u + 8u);
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i]->attr("display"), i == 0 ? "" : "none") << i;
    EXPECT_EQ(frames[i]->all("line").size(), skeleton(SkeletonKind::kH36m).bones.size());
  }
  EXPECT_NE(html.find("<script>"), std::string::npos);
  for (const char* external : {"src=", "href=", "<link", "@import", "url("})
    EXPECT_EQ(html.find(external), std::string::npos) << external;
}

// ---- error plots ----

// A report as evaluate() fills it: actions "a" and "b" present, "c" absent, model error
// 0.01 * (frame + 1) * k for action k, zero-velocity twice that.
eval::Report synthetic_report() {
  eval::Report rep;
  rep.model_path = "m.safetensors";
  rep.windows = 2;
  rep.horizon = 25;
  rep.frame_ms = 40;
  rep.metrics = {"euler"};
  rep.metric_descriptions = {"Euler angle error (radians)"};
  rep.predictors = {"model", "zero_velocity"};
  for (int k = 1; k <= 3; ++k) {
    eval::ActionResult a;
    a.action = std::string(1, static_cast<char>('a' + k - 1));
    a.present = k < 3;
    if (a.present) {
      a.errors.assign(1, std::vector<eval::ErrorTable>(2));
      for (int p = 0; p < 2; ++p) {
        eval::ErrorTable& t = a.errors[0][static_cast<size_t>(p)];
        t.windows = 2;
        t.horizon = 25;
        for (int w = 0; w < 2; ++w)
          for (int f = 0; f < 25; ++f) t.values.push_back(0.01 * (f + 1) * k * (p + 1) + (w ? 0.005 : -0.005));
      }
    }
    rep.actions.push_back(std::move(a));
  }
  return rep;
}

std::vector<float> points_of(const Node* polyline) {
  std::vector<float> out;
  std::string pts = polyline->attr("points");
  for (char& c : pts)
    if (c == ',') c = ' ';
  std::istringstream in(pts);
  for (float v; in >> v;) out.push_back(v);
  return out;
}

TEST(RenderPlot, ErrorPlotHasAPanelPerActionAndTheAverage) {
  const auto doc = parse_xml(render::to_svg(render::error_plot(synthetic_report(), 0)));
  ASSERT_TRUE(doc);
  std::vector<const Node*> panels;
  for (const Node* g : doc->root.children[0]->all("g"))
    if (g->attr("class") == "panel") panels.push_back(g);
  ASSERT_EQ(panels.size(), 3u);
  EXPECT_EQ(panels[0]->attr("data-title"), "a");
  EXPECT_EQ(panels[1]->attr("data-title"), "b");
  EXPECT_EQ(panels[2]->attr("data-title"), "average (2)");
  // Per panel: the axes (first polyline), then model (solid) and zero-velocity (dashed), each
  // a point per forecast frame. Relative to its panel the average's curve is the mean of the
  // others' (the panels share their axes).
  std::vector<std::vector<std::vector<float>>> curves;  // panel -> series -> x, y relative to the panel
  for (const Node* p : panels) {
    const auto lines = p->all("polyline");
    ASSERT_EQ(lines.size(), 3u);
    EXPECT_EQ(lines[1]->attr("stroke-dasharray"), "");
    EXPECT_NE(lines[2]->attr("stroke-dasharray"), "");
    const std::vector<float> axes = points_of(lines[0]);  // top-left, bottom-left, bottom-right
    ASSERT_EQ(axes.size(), 6u);
    curves.emplace_back();
    for (int s = 1; s <= 2; ++s) {
      std::vector<float> xy = points_of(lines[s]);
      ASSERT_EQ(xy.size(), 50u);
      for (size_t i = 0; i < xy.size(); i += 2) {
        xy[i] -= axes[0];
        xy[i + 1] = axes[3] - xy[i + 1];  // height above the x axis
      }
      curves.back().push_back(xy);
    }
  }
  for (int s = 0; s < 2; ++s)
    for (size_t i = 0; i < 50; ++i)
      EXPECT_NEAR(curves[2][s][i], (curves[0][s][i] + curves[1][s][i]) / 2, 0.02) << s << " " << i;
  // Zero-velocity (twice the model's error) is drawn twice as high; the last frame (1000 ms)
  // sits on the right end of the x axis.
  EXPECT_NEAR(curves[0][1][49], 2 * curves[0][0][49], 0.05);
  const std::vector<float> axes0 = points_of(panels[0]->all("polyline")[0]);
  EXPECT_NEAR(curves[0][0][48], axes0[4] - axes0[0], 0.01);
}

TEST(RenderPlot, FigureFormatFollowsTheExtension) {
  EXPECT_EQ(render::figure_format("x/errors.PNG", false), render::FigureFormat::kPng);
  EXPECT_EQ(render::figure_format("errors.svg", false), render::FigureFormat::kSvg);
  EXPECT_EQ(render::figure_format("a.gif", true), render::FigureFormat::kGif);
  EXPECT_EQ(render::figure_format("a.htm", true), render::FigureFormat::kHtml);
  EXPECT_THROW(render::figure_format("a.gif", false), Error);
  EXPECT_THROW(render::figure_format("a.d/plot", false), Error);
  const std::string png = render::figure_file(render::error_plot(synthetic_report(), 0), render::FigureFormat::kPng);
  EXPECT_GT(decode_png(png).width, 600);
}

// ---- motionpred render ----

class RenderCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (testing::motionpred_path().empty()) GTEST_SKIP() << "motionpred not built";
    nlohmann::json c = testing::small_config(false);
    c["raw_dim"] = 117;
    c["input_dim"] = 60;
    c["dataset"] = "cmu";
    testing::write_bytes(dir.path("cmu.safetensors"), testing::serialize(testing::random_model(c)));
    c["dataset"] = "test";
    testing::write_bytes(dir.path("other.safetensors"), testing::serialize(testing::random_model(c)));
    const Skeleton& sk = skeleton(SkeletonKind::kCmu);
    testing::write_text(dir.path("seed.csv"), format_pose_csv(random_poses(sk, 120, 4).data(), 120, 117));
    testing::write_text(dir.path("future.csv"), format_pose_csv(random_poses(sk, 30, 5).data(), 30, 117));
    testing::write_text(dir.path("narrow.csv"), format_pose_csv(random_poses(sk, 30, 5).data(), 30 * 117 / 116, 116));
  }

  testing::CommandResult render(const std::string& args) {
    return testing::run_command(testing::motionpred_path() + " render -m " + dir.path("cmu.safetensors") + " -i " +
                                dir.path("seed.csv") + " " + args);
  }

  // A failure: exit 1, one line on stderr that contains `what`, and no output file.
  void expect_error(const testing::CommandResult& r, const std::string& what, const std::string& output) {
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.rfind("motionpred: ", 0), 0u) << r.err;
    EXPECT_FALSE(testing::file_exists(output)) << output;
  }

  testing::TempDir dir;
};

TEST_F(RenderCli, WritesEachFormat) {
  const auto svg = render("--truth " + dir.path("future.csv") + " -o " + dir.path("strip.svg"));
  ASSERT_EQ(svg.exit_code, 0) << svg.err;
  const auto doc = parse_xml(testing::read_text(dir.path("strip.svg")));
  ASSERT_TRUE(doc);
  EXPECT_EQ(frames_of(*doc->root.children[0]).size(), 14u);

  ASSERT_EQ(render("--horizon 10 --step 2 -o " + dir.path("strip.png")).exit_code, 0);
  const Image png = decode_png(testing::read_text(dir.path("strip.png")));
  EXPECT_GT(png.width, 400);

  ASSERT_EQ(
      render("--truth " + dir.path("future.csv") + " --horizon 6 --frames 2 -o " + dir.path("anim.gif")).exit_code, 0);
  const GifFile gif = decode_gif(testing::read_text(dir.path("anim.gif")));
  EXPECT_EQ(gif.frames.size(), 6u + 6u);  // seed frames -200..0 ms (2 shown at step 5 span 6 frames), 6 forecast

  ASSERT_EQ(render("--horizon 6 -o " + dir.path("anim.html")).exit_code, 0);
  EXPECT_EQ(testing::read_text(dir.path("anim.html")).rfind("<!DOCTYPE html>", 0), 0u);
}

TEST_F(RenderCli, StartEveryAndContinuation) {
  // 120 rows, every 2nd: 60 frames; seed 5..54, truth 55..59.
  const auto r = render("--every 2 --start 5 --continuation --horizon 5 --step 1 --frames 2 -o " + dir.path("s.svg"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto doc = parse_xml(testing::read_text(dir.path("s.svg")));
  ASSERT_TRUE(doc);
  EXPECT_EQ(labels(frames_of(*doc->root.children[0])),
            (std::vector<std::string>{"-40", "0", "40", "40", "80", "80", "120", "120", "160", "160", "200", "200"}));
  expect_error(render("--every 2 --start 5 --continuation --horizon 6 -o " + dir.path("t.svg")),
               "--continuation needs 6 frames after the seed", dir.path("t.svg"));
  expect_error(render("--every 2 --start 11 -o " + dir.path("t.svg")), "60 frames after --every 2", dir.path("t.svg"));
}

TEST_F(RenderCli, BadInputsGiveOneLineAndNoFile) {
  expect_error(render("-o " + dir.path("strip.jpg")), "unknown output type \".jpg\"", dir.path("strip.jpg"));
  expect_error(render("-o " + dir.path("strip")), "unknown output type", dir.path("strip"));
  expect_error(render("-o " + dir.path("no/such/strip.svg")),
               dir.path("no/such/strip.svg") + ": cannot create the output file: folder " + dir.path("no/such"),
               dir.path("no/such/strip.svg"));
  expect_error(render("--truth " + dir.path("narrow.csv") + " -o " + dir.path("a.svg")),
               dir.path("narrow.csv") + ":1:", dir.path("a.svg"));
  expect_error(render("--truth " + dir.path("future.csv") + " --horizon 31 -o " + dir.path("a.svg")),
               "future.csv: 30 frames, --horizon 31 needs 31", dir.path("a.svg"));
  expect_error(render("--truth " + dir.path("future.csv") + " --continuation -o " + dir.path("a.svg")),
               "--truth and --continuation", dir.path("a.svg"));

  const std::string other = testing::motionpred_path() + " render -m " + dir.path("other.safetensors") + " -i " +
                            dir.path("seed.csv") + " -o ";
  expect_error(testing::run_command(other + dir.path("b.svg")), "no known skeleton: give --skeleton",
               dir.path("b.svg"));
  const auto ok = testing::run_command(other + dir.path("b.svg") + " --skeleton cmu");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  expect_error(testing::run_command(other + dir.path("c.svg") + " --skeleton h36m"),
               "raw_dim is 117 but the h36m skeleton needs 99", dir.path("c.svg"));
}

// A CMU data folder with one short test file (76 frames after every second row) and the
// small CMU-shaped evaluation fixture.
class EvalPlotCli : public RenderCli {
 protected:
  void SetUp() override {
    RenderCli::SetUp();
    if (IsSkipped()) return;
    std::filesystem::create_directories(dir.path("data/test/walking"));
    const Skeleton& sk = skeleton(SkeletonKind::kCmu);
    testing::write_text(dir.path("data/test/walking/walking_1.txt"),
                        format_pose_csv(random_poses(sk, 151, 9).data(), 151, 117));
  }
  testing::CommandResult eval(const std::string& args) {
    return testing::run_command(testing::motionpred_path() + " eval -m " + std::string(CONVMOTION_FIXTURES_DIR) +
                                "/eval/cmu_small.safetensors -d " + dir.path("data") + " " + args);
  }
};

TEST_F(EvalPlotCli, TableAndJsonReportTheJointErrorAndThePlotIsWritten) {
  const auto table = eval("--plot " + dir.path("errors.png"));
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("Euler angle error"), std::string::npos);
  EXPECT_NE(table.out.find("mean per-joint position error (cmu skeleton units"), std::string::npos);
  const Image png = decode_png(testing::read_text(dir.path("errors.png")));
  EXPECT_GT(png.width, 300);

  const auto js = eval("--json --plot " + dir.path("errors.svg") + " --plot-metric mpjpe");
  ASSERT_EQ(js.exit_code, 0) << js.err;
  const nlohmann::json j = nlohmann::json::parse(js.out);
  EXPECT_EQ(j["metrics"], (nlohmann::json{"euler", "mpjpe"}));
  for (const char* key : {"model", "zero_velocity", "model_mpjpe", "zero_velocity_mpjpe"}) {
    ASSERT_TRUE(j["actions"]["walking"].contains(key)) << key;
    ASSERT_TRUE(j["average"].contains(key)) << key;
  }
  EXPECT_GT(j["actions"]["walking"]["model_mpjpe"]["1000"].get<double>(), 0.0);
  const auto doc = parse_xml(testing::read_text(dir.path("errors.svg")));
  ASSERT_TRUE(doc);
  int panels = 0;
  for (const Node* g : doc->root.children[0]->all("g")) panels += g->attr("class") == "panel";
  EXPECT_EQ(panels, 2);  // walking and the average
  EXPECT_NE(testing::read_text(dir.path("errors.svg")).find("mean per-joint position error"), std::string::npos);
}

TEST_F(EvalPlotCli, BadPlotNameFailsBeforeTheEvaluation) {
  const auto r = eval("--plot " + dir.path("errors.jpg"));
  expect_error(r, "unknown output type \".jpg\" (.png or .svg)", dir.path("errors.jpg"));
  EXPECT_EQ(r.out, "");
  const auto folder = eval("--plot " + dir.path("no/such/errors.png"));
  expect_error(folder, dir.path("no/such/errors.png") + ": cannot create the output file: folder", dir.path("no"));
  EXPECT_EQ(folder.out, "");  // no table: the evaluation never ran
  const auto m = eval("--plot " + dir.path("e.png") + " --plot-metric nope");
  EXPECT_EQ(m.exit_code, 2) << m.err;  // a command-line error
  EXPECT_FALSE(testing::file_exists(dir.path("e.png")));
}

}  // namespace
}  // namespace convmotion
