#include <cblas.h>

#include <Eigen/Core>
#include <mutex>

#include "kernels/kernels.hpp"

namespace convmotion::kernels {

void gemm(int m, int n, int k, const float* a, const float* b, float* c, bool accumulate) {
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, m, n, k, 1.0f, a, k, b, n, accumulate ? 1.0f : 0.0f, c, n);
}

void gemm_f64(int m, int n, int k, const double* a, const double* b, double* c) {
  // Eigen, single-threaded (no OpenMP here): the load-time fold must not touch OpenBLAS's
  // process-wide thread setting, which belongs to the application.
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<Matrix>(c, m, n).noalias() = Eigen::Map<const Matrix>(a, m, k) * Eigen::Map<const Matrix>(b, k, n);
}

void use_single_threaded_blas() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}

}  // namespace convmotion::kernels
