// SPDX-License-Identifier: Apache-2.0
/// @file 2-D convolution (any square kernel, stride, zero padding, groups) on NCHW views:
/// 1×1 as a plain GEMM, depth-wise directly, wide 3×3 layers by Winograd (winograd.hpp), other
/// stride-1 kernels as an implicit GEMM over the zero-padded input, the rest as im2col + GEMM;
/// batched over samples when the maps are small so that the GEMM stays wide.
#pragma once

#include <algorithm>
#include <cstdint>

#include <spvloc/core/parallel.hpp>
#include <spvloc/nn/ops/pointwise.hpp>
#include <spvloc/nn/ops/winograd.hpp>
#include <spvloc/nn/workspace.hpp>
#include <spvloc/tensor/gemm.hpp>

namespace spvloc::nn {

/// Hyper-parameters of a convolution, as torch.nn.Conv2d (square kernel, symmetric zero pad).
struct Conv2dSpec {
    int in_channels = 1;
    int out_channels = 1;
    int kernel = 3;
    int stride = 1;
    int padding = 0;
    int groups = 1;
    bool bias = false;

    friend constexpr bool operator==(const Conv2dSpec&, const Conv2dSpec&) = default;
    /// PyTorch's output size formula for one spatial dimension.
    [[nodiscard]] constexpr int out_size(int in) const noexcept {
        return (in + 2 * padding - kernel) / stride + 1;
    }
    /// Output shape for input shape `in`.
    [[nodiscard]] constexpr Shape4 output_shape(Shape4 in) const noexcept {
        return {in.n, out_channels, out_size(in.h), out_size(in.w)};
    }
    /// True for a depth-wise convolution (groups = in = out channels).
    [[nodiscard]] constexpr bool depthwise() const noexcept {
        return groups == in_channels && groups == out_channels && groups > 1;
    }
    /// Multiply-accumulates per output element.
    [[nodiscard]] constexpr std::int64_t macs_per_output() const noexcept {
        return std::int64_t(in_channels / groups) * kernel * kernel;
    }
};

/// Depth-wise correlation/convolution: out[n,c] = sum_{i,j} w[c,i,j] · in[n,c, y·s−p+i, x·s−p+j]
/// (cross-correlation, zero padding, no flip). `weight` holds k×k values per channel;
/// `weight_batch_stride` is 0 when one kernel set serves every sample (SPVLoc's query kernel F̂
/// shared across panoramas) and C·k·k for per-sample kernels. No epilogue bias when null.
inline void depthwise_conv2d(View4<const float> in, View4<float> out, const float* weight,
                             std::int64_t weight_batch_stride, int kernel, int stride, int padding,
                             const Epilogue& e) noexcept {
    if (out.empty())
        return;
    const int c = in.shape.c, ih = in.shape.h, iw = in.shape.w;
    const int oh = out.shape.h, ow = out.shape.w;
    SPVLOC_ASSERT(out.shape.c == c && out.shape.n == in.shape.n);
    for_planes(std::int64_t(in.shape.n) * c, in.shape.plane(), [&](std::int64_t idx) {
        const int n = int(idx / c), ch = int(idx % c);
        const float* src = in.plane(n, ch);
        float* dst = out.plane(n, ch);
        const float* w = weight + n * weight_batch_stride + std::int64_t(ch) * kernel * kernel;
        std::fill(dst, dst + std::int64_t(oh) * ow, 0.f);
        for (int i = 0; i < kernel; ++i)
            for (int j = 0; j < kernel; ++j) {
                const float wv = w[i * kernel + j];
                // valid x range: 0 <= x*stride - padding + j < iw
                const int x0 = std::max(0, (padding - j + stride - 1) / stride);
                const int last = iw - 1 + padding - j;
                const int x1 = last < 0 ? 0 : std::min(ow, last / stride + 1);
                for (int y = 0; y < oh; ++y) {
                    const int sy = y * stride - padding + i;
                    if (sy < 0 || sy >= ih)
                        continue;
                    const float* row = src + std::int64_t(sy) * iw - padding + j;
                    float* orow = dst + std::int64_t(y) * ow;
                    if (stride == 1)
                        for (int x = x0; x < x1; ++x)
                            orow[x] += wv * row[x];
                    else
                        for (int x = x0; x < x1; ++x)
                            orow[x] += wv * row[x * stride];
                }
            }
        const float* res = e.residual.empty() ? nullptr : e.residual.plane(n, ch);
        apply_epilogue(dst, std::int64_t(oh) * ow, ch, e, res);
    });
}

namespace detail {

/// im2col of samples [n0, n0+nb), output rows [y0, y1), channels [c0, c0+cg) into `col`
/// (rows: c·k·k + i·k + j; columns: sample-major, then output pixels), `ld` columns per row.
inline void im2col(View4<const float> in, const Conv2dSpec& s, int c0, int cg, int n0, int nb,
                   int y0, int y1, int ow, float* col, std::int64_t ld) noexcept {
    const int k = s.kernel, ih = in.shape.h, iw = in.shape.w;
    const std::int64_t cols_per_sample = std::int64_t(y1 - y0) * ow;
    for_planes(std::int64_t(cg) * k * k, nb * cols_per_sample, [&](std::int64_t r) {
        const int cc = int(r / (k * k)), i = int(r / k % k), j = int(r % k);
        float* dst_row = col + r * ld;
        for (int b = 0; b < nb; ++b) {
            const float* src = in.plane(n0 + b, c0 + cc);
            float* dst = dst_row + b * cols_per_sample;
            for (int y = y0; y < y1; ++y) {
                const int sy = y * s.stride - s.padding + i;
                float* d = dst + std::int64_t(y - y0) * ow;
                if (sy < 0 || sy >= ih) {
                    std::fill(d, d + ow, 0.f);
                    continue;
                }
                const float* row = src + std::int64_t(sy) * iw;
                // Valid columns x0 <= x < x1 read row[x·stride − padding + j]; the rest is padding.
                const int x0 = std::min(ow, std::max(0, (s.padding - j + s.stride - 1) / s.stride));
                const int last = iw - 1 + s.padding - j;
                const int x1 = last < 0 ? 0 : std::max(x0, std::min(ow, last / s.stride + 1));
                std::fill(d, d + x0, 0.f);
                if (s.stride == 1)
                    std::copy(row + x0 - s.padding + j, row + x1 - s.padding + j, d + x0);
                else
                    for (int x = x0; x < x1; ++x)
                        d[x] = row[x * s.stride - s.padding + j];
                std::fill(d + x1, d + ow, 0.f);
            }
        }
    });
}

/// Floats of im2col buffer a convolution may use (bounded so that big maps are tiled by rows).
inline constexpr std::int64_t im2col_budget = std::int64_t(1) << 22;

/// Stride-1 convolution as one implicit GEMM, without im2col: each sample is zero-padded once
/// to hp×wp, and output row y, column x is computed at padded-grid column y·wp + x, so the B
/// row of (channel c, tap i, j) is the padded input shifted by c·hp·wp + i·wp + j and every
/// B panel is contiguous runs of it. The wp − ow columns per output row that wrap around the
/// border are computed and dropped. Samples are processed in groups that keep the padded
/// input and the GEMM output within im2col_budget floats.
inline void conv2d_stride1(View4<const float> in, View4<float> out, const float* weight,
                           const Conv2dSpec& s, const Epilogue& e, Workspace& ws) noexcept {
    const int k = s.kernel, cin = s.in_channels, cout = s.out_channels;
    const int hp = in.shape.h + 2 * s.padding, wp = in.shape.w + 2 * s.padding;
    const int oh = out.shape.h, ow = out.shape.w;
    const std::int64_t padded = std::int64_t(cin) * hp * wp; // floats per padded sample
    const std::int64_t cols = std::int64_t(oh) * wp;         // GEMM columns per sample
    const int kdim = cin * k * k;
    const int group =
        int(std::clamp<std::int64_t>(im2col_budget / (padded + cout * cols), 1, in.shape.n));

    WorkspaceScope scope(ws);
    // k − 1 floats of slack: the dropped columns of the last row read past the last plane.
    float* xpad = ws.alloc(std::size_t(group * padded + k));
    float* c = ws.alloc(std::size_t(std::int64_t(cout) * group * cols));
    if (out.empty())
        return;
    std::fill(xpad, xpad + group * padded + k, 0.f);

    for (int n0 = 0; n0 < in.shape.n; n0 += group) {
        const int nb = std::min(group, in.shape.n - n0);
        for_planes(std::int64_t(nb) * cin, std::int64_t(hp) * wp, [&](std::int64_t idx) {
            const int b = int(idx / cin), ch = int(idx % cin);
            const float* src = in.plane(n0 + b, ch);
            float* dst = xpad + idx * hp * wp + std::int64_t(s.padding) * wp + s.padding;
            for (int y = 0; y < in.shape.h; ++y)
                std::copy_n(src + std::int64_t(y) * in.shape.w, in.shape.w,
                            dst + std::int64_t(y) * wp);
        });
        const tensor::GemmB shifted{.data = xpad,
                                    .ld = std::int64_t(hp) * wp,
                                    .taps = k,
                                    .tap_pitch = wp,
                                    .group_cols = cols,
                                    .group_stride = padded};
        tensor::gemm(cout, nb * cols, kdim, weight, kdim, shifted, c, nb * cols, false,
                     ws.precision(), ws.packed(weight, cout, kdim));
        for_planes(std::int64_t(nb) * cout, std::int64_t(oh) * ow, [&](std::int64_t idx) {
            const int b = int(idx / cout), oc = int(idx % cout);
            const float* src = c + oc * nb * cols + b * cols;
            float* dst = out.plane(n0 + b, oc);
            for (int y = 0; y < oh; ++y)
                std::copy_n(src + std::int64_t(y) * wp, ow, dst + std::int64_t(y) * ow);
            const float* res = e.residual.empty() ? nullptr : e.residual.plane(n0 + b, oc);
            apply_epilogue(dst, std::int64_t(oh) * ow, oc, e, res);
        });
    }
}

} // namespace detail

/// out = epilogue(conv(in, weight)). `weight` is PyTorch's [out, in/groups, k, k] layout.
/// Scratch (im2col, batched GEMM output) comes from `ws`, and so does the GEMMs' precision;
/// planning views are skipped.
inline void conv2d(View4<const float> in, View4<float> out, const float* weight,
                   const Conv2dSpec& s, const Epilogue& e, Workspace& ws) noexcept {
    SPVLOC_ASSERT(in.shape.c == s.in_channels);
    SPVLOC_ASSERT(out.shape == s.output_shape(in.shape));
    if (s.depthwise()) {
        depthwise_conv2d(in, out, weight, 0, s.kernel, s.stride, s.padding, e);
        return;
    }
    const int nbatch = in.shape.n, oh = out.shape.h, ow = out.shape.w;
    const std::int64_t ohw = std::int64_t(oh) * ow;
    const int cin_g = s.in_channels / s.groups, cout_g = s.out_channels / s.groups;
    const std::int64_t kdim = std::int64_t(cin_g) * s.kernel * s.kernel;
    const bool pointwise_conv = s.kernel == 1 && s.stride == 1 && s.padding == 0;
#if defined(__AVX512F__)
    if (winograd_pays(s.kernel, s.stride, s.padding, s.groups, s.in_channels, s.out_channels)) {
        conv2d_winograd(in, out, weight, s.in_channels, s.out_channels, e, ws);
        return;
    }
#endif
    if (s.stride == 1 && s.kernel > 1 && s.groups == 1) {
        detail::conv2d_stride1(in, out, weight, s, e, ws);
        return;
    }

    if (pointwise_conv && (ohw >= 256 || nbatch == 1)) {
        if (out.empty())
            return;
        for (int n = 0; n < nbatch; ++n)
            for (int g = 0; g < s.groups; ++g)
                tensor::gemm(cout_g, int(ohw), int(kdim), weight + g * cout_g * kdim, kdim,
                             in.plane(n, g * cin_g), ohw, out.plane(n, g * cout_g), ohw, false,
                             ws.precision(),
                             ws.packed(weight + g * cout_g * kdim, cout_g, int(kdim)));
        apply_epilogue(out, e);
        return;
    }

    // Tile: several whole samples per GEMM when maps are small, row bands when they are big.
    const std::int64_t max_cols = std::max<std::int64_t>(ow, detail::im2col_budget / kdim);
    const int samples_per_tile =
        ohw >= max_cols ? 1 : int(std::min<std::int64_t>(nbatch, max_cols / ohw));
    const int rows_per_tile =
        samples_per_tile > 1 ? oh : int(std::max<std::int64_t>(1, max_cols / ow));
    const std::int64_t tile_cols =
        std::int64_t(samples_per_tile) * std::min(rows_per_tile, oh) * ow;
    const bool batched = samples_per_tile > 1;

    WorkspaceScope scope(ws);
    float* col = ws.alloc(std::size_t(kdim * tile_cols));
    float* tmp = batched ? ws.alloc(std::size_t(cout_g * tile_cols)) : nullptr;
    if (out.empty())
        return;

    for (int n0 = 0; n0 < nbatch; n0 += samples_per_tile) {
        const int nb = std::min(samples_per_tile, nbatch - n0);
        for (int y0 = 0; y0 < oh; y0 += rows_per_tile) {
            const int y1 = std::min(oh, y0 + rows_per_tile);
            const std::int64_t cols = std::int64_t(nb) * (y1 - y0) * ow;
            for (int g = 0; g < s.groups; ++g) {
                const float* wg = weight + g * cout_g * kdim;
                if (pointwise_conv) {
                    // 1×1 over several small samples: gather them side by side, no im2col.
                    for (int b = 0; b < nb; ++b)
                        for (int c = 0; c < cin_g; ++c)
                            std::copy_n(in.plane(n0 + b, g * cin_g + c), ohw,
                                        col + c * cols + b * ohw);
                } else {
                    detail::im2col(in, s, g * cin_g, cin_g, n0, nb, y0, y1, ow, col, cols);
                }
                const tensor::PackedA* packed = ws.packed(wg, cout_g, int(kdim));
                if (!batched) {
                    tensor::gemm(cout_g, int(cols), int(kdim), wg, kdim, col, cols,
                                 out.plane(n0, g * cout_g) + std::int64_t(y0) * ow, ohw, false,
                                 ws.precision(), packed);
                    continue;
                }
                tensor::gemm(cout_g, int(cols), int(kdim), wg, kdim, col, cols, tmp, cols, false,
                             ws.precision(), packed);
                for_planes(std::int64_t(nb) * cout_g, ohw, [&](std::int64_t i) {
                    const int b = int(i / cout_g), oc = int(i % cout_g);
                    std::copy_n(tmp + oc * cols + b * ohw, ohw, out.plane(n0 + b, g * cout_g + oc));
                });
            }
        }
    }
    apply_epilogue(out, e);
}

} // namespace spvloc::nn
