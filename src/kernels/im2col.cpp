#include <algorithm>
#include <cstring>

#include "kernels/kernels.hpp"

namespace convmotion::kernels {

bool conv_axis(int in, int kernel, int stride, bool same, int* out, int* pad_before) {
  if (in <= 0 || kernel <= 0 || stride <= 0) return false;
  if (same) {
    *out = (in + stride - 1) / stride;
    const int pad_total = std::max((*out - 1) * stride + kernel - in, 0);
    *pad_before = pad_total / 2;
  } else {
    if (in < kernel) return false;
    *out = (in - kernel) / stride + 1;
    *pad_before = 0;
  }
  return *out >= 1;
}

void im2col_row(const ConvShape& s, const float* const* in_rows, float* col) {
  const int c = s.in_c;
  const size_t row_floats = static_cast<size_t>(s.kernel_w) * c;
  for (int ow = 0; ow < s.out_w; ++ow) {
    const int w0 = ow * s.stride_w - s.pad_w;
    for (int kt = 0; kt < s.kernel_t; ++kt) {
      float* dst = col + kt * row_floats;
      const float* src_row = in_rows[kt];
      if (!src_row) {
        std::fill(dst, dst + row_floats, 0.f);
      } else if (w0 >= 0 && w0 + s.kernel_w <= s.in_w) {
        // Interior: the kw x c patch row is contiguous in the channel-last layout.
        std::memcpy(dst, src_row + static_cast<size_t>(w0) * c, row_floats * sizeof(float));
      } else {
        for (int kw = 0; kw < s.kernel_w; ++kw) {
          const int w = w0 + kw;
          float* d = dst + static_cast<size_t>(kw) * c;
          if (w < 0 || w >= s.in_w) {
            std::fill(d, d + c, 0.f);
          } else {
            std::memcpy(d, src_row + static_cast<size_t>(w) * c, sizeof(float) * c);
          }
        }
      }
    }
    col += s.patch();
  }
}

void im2col(const ConvShape& s, const float* in, int row_begin, int row_end, float* col) {
  constexpr int kMaxKernelT = 64;  // the loader bounds kernel extents to this
  const float* rows[kMaxKernelT];
  for (int ot = row_begin; ot < row_end; ++ot) {
    for (int kt = 0; kt < s.kernel_t; ++kt) {
      const int t = ot * s.stride_t - s.pad_t + kt;
      rows[kt] = (t < 0 || t >= s.in_t) ? nullptr : in + static_cast<size_t>(t) * s.in_w * s.in_c;
    }
    im2col_row(s, rows, col);
    col += static_cast<size_t>(s.out_w) * s.patch();
  }
}

void pack_conv_weight(const ConvShape& s, const float* torch_weight, float* packed) {
  for (int o = 0; o < s.out_c; ++o)
    for (int i = 0; i < s.in_c; ++i)
      for (int kt = 0; kt < s.kernel_t; ++kt)
        for (int kw = 0; kw < s.kernel_w; ++kw) {
          const size_t src = ((static_cast<size_t>(o) * s.in_c + i) * s.kernel_t + kt) * s.kernel_w + kw;
          const size_t k = (static_cast<size_t>(kt) * s.kernel_w + kw) * s.in_c + i;
          packed[k * s.out_c + o] = torch_weight[src];
        }
}

}  // namespace convmotion::kernels
