// SPDX-License-Identifier: Apache-2.0
/// @file Max and average pooling (floor mode, zero padding for average only) and global average.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>

#include <spvloc/core/parallel.hpp>
#include <spvloc/nn/ops/pointwise.hpp>
#include <spvloc/tensor/view.hpp>

namespace spvloc::nn {

/// Hyper-parameters of MaxPool2d / AvgPool2d (square window; AvgPool counts padded zeros, as
/// PyTorch's default count_include_pad=True).
struct Pool2dSpec {
    int kernel = 2;
    int stride = 2;
    int padding = 0;
    /// Output size for one dimension (floor mode).
    [[nodiscard]] constexpr int out_size(int in) const noexcept {
        return (in + 2 * padding - kernel) / stride + 1;
    }
    [[nodiscard]] constexpr tensor::Shape4 output_shape(tensor::Shape4 in) const noexcept {
        return {in.n, in.c, out_size(in.h), out_size(in.w)};
    }
};

/// Pooling reductions.
enum class PoolKind { max, average };

/// out = pool(in) per channel plane.
inline void pool2d(tensor::View4<const float> in, tensor::View4<float> out, const Pool2dSpec& s,
                   PoolKind kind) noexcept {
    if (out.empty())
        return;
    SPVLOC_ASSERT(out.shape == s.output_shape(in.shape));
    const int ih = in.shape.h, iw = in.shape.w, oh = out.shape.h, ow = out.shape.w;
    const int c = in.shape.c;
    const float inv_area = 1.f / float(s.kernel * s.kernel);
    for_planes(std::int64_t(in.shape.n) * c, in.shape.plane(), [&](std::int64_t idx) {
        const int n = int(idx / c), ch = int(idx % c);
        const float* src = in.plane(n, ch);
        float* dst = out.plane(n, ch);
        for (int y = 0; y < oh; ++y)
            for (int x = 0; x < ow; ++x) {
                const int ys = y * s.stride - s.padding, xs = x * s.stride - s.padding;
                float acc = kind == PoolKind::max ? -std::numeric_limits<float>::infinity() : 0.f;
                for (int i = std::max(0, ys); i < std::min(ih, ys + s.kernel); ++i)
                    for (int j = std::max(0, xs); j < std::min(iw, xs + s.kernel); ++j)
                        acc = kind == PoolKind::max ? std::max(acc, src[i * iw + j])
                                                    : acc + src[i * iw + j];
                dst[y * ow + x] = kind == PoolKind::max ? acc : acc * inv_area;
            }
    });
}

/// out[n,c] = mean over the plane of in[n,c]; `out` holds n·c floats (sample-major).
inline void global_average_pool(tensor::View4<const float> in, float* out) noexcept {
    if (!out)
        return;
    const int c = in.shape.c;
    const std::int64_t hw = in.shape.plane();
    for (int n = 0; n < in.shape.n; ++n)
        for (int ch = 0; ch < c; ++ch) {
            const float* p = in.plane(n, ch);
            double acc = 0;
            for (std::int64_t k = 0; k < hw; ++k)
                acc += p[k];
            out[n * c + ch] = float(acc / double(hw));
        }
}

} // namespace spvloc::nn
