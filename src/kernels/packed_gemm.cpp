#include "kernels/packed_gemm.hpp"

#include <algorithm>
#include <cmath>

namespace convmotion::kernels {

// Defined in packed_gemm_avx512.cpp, compiled for AVX-512.
void packed_gemm_avx512(int m, const float* a, int lda, const PackedMatrix& b, float* c, int ldc, bool accumulate,
                        const Epilogue& epilogue, int panel_begin, int panel_end);

PackedMatrix pack_b(const float* b, int k, int n) {
  PackedMatrix p;
  p.k = k;
  p.n = n;
  p.data.assign(static_cast<size_t>(p.panels()) * k * kPanel, 0.f);
  for (int kk = 0; kk < k; ++kk)
    for (int j = 0; j < n; ++j)
      p.data[(static_cast<size_t>(j / kPanel) * k + kk) * kPanel + j % kPanel] = b[static_cast<size_t>(kk) * n + j];
  return p;
}

std::vector<float> unpack_b(const PackedMatrix& p) {
  std::vector<float> b(static_cast<size_t>(p.k) * p.n);
  for (int kk = 0; kk < p.k; ++kk)
    for (int j = 0; j < p.n; ++j)
      b[static_cast<size_t>(kk) * p.n + j] = p.data[(static_cast<size_t>(j / kPanel) * p.k + kk) * kPanel + j % kPanel];
  return b;
}

void packed_gemm_generic(int m, const float* a, int lda, const PackedMatrix& b, float* c, int ldc, bool accumulate,
                         const Epilogue& epilogue, int panel_begin, int panel_end) {
  for (int p = panel_begin; p < panel_end; ++p) {
    const float* bp = b.data.data() + static_cast<size_t>(p) * b.k * kPanel;
    const int cols = std::min(kPanel, b.n - p * kPanel);
    for (int i = 0; i < m; ++i) {
      float* ci = c + static_cast<size_t>(i) * ldc + p * kPanel;
      const float* ai = a + static_cast<size_t>(i) * lda;
      for (int j = 0; j < cols; ++j) {
        float acc = accumulate ? ci[j] : 0.f;
        for (int kk = 0; kk < b.k; ++kk) acc = std::fma(ai[kk], bp[static_cast<size_t>(kk) * kPanel + j], acc);
        if (epilogue.bias) acc += epilogue.bias[p * kPanel + j];
        if (epilogue.leaky_relu && !(acc > 0.f)) acc *= epilogue.slope;
        ci[j] = acc;
      }
    }
  }
}

namespace {

using Kernel = void (*)(int, const float*, int, const PackedMatrix&, float*, int, bool, const Epilogue&, int, int);

Kernel pick_kernel() {
#if defined(__x86_64__) && defined(CONVMOTION_HAVE_AVX512_KERNEL)
  if (__builtin_cpu_supports("avx512f")) return packed_gemm_avx512;
#endif
  return packed_gemm_generic;
}

}  // namespace

void packed_gemm(int m, const float* a, int lda, const PackedMatrix& b, float* c, int ldc, bool accumulate,
                 const Epilogue& epilogue, int panel_begin, int panel_end) {
  static const Kernel kernel = pick_kernel();  // the CPU does not change under us
  if (panel_end < 0) panel_end = b.panels();
  if (m <= 0 || panel_begin >= panel_end) return;
  kernel(m, a, lda, b, c, ldc, accumulate, epilogue, panel_begin, panel_end);
}

}  // namespace convmotion::kernels
