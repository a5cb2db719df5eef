// AVX2 + FMA body of packed_gemm_rows (packed_gemm.hpp), for x86-64 CPUs without AVX-512
// (AMD Zen 1-3, Intel before Skylake-SP and most client parts). Compiled with -mavx2 -mfma;
// only called after a CPU check. A 16-column panel is two 8-float registers here.
//
// Same arithmetic as the other kernels: each element of C is one fused multiply-add chain
// over k = 0, 1, ..., K-1 in order, so the results equal the AVX-512 and the portable
// kernel's bit for bit (tests/test_packed_gemm.cpp checks it at odd sizes).
#include <immintrin.h>

#include <algorithm>

#include "kernels/packed_gemm.hpp"

namespace convmotion::kernels {
namespace {

// Of the 16 registers, a tile keeps R x P x 2 accumulators, its P x 2 panel loads and one
// broadcast. Six rows x one panel (12 accumulators) for calls of 4 rows or more; a call of
// 2-3 rows takes two panels and one row takes four, so that a tile still runs at least 8
// independent chains (FMA latency 4 x 2 pipes on Zen 3).
constexpr int kRowsAvx2 = 6;
// 512 x 16 floats of one panel: 32 KiB. Against 256: batch 64 0.955 (p10 0.945), batch 1 level
// (tools/ab_bench.py, Zen 3, docs/PERF-LOG.md).
constexpr int kKChunk = 512;

constexpr int panels_avx2(int rows) { return rows <= 1 ? 4 : rows <= 3 ? 2 : 1; }

// Lanes [0, valid) set, for _mm256_maskload_ps / _mm256_maskstore_ps.
inline __m256i lanes(int valid) {
  const __m256i index = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(valid), index);
}

struct TileArgs {
  int segments, seg_len;
  const float* b;
  size_t panel_floats;
  int col;
  bool accumulate;
  int last_cols;  // valid columns of the tile's last panel, 1..16
  const float* bias;
  bool leaky;
  float slope;
  int k0, k1;
  bool finish;
};

// R rows x P panels of C, columns [col, col + 16 P): multiply-adds k0 <= k < k1 of each
// element's chain, resumed from C unless the chain starts here without `accumulate`. The
// chunk that finishes the chain applies the epilogue; others store the partial sums.
template <int R, int P>
void tile(const float* const* a, float* const* c, const TileArgs& t) {
  constexpr int V = 2 * P;  // registers per row: panel q is registers 2q, 2q + 1
  const auto valid = [&t](int v) { return v / 2 == P - 1 ? t.last_cols - 8 * (v % 2) : 8; };  // of its 8 columns
  // The loops over rows and registers are unrolled by pragma, so that GCC replaces the
  // array by registers: without it (GCC 12) tiles of one panel kept a copy of the
  // accumulators on the stack, one store per multiply-add, which halved their speed.
  __m256 acc[R][V];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v)
      acc[r][v] = t.accumulate ? _mm256_maskload_ps(c[r] + t.col + 8 * v, lanes(valid(v))) : _mm256_setzero_ps();
  const size_t seg_floats = static_cast<size_t>(t.seg_len) * kPanel;
  for (int s = t.k0 / t.seg_len; s < t.segments && s * t.seg_len < t.k1; ++s) {
    const int lo = std::max(0, t.k0 - s * t.seg_len), hi = std::min(t.seg_len, t.k1 - s * t.seg_len);
    const float* ar[R];
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) ar[r] = a[r * t.segments + s];
    const float* bs = t.b + s * seg_floats;
    // Unrolled so that the row pointers advance once per 4 steps (as in the AVX-512 kernel).
#pragma GCC unroll 4
    for (int kk = lo; kk < hi; ++kk) {
      __m256 b[V];
#pragma GCC unroll 16
      for (int v = 0; v < V; ++v)
        b[v] = _mm256_loadu_ps(bs + (v / 2) * t.panel_floats + static_cast<size_t>(kk) * kPanel + 8 * (v % 2));
#pragma GCC unroll 16
      for (int r = 0; r < R; ++r) {
        const __m256 x = _mm256_broadcast_ss(ar[r] + kk);
#pragma GCC unroll 16
        for (int v = 0; v < V; ++v) acc[r][v] = _mm256_fmadd_ps(x, b[v], acc[r][v]);
      }
    }
  }
  const __m256 slope = _mm256_set1_ps(t.slope), zero = _mm256_setzero_ps();
#pragma GCC unroll 16
  for (int v = 0; v < V; ++v) {
    const __m256i mask = lanes(valid(v));
    const __m256 bias = (t.finish && t.bias) ? _mm256_maskload_ps(t.bias + 8 * v, mask) : zero;
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      __m256 x = acc[r][v];
      if (t.finish && t.bias) x = _mm256_add_ps(x, bias);
      if (t.finish && t.leaky) {
        // x > 0 keeps x, else x * slope (NaN takes the multiply, as in the scalar kernel).
        const __m256 positive = _mm256_cmp_ps(x, zero, _CMP_GT_OQ);
        x = _mm256_blendv_ps(_mm256_mul_ps(x, slope), x, positive);
      }
      _mm256_maskstore_ps(c[r] + t.col + 8 * v, mask, x);
    }
  }
}

// A tile of r <= MaxR rows.
template <int P, int MaxR>
void tile_of(int r, const float* const* a, float* const* c, const TileArgs& t) {
  if constexpr (MaxR > 1) {
    if (r < MaxR) return tile_of<P, MaxR - 1>(r, a, c, t);
  }
  tile<MaxR, P>(a, c, t);
}

// Rows in tiles of kRowsAvx2 (P = 1) or one to three rows (P = 2, 4). A remainder of 1-3
// rows after full tiles is merged with the last full tile into two tiles of 4-5 rows, so no
// tile is a latency-bound 2-6 chains.
template <int P>
void rows(int m, const float* const* a, float* const* c, const TileArgs& t) {
  if constexpr (P > 1) {
    constexpr int kRows = P == 2 ? 3 : 1;
    for (int i = 0; i < m; i += kRows)
      tile_of<P, kRows>(std::min(kRows, m - i), a + static_cast<size_t>(i) * t.segments, c + i, t);
  } else {
    split_rows(m, kRowsAvx2,
               [&](int i, int r) { tile_of<1, kRowsAvx2>(r, a + static_cast<size_t>(i) * t.segments, c + i, t); });
  }
}

}  // namespace

void packed_gemm_rows_avx2(int m, const float* const* a, int segments, const PackedMatrix& b, float* const* c,
                           bool accumulate, const Epilogue& epilogue, int panel_begin, int panel_end) {
  const size_t panel_floats = static_cast<size_t>(b.k) * kPanel;
  const int seg_len = b.k / segments;
  // Rows in blocks of about 256 KiB of A (L2), as in the AVX-512 kernel.
  const int row_block =
      std::max(kRowsAvx2, static_cast<int>((size_t{1} << 16) / std::max(1, b.k)) / kRowsAvx2 * kRowsAvx2);
  for (int i0 = 0; i0 < m; i0 += row_block) {
    const int mb = std::min(row_block, m - i0);
    const float* const* ai = a + static_cast<size_t>(i0) * segments;
    float* const* ci = c + i0;
    const int width = panels_avx2(mb);
    // Several tiles share a panel: it is taken kKChunk rows of K at a time so that it stays
    // in L1 for all of them; partial sums wait in C, so every chain is still in k order.
    const int kc = mb > kRowsAvx2 ? kKChunk : b.k;
    for (int k0 = 0; k0 < b.k; k0 += kc) {
      const int k1 = std::min(b.k, k0 + kc);
      for (int p = panel_begin; p < panel_end;) {
        int P = width;
        while (P > panel_end - p) P /= 2;
        TileArgs t{segments,
                   seg_len,
                   b.values + p * panel_floats,
                   panel_floats,
                   p * kPanel,
                   k0 > 0 || accumulate,
                   std::min(kPanel, b.n - (p + P - 1) * kPanel),
                   epilogue.bias ? epilogue.bias + p * kPanel : nullptr,
                   epilogue.leaky_relu,
                   epilogue.slope,
                   k0,
                   k1,
                   k1 == b.k};
        switch (P) {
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
