// Reader for the safetensors container: little-endian u64 header size N, N bytes of JSON,
// then the data area. Everything in the header is validated before any tensor data is read,
// and nothing larger than the file itself is ever allocated.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace convmotion {

struct SafetensorsEntry {
  std::string dtype;
  std::vector<int64_t> shape;
  uint64_t begin = 0, end = 0;  // byte offsets into the data area
  int64_t elements() const;
};

class SafetensorsFile {
 public:
  // Limits on untrusted files (docs/SECURITY.md). A format-v1 model has 17 tensors and a
  // header of a few KiB; the reference implementation allows a 100 MiB header, but a JSON DOM
  // costs several times its text, so this reader stays well below that.
  static constexpr uint64_t kMaxFileBytes = uint64_t{2} << 30;  // 2 GiB: ~500 M float32 weights
  static constexpr uint64_t kMaxHeaderBytes = uint64_t{16} << 20;
  static constexpr size_t kMaxTensors = 1024;  // entries besides __metadata__
  static constexpr size_t kMaxRank = 8;        // dimensions of one tensor

  // Throws Error("<path>: ...") for an unreadable file or a malformed container. read()
  // allocates the file's size once (nothing for a file it rejects by size); parse() allocates
  // at most a small multiple of the header's size on top of `bytes`.
  static SafetensorsFile read(const std::string& path);
  static SafetensorsFile parse(const std::string& path, std::vector<char> bytes);

  const std::string& path() const { return path_; }
  const std::map<std::string, SafetensorsEntry>& entries() const { return entries_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

  // The entry `name`; throws naming the file and the tensor when it is missing.
  const SafetensorsEntry& entry(const std::string& name) const;
  // Copies of a tensor's elements (little-endian host assumed, checked at compile time).
  // Throw when the dtype differs.
  std::vector<float> f32(const std::string& name) const;
  std::vector<int64_t> i64(const std::string& name) const;

 private:
  std::string path_;
  std::vector<char> bytes_;  // the whole file
  uint64_t data_start_ = 0;
  std::map<std::string, SafetensorsEntry> entries_;
  std::map<std::string, std::string> metadata_;
};

// Byte size of one element of a safetensors dtype, 0 when the dtype is unknown.
int dtype_size(const std::string& dtype);
std::string shape_string(const std::vector<int64_t>& shape);

}  // namespace convmotion
