#include "kernels/packed_gemm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <new>
#include <stdexcept>
#include <string>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace convmotion::kernels {

// Defined in packed_gemm_avx512.cpp and packed_gemm_avx2.cpp, each compiled for its
// instruction set (CMakeLists.txt); called only where the CPU has it.
void packed_gemm_rows_avx512(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                             bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end);
void packed_gemm_rows_avx2(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                           bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end);

PackedMatrix pack_b(const float* b, int k, int n) {
  PackedMatrix p;
  p.k = k;
  p.n = n;
  p.storage.reset(new float[p.size()]());
  p.values = p.storage.get();
  for (int kk = 0; kk < k; ++kk)
    for (int j = 0; j < n; ++j)
      p.values[(static_cast<size_t>(j / kPanel) * k + kk) * kPanel + j % kPanel] = b[static_cast<size_t>(kk) * n + j];
  return p;
}

void gather_packed(const std::vector<PackedMatrix*>& matrices) {
  constexpr size_t kHugePage = size_t{2} << 20;
  constexpr size_t kLineFloats = 64 / sizeof(float);  // each matrix starts on a cache line
  const auto line_up = [](size_t n) { return (n + kLineFloats - 1) / kLineFloats * kLineFloats; };
  size_t floats = 0;
  for (const PackedMatrix* m : matrices) floats += line_up(m->size());
  if (floats == 0) return;
  // Weights smaller than one huge page fit any L2 as they are: no rounding up for them.
  const bool huge = floats * sizeof(float) >= kHugePage;
  const size_t align = huge ? kHugePage : 64;
  const size_t bytes = (floats * sizeof(float) + align - 1) / align * align;
  float* block = static_cast<float*>(std::aligned_alloc(align, bytes));
  if (!block) throw std::bad_alloc();
  std::shared_ptr<float[]> owner(block, [](float* q) { std::free(q); });
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  if (huge) madvise(block, bytes, MADV_HUGEPAGE);  // a hint: refused (THP off), small pages stay
#endif
  size_t offset = 0;
  for (PackedMatrix* m : matrices) {
    float* dest = block + offset;
    std::copy(m->values, m->values + m->size(), dest);
    m->values = dest;
    m->storage = std::shared_ptr<float[]>(owner, dest);  // shares the block's ownership
    offset += line_up(m->size());
  }
}

std::vector<float> unpack_b(const PackedMatrix& p) {
  std::vector<float> b(static_cast<size_t>(p.k) * p.n);
  for (int kk = 0; kk < p.k; ++kk)
    for (int j = 0; j < p.n; ++j)
      b[static_cast<size_t>(kk) * p.n + j] =
          p.values[(static_cast<size_t>(j / kPanel) * p.k + kk) * kPanel + j % kPanel];
  return b;
}

void packed_gemm_rows_generic(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                              bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end) {
  const int seg_len = b.k / segments;
  for (int p = panel_begin; p < panel_end; ++p) {
    const float* bp = b.values + static_cast<size_t>(p) * b.k * kPanel;
    const int cols = std::min(kPanel, b.n - p * kPanel);
    for (int i = 0; i < m; ++i) {
      float* ci = c[i] + p * kPanel;
      for (int j = 0; j < cols; ++j) {
        float acc = accumulate ? ci[j] : 0.f;
        for (int s = 0; s < segments; ++s) {
          const float* piece = a[static_cast<size_t>(i) * segments + s];
          const float* bs = bp + static_cast<size_t>(s) * seg_len * kPanel;
          for (int kk = 0; kk < seg_len; ++kk) acc = std::fma(piece[kk], bs[static_cast<size_t>(kk) * kPanel + j], acc);
        }
        if (epilogue.bias) acc += epilogue.bias[p * kPanel + j];
        if (epilogue.leaky_relu && !(acc > 0.f)) acc *= epilogue.slope;
        ci[j] = acc;
      }
    }
  }
}

namespace {

using Kernel = void (*)(int, const float* const*, int, const PackedMatrix&, float* const*, bool, const Epilogue&, int,
                        int);

Kernel body(GemmKernel kernel) {
  switch (kernel) {
#if defined(CONVMOTION_HAVE_AVX512_KERNEL)
    case GemmKernel::avx512:
      return packed_gemm_rows_avx512;
#endif
#if defined(CONVMOTION_HAVE_AVX2_KERNEL)
    case GemmKernel::avx2:
      return packed_gemm_rows_avx2;
#endif
    case GemmKernel::portable:
      return packed_gemm_rows_generic;
    default:
      return nullptr;  // not compiled in
  }
}

bool cpu_has(GemmKernel kernel) {
#if defined(__x86_64__)
  if (kernel == GemmKernel::avx512) return __builtin_cpu_supports("avx512f");
  if (kernel == GemmKernel::avx2) return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
  return kernel == GemmKernel::portable;
}

GemmKernel pick_kernel() {
  for (GemmKernel k : {GemmKernel::avx512, GemmKernel::avx2})
    if (gemm_kernel_runs_here(k)) return k;
  return GemmKernel::portable;
}

void check_call(int segments, const PackedMatrix& b) {
  if (segments < 1 || b.k % segments != 0)
    throw std::invalid_argument("packed_gemm_rows: K " + std::to_string(b.k) + " is not " + std::to_string(segments) +
                                " equal pieces");
}

}  // namespace

bool gemm_kernel_runs_here(GemmKernel kernel) { return body(kernel) != nullptr && cpu_has(kernel); }

GemmKernel active_gemm_kernel() {
  static const GemmKernel kernel = pick_kernel();  // the CPU does not change under us
  return kernel;
}

const char* gemm_kernel_name(GemmKernel kernel) {
  switch (kernel) {
    case GemmKernel::avx512:
      return "avx512";
    case GemmKernel::avx2:
      return "avx2";
    default:
      return "portable";
  }
}

void packed_gemm_rows(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                      bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end) {
  static const Kernel kernel = body(active_gemm_kernel());
  check_call(segments, b);
  if (panel_end < 0) panel_end = b.panels();
  if (m <= 0 || panel_begin >= panel_end) return;
  kernel(m, a, segments, b, c, accumulate, epilogue, panel_begin, panel_end);
}

void packed_gemm_rows_using(GemmKernel kernel, int m, const float* const* a, int segments, const PackedMatrix& b,
                            float* const* c, bool accumulate, const Epilogue& epilogue, int panel_begin,
                            int panel_end) {
  if (!gemm_kernel_runs_here(kernel))
    throw std::invalid_argument(std::string("packed_gemm_rows_using: the ") + gemm_kernel_name(kernel) +
                                " kernel does not run on this CPU or was not compiled in");
  check_call(segments, b);
  if (panel_end < 0) panel_end = b.panels();
  if (m <= 0 || panel_begin >= panel_end) return;
  body(kernel)(m, a, segments, b, c, accumulate, epilogue, panel_begin, panel_end);
}

void packed_gemm(int m, const float* a, int lda, const PackedMatrix& b, float* c, int ldc, bool accumulate,
                 const Epilogue& epilogue, int panel_begin, int panel_end) {
  // Row tables on the stack, a block of rows at a time: the kernels see one layout only.
  constexpr int kBlock = 240;  // a multiple of the kernels' eight-row tiles
  const float* a_rows[kBlock];
  float* c_rows[kBlock];
  for (int i0 = 0; i0 < m; i0 += kBlock) {
    const int mb = std::min(kBlock, m - i0);
    for (int i = 0; i < mb; ++i) {
      a_rows[i] = a + static_cast<size_t>(i0 + i) * lda;
      c_rows[i] = c + static_cast<size_t>(i0 + i) * ldc;
    }
    packed_gemm_rows(mb, a_rows, 1, b, c_rows, accumulate, epilogue, panel_begin, panel_end);
  }
}

}  // namespace convmotion::kernels
