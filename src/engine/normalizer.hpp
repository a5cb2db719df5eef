// The one conversion between raw poses and what the network sees, from the file's norm.*
// tensors: x[j] = (raw[dims[j]] - mean[dims[j]]) / std[dims[j]], and back, where the raw dims
// the network does not see come back as the training mean. The engine runs it in float; the
// evaluation's ground truth in double (T), with the same operations.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace convmotion {

struct Normalizer {
  std::vector<float> mean, std;            // raw_dim
  std::vector<int> dims;                   // input_dim indices into the raw vector, increasing
  std::vector<float> used_mean, used_std;  // mean and std at dims, in order: read contiguously

  // Normalized dim j of a raw pose.
  float normalized(const float* raw, size_t j) const { return (raw[dims[j]] - used_mean[j]) / used_std[j]; }

  // raw: raw_dim floats; x: input_dim values.
  template <class T>
  void normalize(const float* raw, T* x) const {
    // Gathered first, then one contiguous pass the compiler can vectorize.
    for (size_t j = 0; j < dims.size(); ++j) x[j] = static_cast<T>(raw[dims[j]]);
    for (size_t j = 0; j < dims.size(); ++j) x[j] = (x[j] - static_cast<T>(used_mean[j])) / static_cast<T>(used_std[j]);
  }

  // x: input_dim values; raw: raw_dim values, written.
  template <class T>
  void denormalize(const T* x, T* raw) const {
    std::copy(mean.begin(), mean.end(), raw);
    for (size_t j = 0; j < dims.size(); ++j) {
      const int d = dims[j];
      raw[d] = x[j] * static_cast<T>(std[d]) + static_cast<T>(mean[d]);
    }
  }
};

}  // namespace convmotion
