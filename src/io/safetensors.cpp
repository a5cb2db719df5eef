#include "io/safetensors.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "convmotion/convmotion.hpp"
#include "io/json_checked.hpp"

namespace convmotion {
namespace {

static_assert(sizeof(float) == 4, "float must be IEEE binary32");

bool host_is_little_endian() {
  const uint32_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw Error(path + ": " + what); }

// a * b, false on overflow of int64.
bool checked_mul(int64_t a, int64_t b, int64_t* out) {
  if (a != 0 && b > std::numeric_limits<int64_t>::max() / a) return false;
  *out = a * b;
  return true;
}

uint64_t json_u64(const std::string& path, const std::string& where, const nlohmann::json& v) {
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<int64_t>() >= 0))
    fail(path, where + " must be a non-negative integer, got " + printable(v.dump()));
  return v.get<uint64_t>();
}

}  // namespace

int64_t SafetensorsEntry::elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;  // overflow excluded when the entry was parsed
  return n;
}

int dtype_size(const std::string& dtype) {
  static const std::map<std::string, int> sizes = {{"BOOL", 1}, {"U8", 1},  {"I8", 1},  {"F8_E4M3", 1}, {"F8_E5M2", 1},
                                                   {"I16", 2},  {"U16", 2}, {"F16", 2}, {"BF16", 2},    {"I32", 4},
                                                   {"U32", 4},  {"F32", 4}, {"I64", 8}, {"U64", 8},     {"F64", 8}};
  auto it = sizes.find(dtype);
  return it == sizes.end() ? 0 : it->second;
}

std::string shape_string(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

SafetensorsFile SafetensorsFile::read(const std::string& path) {
  // The size comes from fstat of the open descriptor, never from seeking: a directory, a
  // pipe or a device has no meaningful size and is refused before anything is allocated.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(path, std::string("cannot open: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) fail(path, std::string("cannot stat: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) fail(path, "not a regular file");
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > kMaxFileBytes)
    fail(path, "file is " + std::to_string(size) + " bytes, over the limit of " + std::to_string(kMaxFileBytes));
  std::vector<char> bytes(static_cast<size_t>(size));
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, std::string("read error: ") + std::strerror(errno));
    if (n == 0)
      fail(path, "file shrank while being read (" + std::to_string(done) + " of " + std::to_string(size) + " bytes)");
    done += static_cast<size_t>(n);
  }
  return parse(path, std::move(bytes));
}

SafetensorsFile SafetensorsFile::parse(const std::string& path, std::vector<char> bytes) {
  if (!host_is_little_endian()) fail(path, "big-endian hosts are not supported");
  SafetensorsFile f;
  f.path_ = path;
  const uint64_t file_size = bytes.size();
  if (file_size == 0) fail(path, "file is empty (expected a safetensors file)");
  if (file_size > kMaxFileBytes)
    fail(path, "file is " + std::to_string(file_size) + " bytes, over the limit of " + std::to_string(kMaxFileBytes));
  if (file_size < 8)
    fail(path, "file is truncated: " + std::to_string(file_size) + " bytes, shorter than the 8-byte header length");
  uint64_t header_size = 0;
  std::memcpy(&header_size, bytes.data(), 8);
  // A length that cannot be right, followed by something other than the start of a JSON
  // object, is not a damaged model but another kind of file given by mistake (a pose CSV,
  // a gzip file, a PyTorch checkpoint): say that rather than quote a nonsense length.
  const unsigned char after = file_size > 8 ? static_cast<unsigned char>(bytes[8]) : '{';
  const bool json_start = after == '{' || after == ' ' || after == '\t' || after == '\n' || after == '\r';
  if ((header_size > file_size - 8 || header_size > kMaxHeaderBytes) && !json_start) {
    const unsigned char b0 = static_cast<unsigned char>(bytes[0]), b1 = static_cast<unsigned char>(bytes[1]);
    std::string looks;
    if (b0 == 0x1f && b1 == 0x8b) {
      looks = "a gzip file";
    } else if (b0 == 'P' && b1 == 'K') {
      looks = "a zip archive, as a PyTorch checkpoint is: export it with tools/export.py";
    } else if (std::all_of(bytes.begin(), bytes.begin() + 8,
                           [](char c) { return (c >= 0x20 && c < 0x7f) || c == '\t' || c == '\n' || c == '\r'; })) {
      std::string start(bytes.begin(), bytes.begin() + 8);
      for (char& c : start)
        if (c < 0x20) c = ' ';
      looks = "text beginning '" + start + "'";
    }
    fail(path, "not a safetensors file (expected an 8-byte header length and a JSON header" +
                   (looks.empty() ? std::string(")") : "; this is " + looks + ")"));
  }
  if (header_size > file_size - 8)
    fail(path, "header length " + std::to_string(header_size) + " runs past the end of the file (" +
                   std::to_string(file_size - 8) + " bytes follow the length field)");
  if (header_size > kMaxHeaderBytes)
    fail(path, "header length " + std::to_string(header_size) + " exceeds the limit of " +
                   std::to_string(kMaxHeaderBytes) + " bytes");
  if (header_size < 2) fail(path, "header is empty (expected a JSON object)");
  f.data_start_ = 8 + header_size;
  const uint64_t data_size = file_size - f.data_start_;

  // Depth 3: the header object, a tensor entry or __metadata__, a shape or data_offsets array.
  const JsonShapeLimits limits{3, kMaxTensors + 1, kMaxRank};
  const char* text = bytes.data() + 8;
  const nlohmann::json header = parse_checked_json(text, text + header_size, limits, path + ": header");
  if (!header.is_object()) fail(path, "header must be a JSON object, got " + std::string(header.type_name()));

  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const nlohmann::json& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) fail(path, "__metadata__ must be an object of strings");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string())
          fail(path, "__metadata__." + printable(m.key()) + " must be a string, got " + printable(m.value().dump()));
        f.metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + printable(name) + "'";
    // Names are printed (motionpred info) and quoted in one-line errors.
    if (has_control_byte(name)) fail(path, where + ": the name holds a control character");
    if (!v.is_object()) fail(path, where + ": entry must be an object");
    if (!v.contains("dtype") || !v["dtype"].is_string()) fail(path, where + ": missing string 'dtype'");
    if (!v.contains("shape") || !v["shape"].is_array()) fail(path, where + ": missing array 'shape'");
    if (!v.contains("data_offsets") || !v["data_offsets"].is_array() || v["data_offsets"].size() != 2)
      fail(path, where + ": 'data_offsets' must be an array [begin, end]");
    SafetensorsEntry e;
    e.dtype = v["dtype"].get<std::string>();
    const int esize = dtype_size(e.dtype);
    if (esize == 0) fail(path, where + ": unknown dtype '" + printable(e.dtype) + "'");
    int64_t bytes_needed = esize;
    for (const auto& d : v["shape"]) {
      const uint64_t dim = json_u64(path, where + " shape entry", d);
      if (dim > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()) ||
          !checked_mul(bytes_needed, static_cast<int64_t>(dim), &bytes_needed))
        fail(path, where + ": shape " + v["shape"].dump() + " overflows 64 bits");
      e.shape.push_back(static_cast<int64_t>(dim));
    }
    e.begin = json_u64(path, where + " data_offsets[0]", v["data_offsets"][0]);
    e.end = json_u64(path, where + " data_offsets[1]", v["data_offsets"][1]);
    if (e.begin > e.end)
      fail(path, where + ": data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) +
                     "] end before they begin");
    if (e.end > data_size)
      fail(path, where + ": data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) +
                     "] out of range (data area is " + std::to_string(data_size) + " bytes)");
    if (e.end - e.begin != static_cast<uint64_t>(bytes_needed))
      fail(path, where + ": data_offsets span " + std::to_string(e.end - e.begin) + " bytes but " + e.dtype + " " +
                     shape_string(e.shape) + " needs " + std::to_string(bytes_needed));
    f.entries_[name] = std::move(e);
  }

  // Tensors may not share bytes.
  std::vector<std::pair<const std::string*, const SafetensorsEntry*>> by_offset;
  for (const auto& [name, e] : f.entries_)
    if (e.end > e.begin) by_offset.emplace_back(&name, &e);
  std::sort(by_offset.begin(), by_offset.end(),
            [](const auto& a, const auto& b) { return a.second->begin < b.second->begin; });
  for (size_t i = 1; i < by_offset.size(); ++i)
    if (by_offset[i].second->begin < by_offset[i - 1].second->end)
      fail(path, "tensors '" + printable(*by_offset[i - 1].first) + "' [" +
                     std::to_string(by_offset[i - 1].second->begin) + ", " +
                     std::to_string(by_offset[i - 1].second->end) + ") and '" + printable(*by_offset[i].first) + "' [" +
                     std::to_string(by_offset[i].second->begin) + ", " + std::to_string(by_offset[i].second->end) +
                     ") overlap in the data area");

  f.bytes_ = std::move(bytes);
  return f;
}

const SafetensorsEntry& SafetensorsFile::entry(const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end()) fail(path_, "missing tensor '" + printable(name) + "'");
  return it->second;
}

std::vector<float> SafetensorsFile::f32(const std::string& name) const {
  const SafetensorsEntry& e = entry(name);
  if (e.dtype != "F32") fail(path_, "tensor '" + printable(name) + "': dtype F32 expected, got " + printable(e.dtype));
  std::vector<float> out(static_cast<size_t>(e.elements()));
  if (!out.empty()) std::memcpy(out.data(), bytes_.data() + data_start_ + e.begin, out.size() * sizeof(float));
  return out;
}

std::vector<int64_t> SafetensorsFile::i64(const std::string& name) const {
  const SafetensorsEntry& e = entry(name);
  if (e.dtype != "I64") fail(path_, "tensor '" + printable(name) + "': dtype I64 expected, got " + printable(e.dtype));
  std::vector<int64_t> out(static_cast<size_t>(e.elements()));
  if (!out.empty()) std::memcpy(out.data(), bytes_.data() + data_start_ + e.begin, out.size() * sizeof(int64_t));
  return out;
}

}  // namespace convmotion
