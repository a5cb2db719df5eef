// AVX-512 body of packed_gemm_rows (packed_gemm.hpp). Compiled with -mavx512f; only called
// after a CPU check.
#include <immintrin.h>

#include <algorithm>

#include "kernels/packed_gemm_driver.hpp"

namespace convmotion::kernels {
namespace {

// R rows x P panels (TileArgs in packed_gemm_driver.hpp, unpacked into registers);
// `last_mask` selects the valid columns of the last panel.
template <int R, int P>
inline void tile_body(const float* const* a, int segments, int seg_len, const float* b, size_t panel_floats,
                      float* const* c, int col, bool accumulate, __mmask16 last_mask, const float* bias, bool leaky,
                      float slope, int k0, int k1, bool finish) {
  __m512 acc[R][P];
  for (int r = 0; r < R; ++r)
    for (int q = 0; q < P; ++q) {
      const __mmask16 m = (q == P - 1) ? last_mask : __mmask16(0xFFFF);
      acc[r][q] = accumulate ? _mm512_maskz_loadu_ps(m, c[r] + col + q * kPanel) : _mm512_setzero_ps();
    }
  const size_t seg_floats = static_cast<size_t>(seg_len) * kPanel;
  for (int s = k0 / seg_len; s < segments && s * seg_len < k1; ++s) {
    const int lo = std::max(0, k0 - s * seg_len), hi = std::min(seg_len, k1 - s * seg_len);
    const float* ar[R];
    for (int r = 0; r < R; ++r) ar[r] = a[r * segments + s];
    const float* bs = b + s * seg_floats;
    // Unrolled so that the R row pointers advance once per 4 steps, not every step: their
    // increments otherwise compete with the multiply-adds for ports.
#pragma GCC unroll 4
    for (int kk = lo; kk < hi; ++kk) {
      __m512 v[P];
      for (int q = 0; q < P; ++q) v[q] = _mm512_loadu_ps(bs + q * panel_floats + static_cast<size_t>(kk) * kPanel);
      for (int r = 0; r < R; ++r) {
        const __m512 x = _mm512_set1_ps(ar[r][kk]);
        for (int q = 0; q < P; ++q) acc[r][q] = _mm512_fmadd_ps(x, v[q], acc[r][q]);
      }
    }
  }
  if (!finish) {
    for (int q = 0; q < P; ++q) {
      const __mmask16 m = (q == P - 1) ? last_mask : __mmask16(0xFFFF);
      for (int r = 0; r < R; ++r) _mm512_mask_storeu_ps(c[r] + col + q * kPanel, m, acc[r][q]);
    }
    return;
  }
  const __m512 sl = _mm512_set1_ps(slope);
  for (int q = 0; q < P; ++q) {
    const __mmask16 m = (q == P - 1) ? last_mask : __mmask16(0xFFFF);
    const __m512 bq = bias ? _mm512_maskz_loadu_ps(m, bias + q * kPanel) : _mm512_setzero_ps();
    for (int r = 0; r < R; ++r) {
      __m512 v = acc[r][q];
      if (bias) v = _mm512_add_ps(v, bq);
      if (leaky) {
        // v > 0 keeps v, else v * slope (NaN takes the multiply, as in the scalar kernel).
        const __mmask16 positive = _mm512_cmp_ps_mask(v, _mm512_setzero_ps(), _CMP_GT_OQ);
        v = _mm512_mask_blend_ps(positive, _mm512_mul_ps(v, sl), v);
      }
      _mm512_mask_storeu_ps(c[r] + col + q * kPanel, m, v);
    }
  }
}

// 32 registers: a full tile is eight rows x two panels (16 accumulators, 2 panel loads and
// 1 broadcast). Fewer rows take more panels, so that a tile still has at least 8 independent
// chains to cover the multiply-add latency: one row (a GEMV) runs 8 panels, two or three 4.
struct Avx512 {
  static constexpr int kTileRows = kernels::kTileRows;
  static constexpr int kFullPanels = 2;
  static constexpr int kMaxPanels = 8;
  static constexpr int kKChunk = 256;  // 256 x 16 floats of a pair of panels: 32 KiB, L1
  static constexpr int panels(int rows) { return panels_per_tile(rows); }
  template <int R, int P>
  static void tile(const float* const* a, float* const* c, const TileArgs& t) {
    tile_body<R, P>(a, t.segments, t.seg_len, t.b, t.panel_floats, c, t.col, t.accumulate,
                    static_cast<__mmask16>((1u << t.last_cols) - 1u), t.bias, t.leaky, t.slope, t.k0, t.k1, t.finish);
  }
};

}  // namespace

void packed_gemm_rows_avx512(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                             bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end) {
  packed_gemm_rows_body<Avx512>(m, a, segments, b, c, accumulate, epilogue, panel_begin, panel_end);
}

}  // namespace convmotion::kernels
