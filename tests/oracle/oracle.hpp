// The test oracle: the plain forward pass of docs/MODEL.md, every window encoded from
// scratch, and the kernels it runs on (im2col, OpenBLAS's sgemm, bias and leaky ReLU passes,
// a direct convolution). The engine and its kernels are tested against these. Test-only
// (libconvmotion_oracle, linked by tests/ and bench/): the library itself links no BLAS.
#pragma once

#include "engine/model_impl.hpp"
#include "kernels/kernels.hpp"

namespace convmotion::oracle {

// Unfolds output rows [row_begin, row_end) of the map `in` into `col`, one patch per output
// position, patch elements ordered (kt, kw, c) as kernels::pack_conv_weight orders them.
// Positions in the padding read zeros. col holds (row_end - row_begin) * out_w patches.
void im2col(const kernels::ConvShape& s, const float* in, int row_begin, int row_end, float* col);
// One output row (out_w patches) from the kernel_t input rows it covers, each in_w x in_c
// floats or null for a zero-padding row.
void im2col_row(const kernels::ConvShape& s, const float* const* in_rows, float* col);

// C[M x N] = A[M x K] * B[K x N] (+ C when accumulate), row-major, through cblas_sgemm.
void gemm(int m, int n, int k, const float* a, const float* b, float* c, bool accumulate = false);
// Sets OpenBLAS to one thread, once per process: its threads would spin beside the tests'.
void use_single_threaded_blas();

// y[M x N] = leaky_relu(y + bias) with bias broadcast over rows; bias may be null.
void bias_leaky_relu(float* y, int m, int n, const float* bias, float slope);
// y[M x N] += bias broadcast over rows.
void add_bias(float* y, int m, int n, const float* bias);

// Direct convolution straight from the PyTorch weight layout. Writes out_t x out_w x out_c.
void conv2d_naive(const kernels::ConvShape& s, const float* in, const float* torch_weight, float* out);

// The plain forward pass over the model's packed weights (unpacked again): raw seeds in,
// raw forecasts out, as Forecaster::forecast. Allocates; slow.
void reference_forecast(const Model::Impl& model, const float* raw_seeds, int batch, int horizon, float* raw_out);

}  // namespace convmotion::oracle
