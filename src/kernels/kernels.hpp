// Compute kernels, kept apart from the model logic. Activations are stored time-major and
// channel-last: element (t, d, c) of a T x W x C map is at index (t * W + d) * C + c.
#pragma once

#include <cstddef>

namespace convmotion::kernels {

// Geometry of one 2-D convolution over a T x W x C_in map (time x dims x channels).
struct ConvShape {
  int in_t = 0, in_w = 0, in_c = 0;
  int out_t = 0, out_w = 0, out_c = 0;
  int kernel_t = 0, kernel_w = 0;
  int stride_t = 0, stride_w = 0;
  int pad_t = 0, pad_w = 0;  // zeros before the first row / column (more may follow the last)

  int patch() const { return kernel_t * kernel_w * in_c; }  // K of the GEMM
  int positions() const { return out_t * out_w; }           // M of the GEMM, per sequence
};

// Output size and leading padding along one axis. `same` is TensorFlow's: out = ceil(in/s),
// pad_total = max((out-1)*s + k - in, 0), pad_before = pad_total/2, the rest after.
// Returns false when the axis is too short to give one output.
bool conv_axis(int in, int kernel, int stride, bool same, int* out, int* pad_before);

// Unfolds output rows [row_begin, row_end) of the map `in` into `col`, one patch per output
// position, patch elements ordered (kt, kw, c) to match pack_conv_weight. Positions that fall
// in the padding read zeros. col holds (row_end - row_begin) * out_w rows of patch() floats.
void im2col(const ConvShape& s, const float* in, int row_begin, int row_end, float* col);

// One output row (out_w patches) from the kernel_t input rows it covers, each a pointer to
// in_w x in_c floats or null for a zero-padding row. Used when input rows live in caches
// rather than in one contiguous map.
void im2col_row(const ConvShape& s, const float* const* in_rows, float* col);

// PyTorch conv weight [out_c, in_c, kT, kW] -> GEMM operand B [kT*kW*in_c, out_c].
void pack_conv_weight(const ConvShape& s, const float* torch_weight, float* packed);

// C[M x N] = A[M x K] * B[K x N] (+ C when accumulate), row-major, through cblas_sgemm.
void gemm(int m, int n, int k, const float* a, const float* b, float* c, bool accumulate = false);

// The same in double precision, for folding weight matrices together at load time
// (Eigen: it leaves OpenBLAS, and its process-wide thread count, alone).
void gemm_f64(int m, int n, int k, const double* a, const double* b, double* c);

// Forecasts never call OpenBLAS (packed_gemm.hpp is the engine's GEMM). Only the plain
// reference path of the tests (reference_forecast) does, and it sets OpenBLAS to one thread
// first (process-wide, once), since its threads would spin beside the tests' own.
void use_single_threaded_blas();

// y[M x N] = leaky_relu(y + bias) with bias broadcast over rows; bias may be null.
void bias_leaky_relu(float* y, int m, int n, const float* bias, float slope);
// y[M x N] += bias broadcast over rows.
void add_bias(float* y, int m, int n, const float* bias);

// Direct convolution straight from the PyTorch weight layout, no padding tricks: the
// reference the im2col + GEMM path is tested against. Writes out_t x out_w x out_c.
void conv2d_naive(const ConvShape& s, const float* in, const float* torch_weight, float* out);

}  // namespace convmotion::kernels
