#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "convmotion/convmotion.hpp"
#include "render/raster.hpp"

namespace convmotion::render {
namespace {

uint32_t pack(const uint8_t* p) { return (uint32_t{p[0]} << 16) | (uint32_t{p[1]} << 8) | p[2]; }

void put16(std::string& out, int v) {
  out.push_back(static_cast<char>(v & 0xff));
  out.push_back(static_cast<char>((v >> 8) & 0xff));
}

// Figures are a few flat colours on a background plus their anti-aliased edges, so the
// palette is: the frames' own colours when there are at most 256; otherwise the background,
// the most used colours (the strokes' and labels' own colours), and for each of those
// evenly spaced blends towards the background (the edges).
std::vector<Rgb> build_palette(const std::vector<Image>& frames) {
  std::unordered_map<uint32_t, size_t> count;
  for (const Image& im : frames)
    for (size_t i = 0; i < im.rgb.size(); i += 3) ++count[pack(&im.rgb[i])];
  std::vector<std::pair<size_t, uint32_t>> by_use;
  by_use.reserve(count.size());
  for (const auto& [c, n] : count) by_use.emplace_back(n, c);
  std::sort(by_use.begin(), by_use.end(),
            [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
  auto rgb = [](uint32_t c) {
    return Rgb{static_cast<uint8_t>(c >> 16), static_cast<uint8_t>(c >> 8), static_cast<uint8_t>(c)};
  };
  std::vector<Rgb> palette;
  if (by_use.size() <= 256) {
    for (const auto& [n, c] : by_use) palette.push_back(rgb(c));
    return palette;
  }
  const Rgb bg = rgb(by_use[0].second);
  palette.push_back(bg);
  // A base colour must cover at least 1/20000 of the pixels: edges never do, strokes do.
  const size_t pixels = frames.size() * static_cast<size_t>(frames[0].width) * frames[0].height;
  std::vector<Rgb> bases;
  for (size_t i = 1; i < by_use.size() && bases.size() < 15; ++i)
    if (by_use[i].first * 20000 >= pixels) bases.push_back(rgb(by_use[i].second));
  if (bases.empty()) bases.push_back(rgb(by_use[1].second));
  const int levels = std::min(31, static_cast<int>((255 - bases.size()) / bases.size()));
  for (const Rgb& b : bases) {
    palette.push_back(b);
    for (int l = 1; l <= levels; ++l) {
      const float t = static_cast<float>(l) / (levels + 1);
      auto mix = [&](uint8_t from, uint8_t to) { return static_cast<uint8_t>(std::lround(from + (to - from) * t)); };
      palette.push_back({mix(bg.r, b.r), mix(bg.g, b.g), mix(bg.b, b.b)});
    }
  }
  return palette;
}

class LzwWriter {
 public:
  explicit LzwWriter(std::string& out) : out_(out) {}

  void code(int code, int bits) {
    acc_ |= static_cast<uint32_t>(code) << nbits_;
    nbits_ += bits;
    while (nbits_ >= 8) {
      byte(static_cast<uint8_t>(acc_ & 0xff));
      acc_ >>= 8;
      nbits_ -= 8;
    }
  }
  void finish() {
    if (nbits_ > 0) byte(static_cast<uint8_t>(acc_ & 0xff));
    acc_ = 0;
    nbits_ = 0;
    flush_block();
    out_.push_back('\0');  // block terminator
  }

 private:
  void byte(uint8_t b) {
    block_[block_len_++] = static_cast<char>(b);
    if (block_len_ == 255) flush_block();
  }
  void flush_block() {
    if (block_len_ == 0) return;
    out_.push_back(static_cast<char>(block_len_));
    out_.append(block_, static_cast<size_t>(block_len_));
    block_len_ = 0;
  }

  std::string& out_;
  uint32_t acc_ = 0;
  int nbits_ = 0;
  char block_[255];
  int block_len_ = 0;
};

// GIF's variable-width LZW with 8-bit pixels: codes start at 9 bits and grow to 12; when the
// table is full a clear code restarts it. `next` is the code table as a trie:
// next[code * 256 + pixel] = the code of (code's string + pixel), 0 when absent.
void lzw_encode(const std::vector<uint8_t>& pixels, std::vector<uint16_t>& next, std::string& out) {
  constexpr int kMinCodeSize = 8, kClear = 256, kEnd = 257;
  out.push_back(static_cast<char>(kMinCodeSize));
  LzwWriter w(out);
  int bits = kMinCodeSize + 1, max_code = kEnd;
  std::fill(next.begin(), next.end(), 0);
  w.code(kClear, bits);
  int cur = pixels[0];
  for (size_t i = 1; i < pixels.size(); ++i) {
    const int p = pixels[i];
    const uint16_t n = next[static_cast<size_t>(cur) * 256 + p];
    if (n != 0) {
      cur = n;
      continue;
    }
    w.code(cur, bits);
    next[static_cast<size_t>(cur) * 256 + p] = static_cast<uint16_t>(++max_code);
    if (max_code >= (1 << bits)) ++bits;
    if (max_code == 4095) {
      w.code(kClear, bits);
      std::fill(next.begin(), next.end(), 0);
      bits = kMinCodeSize + 1;
      max_code = kEnd;
    }
    cur = p;
  }
  w.code(cur, bits);
  w.code(kEnd, bits);
  w.finish();
}

}  // namespace

std::string encode_gif(const std::vector<Image>& frames, const std::vector<int>& delays_cs) {
  if (frames.empty()) throw Error("GIF: no frames");
  if (delays_cs.size() != frames.size()) throw Error("GIF: one delay per frame needed");
  const int w = frames[0].width, h = frames[0].height;
  if (w <= 0 || h <= 0 || w > 65535 || h > 65535) throw Error("GIF: image size out of range");
  for (const Image& f : frames)
    if (f.width != w || f.height != h) throw Error("GIF: frames differ in size");

  const std::vector<Rgb> palette = build_palette(frames);
  std::string out = "GIF89a";
  put16(out, w);
  put16(out, h);
  out.push_back(static_cast<char>(0xF7));  // global table of 2^(7+1) entries, 8-bit colour resolution
  out.push_back('\0');                     // background: entry 0
  out.push_back('\0');                     // square pixels
  for (int i = 0; i < 256; ++i) {
    const Rgb c = i < static_cast<int>(palette.size()) ? palette[static_cast<size_t>(i)] : Rgb{};
    out.push_back(static_cast<char>(c.r));
    out.push_back(static_cast<char>(c.g));
    out.push_back(static_cast<char>(c.b));
  }
  out += std::string("\x21\xFF\x0BNETSCAPE2.0\x03\x01\x00\x00\x00", 19);  // loop forever

  std::unordered_map<uint32_t, uint8_t> nearest;
  auto index_of = [&](const uint8_t* px) {
    const uint32_t key = pack(px);
    const auto it = nearest.find(key);
    if (it != nearest.end()) return it->second;
    int best = 0, best_d = 1 << 30;
    for (size_t i = 0; i < palette.size(); ++i) {
      const int dr = px[0] - palette[i].r, dg = px[1] - palette[i].g, db = px[2] - palette[i].b;
      const int d = dr * dr + dg * dg + db * db;
      if (d < best_d) best_d = d, best = static_cast<int>(i);
    }
    return nearest[key] = static_cast<uint8_t>(best);
  };

  std::vector<uint8_t> indices(static_cast<size_t>(w) * h);
  std::vector<uint16_t> trie(4096 * 256);
  for (size_t f = 0; f < frames.size(); ++f) {
    const Image& im = frames[f];
    for (size_t i = 0; i < indices.size(); ++i) indices[i] = index_of(&im.rgb[i * 3]);
    out += std::string("\x21\xF9\x04\x04", 4);  // graphic control: keep this frame under the next
    put16(out, std::clamp(delays_cs[f], 0, 65535));
    out += std::string("\x00\x00", 2);
    out.push_back(',');  // image descriptor: the whole screen, no local table
    put16(out, 0);
    put16(out, 0);
    put16(out, w);
    put16(out, h);
    out.push_back('\0');
    lzw_encode(indices, trie, out);
  }
  out.push_back(';');
  return out;
}

}  // namespace convmotion::render
