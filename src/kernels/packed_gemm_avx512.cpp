// AVX-512 body of packed_gemm_rows (packed_gemm.hpp). Compiled with -mavx512f; only called
// after a CPU check.
#include <immintrin.h>

#include <algorithm>

#include "kernels/packed_gemm.hpp"

namespace convmotion::kernels {
namespace {

// Eight rows x two panels: 16 accumulators + 2 panel loads + 1 broadcast of the 32
// registers, 16 multiply-adds per 10 loads (measured 3-4 % above six rows, twelve spill).
// Fewer rows take more panels, so that a tile still has at least 8 independent chains to
// cover the multiply-add latency: one row (a GEMV) runs 8 panels, two or three run 4.
constexpr int kKChunk = 256;

// R rows x P panels of C, columns [col, col + 16 P): multiply-adds k0 <= k < k1 of each
// element's chain, resumed from C unless the chain starts here without `accumulate`. The
// chunk that finishes the chain applies the epilogue; others store the partial sums.
// `last_mask` selects the valid columns of the last panel; a holds R x segments piece
// pointers, c R row pointers, b the first panel (the others follow panel_floats apart).
template <int R, int P>
inline void tile(const float* const* a, int segments, int seg_len, const float* b, size_t panel_floats, float* const* c,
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
    const float* bs = b + s * seg_floats;
    // Unrolled so that the R row pointers advance once per 4 steps, not every step: their
    // increments otherwise compete with the multiply-adds for ports (measured ~5 % faster
    // at batch 1 and 64; 8 is no better, 2 half as good).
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

struct TileArgs {
  int segments, seg_len;
  const float* b;
  size_t panel_floats;
  int col;
  bool accumulate;
  __mmask16 mask;
  const float* bias;
  bool leaky;
  float slope;
  int k0, k1;
  bool finish;
};

template <int R, int P>
void run_tile(const float* const* a, float* const* c, const TileArgs& t) {
  tile<R, P>(a, t.segments, t.seg_len, t.b, t.panel_floats, c, t.col, t.accumulate, t.mask, t.bias, t.leaky, t.slope,
             t.k0, t.k1, t.finish);
}

// A tile of r <= MaxR rows (MaxR * P accumulators fit the 32 registers).
template <int P, int MaxR>
void tile_of(int r, const float* const* a, float* const* c, const TileArgs& t) {
  if constexpr (MaxR > 1) {
    if (r < MaxR) return tile_of<P, MaxR - 1>(r, a, c, t);
  }
  run_tile<MaxR, P>(a, c, t);
}

// Rows in tiles of kTileRows. A remainder of 1-3 rows would make a latency-bound tile of 2-6
// chains: it is merged with the last full tile into two tiles of 4-6 rows instead. Wide
// tiles (P > 2, for calls of 1-3 rows) take at most 8 / P + 1 rows.
template <int P>
void rows(int m, const float* const* a, float* const* c, const TileArgs& t) {
  if constexpr (P > 2) {
    constexpr int kRows = P == 4 ? 3 : 1;
    for (int i = 0; i < m; i += kRows)
      tile_of<P, kRows>(std::min(kRows, m - i), a + static_cast<size_t>(i) * t.segments, c + i, t);
  } else {
    split_rows(m, kTileRows,
               [&](int i, int r) { tile_of<P, kTileRows>(r, a + static_cast<size_t>(i) * t.segments, c + i, t); });
  }
}

}  // namespace

void packed_gemm_rows_avx512(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                             bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end) {
  const size_t panel_floats = static_cast<size_t>(b.k) * kPanel;
  const int seg_len = b.k / segments;
  // Rows in blocks of about 256 KiB of A (L2), panels a tile's width at a time: the tile's
  // panels are reused by every tile of the block, and the tile's rows stay in L1.
  const int row_block =
      std::max(kTileRows, static_cast<int>((size_t{1} << 16) / std::max(1, b.k)) / kTileRows * kTileRows);
  for (int i0 = 0; i0 < m; i0 += row_block) {
    const int mb = std::min(row_block, m - i0);
    const float* const* ai = a + static_cast<size_t>(i0) * segments;
    float* const* ci = c + i0;
    const int width = panels_per_tile(mb);
    // Where several tiles share their panels, the panels are taken kKChunk rows of K at a
    // time (32 KiB for a pair: it stays in L1 for all the block's tiles); partial sums wait
    // in C, so every chain is still k = 0, 1, ..., K-1 in order. A single tile streams B
    // once anyway.
    const int kc = mb > kTileRows ? kKChunk : b.k;
    for (int k0 = 0; k0 < b.k; k0 += kc) {
      const int k1 = std::min(b.k, k0 + kc);
      const bool resume = k0 > 0 || accumulate, finish = k1 == b.k;
      for (int p = panel_begin; p < panel_end;) {
        int P = width;
        while (P > panel_end - p) P /= 2;
        const int last_cols = std::min(kPanel, b.n - (p + P - 1) * kPanel);  // valid columns of the last panel
        TileArgs t{segments,
                   seg_len,
                   b.values + p * panel_floats,
                   panel_floats,
                   p * kPanel,
                   resume,
                   static_cast<__mmask16>((1u << last_cols) - 1u),
                   epilogue.bias ? epilogue.bias + p * kPanel : nullptr,
                   epilogue.leaky_relu,
                   epilogue.slope,
                   k0,
                   k1,
                   finish};
        switch (P) {
          case 8:
            rows<8>(mb, ai, ci, t);
            break;
          case 4:
            rows<4>(mb, ai, ci, t);
            break;
          case 2:
            rows<2>(mb, ai, ci, t);
            break;
          default:
            rows<1>(mb, ai, ci, t);
        }
        p += P;
      }
    }
  }
}

}  // namespace convmotion::kernels
