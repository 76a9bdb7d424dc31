// SPDX-License-Identifier: Apache-2.0
/// @file 2-D convolution (any square kernel, stride, zero padding, groups) on NCHW views:
/// 1×1 as a plain GEMM, depth-wise directly, wide 3×3 layers by Winograd (winograd.hpp), other
/// stride-1 kernels as an implicit GEMM over the zero-padded input, the rest as im2col + GEMM;
/// batched over samples when the maps are small so that the GEMM stays wide.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <span>

#include <spvloc/core/parallel.hpp>
#include <spvloc/core/simd.hpp>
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

namespace detail {

/// dst[m] = src[m·s] for m < ⌈n/s⌉: a row of n floats' share of one stride phase.
inline void copy_strided(const float* src, int n, int s, float* dst) noexcept {
    const int count = (n + s - 1) / s;
#if defined(__AVX512F__)
    if (s <= 2) { // masked vectors: a call to memmove costs more than these short rows
        for (int m = 0; m < count; m += 16) {
            const __mmask16 tail = simd::first_lanes(count - m);
            if (s == 1) {
                _mm512_mask_storeu_ps(dst + m, tail, _mm512_maskz_loadu_ps(tail, src + m));
                continue;
            }
            const __m512 lo = _mm512_maskz_loadu_ps(simd::first_lanes(n - 2 * m), src + 2 * m);
            const __m512 hi =
                _mm512_maskz_loadu_ps(simd::first_lanes(n - 2 * m - 16), src + 2 * m + 16);
            _mm512_mask_storeu_ps(dst + m, tail, simd::deinterleave(lo, hi, 0));
        }
        return;
    }
#endif
    for (int m = 0; m < count; ++m)
        dst[m] = src[m * s];
}

/// out[y·ow + x] = Σ_taps w[tap] · pad[offset[tap] + y·wq + x]: one depth-wise output plane
/// (oh × ow) from its padded stride phases (depthwise_conv2d), the taps summed in order.
inline void depthwise_taps(const float* pad, const float* w, std::span<const std::int64_t> offset,
                           int oh, int ow, int wq, float* out) noexcept {
    for (int y = 0; y < oh; ++y) {
        const float* row = pad + std::int64_t(y) * wq;
        float* dst = out + std::int64_t(y) * ow;
#if defined(__AVX512F__)
        for (int x = 0; x < ow; x += 16) {
            const __mmask16 m = simd::first_lanes(ow - x);
            __m512 a = _mm512_setzero_ps();
            for (std::size_t tap = 0; tap < offset.size(); ++tap)
                a = _mm512_fmadd_ps(_mm512_set1_ps(w[tap]),
                                    _mm512_maskz_loadu_ps(m, row + offset[tap] + x), a);
            _mm512_mask_storeu_ps(dst + x, m, a);
        }
#else
        std::fill_n(dst, ow, 0.f);
        for (std::size_t tap = 0; tap < offset.size(); ++tap)
            for (int x = 0; x < ow; ++x)
                dst[x] += w[tap] * row[offset[tap] + x];
#endif
    }
}

} // namespace detail

/// Depth-wise correlation/convolution: out[n,c] = sum_{i,j} w[c,i,j] · in[n,c, y·s−p+i, x·s−p+j]
/// (cross-correlation, zero padding, no flip; k ≤ 8). `weight` holds k×k values per channel;
/// `weight_batch_stride` is 0 when one kernel set serves every sample (SPVLoc's query kernel F̂
/// shared across panoramas) and C·k·k for per-sample kernels. No epilogue bias when null.
///
/// Each plane is copied once into zero-padded scratch split into its s×s stride phases (phase
/// (a, b) holds padded rows a, a + s, … and columns b, b + s, …, hq × wq each), so that tap (i, j)
/// of output row y reads phase (i mod s, j mod s) at row y + i/s from column j/s on: every tap
/// of a row is one contiguous (masked) vector load for any stride. Scratch is one slot per
/// group of planes.
inline void depthwise_conv2d(View4<const float> in, View4<float> out, const float* weight,
                             std::int64_t weight_batch_stride, int kernel, int stride, int padding,
                             const Epilogue& e, Workspace& ws) noexcept {
    const int c = in.shape.c, ih = in.shape.h, iw = in.shape.w, s = stride, k = kernel;
    const int oh = out.shape.h, ow = out.shape.w;
    SPVLOC_ASSERT(out.shape.c == c && out.shape.n == in.shape.n && k <= 8 && s <= 8);
    const int hq = (ih + 2 * padding + s - 1) / s, wq = (iw + 2 * padding + s - 1) / s;
    const std::int64_t phase = std::int64_t(hq) * wq;
    std::array<std::int64_t, 64> offsets{}; // per tap (i, j): its phase and shift
    for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j)
            offsets[std::size_t(i * k + j)] =
                ((i % s) * s + j % s) * phase + std::int64_t(i / s) * wq + j / s;
    const std::span<const std::int64_t> offset(offsets.data(), std::size_t(k * k));
    // Per column phase b: the first input column x0 with x0 + padding ≡ b (mod s), and where
    // it goes in the phase's row.
    std::array<int, 8> first{}, column{};
    for (int b = 0; b < s; ++b) {
        first[std::size_t(b)] = ((b - padding) % s + s) % s;
        column[std::size_t(b)] = (first[std::size_t(b)] + padding) / s;
    }
    const std::int64_t padded = std::int64_t(s) * s * phase;
    const std::int64_t slot = (padded + 15) / 16 * 16;
    const std::int64_t planes = std::int64_t(in.shape.n) * c;
    constexpr std::int64_t slots_max = 32; ///< groups enough for any team to balance
    const std::int64_t slots = std::clamp<std::int64_t>(planes, 1, slots_max);
    WorkspaceScope scope(ws);
    float* scratch = ws.alloc(std::size_t(slots * slot));
    if (out.empty())
        return;
    for_planes(slots, in.shape.plane() * ((planes + slots - 1) / slots), [&](std::int64_t group) {
        // Every plane writes the same interior positions, so the padding is zeroed once per slot.
        float* pad = scratch + group * slot;
        std::fill_n(pad, padded, 0.f);
        for (std::int64_t idx = group * planes / slots; idx < (group + 1) * planes / slots; ++idx) {
            const int n = int(idx / c), ch = int(idx % c);
            // Input row y is padded row y + padding: row q of row phase a (a counts up to s).
            for (int y = 0, a = padding % s, q = padding / s; y < ih; ++y) {
                const float* row = in.plane(n, ch) + std::int64_t(y) * iw;
                for (int b = 0; b < s; ++b) {
                    const int x0 = first[std::size_t(b)];
                    if (x0 < iw)
                        detail::copy_strided(row + x0, iw - x0, s,
                                             pad + (a * s + b) * phase + std::int64_t(q) * wq +
                                                 column[std::size_t(b)]);
                }
                if (++a == s)
                    a = 0, ++q;
            }
            float* dst = out.plane(n, ch);
            detail::depthwise_taps(pad, weight + n * weight_batch_stride + std::int64_t(ch) * k * k,
                                   offset, oh, ow, wq, dst);
            const float* res = e.residual.empty() ? nullptr : e.residual.plane(n, ch);
            apply_epilogue(dst, std::int64_t(oh) * ow, ch, e, res);
        }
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
        depthwise_conv2d(in, out, weight, 0, s.kernel, s.stride, s.padding, e, ws);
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
