// Model::load on broken, hostile and unusual files: one test per rejected case, each
// checking that the one-line message names the file and what is wrong (tensor or config
// field, expected and actual). Files are built with tests/testing.hpp and then corrupted.
#include <gtest/gtest.h>
#include <malloc.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <new>

#include "convmotion/convmotion.hpp"
#include "counting_allocator.hpp"  // what a rejected load allocated: never much more than the file
#include "io/safetensors.hpp"
#include "testing.hpp"

namespace convmotion {
namespace {

using nlohmann::json;
using testing::Allocations;
using testing::count_allocations;
using testing::TempDir;
using testing::TensorFileSpec;

// The header and the data area of a safetensors file, for surgery on the header.
struct Parts {
  json header;
  std::vector<char> data;
};

Parts split(const std::vector<char>& file) {
  uint64_t n = 0;
  std::memcpy(&n, file.data(), 8);
  Parts p;
  p.header = json::parse(file.begin() + 8, file.begin() + 8 + static_cast<std::ptrdiff_t>(n));
  p.data.assign(file.begin() + 8 + static_cast<std::ptrdiff_t>(n), file.end());
  return p;
}

std::vector<char> join(const std::string& header_text, const std::vector<char>& data) {
  std::string text = header_text;
  while (text.size() % 8) text.push_back(' ');
  const uint64_t n = text.size();
  std::vector<char> out(8 + text.size() + data.size());
  std::memcpy(out.data(), &n, 8);
  std::copy(text.begin(), text.end(), out.begin() + 8);
  std::copy(data.begin(), data.end(), out.begin() + 8 + static_cast<std::ptrdiff_t>(text.size()));
  return out;
}
std::vector<char> join(const Parts& p) { return join(p.header.dump(), p.data); }

void set_float(testing::RawTensor* t, size_t i, float v) { std::memcpy(t->bytes.data() + i * 4, &v, 4); }
void set_i64(testing::RawTensor* t, size_t i, int64_t v) { std::memcpy(t->bytes.data() + i * 8, &v, 8); }
int64_t get_i64(const testing::RawTensor& t, size_t i) {
  int64_t v = 0;
  std::memcpy(&v, t.bytes.data() + i * 8, 8);
  return v;
}

const char* const kRequiredTensors[] = {
    "long.conv1.weight",  "long.conv2.weight",  "long.conv3.weight",  "long.fc.weight",   "long.fc.bias",
    "short.conv1.weight", "short.conv2.weight", "short.conv3.weight", "short.fc.weight",  "short.fc.bias",
    "decoder.fc1.weight", "decoder.fc1.bias",   "decoder.fc2.weight", "decoder.fc2.bias", "norm.mean",
    "norm.std",           "norm.dims_to_use"};

class Loader : public ::testing::Test {
 protected:
  TempDir dir_;
  int files_ = 0;

  std::string write(const std::vector<char>& bytes) {
    const std::string path = dir_.path("model" + std::to_string(++files_) + ".safetensors");
    testing::write_bytes(path, bytes);
    return path;
  }
  std::string write(const TensorFileSpec& spec) { return write(testing::serialize(spec)); }

  static TensorFileSpec valid(bool same = false) { return testing::random_model(testing::small_config(same), 7); }

  // The message of the Error that loading `path` throws, checked to be one line that starts
  // with the path; a load that succeeds or throws anything else fails the test.
  static std::string load_error(const std::string& path) {
    try {
      Model::load(path);
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(path + ": ", 0), 0u) << "message does not start with the file name: " << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << "message is not one line: " << what;
      return what;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "load threw a non-convmotion exception: " << e.what();
      return "";
    }
    ADD_FAILURE() << path << " loaded but should have been rejected";
    return "";
  }

  // Loading spec-with-config `config` fails with a message holding every piece.
  void expect_config_rejected(const json& config, std::initializer_list<std::string> pieces) {
    TensorFileSpec spec = valid();
    spec.config = config;
    expect_rejected(write(spec), pieces);
  }
  void expect_rejected(const std::string& path, std::initializer_list<std::string> pieces) {
    const std::string what = load_error(path);
    for (const std::string& piece : pieces)
      EXPECT_NE(what.find(piece), std::string::npos) << "'" << piece << "' not in: " << what;
  }
};

#define EXPECT_HAS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "'" << (needle) << "' not in: " << (haystack)

// ---- files that load ----

TEST_F(Loader, ValidFileFromTheTestWriterLoads) {
  for (bool same : {false, true}) {
    const TensorFileSpec spec = valid(same);
    const auto model = Model::load(write(spec));
    const Config& c = model->config();
    const json cfg = testing::small_config(same);
    EXPECT_EQ(c.raw_dim, cfg["raw_dim"].get<int>());
    EXPECT_EQ(c.input_dim, cfg["input_dim"].get<int>());
    EXPECT_EQ(c.channels, cfg["channels"].get<std::vector<int>>());
    EXPECT_EQ(c.padding, same ? Padding::kSame : Padding::kValid);
    EXPECT_FLOAT_EQ(c.leaky_slope, 0.2f);
    EXPECT_EQ(c.classes, (std::vector<std::string>{"a", "b"}));
    EXPECT_EQ(model->tensors().size(), spec.tensors.size());
    int64_t params = 0;
    for (const auto& [name, t] : spec.tensors)
      if (name.rfind("norm.", 0) != 0) params += static_cast<int64_t>(t.bytes.size() / 4);
    EXPECT_EQ(model->parameter_count(), params);
    Forecaster f(model);
    const std::vector<float> seed(static_cast<size_t>(c.seed_length) * c.raw_dim, 0.25f);
    for (float v : f.forecast(seed, 1, 3)) EXPECT_TRUE(std::isfinite(v));
  }
}

TEST_F(Loader, FixturesLoad) {
  for (const char* name : {"valid_d45", "same_d24", "same_odd", "valid_odd", "positions_h36m5"})
    EXPECT_NO_THROW(Model::load(std::string(CONVMOTION_FIXTURES_DIR) + "/" + name + ".safetensors")) << name;
}

// ---- what a frame holds (docs/FORMAT.md) ----

// small_config(same = true) has raw_dim 15: five joints of x, y, z.
json positions_config() {
  json c = testing::small_config(true);
  c["dataset"] = "h36m";
  c["representation"] = "positions";
  c["joints"] = {"RightLeg", "RightFoot", "Head", "LeftHand", "RightArm"};
  c["units"] = "mm";
  c["coordinates"] = "root";
  return c;
}

TEST_F(Loader, AFileWithoutRepresentationHoldsAngles) {
  const auto model = Model::load(write(valid()));
  EXPECT_EQ(model->config().representation, Representation::kAngles);
  EXPECT_TRUE(model->config().joints.empty());
  TensorFileSpec spec = valid();
  spec.config["representation"] = "angles";
  EXPECT_EQ(Model::load(write(spec))->config().representation, Representation::kAngles);
}

TEST_F(Loader, APositionsFileLoadsWithItsJointsInOrder) {
  TensorFileSpec spec = valid(true);
  spec.config = positions_config();
  const auto model = Model::load(write(spec));
  EXPECT_EQ(model->config().representation, Representation::kPositions);
  EXPECT_EQ(model->config().joints,
            (std::vector<std::string>{"RightLeg", "RightFoot", "Head", "LeftHand", "RightArm"}));
  const auto fixture = Model::load(std::string(CONVMOTION_FIXTURES_DIR) + "/positions_h36m5.safetensors");
  EXPECT_EQ(fixture->config().representation, Representation::kPositions);
  EXPECT_EQ(fixture->config().joints.size(), 5u);
}

TEST_F(Loader, AnAnglesConfigCarryingPositionsKeysIsRefused) {
  for (const char* key : {"joints", "units", "coordinates"}) {
    SCOPED_TRACE(key);
    json c = testing::small_config();
    c[key] = positions_config()[key];
    expect_config_rejected(c, {std::string("config.") + key, "is for a positions model", "\"angles\""});
    c["representation"] = "angles";
    expect_config_rejected(c, {std::string("config.") + key, "is for a positions model"});
  }
}

TEST_F(Loader, PositionsConfigsThatBreakTheFormatAreRefusedNamingKeyAndValue) {
  struct Case {
    const char* key;
    json value;  // nullptr: the key removed
    std::vector<std::string> pieces;
  };
  const std::vector<Case> cases = {
      {"representation", "quaternions", {"config.representation is \"quaternions\"", "\"positions\""}},
      {"representation", 3, {"config.representation must be a string, got 3"}},
      {"joints", nullptr, {"config is missing key 'joints'"}},
      {"units", nullptr, {"config is missing key 'units'"}},
      {"coordinates", nullptr, {"config is missing key 'coordinates'"}},
      {"units", "m", {"config.units is \"m\", expected \"mm\""}},
      {"coordinates", "world", {"config.coordinates is \"world\", expected \"root\""}},
      {"joints", json::array(), {"config.joints must be a non-empty array of joint names, got []"}},
      {"joints", "Head", {"config.joints must be a non-empty array"}},
      {"joints", {"RightLeg", "RightFoot", "Head", "LeftHand", 7}, {"config.joints[4] must be a joint name, got 7"}},
      {"joints",
       {"RightLeg", "RightFoot", "Head", "LeftHand", "Tail"},
       {"config.joints[4] \"Tail\" is not a joint of the h36m skeleton"}},
      {"joints",
       {"RightLeg", "RightFoot", "Head", "LeftHand", "RightFoot"},
       {"config.joints[4] \"RightFoot\" repeats config.joints[1]"}},
      {"joints", {"RightLeg", "RightFoot", "Head", "LeftHand"}, {"config.raw_dim = 15 is not 3 x the 4 joints"}},
      {"dataset", "test", {"config.dataset \"test\" has no skeleton"}},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(std::string(k.key) + " = " + k.value.dump());
    TensorFileSpec spec = valid(true);
    spec.config = positions_config();
    if (k.value.is_null())
      spec.config.erase(k.key);
    else
      spec.config[k.key] = k.value;
    const std::string what = load_error(write(spec));
    for (const std::string& piece : k.pieces) EXPECT_HAS(what, piece);
  }
}

// Readers ignore unknown config keys (docs/FORMAT.md), nested ones included.
TEST_F(Loader, UnknownConfigKeysAreIgnored) {
  TensorFileSpec spec = valid();
  spec.config["future_key"] = "x";
  spec.config["training"] = {{"lr", 5e-5}, {"steps", {1, 2, 3}}, {"nested", {{"deeper", {{"a", 1}}}}}};
  spec.metadata["exporter"] = "some other tool";
  EXPECT_NO_THROW(Model::load(write(spec)));
}

// Decision (docs/SECURITY.md): extra tensors are accepted, validated as safetensors entries
// (dtype, shape, offsets, no overlap) but never read; tensors() lists them and
// parameter_count() does not count them.
TEST_F(Loader, ExtraTensorsAreAcceptedListedAndNotCounted) {
  const TensorFileSpec base = valid();
  const int64_t base_params = Model::load(write(base))->parameter_count();
  TensorFileSpec spec = base;
  spec.tensors["discriminator.fc.weight"] = testing::f32_tensor({3, 2}, {1, 2, 3, 4, 5, 6});
  spec.tensors["decoder.extra"] = testing::f32_tensor({2}, {std::nanf(""), 1.f});  // never read: NaN is fine
  spec.tensors["step"] = testing::i64_tensor({}, {1234});
  const auto model = Model::load(write(spec));
  EXPECT_EQ(model->parameter_count(), base_params);
  EXPECT_EQ(model->tensors().size(), base.tensors.size() + 3);
  bool listed = false;
  for (const auto& t : model->tensors()) listed |= t.name == "discriminator.fc.weight" && t.bytes == 24;
  EXPECT_TRUE(listed);
}

// The one optional tensor the library reads (docs/FORMAT.md): the pose prior's covariance,
// raw_dim x raw_dim, given back by pose_covariance() as stored; absent, nothing.
TensorFileSpec with_covariance(TensorFileSpec spec, size_t n, const std::function<void(std::vector<float>&)>& edit) {
  std::vector<float> c(n * n, 0.f);
  for (size_t i = 0; i < n; ++i) {
    c[i * n + i] = 0.5f + 0.01f * static_cast<float>(i);
    if (i > 0) c[i * n + i - 1] = c[(i - 1) * n + i] = 0.1f;
  }
  edit(c);
  spec.tensors["prior.pose_covariance"] = testing::f32_tensor({static_cast<int64_t>(n), static_cast<int64_t>(n)}, c);
  return spec;
}

TEST_F(Loader, PoseCovarianceIsReadAndGivenBackAsStored) {
  EXPECT_TRUE(Model::load(write(valid()))->pose_covariance().empty());
  const TensorFileSpec spec = with_covariance(valid(), 48, [](std::vector<float>&) {});
  const auto model = Model::load(write(spec));
  ASSERT_EQ(model->pose_covariance().size(), 48u * 48u);
  EXPECT_FLOAT_EQ(model->pose_covariance()[5 * 48 + 5], 0.55f);
  EXPECT_FLOAT_EQ(model->pose_covariance()[5 * 48 + 4], 0.1f);
  EXPECT_EQ(model->parameter_count(), Model::load(write(valid()))->parameter_count());
}

TEST_F(Loader, PoseCovarianceOfTheWrongShapeIsRejected) {
  expect_rejected(write(with_covariance(valid(), 47, [](std::vector<float>&) {})),
                  {"prior.pose_covariance", "[48, 48]", "[47, 47]"});
}

TEST_F(Loader, PoseCovarianceThatIsNoCovarianceIsRejected) {
  expect_rejected(write(with_covariance(valid(), 48, [](std::vector<float>& c) { c[3 * 48 + 7] = std::nanf(""); })),
                  {"prior.pose_covariance", "element 151", "not finite"});
  expect_rejected(write(with_covariance(valid(), 48, [](std::vector<float>& c) { c[9 * 48 + 9] = -0.5f; })),
                  {"prior.pose_covariance", "variance [9, 9]", "negative"});
  expect_rejected(write(with_covariance(valid(), 48, [](std::vector<float>& c) { c[2 * 48 + 10] = 0.3f; })),
                  {"prior.pose_covariance", "not symmetric", "[10, 2]", "[2, 10] = 0.3"});
}

// A zero std on an unused dim is never divided by.
TEST_F(Loader, ZeroStdOnAnUnusedDimIsAccepted) {
  TensorFileSpec spec = valid();
  const auto& dims = spec.tensors["norm.dims_to_use"];
  std::vector<bool> used(48, false);
  for (size_t i = 0; i < dims.bytes.size() / 8; ++i) used[static_cast<size_t>(get_i64(dims, i))] = true;
  size_t unused = 0;
  while (used[unused]) ++unused;
  set_float(&spec.tensors["norm.std"], unused, 0.f);
  EXPECT_NO_THROW(Model::load(write(spec)));
}

// ---- the file and its container ----

TEST_F(Loader, MissingFile) { expect_rejected(dir_.path("nope.safetensors"), {"cannot open", "No such file"}); }

TEST_F(Loader, DirectoryInsteadOfFile) { expect_rejected(dir_.dir(), {"not a regular file"}); }

TEST_F(Loader, EmptyFile) { expect_rejected(write(std::vector<char>{}), {"file is empty"}); }

TEST_F(Loader, TruncatedInsideTheLengthField) {
  const std::vector<char> file = testing::serialize(valid());
  for (size_t cut = 1; cut < 8; ++cut)
    expect_rejected(write(std::vector<char>(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(cut))),
                    {"truncated", std::to_string(cut) + " bytes", "8-byte header length"});
}

TEST_F(Loader, TruncatedInsideTheHeader) {
  const std::vector<char> file = testing::serialize(valid());
  uint64_t n = 0;
  std::memcpy(&n, file.data(), 8);
  for (uint64_t cut : {uint64_t{8}, uint64_t{9}, 8 + n / 2, 8 + n - 1}) {
    const std::vector<char> part(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(cut));
    expect_rejected(write(part), {"header length " + std::to_string(n), "runs past the end of the file",
                                  "(" + std::to_string(cut - 8) + " bytes follow"});
  }
}

TEST_F(Loader, TruncatedInsideTheData) {
  const std::vector<char> file = testing::serialize(valid());
  uint64_t n = 0;
  std::memcpy(&n, file.data(), 8);
  const size_t data = file.size() - 8 - n;
  for (size_t keep : {size_t{0}, size_t{4}, data / 3, data - 1}) {
    const std::vector<char> part(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(8 + n + keep));
    expect_rejected(write(part), {"tensor '", "out of range", "(data area is " + std::to_string(keep) + " bytes)"});
  }
}

TEST_F(Loader, HeaderLengthPastTheEndOfTheFile) {
  std::vector<char> file = testing::serialize(valid());
  for (uint64_t claim : {uint64_t{file.size()}, uint64_t{1} << 40, std::numeric_limits<uint64_t>::max()}) {
    std::memcpy(file.data(), &claim, 8);
    expect_rejected(write(file), {"header length " + std::to_string(claim), "runs past the end of the file"});
  }
}

TEST_F(Loader, HeaderLongerThanTheLimit) {
  const uint64_t n = SafetensorsFile::kMaxHeaderBytes + 8;
  std::vector<char> file(8 + n, ' ');
  std::memcpy(file.data(), &n, 8);
  expect_rejected(write(file), {"header length " + std::to_string(n) + " exceeds the limit of 16777216 bytes"});
}

TEST_F(Loader, HeaderTooShortToBeAnObject) {
  expect_rejected(write(join("", {})), {"header is empty"});
  std::vector<char> one(9, ' ');
  const uint64_t n = 1;
  std::memcpy(one.data(), &n, 8);
  expect_rejected(write(one), {"header is empty"});
}

TEST_F(Loader, HeaderNotJson) {
  expect_rejected(write(join("this is not json", {})), {"header: not valid JSON"});
  expect_rejected(write(join("{\"a\": ", {})), {"header: not valid JSON"});
  // Invalid UTF-8 inside a string.
  expect_rejected(write(join("{\"\xff\xfe\": 1}", {})), {"header: not valid JSON"});
}

TEST_F(Loader, HeaderJsonButNotAnObject) {
  expect_rejected(write(join("[1, 2, 3]", {})), {"header must be a JSON object, got array"});
  expect_rejected(write(join("\"text\"", {})), {"header must be a JSON object, got string"});
  expect_rejected(write(join("42", {})), {"header must be a JSON object, got number"});
}

TEST_F(Loader, HeaderWithDuplicateKeys) {
  Parts p = split(testing::serialize(valid()));
  std::string text = p.header.dump();
  // A second entry for an existing tensor: which one wins would depend on the reader.
  text.insert(1, "\"norm.mean\":{\"dtype\":\"F32\",\"shape\":[0],\"data_offsets\":[0,0]},");
  expect_rejected(write(join(text, p.data)), {"header: duplicate key \"norm.mean\""});
}

TEST_F(Loader, HeaderNestedTooDeep) {
  expect_rejected(write(join("{\"a\":{\"b\":[[1]]}}", {})), {"header: nesting is deeper than 3 levels"});
  // Deep nesting is refused as it is read, not after building it.
  expect_rejected(write(join(std::string(100000, '[') + std::string(100000, ']'), {})),
                  {"header: nesting is deeper than 3 levels"});
}

TEST_F(Loader, TooManyTensors) {
  json h = json::object();
  for (size_t i = 0; i <= SafetensorsFile::kMaxTensors + 1; ++i)
    h["t" + std::to_string(i)] = {{"dtype", "F32"}, {"shape", {0}}, {"data_offsets", {0, 0}}};
  expect_rejected(write(join(h.dump(), {})), {"header: an object has more than 1025 keys"});
}

TEST_F(Loader, TensorRankAboveTheLimit) {
  Parts p = split(testing::serialize(valid()));
  p.header["norm.mean"]["shape"] = {1, 1, 1, 1, 1, 1, 1, 1, 48};
  expect_rejected(write(join(p)), {"header: an array has more than 8 items"});
}

TEST_F(Loader, MalformedTensorEntries) {
  const Parts base = split(testing::serialize(valid()));
  struct Case {
    const char* field;
    json value;
    const char* message;
  };
  const Case cases[] = {
      {"dtype", 5, "tensor 'norm.std': missing string 'dtype'"},
      {"dtype", "Q4", "tensor 'norm.std': unknown dtype 'Q4'"},
      {"shape", "48", "tensor 'norm.std': missing array 'shape'"},
      {"shape", {-48}, "tensor 'norm.std' shape entry must be a non-negative integer, got -48"},
      {"shape", {48.0}, "tensor 'norm.std' shape entry must be a non-negative integer, got 48.0"},
      {"shape", {"48"}, "tensor 'norm.std' shape entry must be a non-negative integer, got \"48\""},
      {"data_offsets", {0}, "tensor 'norm.std': 'data_offsets' must be an array [begin, end]"},
      {"data_offsets", {0, 1, 2}, "tensor 'norm.std': 'data_offsets' must be an array [begin, end]"},
      {"data_offsets", {-4, 188}, "tensor 'norm.std' data_offsets[0] must be a non-negative integer, got -4"},
  };
  for (const Case& c : cases) {
    Parts p = base;
    p.header["norm.std"][c.field] = c.value;
    expect_rejected(write(join(p)), {c.message});
  }
  Parts p = base;
  p.header["norm.std"] = "not an object";
  expect_rejected(write(join(p)), {"tensor 'norm.std': entry must be an object"});
  p = base;
  p.header["norm.std"].erase("dtype");
  expect_rejected(write(join(p)), {"tensor 'norm.std': missing string 'dtype'"});
}

TEST_F(Loader, ShapeWhoseByteSizeOverflows) {
  Parts p = split(testing::serialize(valid()));
  p.header["norm.std"]["shape"] = {uint64_t{1} << 32, uint64_t{1} << 32};
  expect_rejected(write(join(p)), {"tensor 'norm.std': shape [4294967296,4294967296] overflows 64 bits"});
}

TEST_F(Loader, OffsetsOutOfRange) {
  Parts p = split(testing::serialize(valid()));
  const uint64_t size = p.data.size();
  p.header["norm.std"]["data_offsets"] = {size - 100, size + 92};
  expect_rejected(write(join(p)),
                  {"tensor 'norm.std': data_offsets [" + std::to_string(size - 100) + ", " + std::to_string(size + 92) +
                   "] out of range (data area is " + std::to_string(size) + " bytes)"});
  p.header["norm.std"]["data_offsets"] = {std::numeric_limits<uint64_t>::max() - 191,
                                          std::numeric_limits<uint64_t>::max()};
  expect_rejected(write(join(p)), {"tensor 'norm.std'", "out of range"});
}

TEST_F(Loader, OffsetsEndBeforeTheyBegin) {
  Parts p = split(testing::serialize(valid()));
  p.header["norm.std"]["data_offsets"] = {192, 0};
  expect_rejected(write(join(p)), {"tensor 'norm.std': data_offsets [192, 0] end before they begin"});
}

TEST_F(Loader, OffsetsNotMatchingTheShape) {
  Parts p = split(testing::serialize(valid()));
  const uint64_t begin = p.header["norm.std"]["data_offsets"][0];
  p.header["norm.std"]["data_offsets"][1] = begin + 188;
  expect_rejected(write(join(p)), {"tensor 'norm.std': data_offsets span 188 bytes but F32 [48] needs 192"});
  p.header["norm.std"]["data_offsets"][1] = begin + 196;
  expect_rejected(write(join(p)), {"tensor 'norm.std': data_offsets span 196 bytes but F32 [48] needs 192"});
}

TEST_F(Loader, OverlappingTensors) {
  Parts p = split(testing::serialize(valid()));
  // norm.mean and norm.std have the same size: point norm.std half-way into norm.mean.
  const uint64_t mean = p.header["norm.mean"]["data_offsets"][0];
  p.header["norm.std"]["data_offsets"] = {mean + 96, mean + 288};
  expect_rejected(write(join(p)), {"tensors 'norm.mean' [" + std::to_string(mean) + ", " + std::to_string(mean + 192) +
                                       ") and 'norm.std' [" + std::to_string(mean + 96) + ", ",
                                   "overlap in the data area"});
  // Exactly the same bytes for two tensors is an overlap too.
  p.header["norm.std"]["data_offsets"] = p.header["norm.mean"]["data_offsets"];
  expect_rejected(write(join(p)), {"'norm.mean'", "'norm.std'", "overlap in the data area"});
}

TEST_F(Loader, NamesWithControlCharactersStayOnOneLine) {
  Parts p = split(testing::serialize(valid()));
  p.header["evil\nname\x01"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {0, 8}}};
  // Refused for the name itself (motionpred info prints names), quoted escaped.
  expect_rejected(write(join(p)), {"tensor 'evil\\x0aname\\x01': the name holds a control character"});
}

// ---- __metadata__ ----

TEST_F(Loader, MetadataNotAnObjectOfStrings) {
  Parts p = split(testing::serialize(valid()));
  p.header["__metadata__"]["format_version"] = 1;
  expect_rejected(write(join(p)), {"__metadata__.format_version must be a string, got 1"});
  p.header["__metadata__"] = "x";
  expect_rejected(write(join(p)), {"__metadata__ must be an object of strings"});
}

TEST_F(Loader, MissingFormat) {
  TensorFileSpec spec = valid();
  spec.metadata.erase("format");
  expect_rejected(write(spec), {"__metadata__ has no 'format' (expected \"convmotion\")"});
  spec.metadata["format"] = "pt";
  expect_rejected(write(spec), {"__metadata__.format is \"pt\", expected \"convmotion\""});
}

TEST_F(Loader, UnknownFormatVersion) {
  TensorFileSpec spec = valid();
  for (const char* v : {"2", "0", "1.0", ""}) {
    spec.metadata["format_version"] = v;
    expect_rejected(write(spec),
                    {std::string("unknown format_version \"") + v + "\" (this engine reads version \"1\")"});
  }
  spec.metadata.erase("format_version");
  expect_rejected(write(spec), {"__metadata__ has no 'format_version'"});
}

TEST_F(Loader, MissingConfig) {
  TensorFileSpec spec = valid();
  spec.config = nullptr;  // serialize() then writes no config entry
  expect_rejected(write(spec), {"__metadata__ has no 'config'"});
}

TEST_F(Loader, ConfigNotJson) {
  TensorFileSpec spec = valid();
  spec.config = nullptr;
  for (const char* text : {"{raw_dim: 48}", "", "{\"raw_dim\": 48", "{\"a\":1}}"}) {
    spec.metadata["config"] = text;
    expect_rejected(write(spec), {"__metadata__.config: not valid JSON"});
  }
}

TEST_F(Loader, ConfigJsonButNotAnObject) {
  TensorFileSpec spec = valid();
  spec.config = nullptr;
  spec.metadata["config"] = "[48, 45]";
  expect_rejected(write(spec), {"__metadata__.config must be a JSON object, got array"});
}

TEST_F(Loader, ConfigWithDuplicateKeys) {
  TensorFileSpec spec = valid();
  std::string text = spec.config.dump();
  text.insert(1, "\"hidden\":9,");
  spec.config = nullptr;
  spec.metadata["config"] = text;
  expect_rejected(write(spec), {"__metadata__.config: duplicate key \"hidden\""});
}

TEST_F(Loader, ConfigTooLarge) {
  TensorFileSpec spec = valid();
  spec.config["padding_text"] = std::string(300 << 10, 'x');
  expect_rejected(write(spec), {"__metadata__.config is", "over the limit of 262144"});
}

TEST_F(Loader, ConfigMissingEachRequiredKey) {
  const json full = testing::small_config();
  for (const auto& [key, value] : full.items()) {
    json c = full;
    c.erase(key);
    SCOPED_TRACE(key);
    expect_config_rejected(c, {"config is missing key '" + key + "'"});
  }
}

TEST_F(Loader, ConfigWrongTypes) {
  const json full = testing::small_config();
  for (const auto& [key, value] : full.items()) {
    // A value of the wrong JSON type for every key: strings where numbers or arrays go and
    // numbers where strings go.
    const json wrong = value.is_string() ? json(3) : json("3");
    json c = full;
    c[key] = wrong;
    SCOPED_TRACE(key);
    expect_config_rejected(c, {"config." + key});
  }
  json c = full;
  c["seed_length"] = 50.0;
  expect_config_rejected(c, {"config.seed_length must be an integer, got 50.0"});
  c = full;
  c["hidden"] = true;
  expect_config_rejected(c, {"config.hidden must be an integer, got true"});
  c = full;
  c["channels"] = {3, 4};
  expect_config_rejected(c, {"config.channels must be an array of 3 integers, got [3,4]"});
  c = full;
  c["kernel"] = {2, 7.5};
  expect_config_rejected(c, {"config.kernel entries must be integers in [1, 64], got [2,7.5]"});
  c = full;
  c["classes"] = {"a", 2};
  expect_config_rejected(c, {"config.classes must hold strings, got 2"});
  c = full;
  c["leaky_slope"] = "0.2";
  expect_config_rejected(c, {"config.leaky_slope must be a number in [0, 1], got \"0.2\""});
}

TEST_F(Loader, ConfigValuesOutOfRange) {
  const json full = testing::small_config();
  struct Case {
    const char* key;
    json value;
    std::string message;
  };
  const Case cases[] = {
      {"raw_dim", 0, "config.raw_dim = 0 is out of range [1, 65536]"},
      {"raw_dim", -48, "config.raw_dim = -48 is out of range [1, 65536]"},
      {"hidden", int64_t{1} << 40, "config.hidden = 1099511627776 is out of range [1, 65536]"},
      {"hidden", std::numeric_limits<uint64_t>::max(), "config.hidden = 18446744073709551615 is out of range"},
      {"window", 0, "config.window = 0 is out of range"},
      {"frame_ms", 0, "config.frame_ms = 0 is out of range"},
      {"channels", {3, 0, 5}, "config.channels entries must be integers in [1, 65536], got [3,0,5]"},
      {"channels",
       {3, std::numeric_limits<uint64_t>::max(), 5},
       "config.channels entries must be integers in [1, 65536]"},
      {"kernel", {2, 65}, "config.kernel entries must be integers in [1, 64], got [2,65]"},
      {"stride", {0, 2}, "config.stride entries must be integers in [1, 64], got [0,2]"},
      {"padding", "full", "config.padding is \"full\", expected \"valid\" or \"same\""},
      {"padding", "VALID", "config.padding is \"VALID\", expected \"valid\" or \"same\""},
      {"leaky_slope", -0.1, "config.leaky_slope must be a number in [0, 1], got -0.1"},
      {"leaky_slope", 1e300, "config.leaky_slope must be a number in [0, 1], got 1e+300"},
      {"classes", {"ok", "line\nbreak"}, "config.classes entry \"line\\x0abreak\" must be at most 256 bytes"},
      {"classes", json::array({std::string(300, 'c')}), "must be at most 256 bytes without control characters"},
      {"classes", {"walk", ""}, "config.classes[1] is an empty name"},
      {"classes", {"walk", "run", "walk"}, "config.classes[2] \"walk\" repeats classes[0]"},
      {"dataset", "cm\nu\x1b[31m", "config.dataset \"cm\\x0au\\x1b[31m\" must be at most 256 bytes without control"},
      {"dataset", std::string("cmu\0x", 5), "config.dataset \"cmu\\x00x\" must be at most 256 bytes"},
  };
  for (const Case& k : cases) {
    json c = full;
    c[k.key] = k.value;
    SCOPED_TRACE(k.message);
    expect_config_rejected(c, {k.message});
  }
  json c = full;
  c["classes"] = json::array();
  for (int i = 0; i < 1025; ++i) c["classes"].push_back("c" + std::to_string(i));
  expect_config_rejected(c, {"config.classes has 1025 entries, over the limit of 1024"});
}

TEST_F(Loader, WindowLongerThanTheSeed) {
  json c = testing::small_config();
  c["window"] = 51;
  expect_config_rejected(c, {"config.window = 51 exceeds config.seed_length = 50"});
}

TEST_F(Loader, LongFramesLongerThanTheSeed) {
  json c = testing::small_config();
  c["long_frames"] = 60;
  expect_config_rejected(c, {"config.long_frames = 60 exceeds config.seed_length = 50"});
}

TEST_F(Loader, InputDimAboveRawDim) {
  json c = testing::small_config();
  c["input_dim"] = 49;
  expect_config_rejected(c, {"config.input_dim = 49 exceeds config.raw_dim = 48"});
}

// ---- the config against the tensors ----

TEST_F(Loader, MissingTensor) {
  for (const char* name : kRequiredTensors) {
    TensorFileSpec spec = valid();
    spec.tensors.erase(name);
    SCOPED_TRACE(name);
    expect_rejected(write(spec), {std::string("missing tensor '") + name + "'"});
  }
}

TEST_F(Loader, WrongShape) {
  TensorFileSpec spec = valid();
  // Same element count, transposed: only the shape check can catch it.
  spec.tensors["decoder.fc1.weight"].shape = {16, 6};
  expect_rejected(write(spec), {"tensor 'decoder.fc1.weight': shape [6, 16] expected from the config, got [16, 6]"});
  spec = valid();
  spec.tensors["long.conv1.weight"] = testing::f32_tensor({3, 1, 7, 2}, std::vector<float>(42, 0.1f));
  expect_rejected(write(spec),
                  {"tensor 'long.conv1.weight': shape [3, 1, 2, 7] expected from the config, got [3, 1, 7, 2]"});
  spec = valid();
  spec.tensors["norm.mean"] = testing::f32_tensor({1, 48}, std::vector<float>(48, 0.f));
  expect_rejected(write(spec), {"tensor 'norm.mean': shape [48] expected from the config, got [1, 48]"});
}

TEST_F(Loader, WrongDtype) {
  TensorFileSpec spec = valid();
  testing::RawTensor& bias = spec.tensors["decoder.fc1.bias"];
  bias.dtype = "F64";
  bias.bytes.resize(bias.bytes.size() * 2);
  expect_rejected(write(spec), {"tensor 'decoder.fc1.bias': dtype F32 expected, got F64"});
  spec = valid();
  testing::RawTensor& dims = spec.tensors["norm.dims_to_use"];
  dims.dtype = "I32";
  dims.bytes.resize(dims.bytes.size() / 2);
  expect_rejected(write(spec), {"tensor 'norm.dims_to_use': dtype I64 expected, got I32"});
  spec = valid();
  spec.tensors["norm.std"].dtype = "I32";  // same byte size, wrong type
  expect_rejected(write(spec), {"tensor 'norm.std': dtype F32 expected, got I32"});
}

// Each config size the tensors also carry, set to a value they contradict: the first tensor
// whose shape disagrees is named with both shapes.
TEST_F(Loader, ConfigSizesThatDisagreeWithTheTensorsNameTheFirstTensorAndBothShapes) {
  struct Case {
    const char* what;
    const char* key;
    json value;
    const char* message;
  };
  const Case cases[] = {
      {"hidden", "hidden", 9, "tensor 'long.fc.weight': shape [11, 30] expected from the config, got [10, 30]"},
      {"decoder_hidden", "decoder_hidden", 7,
       "tensor 'decoder.fc1.weight': shape [7, 16] expected from the config, got [6, 16]"},
      {"channels",
       "channels",
       {3, 4, 6},
       "tensor 'long.conv3.weight': shape [6, 4, 2, 7] expected from the config, got [5, 4, 2, 7]"},
      // same conv geometry, so the decoder is the first to disagree
      {"input_dim", "input_dim", 44,
       "tensor 'decoder.fc2.weight': shape [44, 6] expected from the config, got [45, 6]"},
      {"raw_dim", "raw_dim", 47, "tensor 'norm.mean': shape [47] expected from the config, got [48]"},
      {"classes",
       "classes",
       {"a", "b", "c"},
       "tensor 'long.fc.weight': shape [11, 30] expected from the config, got [10, 30]"},
      {"kernel",
       "kernel",
       {2, 5},
       "tensor 'long.conv1.weight': shape [3, 1, 2, 5] expected from the config, got [3, 1, 2, 7]"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    json config = testing::small_config();
    config[c.key] = c.value;
    expect_config_rejected(config, {c.message});
  }
}

TEST_F(Loader, WindowTooShortForValidPadding) {
  json c = testing::small_config();
  c["window"] = 4;  // 4 -> 2 -> 1 rows: conv3 has nothing to cover
  expect_config_rejected(c, {"config: the short-term encoder's input of 4 frames is too short: conv3 gets 1 rows, "
                             "fewer than the kernel's 2 with valid padding"});
  c = testing::small_config();
  c["long_frames"] = 5;
  expect_config_rejected(c, {"the long-term encoder's input of 5 frames is too short"});
}

TEST_F(Loader, InputDimTooSmallForValidPadding) {
  json c = testing::small_config();
  c["input_dim"] = 20;  // 20 -> 7 -> 1 columns: conv3 has nothing to cover
  expect_config_rejected(c, {"config: input_dim = 20 is too small for the long-term encoder: conv3 gets 1 columns"});
}

// Sizes whose products overflow int (and int64 further down) must be refused before any
// code computes them; a tiny file may not make a Forecaster allocate gigabytes.
TEST_F(Loader, ConfigWhoseScratchMemoryIsAbsurd) {
  json c = testing::small_config();
  c["raw_dim"] = 65536;
  c["input_dim"] = 65536;
  c["seed_length"] = 65536;
  c["long_frames"] = 65536;
  c["window"] = 65536;
  c["kernel"] = {1, 1};
  c["stride"] = {1, 1};
  c["channels"] = {1, 1, 1};
  expect_config_rejected(c, {"config: the im2col patches of the long-term conv1 of one sequence would take "
                             "4294967296 floats, over the limit of 16777216 (64 MiB)"});
  c["channels"] = {65536, 65536, 65536};
  c["kernel"] = {64, 64};
  c["stride"] = {1, 1};
  c["padding"] = "same";
  expect_config_rejected(c, {"config: the im2col patches of the long-term conv1 of one sequence would take"});
  c["kernel"] = {1, 1};
  c["seed_length"] = c["long_frames"] = c["window"] = 4096;
  c["raw_dim"] = 8192;
  c["input_dim"] = 4096;  // every conv buffer exactly at the limit, the raw seed over it
  c["channels"] = {1, 1, 1};
  expect_config_rejected(c, {"config: the raw seed of one sequence would take 33554432 floats"});
  c["raw_dim"] = c["input_dim"] = 4000;
  expect_config_rejected(c, {"config: forecast scratch memory of one sequence would take", "over the limit"});
}

// A file of a few KB whose time strides (64 per layer, kernel 1) make the incremental engine's
// row rings 2 x 64^3 rows long: refused at load, not when a Forecaster would allocate them.
TEST_F(Loader, ConfigWhoseIncrementalRowCachesAreAbsurd) {
  const std::string path = write(testing::random_model(testing::strided_rings_config(65536), 7));
  expect_rejected(path, {"config: forecasting one sequence would need ",
                         " MiB of scratch (the incremental engine's conv row caches), over the limit of 64 MiB"});
  // The same rings, 4 floats a row: 16 MiB in all, under the limit.
  EXPECT_NO_THROW(Model::load(write(testing::random_model(testing::strided_rings_config(4), 7))));
}

// ---- the data ----

TEST_F(Loader, NonFiniteWeights) {
  struct Case {
    const char* tensor;
    size_t index;
    float value;
    const char* shown;
  };
  const Case cases[] = {
      {"decoder.fc2.weight", 3, std::numeric_limits<float>::quiet_NaN(), "nan"},
      {"decoder.fc2.weight", 0, std::numeric_limits<float>::infinity(), "inf"},
      {"long.conv1.weight", 41, -std::numeric_limits<float>::infinity(), "-inf"},
      {"short.fc.bias", 7, std::numeric_limits<float>::quiet_NaN(), "nan"},
      {"norm.mean", 5, std::numeric_limits<float>::quiet_NaN(), "nan"},
      {"norm.std", 2, std::numeric_limits<float>::quiet_NaN(), "nan"},
      {"norm.std", 47, std::numeric_limits<float>::infinity(), "inf"},
  };
  for (const Case& k : cases) {
    TensorFileSpec spec = valid();
    set_float(&spec.tensors[k.tensor], k.index, k.value);
    SCOPED_TRACE(k.tensor);
    expect_rejected(write(spec), {std::string("tensor '") + k.tensor + "': element " + std::to_string(k.index) +
                                  " is not finite (" + k.shown + ")"});
  }
}

TEST_F(Loader, DimsToUseOutOfRange) {
  TensorFileSpec spec = valid();
  set_i64(&spec.tensors["norm.dims_to_use"], 44, 48);
  expect_rejected(write(spec), {"tensor 'norm.dims_to_use': element 44 = 48 is outside [0, raw_dim = 48)"});
  spec = valid();
  set_i64(&spec.tensors["norm.dims_to_use"], 0, -1);
  expect_rejected(write(spec), {"tensor 'norm.dims_to_use': element 0 = -1 is outside [0, raw_dim = 48)"});
  spec = valid();
  set_i64(&spec.tensors["norm.dims_to_use"], 10, std::numeric_limits<int64_t>::min());
  expect_rejected(write(spec), {"tensor 'norm.dims_to_use': element 10 = -9223372036854775808 is outside"});
}

TEST_F(Loader, DimsToUseNotIncreasing) {
  TensorFileSpec spec = valid();
  testing::RawTensor& dims = spec.tensors["norm.dims_to_use"];
  const int64_t a = get_i64(dims, 3), b = get_i64(dims, 4);
  set_i64(&dims, 3, b);
  set_i64(&dims, 4, a);
  expect_rejected(write(spec), {"tensor 'norm.dims_to_use': must be strictly increasing, element 4 = " +
                                std::to_string(a) + " follows " + std::to_string(b)});
  spec = valid();
  set_i64(&spec.tensors["norm.dims_to_use"], 4, get_i64(spec.tensors["norm.dims_to_use"], 3));
  expect_rejected(write(spec), {"tensor 'norm.dims_to_use': must be strictly increasing, element 4"});
}

TEST_F(Loader, StdNotPositiveOnAUsedDim) {
  const TensorFileSpec base = valid();
  const int64_t dim = get_i64(base.tensors.at("norm.dims_to_use"), 5);
  for (float s : {0.f, -0.5f, -0.f, 1e-40f}) {
    TensorFileSpec spec = base;
    set_float(&spec.tensors["norm.std"], static_cast<size_t>(dim), s);
    SCOPED_TRACE(s);
    expect_rejected(write(spec), {"tensor 'norm.std': element " + std::to_string(dim) +
                                  " (a used dim) must be a positive normal float"});
  }
}

// ---- allocation bounds ----

// A small file claiming a huge header, a huge tensor or a huge model is refused having
// allocated little more than the file itself.
TEST_F(Loader, HugeClaimsAllocateNoMoreThanTheFile) {
  std::vector<std::pair<std::string, std::vector<char>>> files;
  {
    std::vector<char> f = testing::serialize(valid());
    const uint64_t claim = uint64_t{1} << 40;
    std::memcpy(f.data(), &claim, 8);
    files.emplace_back("header length 2^40", f);
  }
  {
    Parts p = split(testing::serialize(valid()));
    p.header["norm.std"]["shape"] = {uint64_t{1} << 20, uint64_t{1} << 20};
    p.header["norm.std"]["data_offsets"] = {0, uint64_t{4} << 40};
    files.emplace_back("tensor of 4 TiB", join(p));
  }
  {
    TensorFileSpec spec = valid();
    spec.config["seed_length"] = spec.config["long_frames"] = spec.config["window"] = 65536;
    spec.config["raw_dim"] = spec.config["input_dim"] = 65536;
    spec.config["kernel"] = {1, 1};
    spec.config["stride"] = {1, 1};
    files.emplace_back("config of 2^32-float activations", testing::serialize(spec));
  }
  for (const auto& [what, bytes] : files) {
    const std::string path = write(bytes);
    const Allocations a = count_allocations([&] { EXPECT_THROW(Model::load(path), Error) << what; });
    std::printf("[ alloc ] %s: file %zu bytes, %lld bytes allocated in all, largest block %lld\n", what.c_str(),
                bytes.size(), static_cast<long long>(a.total), static_cast<long long>(a.largest));
    // The file is read once; parsing the JSON costs a small multiple of the header on top.
    EXPECT_LE(a.largest, static_cast<int64_t>(bytes.size())) << what;
    EXPECT_LE(a.total, 4 * static_cast<int64_t>(bytes.size()) + (64 << 10)) << what;
  }
}

// A valid model: the file, a copy of each tensor while it is packed, the packed weights and
// whatever precomputed layouts the engine keeps (the folded short and long FCs); measured
// 8.6x for this fixture.
TEST_F(Loader, ValidLoadAllocatesAFewTimesTheFileSize) {
  const std::string path = std::string(CONVMOTION_FIXTURES_DIR) + "/same_d24.safetensors";
  const int64_t size = static_cast<int64_t>(testing::read_text(path).size());
  std::shared_ptr<const Model> model;
  const Allocations a = count_allocations([&] { model = Model::load(path); });
  std::printf("[ alloc ] load of %s (%lld bytes): %lld bytes allocated in all, largest block %lld\n", path.c_str(),
              static_cast<long long>(size), static_cast<long long>(a.total), static_cast<long long>(a.largest));
  EXPECT_LE(a.largest, size);
  EXPECT_LE(a.total, 10 * size);
}

// SafetensorsFile::parse is the entry point the fuzzer drives; it must agree with read().
TEST_F(Loader, ParseFromBytesMatchesRead) {
  const std::vector<char> bytes = testing::serialize(valid());
  const std::string path = write(bytes);
  const SafetensorsFile a = SafetensorsFile::read(path);
  const SafetensorsFile b = SafetensorsFile::parse("mem", bytes);
  ASSERT_EQ(a.entries().size(), b.entries().size());
  EXPECT_EQ(a.f32("norm.mean"), b.f32("norm.mean"));
  EXPECT_EQ(a.metadata(), b.metadata());
  try {
    SafetensorsFile::parse("mem", {});
    ADD_FAILURE() << "empty bytes parsed";
  } catch (const Error& e) {
    EXPECT_HAS(e.what(), "mem: file is empty");
  }
}

}  // namespace
}  // namespace convmotion
