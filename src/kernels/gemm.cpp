#include <cblas.h>

#include "kernels/kernels.hpp"

namespace convmotion::kernels {

void gemm(int m, int n, int k, const float* a, const float* b, float* c, bool accumulate) {
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, m, n, k, 1.0f, a, k, b, n,
              accumulate ? 1.0f : 0.0f, c, n);
}

}  // namespace convmotion::kernels
