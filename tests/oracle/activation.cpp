#include "oracle/oracle.hpp"

namespace convmotion::oracle {

void bias_leaky_relu(float* y, int m, int n, const float* bias, float slope) {
  for (int i = 0; i < m; ++i) {
    float* row = y + static_cast<size_t>(i) * n;
    for (int j = 0; j < n; ++j) {
      const float v = bias ? row[j] + bias[j] : row[j];
      row[j] = v > 0.f ? v : v * slope;
    }
  }
}

void add_bias(float* y, int m, int n, const float* bias) {
  for (int i = 0; i < m; ++i) {
    float* row = y + static_cast<size_t>(i) * n;
    for (int j = 0; j < n; ++j) row[j] += bias[j];
  }
}

}  // namespace convmotion::oracle
