#include <Eigen/Core>

#include "kernels/kernels.hpp"

namespace convmotion::kernels {

// Its own file, apart from the cblas GEMM of gemm.cpp: the load-time fold is on the path of
// every user, the cblas one only on the tests' reference path, so a program linking the
// static library pulls no BLAS for it.
void gemm_f64(int m, int n, int k, const double* a, const double* b, double* c) {
  // Eigen, single-threaded (no OpenMP here): the load-time fold must not touch OpenBLAS's
  // process-wide thread setting, which belongs to the application.
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<Matrix>(c, m, n).noalias() = Eigen::Map<const Matrix>(a, m, k) * Eigen::Map<const Matrix>(b, k, n);
}

}  // namespace convmotion::kernels
