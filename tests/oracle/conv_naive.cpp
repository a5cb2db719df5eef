#include "oracle/oracle.hpp"

namespace convmotion::oracle {

void conv2d_naive(const kernels::ConvShape& s, const float* in, const float* torch_weight, float* out) {
  for (int ot = 0; ot < s.out_t; ++ot)
    for (int ow = 0; ow < s.out_w; ++ow)
      for (int o = 0; o < s.out_c; ++o) {
        double acc = 0.0;
        for (int i = 0; i < s.in_c; ++i)
          for (int kt = 0; kt < s.kernel_t; ++kt)
            for (int kw = 0; kw < s.kernel_w; ++kw) {
              const int t = ot * s.stride_t - s.pad_t + kt;
              const int w = ow * s.stride_w - s.pad_w + kw;
              if (t < 0 || t >= s.in_t || w < 0 || w >= s.in_w) continue;
              const float x = in[(static_cast<size_t>(t) * s.in_w + w) * s.in_c + i];
              const float k = torch_weight[((static_cast<size_t>(o) * s.in_c + i) * s.kernel_t + kt) * s.kernel_w + kw];
              acc += static_cast<double>(x) * k;
            }
        out[(static_cast<size_t>(ot) * s.out_w + ow) * s.out_c + o] = static_cast<float>(acc);
      }
}

}  // namespace convmotion::oracle
