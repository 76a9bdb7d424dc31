// SPDX-License-Identifier: Apache-2.0
/// @file Bilinear (align_corners=False, no antialias) and nearest (legacy floor index) resize,
/// with PyTorch's index arithmetic so that parity holds for up- and downscaling alike.
#pragma once

#include <algorithm>
#include <cstdint>

#include <spvloc/core/parallel.hpp>
#include <spvloc/nn/ops/pointwise.hpp>
#include <spvloc/tensor/view.hpp>

namespace spvloc::nn {

namespace detail {
/// One source tap pair of a bilinear resize along one axis.
struct LinearTap {
    int i0, i1;
    float l0, l1;
};
/// PyTorch's area_pixel_compute_source_index with align_corners=False; `scale` = in / out for
/// a size-based resize, 1 / factor for a scale_factor-based one.
inline LinearTap linear_tap(int dst, int in, float scale) noexcept {
    float src = scale * (float(dst) + 0.5f) - 0.5f;
    src = std::max(src, 0.f);
    const int i0 = std::min(int(src), in - 1);
    const int i1 = i0 + (i0 < in - 1 ? 1 : 0);
    const float l1 = src - float(i0);
    return {i0, i1, 1.f - l1, l1};
}
} // namespace detail

namespace detail {
/// Calls fn(src, dst, scale_h, scale_w) for every (sample, channel) plane of a resize from `in`
/// to the spatial size of `out`; a scale ≤ 0 means in / out.
template <class Fn>
void for_resized_planes(tensor::View4<const float> in, tensor::View4<float> out, float scale_h,
                        float scale_w, Fn&& fn) noexcept {
    if (out.empty())
        return;
    SPVLOC_ASSERT(in.shape.n == out.shape.n && in.shape.c == out.shape.c);
    const float sh = scale_h > 0 ? scale_h : float(in.shape.h) / float(out.shape.h);
    const float sw = scale_w > 0 ? scale_w : float(in.shape.w) / float(out.shape.w);
    const int c = in.shape.c;
    for_planes(std::int64_t(in.shape.n) * c, in.shape.plane(), [&](std::int64_t idx) {
        const int n = int(idx / c), ch = int(idx % c);
        fn(in.plane(n, ch), out.plane(n, ch), sh, sw);
    });
}
} // namespace detail

/// Bilinear resize of every plane of `in` to the spatial size of `out` (as F.interpolate with
/// size=..., mode="bilinear", align_corners=False). `scale_h`/`scale_w` default to in/out;
/// pass 1/factor to mimic a scale_factor call.
inline void resize_bilinear(tensor::View4<const float> in, tensor::View4<float> out,
                            float scale_h = 0.f, float scale_w = 0.f) noexcept {
    const int ih = in.shape.h, iw = in.shape.w, oh = out.shape.h, ow = out.shape.w;
    detail::for_resized_planes(
        in, out, scale_h, scale_w, [&](const float* src, float* dst, float sh, float sw) {
            for (int y = 0; y < oh; ++y) {
                const auto a = detail::linear_tap(y, ih, sh);
                const float* r0 = src + std::int64_t(a.i0) * iw;
                const float* r1 = src + std::int64_t(a.i1) * iw;
                for (int x = 0; x < ow; ++x) {
                    const auto b = detail::linear_tap(x, iw, sw);
                    dst[y * ow + x] = a.l0 * (b.l0 * r0[b.i0] + b.l1 * r0[b.i1]) +
                                      a.l1 * (b.l0 * r1[b.i0] + b.l1 * r1[b.i1]);
                }
            }
        });
}

/// Nearest resize (F.interpolate mode="nearest", legacy: src = floor(dst · in / out)).
/// `scale_h`/`scale_w` as for resize_bilinear.
inline void resize_nearest(tensor::View4<const float> in, tensor::View4<float> out,
                           float scale_h = 0.f, float scale_w = 0.f) noexcept {
    const int ih = in.shape.h, iw = in.shape.w, oh = out.shape.h, ow = out.shape.w;
    detail::for_resized_planes(
        in, out, scale_h, scale_w, [&](const float* src, float* dst, float sh, float sw) {
            for (int y = 0; y < oh; ++y) {
                const float* row = src + std::int64_t(std::min(int(float(y) * sh), ih - 1)) * iw;
                for (int x = 0; x < ow; ++x)
                    dst[y * ow + x] = row[std::min(int(float(x) * sw), iw - 1)];
            }
        });
}

} // namespace spvloc::nn
