// AVX-512 body of packed_gemm_rows (packed_gemm.hpp). Compiled with -mavx512f; only called
// after a CPU check.
#include <immintrin.h>

#include <algorithm>

#include "kernels/packed_gemm.hpp"

namespace convmotion::kernels {
namespace {

// Eight rows x two panels: 16 accumulators + 2 panel loads + 1 broadcast of the 32
// registers, 16 multiply-adds per 10 loads (measured 3-4 % above six rows, twelve spill).
constexpr int kTileRows = 8;
constexpr int kKChunk = 256;

// R rows x P panels (P = 1 or 2) of C, columns [col, col + 16 P): multiply-adds
// k0 <= k < k1 of each element's chain, resumed from C unless the chain starts here without
// `accumulate`. The chunk that finishes the chain applies the epilogue; others store the
// partial sums. `last_mask` selects the valid columns of the last panel; a holds R x
// segments piece pointers, c R row pointers.
template <int R, int P>
inline void tile(const float* const* a, int segments, int seg_len, const float* b0, const float* b1, float* const* c,
                 int col, bool accumulate, __mmask16 last_mask, const float* bias, bool leaky, float slope, int k0,
                 int k1, bool finish) {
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
    const float* bs0 = b0 + s * seg_floats;
    const float* bs1 = b1 + s * seg_floats;
    for (int kk = lo; kk < hi; ++kk) {
      const __m512 v0 = _mm512_loadu_ps(bs0 + static_cast<size_t>(kk) * kPanel);
      const __m512 v1 = P == 2 ? _mm512_loadu_ps(bs1 + static_cast<size_t>(kk) * kPanel) : v0;
      for (int r = 0; r < R; ++r) {
        const __m512 x = _mm512_set1_ps(ar[r][kk]);
        acc[r][0] = _mm512_fmadd_ps(x, v0, acc[r][0]);
        if (P == 2) acc[r][P - 1] = _mm512_fmadd_ps(x, v1, acc[r][P - 1]);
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

// Rows in tiles of kTileRows; the remainder with a tile of its own height.
template <int P, int R = kTileRows>
void rows(int m, const float* const* a, int segments, int seg_len, const float* b0, const float* b1, float* const* c,
          int col, bool accumulate, __mmask16 mask, const float* bias, bool leaky, float slope, int k0, int k1,
          bool finish) {
  int i = 0;
  for (; i + R <= m; i += R)
    tile<R, P>(a + static_cast<size_t>(i) * segments, segments, seg_len, b0, b1, c + i, col, accumulate, mask, bias,
               leaky, slope, k0, k1, finish);
  if constexpr (R > 1) {
    if (i < m)
      rows<P, R - 1>(m - i, a + static_cast<size_t>(i) * segments, segments, seg_len, b0, b1, c + i, col, accumulate,
                     mask, bias, leaky, slope, k0, k1, finish);
  }
}

}  // namespace

void packed_gemm_rows_avx512(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                             bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end) {
  const size_t panel_floats = static_cast<size_t>(b.k) * kPanel;
  const int seg_len = b.k / segments;
  // Rows in blocks of about 256 KiB of A (L2), panels in pairs: a pair of B panels is
  // reused by every tile of the block, and the tile's rows stay in L1.
  const int row_block =
      std::max(kTileRows, static_cast<int>((size_t{1} << 16) / std::max(1, b.k)) / kTileRows * kTileRows);
  for (int i0 = 0; i0 < m; i0 += row_block) {
    const int mb = std::min(row_block, m - i0);
    const float* const* ai = a + static_cast<size_t>(i0) * segments;
    float* const* ci = c + i0;
    // Where several tiles share a pair of panels, the pair is taken kKChunk rows of K at a
    // time (32 KiB: it stays in L1 for all the block's tiles); partial sums wait in C, so
    // every chain is still k = 0, 1, ..., K-1 in order. A single tile streams B once anyway.
    const int kc = mb > kTileRows ? kKChunk : b.k;
    for (int k0 = 0; k0 < b.k; k0 += kc) {
      const int k1 = std::min(b.k, k0 + kc);
      const bool resume = k0 > 0 || accumulate, finish = k1 == b.k;
      for (int p = panel_begin; p < panel_end;) {
        const float* b0 = b.values + p * panel_floats;
        const int left = b.n - p * kPanel;  // columns from panel p on
        const float* bias = epilogue.bias ? epilogue.bias + p * kPanel : nullptr;
        if (p + 1 < panel_end) {
          const int cols1 = std::min(kPanel, left - kPanel);
          const __mmask16 mask = static_cast<__mmask16>((1u << cols1) - 1u);
          rows<2>(mb, ai, segments, seg_len, b0, b0 + panel_floats, ci, p * kPanel, resume, mask, bias,
                  epilogue.leaky_relu, epilogue.slope, k0, k1, finish);
          p += 2;
        } else {
          const int cols0 = std::min(kPanel, left);
          const __mmask16 mask = static_cast<__mmask16>((1u << cols0) - 1u);
          rows<1>(mb, ai, segments, seg_len, b0, b0, ci, p * kPanel, resume, mask, bias, epilogue.leaky_relu,
                  epilogue.slope, k0, k1, finish);
          p += 1;
        }
      }
    }
  }
}

}  // namespace convmotion::kernels
