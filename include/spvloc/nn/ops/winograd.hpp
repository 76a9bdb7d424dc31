// SPDX-License-Identifier: Apache-2.0
/// @file 3×3 stride-1 convolutions (zero pad 1) as Winograd F(2×2, 3×3) (Lavin & Gray 2016):
/// every 2×2 output tile costs 16 multiply-accumulates per channel pair instead of 36. The
/// input's 4×4 tiles and the outputs are transformed with AVX-512 (16 tiles of a tile row per
/// vector, or a tile row of two channels on narrow maps), and the 16 products of the
/// transformed domain are GEMMs with the transformed weights, made and packed once. Used for
/// the wide layers only (winograd_pays), where the GEMM work dominates.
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

/// Whether a convolution takes the Winograd path: 3×3, stride 1, pad 1, one group, with at
/// least 128 output and 32 input channels, where the saved GEMM work outweighs the transforms
/// (the paper network's pair stage, heads and query encoder; measured slower on the mini
/// network's 64-channel heads, benchmarks/README.md).
[[nodiscard]] constexpr bool winograd_pays(int kernel, int stride, int padding, int groups, int cin,
                                           int cout) noexcept {
    return winograd_available && kernel == 3 && stride == 1 && padding == 1 && groups == 1 &&
           cin >= 32 && cout >= 128;
}

#if defined(__AVX512F__)
namespace detail::winograd {

/// Planes per vector in the transforms: the tile row of two planes where a row has ≤ 8 tiles
/// (the pair stage's 7×15 maps), else 16 tiles of one plane's row.
[[nodiscard]] constexpr int planes_per_vector(int tw) noexcept {
    return tw <= 8 ? 2 : 1;
}

/// Lanes 2i + offset of the 32 floats (lo, hi): the even (offset 0) or odd (1) elements.
[[nodiscard]] inline __m512 deinterleave(__m512 lo, __m512 hi, int offset) noexcept {
    const __m512i even =
        _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    return _mm512_permutex2var_ps(lo, _mm512_add_epi32(even, _mm512_set1_epi32(offset)), hi);
}

/// The 16 floats of `row` (width w) from column c0 on, zero outside [0, w): the zero padding.
/// Lanes outside the row are masked off and never read, so c0 may be −1 or run past the row.
[[nodiscard]] inline __m512 load_padded(const float* row, int c0, int w) noexcept {
    const __mmask16 m = simd::first_lanes(w - c0) & ~simd::first_lanes(-c0);
    return _mm512_maskz_loadu_ps(m, row + c0);
}

/// Bᵀ·(d0, d1, d2, d3) for Bᵀ = [1 0 −1 0; 0 1 1 0; 0 −1 1 0; 0 1 0 −1], in place.
inline void input_1d(__m512 (&d)[4]) noexcept {
    const __m512 a = _mm512_sub_ps(d[0], d[2]), b = _mm512_add_ps(d[1], d[2]);
    const __m512 c = _mm512_sub_ps(d[2], d[1]), e = _mm512_sub_ps(d[1], d[3]);
    d[0] = a, d[1] = b, d[2] = c, d[3] = e;
}

/// Bᵀ·d·B of 16 tiles into v[ξ]: `row(r, x)` sets x[j] to the column-j inputs of row r of
/// every lane's tile.
template <class Row> inline void input_transform(Row&& row, __m512 (&v)[16]) noexcept {
    __m512 d[4][4]; // d[row][column]
    for (int r = 0; r < 4; ++r) {
        __m512 x[4];
        row(r, x);
        input_1d(x);
        for (int j = 0; j < 4; ++j)
            d[r][j] = x[j];
    }
    for (int j = 0; j < 4; ++j) {
        __m512 col[4] = {d[0][j], d[1][j], d[2][j], d[3][j]};
        input_1d(col);
        for (int i = 0; i < 4; ++i)
            v[4 * i + j] = col[i];
    }
}

/// V[ξ][t] of one plane's tiles (th × tw; output rows 2·ty, 2·ty + 1), read straight from the
/// h×w plane with the zero padding made by masked loads: 16 tiles of a tile row per vector,
/// or, for tw ≤ 8, the tile row of two planes at once (`next`, may be null: zero), lanes 0–7
/// the first, 8–15 the second, written to v and v_next.
inline void input_tiles(const float* src, const float* next, int h, int w, float* v, float* v_next,
                        std::int64_t xi_stride) noexcept {
    const int th = (h + 1) / 2, tw = (w + 1) / 2;
    const auto row_of = [&](const float* plane, int y) {
        return plane && y >= 0 && y < h ? plane + std::int64_t(y) * w : nullptr;
    };
    __m512 out[16];
    if (planes_per_vector(tw) == 2) {
        const __mmask16 lo = simd::first_lanes(tw), hi = __mmask16(lo << 8);
        for (int ty = 0; ty < th; ++ty) {
            input_transform(
                [&](int r, __m512(&x)[4]) {
                    const float* a = row_of(src, 2 * ty - 1 + r);
                    const float* b = row_of(next, 2 * ty - 1 + r);
                    // Columns −1… and 1… of both rows: lanes 0–7 from a, 8–15 from b.
                    const __m512 a0 = a ? load_padded(a, -1, w) : _mm512_setzero_ps();
                    const __m512 b0 = b ? load_padded(b, -1, w) : _mm512_setzero_ps();
                    const __m512 a2 = a ? load_padded(a, 1, w) : _mm512_setzero_ps();
                    const __m512 b2 = b ? load_padded(b, 1, w) : _mm512_setzero_ps();
                    x[0] = deinterleave(a0, b0, 0), x[1] = deinterleave(a0, b0, 1);
                    x[2] = deinterleave(a2, b2, 0), x[3] = deinterleave(a2, b2, 1);
                },
                out);
            for (int xi = 0; xi < 16; ++xi) {
                _mm512_mask_storeu_ps(v + xi * xi_stride + ty * tw, lo, out[xi]);
                if (next) // lane 8 lands on the second plane's first tile
                    _mm512_mask_storeu_ps(v_next + xi * xi_stride + ty * tw - 8, hi, out[xi]);
            }
        }
        return;
    }
    for (int ty = 0; ty < th; ++ty)
        for (int tx = 0; tx < tw; tx += 16) {
            input_transform(
                [&](int r, __m512(&x)[4]) {
                    const float* a = row_of(src, 2 * ty - 1 + r);
                    if (!a) {
                        for (auto& xj : x)
                            xj = _mm512_setzero_ps();
                        return;
                    }
                    const int c0 = 2 * tx - 1; // tile tx + i reads columns c0 + 2i … c0 + 2i + 3
                    const __m512 a0 = load_padded(a, c0, w), a1 = load_padded(a, c0 + 16, w);
                    const __m512 b0 = load_padded(a, c0 + 2, w), b1 = load_padded(a, c0 + 18, w);
                    x[0] = deinterleave(a0, a1, 0), x[1] = deinterleave(a0, a1, 1);
                    x[2] = deinterleave(b0, b1, 0), x[3] = deinterleave(b0, b1, 1);
                },
                out);
            const __mmask16 m = simd::first_lanes(tw - tx);
            for (int xi = 0; xi < 16; ++xi)
                _mm512_mask_storeu_ps(v + xi * xi_stride + ty * tw + tx, m, out[xi]);
        }
}

/// Aᵀ·(m0, m1, m2, m3) for Aᵀ = [1 1 1 0; 0 1 −1 −1].
inline void output_1d(const __m512 (&m)[4], __m512& y0, __m512& y1) noexcept {
    y0 = _mm512_add_ps(_mm512_add_ps(m[0], m[1]), m[2]);
    y1 = _mm512_sub_ps(_mm512_sub_ps(m[1], m[2]), m[3]);
}

/// Aᵀ·M·A of 16 tiles: `load(ξ)` gives M[ξ] of every lane's tile; `store(r, y)` takes output
/// row r (0, 1) of every tile, columns 2i and 2i + 1 of lane i interleaved (y[0]: lanes 0–7,
/// y[1]: lanes 8–15).
template <class Load, class Store>
inline void output_transform(Load&& load, Store&& store) noexcept {
    __m512 s[2][4]; // Aᵀ·M along the tile's rows: s[output row][column ξ]
    for (int j = 0; j < 4; ++j) {
        const __m512 col[4] = {load(j), load(4 + j), load(8 + j), load(12 + j)};
        output_1d(col, s[0][j], s[1][j]);
    }
    const __m512i lo = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
    const __m512i hi = _mm512_add_epi32(lo, _mm512_set1_epi32(8));
    for (int r = 0; r < 2; ++r) {
        __m512 y0, y1;
        output_1d(s[r], y0, y1);
        const __m512 y[2] = {_mm512_permutex2var_ps(y0, lo, y1),
                             _mm512_permutex2var_ps(y0, hi, y1)};
        store(r, y);
    }
}

/// The h×w output plane `dst` from its tiles' M[ξ][t] (`mt`, ξ stride xi_stride), like
/// input_tiles: 16 tiles of a tile row per vector, or for tw ≤ 8 two planes at once (`mt_next`
/// into `dst_next`; may be null).
inline void output_tiles(const float* mt, const float* mt_next, std::int64_t xi_stride, int h,
                         int w, float* dst, float* dst_next) noexcept {
    const int th = (h + 1) / 2, tw = (w + 1) / 2;
    if (planes_per_vector(tw) == 2) {
        const __mmask16 lo = simd::first_lanes(tw), hi = __mmask16(lo << 8);
        const __mmask16 cols = simd::first_lanes(w);
        for (int ty = 0; ty < th; ++ty)
            output_transform(
                [&](int xi) {
                    const __m512 a = _mm512_maskz_loadu_ps(lo, mt + xi * xi_stride + ty * tw);
                    return mt_next
                               ? _mm512_mask_loadu_ps(a, hi, mt_next + xi * xi_stride + ty * tw - 8)
                               : a;
                },
                [&](int r, const __m512(&y)[2]) {
                    const int row = 2 * ty + r;
                    if (row >= h)
                        return;
                    _mm512_mask_storeu_ps(dst + std::int64_t(row) * w, cols, y[0]);
                    if (dst_next)
                        _mm512_mask_storeu_ps(dst_next + std::int64_t(row) * w, cols, y[1]);
                });
        return;
    }
    for (int ty = 0; ty < th; ++ty)
        for (int tx = 0; tx < tw; tx += 16) {
            const __mmask16 m = simd::first_lanes(tw - tx);
            const int width = std::min(32, w - 2 * tx);
            output_transform(
                [&](int xi) {
                    return _mm512_maskz_loadu_ps(m, mt + xi * xi_stride + ty * tw + tx);
                },
                [&](int r, const __m512(&y)[2]) {
                    const int row = 2 * ty + r;
                    if (row >= h)
                        return;
                    float* d = dst + std::int64_t(row) * w + 2 * tx;
                    _mm512_mask_storeu_ps(d, simd::first_lanes(width), y[0]);
                    _mm512_mask_storeu_ps(d + 16, simd::first_lanes(width - 16), y[1]);
                });
        }
}

} // namespace detail::winograd

/// Floats of scratch (transformed input and products) per group of samples: 64 MB, enough for
/// 20 of the paper network's 40 pairs at once, whose 16 GEMMs are then wide enough to run near
/// the kernel's peak (a quarter of it was 8–15 % slower; benchmarks/README.md).
inline constexpr std::int64_t winograd_budget = std::int64_t(1) << 24;

/// out = epilogue(conv3×3(in, weight)), stride 1, pad 1, one group, by Winograd F(2×2, 3×3).
/// Samples are processed in equal groups within winograd_budget; the transformed weights are
/// made and packed at first use and kept in `ws`; planning views are skipped.
inline void conv2d_winograd(View4<const float> in, View4<float> out, const float* weight, int cin,
                            int cout, const Epilogue& e, Workspace& ws) {
    namespace wg = detail::winograd;
    const int h = in.shape.h, w = in.shape.w;
    const int th = (h + 1) / 2, tw = (w + 1) / 2;
    const std::int64_t tiles = std::int64_t(th) * tw; // per sample
    const std::int64_t per_sample = 16 * (cin + cout) * tiles;
    // Equal groups (40 samples in two of 20, not 29 + 11): every group's GEMMs stay wide.
    const int most = int(std::clamp<std::int64_t>(winograd_budget / per_sample, 1, in.shape.n));
    const int groups = (in.shape.n + most - 1) / most;
    const int group = (in.shape.n + groups - 1) / groups;
    const std::int64_t group_tiles = group * tiles;

    WorkspaceScope scope(ws);
    float* v = ws.alloc(std::size_t(16 * cin * group_tiles));
    float* m = ws.alloc(std::size_t(16 * cout * group_tiles));
    const float* u = ws.derived(weight, [&] { return winograd_weights(weight, cout, cin); });
    if (out.empty())
        return;
    std::array<const tensor::PackedA*, 16> packed{};
    for (int xi = 0; xi < 16; ++xi)
        packed[std::size_t(xi)] = ws.packed(u + std::int64_t(xi) * cout * cin, cout, cin);

    // Each task transforms `per` planes (two on narrow maps, wg::planes_per_vector).
    const int per = wg::planes_per_vector(tw);
    const int in_tasks = (cin + per - 1) / per, out_tasks = (cout + per - 1) / per;
    for (int n0 = 0; n0 < in.shape.n; n0 += group) {
        const int nb = std::min(group, in.shape.n - n0);
        const std::int64_t t_count = nb * tiles; // columns of this group's GEMMs
        // Bᵀ·d·B of every 4×4 tile, V[ξ][c][t].
        for_planes(std::int64_t(nb) * in_tasks, per * std::int64_t(h) * w, [&](std::int64_t idx) {
            const int b = int(idx / in_tasks), c = int(idx % in_tasks) * per;
            const int count = std::min(per, cin - c);
            float* vt = v + std::int64_t(c) * t_count + b * tiles;
            wg::input_tiles(in.plane(n0 + b, c), count == 2 ? in.plane(n0 + b, c + 1) : nullptr, h,
                            w, vt, vt + t_count, std::int64_t(cin) * t_count);
        });
        // The 16 products M[ξ] = U[ξ]·V[ξ], one per task.
        parallel_for(0, 16, [&](std::int64_t xi) {
            tensor::detail::gemm_serial(
                cout, 0, t_count, cin, u + xi * cout * cin, cin,
                tensor::GemmB{.data = v + xi * cin * t_count, .ld = t_count},
                m + xi * cout * t_count, t_count, false, ws.precision(), packed[std::size_t(xi)]);
        });
        // Aᵀ·M·A of every tile, then the epilogue, plane by plane.
        for_planes(std::int64_t(nb) * out_tasks, per * std::int64_t(h) * w, [&](std::int64_t idx) {
            const int b = int(idx / out_tasks), oc = int(idx % out_tasks) * per;
            const int count = std::min(per, cout - oc);
            const float* mt = m + std::int64_t(oc) * t_count + b * tiles;
            wg::output_tiles(mt, count == 2 ? mt + t_count : nullptr, std::int64_t(cout) * t_count,
                             h, w, out.plane(n0 + b, oc),
                             count == 2 ? out.plane(n0 + b, oc + 1) : nullptr);
            for (int k = 0; k < count; ++k) {
                const float* res = e.residual.empty() ? nullptr : e.residual.plane(n0 + b, oc + k);
                apply_epilogue(out.plane(n0 + b, oc + k), std::int64_t(h) * w, oc + k, e, res);
            }
        });
    }
}
#endif

} // namespace spvloc::nn
