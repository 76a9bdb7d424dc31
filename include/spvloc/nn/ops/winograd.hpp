// SPDX-License-Identifier: Apache-2.0
/// @file 3×3 stride-1 convolutions (zero pad 1) as Winograd F(2×2, 3×3) (Lavin & Gray 2016):
/// every 2×2 output tile costs 16 multiply-accumulates per channel pair instead of 36. The
/// input's 4×4 tiles and the outputs are transformed with AVX-512 (16 tiles per vector), and
/// the 16 products of the transformed domain are GEMMs with the transformed weights, packed
/// once. Used for the wide layers only (winograd_pays), where the GEMM work dominates.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include <spvloc/core/parallel.hpp>
#include <spvloc/core/simd.hpp>
#include <spvloc/nn/ops/pointwise.hpp>
#include <spvloc/nn/workspace.hpp>
#include <spvloc/tensor/gemm.hpp>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace spvloc::nn {

/// Whether this build has the vectorised Winograd path (AVX-512).
inline constexpr bool winograd_available =
#if defined(__AVX512F__)
    true;
#else
    false;
#endif

/// The transformed kernel G·g·Gᵀ of a [out, in, 3, 3] weight, as 16 row-major out×in matrices
/// (element ξ = 4·row + column of the 4×4 transformed tile), G = [1 0 0; ½ ½ ½; ½ −½ ½; 0 0 1].
[[nodiscard]] inline std::vector<float> winograd_weights(const float* w, int cout, int cin) {
    std::vector<float> u(std::size_t(16) * cout * cin);
    const std::size_t plane = std::size_t(cout) * cin;
    for (std::size_t oc = 0; oc < plane; ++oc) {
        const float* g = w + oc * 9;
        float t[4][3]; // G·g
        for (int j = 0; j < 3; ++j) {
            t[0][j] = g[j];
            t[1][j] = 0.5f * (g[j] + g[3 + j] + g[6 + j]);
            t[2][j] = 0.5f * (g[j] - g[3 + j] + g[6 + j]);
            t[3][j] = g[6 + j];
        }
        for (int i = 0; i < 4; ++i) { // (G·g)·Gᵀ
            const float a = t[i][0], b = t[i][1], c = t[i][2];
            u[(4 * i + 0) * plane + oc] = a;
            u[(4 * i + 1) * plane + oc] = 0.5f * (a + b + c);
            u[(4 * i + 2) * plane + oc] = 0.5f * (a - b + c);
            u[(4 * i + 3) * plane + oc] = c;
        }
    }
    return u;
}

/// Whether a convolution takes the Winograd path: 3×3, stride 1, pad 1, one group, and wide
/// enough (≥ 128 channels in and out) that the saved GEMM work outweighs the transforms: on
/// the mini network's 64-channel heads it was slower (benchmarks/README.md).
[[nodiscard]] constexpr bool winograd_pays(int kernel, int stride, int padding, int groups, int cin,
                                           int cout) noexcept {
    return winograd_available && kernel == 3 && stride == 1 && padding == 1 && groups == 1 &&
           cin >= 128 && cout >= 128;
}

#if defined(__AVX512F__)
namespace detail::winograd {

/// Lanes 2i + offset of the 32 floats (lo, hi): the even (offset 0) or odd (1) elements.
[[nodiscard]] inline __m512 deinterleave(__m512 lo, __m512 hi, int offset) noexcept {
    const __m512i even =
        _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    return _mm512_permutex2var_ps(lo, _mm512_add_epi32(even, _mm512_set1_epi32(offset)), hi);
}

/// Bᵀ·(d0, d1, d2, d3) for Bᵀ = [1 0 −1 0; 0 1 1 0; 0 −1 1 0; 0 1 0 −1], in place.
inline void input_1d(__m512 (&d)[4]) noexcept {
    const __m512 a = _mm512_sub_ps(d[0], d[2]), b = _mm512_add_ps(d[1], d[2]);
    const __m512 c = _mm512_sub_ps(d[2], d[1]), e = _mm512_sub_ps(d[1], d[3]);
    d[0] = a, d[1] = b, d[2] = c, d[3] = e;
}

/// V[ξ][t0 + i] for the 16 tiles i of one tile row (count valid): the padded plane `src`
/// (row pitch wp) holds tile i's 4×4 input at rows 0..3, columns 2i..2i+3.
inline void input_tiles(const float* src, std::int64_t wp, int count, float* v,
                        std::int64_t xi_stride) noexcept {
    const __mmask16 m = simd::first_lanes(count);
    __m512 d[4][4]; // d[row][column] for 16 tiles
    for (int r = 0; r < 4; ++r) {
        const float* row = src + r * wp;
        const __m512 a0 = _mm512_loadu_ps(row), a1 = _mm512_loadu_ps(row + 16);
        const __m512 b0 = _mm512_loadu_ps(row + 2), b1 = _mm512_loadu_ps(row + 18);
        __m512 x[4] = {deinterleave(a0, a1, 0), deinterleave(a0, a1, 1), deinterleave(b0, b1, 0),
                       deinterleave(b0, b1, 1)};
        input_1d(x);
        for (int j = 0; j < 4; ++j)
            d[r][j] = x[j];
    }
    for (int j = 0; j < 4; ++j) {
        __m512 col[4] = {d[0][j], d[1][j], d[2][j], d[3][j]};
        input_1d(col);
        for (int i = 0; i < 4; ++i)
            _mm512_mask_storeu_ps(v + (4 * i + j) * xi_stride, m, col[i]);
    }
}

/// Aᵀ·(m0, m1, m2, m3) for Aᵀ = [1 1 1 0; 0 1 −1 −1].
inline void output_1d(const __m512 (&m)[4], __m512& y0, __m512& y1) noexcept {
    y0 = _mm512_add_ps(_mm512_add_ps(m[0], m[1]), m[2]);
    y1 = _mm512_sub_ps(_mm512_sub_ps(m[1], m[2]), m[3]);
}

/// The 2×2 outputs of 16 tiles (count valid) from M[ξ][t0 + i], written to rows `rows` (1 or
/// 2) of `dst` (pitch ow) at columns 2i, 2i + 1 (width columns in all).
inline void output_tiles(const float* mt, std::int64_t xi_stride, int count, float* dst,
                         std::int64_t ow, int width, int rows) noexcept {
    const __mmask16 m = simd::first_lanes(count);
    __m512 s[2][4]; // Aᵀ·M along the tile's rows: s[output row][column ξ]
    for (int j = 0; j < 4; ++j) {
        const __m512 col[4] = {_mm512_maskz_loadu_ps(m, mt + (0 + j) * xi_stride),
                               _mm512_maskz_loadu_ps(m, mt + (4 + j) * xi_stride),
                               _mm512_maskz_loadu_ps(m, mt + (8 + j) * xi_stride),
                               _mm512_maskz_loadu_ps(m, mt + (12 + j) * xi_stride)};
        output_1d(col, s[0][j], s[1][j]);
    }
    const __m512i lo = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
    const __m512i hi = _mm512_add_epi32(lo, _mm512_set1_epi32(8));
    for (int r = 0; r < rows; ++r) {
        __m512 y0, y1;
        output_1d(s[r], y0, y1);
        float* row = dst + r * ow;
        const int n0 = std::min(width, 16), n1 = std::max(0, std::min(width - 16, 16));
        _mm512_mask_storeu_ps(row, simd::first_lanes(n0), _mm512_permutex2var_ps(y0, lo, y1));
        if (n1 > 0)
            _mm512_mask_storeu_ps(row + 16, simd::first_lanes(n1),
                                  _mm512_permutex2var_ps(y0, hi, y1));
    }
}

} // namespace detail::winograd

/// Floats of scratch (padded input, transformed input, products) per group of samples: 64 MB,
/// enough for 20 of the paper network's 40 pairs at once, whose 16 GEMMs are then wide enough
/// to run near the kernel's peak (a quarter of it was 8–15 % slower; benchmarks/README.md).
inline constexpr std::int64_t winograd_budget = std::int64_t(1) << 24;

/// out = epilogue(conv3×3(in, weight)), stride 1, pad 1, one group, by Winograd F(2×2, 3×3).
/// Samples are processed in equal groups within winograd_budget; the transformed weights are
/// made and packed at first use and kept in `ws`; planning views are skipped.
inline void conv2d_winograd(View4<const float> in, View4<float> out, const float* weight, int cin,
                            int cout, const Epilogue& e, Workspace& ws) {
    namespace wg = detail::winograd;
    const int h = in.shape.h, w = in.shape.w;
    const int th = (h + 1) / 2, tw = (w + 1) / 2;
    const int hp = 2 * th + 2, wp = 2 * tw + 2;
    const std::int64_t tiles = std::int64_t(th) * tw; // per sample
    const std::int64_t per_sample = std::int64_t(cin) * hp * wp + 16 * (cin + cout) * tiles;
    // Equal groups (40 samples in two of 20, not 29 + 11): every group's GEMMs stay wide.
    const int most = int(std::clamp<std::int64_t>(winograd_budget / per_sample, 1, in.shape.n));
    const int groups = (in.shape.n + most - 1) / most;
    const int group = (in.shape.n + groups - 1) / groups;
    const std::int64_t group_tiles = group * tiles;

    WorkspaceScope scope(ws);
    constexpr int slack = 48; // the last tile row's vector loads read past the plane
    float* xpad = ws.alloc(std::size_t(std::int64_t(group) * cin * hp * wp + slack));
    float* v = ws.alloc(std::size_t(16 * cin * group_tiles));
    float* m = ws.alloc(std::size_t(16 * cout * group_tiles));
    const float* u = ws.derived(weight, [&] { return winograd_weights(weight, cout, cin); });
    if (out.empty())
        return;
    std::array<const tensor::PackedA*, 16> packed{};
    for (int xi = 0; xi < 16; ++xi)
        packed[std::size_t(xi)] = ws.packed(u + std::int64_t(xi) * cout * cin, cout, cin);
    std::fill_n(xpad + std::int64_t(group) * cin * hp * wp, slack, 0.f);

    for (int n0 = 0; n0 < in.shape.n; n0 += group) {
        const int nb = std::min(group, in.shape.n - n0);
        const std::int64_t t_count = nb * tiles; // columns of this group's GEMMs
        // Zero-padded copy (interior at row 1, column 1; only the border is zeroed), then
        // Bᵀ·d·B of every 4×4 tile.
        for_planes(std::int64_t(nb) * cin, std::int64_t(hp) * wp, [&](std::int64_t idx) {
            const int b = int(idx / cin), c = int(idx % cin);
            const float* src = in.plane(n0 + b, c);
            float* pad = xpad + idx * hp * wp;
            std::fill_n(pad, wp, 0.f);
            for (int y = 0; y < h; ++y) {
                float* row = pad + (y + 1) * std::int64_t(wp);
                row[0] = 0.f;
                std::copy_n(src + std::int64_t(y) * w, w, row + 1);
                std::fill(row + w + 1, row + wp, 0.f);
            }
            std::fill(pad + (h + 1) * std::int64_t(wp), pad + std::int64_t(hp) * wp, 0.f);
            float* vt = v + std::int64_t(c) * t_count + b * tiles;
            for (int ty = 0; ty < th; ++ty)
                for (int tx = 0; tx < tw; tx += 16)
                    wg::input_tiles(pad + 2 * ty * std::int64_t(wp) + 2 * tx, wp,
                                    std::min(16, tw - tx), vt + std::int64_t(ty) * tw + tx,
                                    std::int64_t(cin) * t_count);
        });
        // The 16 products M[ξ] = U[ξ]·V[ξ], one per task.
        parallel_for(0, 16, [&](std::int64_t xi) {
            tensor::detail::gemm_serial(
                cout, 0, t_count, cin, u + xi * cout * cin, cin,
                tensor::GemmB{.data = v + xi * cin * t_count, .ld = t_count},
                m + xi * cout * t_count, t_count, false, ws.precision(), packed[std::size_t(xi)]);
        });
        // Aᵀ·M·A of every tile, then the epilogue, plane by plane.
        for_planes(std::int64_t(nb) * cout, std::int64_t(h) * w, [&](std::int64_t idx) {
            const int b = int(idx / cout), oc = int(idx % cout);
            float* dst = out.plane(n0 + b, oc);
            const float* mt = m + std::int64_t(oc) * t_count + b * tiles;
            for (int ty = 0; ty < th; ++ty)
                for (int tx = 0; tx < tw; tx += 16)
                    wg::output_tiles(mt + std::int64_t(ty) * tw + tx, std::int64_t(cout) * t_count,
                                     std::min(16, tw - tx), dst + 2 * ty * std::int64_t(w) + 2 * tx,
                                     w, std::min(32, w - 2 * tx), std::min(2, h - 2 * ty));
            const float* res = e.residual.empty() ? nullptr : e.residual.plane(n0 + b, oc);
            apply_epilogue(dst, std::int64_t(h) * w, oc, e, res);
        });
    }
}
#endif

} // namespace spvloc::nn
