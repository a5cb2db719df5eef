#include <cblas.h>

#include <mutex>

#include "oracle/oracle.hpp"

namespace convmotion::oracle {

void gemm(int m, int n, int k, const float* a, const float* b, float* c, bool accumulate) {
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, m, n, k, 1.0f, a, k, b, n, accumulate ? 1.0f : 0.0f, c, n);
}

void use_single_threaded_blas() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}

}  // namespace convmotion::oracle
