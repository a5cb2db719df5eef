// Animated GIF through giflib: cairo-drawn RGB frames mapped to one fixed palette.
#include <gif_lib.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <unordered_map>

#include "convmotion/convmotion.hpp"
#include "render/raster.hpp"

namespace convmotion::render {
namespace {

uint32_t pack(Rgb c) { return (uint32_t{c.r} << 16) | (uint32_t{c.g} << 8) | c.b; }

[[noreturn]] void fail(int code) {
  const char* why = GifErrorString(code);  // null for a code it does not know
  throw Error("GIF: " + (why != nullptr ? std::string(why) : "giflib error " + std::to_string(code)));
}

// For an early exit (an exception): EGifCloseFile frees the handle; what it writes is thrown away.
struct GifClose {
  void operator()(GifFileType* gif) const {
    int ignored = 0;
    EGifCloseFile(gif, &ignored);
  }
};

}  // namespace

// A figure is a few flat colours on a background, and cairo's anti-aliasing makes, at an
// edge, a colour partly covering the background. So the palette is the background and each
// colour blended over it at `levels` evenly spaced strengths (the last one the colour
// itself), as many levels as 256 entries allow: 28 for an animation's nine colours, finer
// steps than the eye tells apart at an edge. It is the same for every frame (nothing
// flickers, unlike a palette fitted to each frame), and flat areas keep their exact colour.
// The rarer blend of one stroke over another (where limbs cross) takes the nearest entry.
std::vector<Rgb> blend_palette(Rgb background, const std::vector<Rgb>& colours) {
  std::vector<Rgb> bases;
  for (const Rgb& c : colours)
    if (c != background && std::find(bases.begin(), bases.end(), c) == bases.end() && bases.size() < 255)
      bases.push_back(c);
  std::vector<Rgb> palette{background};
  if (bases.empty()) return palette;
  const int levels = std::min(32, static_cast<int>(255 / bases.size()));
  for (const Rgb& b : bases)
    for (int l = 1; l <= levels; ++l) {
      const double t = static_cast<double>(l) / levels;
      auto mix = [&](uint8_t from, uint8_t to) { return static_cast<uint8_t>(std::lround(from + (to - from) * t)); };
      palette.push_back({mix(background.r, b.r), mix(background.g, b.g), mix(background.b, b.b)});
    }
  return palette;
}

std::string encode_gif(const std::vector<Image>& frames, const std::vector<int>& delays_cs,
                       const std::vector<Rgb>& palette) {
  if (frames.empty()) throw Error("GIF: no frames");
  if (delays_cs.size() != frames.size()) throw Error("GIF: one delay per frame needed");
  if (palette.empty() || palette.size() > 256) throw Error("GIF: the palette must have 1 to 256 colours");
  const int w = frames[0].width, h = frames[0].height;
  if (w <= 0 || h <= 0 || w > 65535 || h > 65535) throw Error("GIF: image size out of range");
  for (const Image& f : frames)
    if (f.width != w || f.height != h) throw Error("GIF: frames differ in size");

  // Into memory: the caller writes the file atomically (a failure leaves none).
  std::string out;
  int err = 0;
  std::unique_ptr<GifFileType, GifClose> gif(EGifOpen(
      &out,
      [](GifFileType* g, const GifByteType* bytes, int n) {
        static_cast<std::string*>(g->UserData)->append(reinterpret_cast<const char*>(bytes), static_cast<size_t>(n));
        return n;
      },
      &err));
  if (!gif) fail(err);
  GifColorType colours[256] = {};  // a GIF colour table has 2^k entries: the rest unused
  for (size_t i = 0; i < palette.size(); ++i) colours[i] = {palette[i].r, palette[i].g, palette[i].b};
  const std::unique_ptr<ColorMapObject, void (*)(ColorMapObject*)> map(GifMakeMapObject(256, colours),
                                                                       GifFreeMapObject);
  if (!map) throw Error("GIF: out of memory");
  EGifSetGifVersion(gif.get(), true);  // GIF89a: frame delays and the loop extension
  if (EGifPutScreenDesc(gif.get(), w, h, 8, 0, map.get()) == GIF_ERROR) fail(gif->Error);
  // The NETSCAPE2.0 application extension: loop count 0, forever.
  const GifByteType loop[3] = {1, 0, 0};
  if (EGifPutExtensionLeader(gif.get(), APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
      EGifPutExtensionBlock(gif.get(), 11, "NETSCAPE2.0") == GIF_ERROR ||
      EGifPutExtensionBlock(gif.get(), 3, loop) == GIF_ERROR || EGifPutExtensionTrailer(gif.get()) == GIF_ERROR)
    fail(gif->Error);

  std::unordered_map<uint32_t, GifPixelType> nearest;  // a figure has few distinct pixel values
  auto index_of = [&](Rgb px) {
    const auto [it, added] = nearest.try_emplace(pack(px), 0);
    if (added) {
      int best_d = 1 << 30;
      for (size_t i = 0; i < palette.size(); ++i) {
        const int dr = px.r - palette[i].r, dg = px.g - palette[i].g, db = px.b - palette[i].b;
        const int d = dr * dr + dg * dg + db * db;
        if (d < best_d) best_d = d, it->second = static_cast<GifPixelType>(i);
      }
    }
    return it->second;
  };
  std::vector<GifPixelType> indices(static_cast<size_t>(w) * h);
  for (size_t f = 0; f < frames.size(); ++f) {
    for (size_t i = 0; i < indices.size(); ++i)
      indices[i] = index_of(frames[f].at(static_cast<int>(i % w), static_cast<int>(i / w)));
    GraphicsControlBlock gcb{};
    gcb.DisposalMode = DISPOSE_DO_NOT;  // each frame covers the whole screen anyway
    gcb.DelayTime = std::clamp(delays_cs[f], 0, 65535);
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    GifByteType ext[4];
    const size_t ext_len = EGifGCBToExtension(&gcb, ext);
    if (EGifPutExtension(gif.get(), GRAPHICS_EXT_FUNC_CODE, static_cast<int>(ext_len), ext) == GIF_ERROR ||
        EGifPutImageDesc(gif.get(), 0, 0, w, h, false, nullptr) == GIF_ERROR)
      fail(gif->Error);
    for (int y = 0; y < h; ++y)
      if (EGifPutLine(gif.get(), indices.data() + static_cast<size_t>(y) * w, w) == GIF_ERROR) fail(gif->Error);
  }
  // Writes the trailer and frees the handle, whether it fails or not.
  if (EGifCloseFile(gif.release(), &err) == GIF_ERROR) fail(err);
  return out;
}

}  // namespace convmotion::render
