#include <zlib.h>

#include "convmotion/convmotion.hpp"
#include "render/raster.hpp"

namespace convmotion::render {
namespace {

void put32(std::string& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<char>((v >> s) & 0xff));
}

void chunk(std::string& out, const char type[5], const std::string& data) {
  put32(out, static_cast<uint32_t>(data.size()));
  const size_t start = out.size();
  out.append(type, 4);
  out += data;
  const uLong crc =
      crc32(0L, reinterpret_cast<const Bytef*>(out.data() + start), static_cast<uInt>(out.size() - start));
  put32(out, static_cast<uint32_t>(crc));
}

}  // namespace

std::string encode_png(const Image& im) {
  if (im.width <= 0 || im.height <= 0) throw Error("PNG: empty image");
  // Filter "Up" on every row: figures are mostly flat colour, which it turns into zeros.
  const size_t stride = static_cast<size_t>(im.width) * 3;
  std::string raw;
  raw.reserve((stride + 1) * im.height);
  for (int y = 0; y < im.height; ++y) {
    raw.push_back(2);
    const uint8_t* row = im.rgb.data() + y * stride;
    const uint8_t* above = y == 0 ? nullptr : row - stride;
    for (size_t i = 0; i < stride; ++i)
      raw.push_back(static_cast<char>(above == nullptr ? row[i] : static_cast<uint8_t>(row[i] - above[i])));
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(packed_size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(&packed[0]), &packed_size, reinterpret_cast<const Bytef*>(raw.data()),
                static_cast<uLong>(raw.size()), 9) != Z_OK)
    throw Error("PNG: zlib compression failed");
  packed.resize(packed_size);

  std::string out = "\x89PNG\r\n\x1a\n";
  std::string ihdr;
  put32(ihdr, static_cast<uint32_t>(im.width));
  put32(ihdr, static_cast<uint32_t>(im.height));
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB, deflate, adaptive filters, no interlace
  chunk(out, "IHDR", ihdr);
  chunk(out, "IDAT", packed);
  chunk(out, "IEND", "");
  return out;
}

}  // namespace convmotion::render
