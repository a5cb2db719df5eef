#include <cstring>

#include "oracle/oracle.hpp"

namespace convmotion::oracle {

void im2col_row(const kernels::ConvShape& s, const float* const* in_rows, float* col) {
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

void im2col(const kernels::ConvShape& s, const float* in, int row_begin, int row_end, float* col) {
  const float* rows[kernels::kMaxKernelExtent];
  for (int ot = row_begin; ot < row_end; ++ot) {
    for (int kt = 0; kt < s.kernel_t; ++kt) {
      const int t = ot * s.stride_t - s.pad_t + kt;
      rows[kt] = (t < 0 || t >= s.in_t) ? nullptr : in + static_cast<size_t>(t) * s.in_w * s.in_c;
    }
    im2col_row(s, rows, col);
    col += static_cast<size_t>(s.out_w) * s.patch();
  }
}

}  // namespace convmotion::oracle
