// SPDX-License-Identifier: Apache-2.0
/// @file 3×3 stride-1 convolutions (zero pad 1) as Winograd F(m×m, 3×3) (Lavin & Gray 2016):
/// every m×m output tile costs (m + 2)² multiply-accumulates per channel pair instead of 9·m²:
/// 16 instead of 36 for m = 2, 36 instead of 144 for m = 4. The input tiles and the outputs are
/// transformed with AVX-512 and the (m + 2)² products of the transformed domain are GEMMs with
/// the transformed weights, made and packed once. Used for the wide layers only
/// (winograd_pays), where the GEMM work dominates; winograd_tile picks m.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include <spvloc/core/assert.hpp>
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

/// Whether a convolution takes the Winograd path: 3×3, stride 1, pad 1, one group, with at
/// least 128 output and 32 input channels, where the saved GEMM work outweighs the transforms
/// (the paper network's pair stage, heads and query encoder; measured slower on the mini
/// network's 64-channel heads, benchmarks/README.md).
[[nodiscard]] constexpr bool winograd_pays(int kernel, int stride, int padding, int groups, int cin,
                                           int cout) noexcept {
    return winograd_available && kernel == 3 && stride == 1 && padding == 1 && groups == 1 &&
           cin >= 32 && cout >= 128;
}

namespace detail::winograd {

/// G of F(m×m, 3×3), the kernel transform: (m + 2)×3, interpolation points 0, ±1 (m = 2) and
/// 0, ±1, ±2 (m = 4), then ∞.
template <int M> [[nodiscard]] constexpr auto kernel_matrix() noexcept {
    if constexpr (M == 2)
        return std::array<std::array<double, 3>, 4>{
            {{1, 0, 0}, {.5, .5, .5}, {.5, -.5, .5}, {0, 0, 1}}};
    else
        return std::array<std::array<double, 3>, 6>{{{1. / 4, 0, 0},
                                                     {-1. / 6, -1. / 6, -1. / 6},
                                                     {-1. / 6, 1. / 6, -1. / 6},
                                                     {1. / 24, 1. / 12, 1. / 6},
                                                     {1. / 24, -1. / 12, 1. / 6},
                                                     {0, 0, 1}}};
}

} // namespace detail::winograd

/// The transformed kernel G·g·Gᵀ of a [out, in, 3, 3] weight, as (m + 2)² row-major out×in
/// matrices (element ξ = (m + 2)·row + column of the transformed tile), computed in double.
template <int M>
[[nodiscard]] std::vector<float> winograd_weights(const float* w, int cout, int cin) {
    constexpr int A = M + 2;
    constexpr auto G = detail::winograd::kernel_matrix<M>();
    std::vector<float> u(std::size_t(A * A) * cout * cin);
    const std::size_t plane = std::size_t(cout) * cin;
    for (std::size_t oc = 0; oc < plane; ++oc) {
        const float* g = w + oc * 9;
        double t[A][3]; // G·g
        for (int i = 0; i < A; ++i)
            for (int j = 0; j < 3; ++j)
                t[i][j] = G[i][0] * g[j] + G[i][1] * g[3 + j] + G[i][2] * g[6 + j];
        for (int i = 0; i < A; ++i) // (G·g)·Gᵀ
            for (int j = 0; j < A; ++j)
                u[(A * i + j) * plane + oc] =
                    float(t[i][0] * G[j][0] + t[i][1] * G[j][1] + t[i][2] * G[j][2]);
    }
    return u;
}

#if defined(__AVX512F__)
namespace detail::winograd {

/// Planes per vector in the transforms: the tile row of two planes where a row has ≤ 8 tiles
/// (the pair stage's 7×15 maps), else 16 tiles of one plane's row.
[[nodiscard]] constexpr int planes_per_vector(int tw) noexcept {
    return tw <= 8 ? 2 : 1;
}

/// The 16 floats of `row` (width w) from column c0 on, zero outside [0, w): the zero padding.
/// Lanes outside the row are masked off and never read, so c0 may be −1 or run past the row.
[[nodiscard]] inline __m512 load_padded(const float* row, int c0, int w) noexcept {
    const __mmask16 m = simd::first_lanes(w - c0) & ~simd::first_lanes(-c0);
    return _mm512_maskz_loadu_ps(m, row + c0);
}

/// Bᵀ·d for F(2×2, 3×3), Bᵀ = [1 0 −1 0; 0 1 1 0; 0 −1 1 0; 0 1 0 −1], and for F(4×4, 3×3),
/// Bᵀ = [4 0 −5 0 1 0; 0 −4 −4 1 1 0; 0 4 −4 −1 1 0; 0 −2 −1 2 1 0; 0 2 −1 −2 1 0;
/// 0 4 0 −5 0 1], in place.
template <int M> inline void input_1d(__m512 (&d)[M + 2]) noexcept {
    if constexpr (M == 2) {
        const __m512 a = _mm512_sub_ps(d[0], d[2]), b = _mm512_add_ps(d[1], d[2]);
        const __m512 c = _mm512_sub_ps(d[2], d[1]), e = _mm512_sub_ps(d[1], d[3]);
        d[0] = a, d[1] = b, d[2] = c, d[3] = e;
    } else {
        const __m512 two = _mm512_set1_ps(2.f), four = _mm512_set1_ps(4.f);
        const __m512 five = _mm512_set1_ps(5.f);
        const __m512 r0 = _mm512_fmadd_ps(four, d[0], _mm512_fnmadd_ps(five, d[2], d[4]));
        const __m512 r5 = _mm512_fmadd_ps(four, d[1], _mm512_fnmadd_ps(five, d[3], d[5]));
        const __m512 s = _mm512_add_ps(d[4], d[3]), t = _mm512_add_ps(d[1], d[2]);
        const __m512 u = _mm512_sub_ps(d[4], d[3]), v = _mm512_sub_ps(d[1], d[2]);
        const __m512 p = _mm512_sub_ps(d[4], d[2]), q = _mm512_sub_ps(d[3], d[1]);
        d[0] = r0, d[1] = _mm512_fnmadd_ps(four, t, s), d[2] = _mm512_fmadd_ps(four, v, u);
        d[3] = _mm512_fmadd_ps(two, q, p), d[4] = _mm512_fnmadd_ps(two, q, p), d[5] = r5;
    }
}

/// Bᵀ·d·B of 16 tiles of F(M×M, 3×3) into v[ξ]: `row(r, x)` sets x[j] to the column-j inputs
/// of row r of every lane's tile.
template <int M, class Row>
inline void input_transform(Row&& row, __m512 (&v)[(M + 2) * (M + 2)]) noexcept {
    constexpr int A = M + 2;
    __m512 d[A][A]; // d[row][column]
    for (int r = 0; r < A; ++r) {
        __m512 x[A];
        row(r, x);
        input_1d<M>(x);
        for (int j = 0; j < A; ++j)
            d[r][j] = x[j];
    }
    for (int j = 0; j < A; ++j) {
        __m512 col[A];
        for (int i = 0; i < A; ++i)
            col[i] = d[i][j];
        input_1d<M>(col);
        for (int i = 0; i < A; ++i)
            v[A * i + j] = col[i];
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
            input_transform<2>(
                [&](int r, __m512(&x)[4]) {
                    const float* a = row_of(src, 2 * ty - 1 + r);
                    const float* b = row_of(next, 2 * ty - 1 + r);
                    // Columns −1… and 1… of both rows: lanes 0–7 from a, 8–15 from b.
                    const __m512 a0 = a ? load_padded(a, -1, w) : _mm512_setzero_ps();
                    const __m512 b0 = b ? load_padded(b, -1, w) : _mm512_setzero_ps();
                    const __m512 a2 = a ? load_padded(a, 1, w) : _mm512_setzero_ps();
                    const __m512 b2 = b ? load_padded(b, 1, w) : _mm512_setzero_ps();
                    x[0] = simd::deinterleave(a0, b0, 0), x[1] = simd::deinterleave(a0, b0, 1);
                    x[2] = simd::deinterleave(a2, b2, 0), x[3] = simd::deinterleave(a2, b2, 1);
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
            input_transform<2>(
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
                    x[0] = simd::deinterleave(a0, a1, 0), x[1] = simd::deinterleave(a0, a1, 1);
                    x[2] = simd::deinterleave(b0, b1, 0), x[3] = simd::deinterleave(b0, b1, 1);
                },
                out);
            const __mmask16 m = simd::first_lanes(tw - tx);
            for (int xi = 0; xi < 16; ++xi)
                _mm512_mask_storeu_ps(v + xi * xi_stride + ty * tw + tx, m, out[xi]);
        }
}

/// Aᵀ·m for F(2×2, 3×3), Aᵀ = [1 1 1 0; 0 1 −1 −1], and for F(4×4, 3×3),
/// Aᵀ = [1 1 1 1 1 0; 0 1 −1 2 −2 0; 0 1 1 4 4 0; 0 1 −1 8 −8 1].
template <int M> inline void output_1d(const __m512 (&m)[M + 2], __m512 (&y)[M]) noexcept {
    if constexpr (M == 2) {
        y[0] = _mm512_add_ps(_mm512_add_ps(m[0], m[1]), m[2]);
        y[1] = _mm512_sub_ps(_mm512_sub_ps(m[1], m[2]), m[3]);
    } else {
        const __m512 a = _mm512_add_ps(m[1], m[2]), b = _mm512_sub_ps(m[1], m[2]);
        const __m512 c = _mm512_add_ps(m[3], m[4]), d = _mm512_sub_ps(m[3], m[4]);
        y[0] = _mm512_add_ps(_mm512_add_ps(m[0], a), c);
        y[1] = _mm512_fmadd_ps(_mm512_set1_ps(2.f), d, b);
        y[2] = _mm512_fmadd_ps(_mm512_set1_ps(4.f), c, a);
        y[3] = _mm512_add_ps(_mm512_fmadd_ps(_mm512_set1_ps(8.f), d, b), m[5]);
    }
}

/// Aᵀ·M·A of 16 tiles: `load(ξ)` gives M[ξ] of every lane's tile; `store(r, y)` takes output
/// row r (0, 1) of every tile, columns 2i and 2i + 1 of lane i interleaved (y[0]: lanes 0–7,
/// y[1]: lanes 8–15).
template <class Load, class Store>
inline void output_transform(Load&& load, Store&& store) noexcept {
    __m512 s[2][4]; // Aᵀ·M along the tile's rows: s[output row][column ξ]
    for (int j = 0; j < 4; ++j) {
        const __m512 col[4] = {load(j), load(4 + j), load(8 + j), load(12 + j)};
        __m512 y[2];
        output_1d<2>(col, y);
        s[0][j] = y[0], s[1][j] = y[1];
    }
    const __m512i lo = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
    const __m512i hi = _mm512_add_epi32(lo, _mm512_set1_epi32(8));
    for (int r = 0; r < 2; ++r) {
        __m512 y[2];
        output_1d<2>(s[r], y);
        const __m512 z[2] = {_mm512_permutex2var_ps(y[0], lo, y[1]),
                             _mm512_permutex2var_ps(y[0], hi, y[1])};
        store(r, z);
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

/// Whether F(4×4, 3×3)'s tile rows of a w-wide map are whole quads (⌈w/4⌉ a multiple of 4),
/// which its transforms (input_columns, output_columns) need.
[[nodiscard]] constexpr bool winograd_quads_fit(int w) noexcept {
    return (w + 3) / 4 % 4 == 0;
}

/// F(4×4, 3×3)'s tiles, numbered t = b·tiles + ty·tw + tx over the samples of a group (the
/// GEMMs' columns), are transformed 16 consecutive columns of one channel at a time: with tw a
/// multiple of 4, each quad of lanes (4q … 4q + 3) is 4 tiles of one tile row, and a vector is
/// one full row segment of V[ξ] or M[ξ].
template <class T> struct Quad {
    T* plane = nullptr; ///< the sample's plane of the channel; null past the last column
    int ty = 0, tx = 0; ///< the quad's tile row and first tile
};

/// The quads of columns t0 … t0 + 15 (tiles per sample `tiles`, per row `tw`); `plane(b)` gives
/// sample b's plane of the channel.
template <class T, class Plane>
[[nodiscard]] inline std::array<Quad<T>, 4> quads_of(std::int64_t t0, std::int64_t t_count,
                                                     std::int64_t tiles, int tw, Plane&& plane) {
    std::array<Quad<T>, 4> quads{};
    for (int q = 0; q < 4; ++q) {
        const std::int64_t t = t0 + 4 * q;
        if (t >= t_count)
            break;
        const std::int64_t rem = t % tiles;
        quads[std::size_t(q)] = {plane(int(t / tiles)), int(rem / tw), int(rem % tw)};
    }
    return quads;
}

/// V[ξ] columns t0 … t0 + 15 of one channel (quads_of), read straight from the h×w planes with
/// the zero padding made by masked loads, Bᵀ·d·B, stored to v + ξ·xi_stride (masked to
/// `columns`, the columns left from t0).
inline void input_columns(const std::array<Quad<const float>, 4>& quads, int h, int w, float* v,
                          std::int64_t xi_stride, std::int64_t columns) noexcept {
    // x[j], lanes 4q + t: element 4·t + j mod 4 of quad q's load at column 4·tx − 1 (j < 4) or
    // 4·tx + 3 (j ≥ 4), tile tx + t reading columns 4·(tx + t) − 1 … 4·(tx + t) + 4.
    const __m512i tile = _mm512_setr_epi32(0, 4, 8, 12, 0, 4, 8, 12, 0, 4, 8, 12, 0, 4, 8, 12);
    __m512i idx[4];
    for (int k = 0; k < 4; ++k)
        idx[k] = _mm512_add_epi32(tile, _mm512_set1_epi32(k));
    __m512 out[36];
    input_transform<4>(
        [&](int r, __m512(&x)[6]) {
            for (auto& xj : x)
                xj = _mm512_setzero_ps();
            for (int q = 0; q < 4; ++q) {
                const auto& qd = quads[std::size_t(q)];
                const int y = 4 * qd.ty - 1 + r;
                if (!qd.plane || y < 0 || y >= h)
                    continue;
                const float* row = qd.plane + std::int64_t(y) * w;
                const __m512 lo = load_padded(row, 4 * qd.tx - 1, w);
                const __m512 hi = load_padded(row, 4 * qd.tx + 3, w);
                const __mmask16 lanes = __mmask16(0xF << (4 * q));
                for (int j = 0; j < 6; ++j)
                    x[j] = _mm512_mask_permutexvar_ps(x[j], lanes, idx[j % 4], j < 4 ? lo : hi);
            }
        },
        out);
    const __mmask16 m = simd::first_lanes(columns);
    for (int xi = 0; xi < 36; ++xi)
        _mm512_mask_storeu_ps(v + xi * xi_stride, m, out[xi]);
}

/// The outputs of columns t0 … t0 + 15 of one channel (quads_of, the planes are the output's)
/// from M[ξ] at mt + ξ·xi_stride (`columns` left from t0): Aᵀ·M·A, each quad's 4 tiles written
/// as 4 rows of 16 columns.
inline void output_columns(const float* mt, std::int64_t xi_stride, std::int64_t columns,
                           const std::array<Quad<float>, 4>& quads, int h, int w) noexcept {
    const __mmask16 m = simd::first_lanes(columns);
    __m512 s[4][6]; // Aᵀ·M along the tiles' columns: s[output row][column ξ]
    for (int j = 0; j < 6; ++j) {
        __m512 col[6], y[4];
        for (int i = 0; i < 6; ++i)
            col[i] = _mm512_maskz_loadu_ps(m, mt + (6 * i + j) * xi_stride);
        output_1d<4>(col, y);
        for (int r = 0; r < 4; ++r)
            s[r][j] = y[r];
    }
    for (int r = 0; r < 4; ++r) {
        __m512 y[4]; // y[c], lane 4q + t: column c of output row r of tile t of quad q
        output_1d<4>(s[r], y);
        // Transpose each quad's 4×4 (lane 4q + t of y[c] → element 4t + c of o[q]) in two
        // rounds of two-source permutes: columns 0 and 1 (e01, f01) and 2 and 3 (e23, f23) of two
        // quads interleaved, then the two column pairs of each quad.
        const __m512i pairs =
            _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
        const __m512i quad =
            _mm512_setr_epi32(0, 1, 16, 17, 2, 3, 18, 19, 4, 5, 20, 21, 6, 7, 22, 23);
        const __m512i eight = _mm512_set1_epi32(8);
        const __m512i pairs_hi = _mm512_add_epi32(pairs, eight),
                      quad_odd = _mm512_add_epi32(quad, eight);
        const __m512 e01 = _mm512_permutex2var_ps(y[0], pairs, y[1]); // quads 0, 1
        const __m512 e23 = _mm512_permutex2var_ps(y[2], pairs, y[3]);
        const __m512 f01 = _mm512_permutex2var_ps(y[0], pairs_hi, y[1]); // quads 2, 3
        const __m512 f23 = _mm512_permutex2var_ps(y[2], pairs_hi, y[3]);
        const __m512 o[4] = {
            _mm512_permutex2var_ps(e01, quad, e23), _mm512_permutex2var_ps(e01, quad_odd, e23),
            _mm512_permutex2var_ps(f01, quad, f23), _mm512_permutex2var_ps(f01, quad_odd, f23)};
        for (int q = 0; q < 4; ++q) {
            const auto& qd = quads[std::size_t(q)];
            const int row = 4 * qd.ty + r;
            if (qd.plane && row < h)
                _mm512_mask_storeu_ps(qd.plane + std::int64_t(row) * w + 4 * qd.tx,
                                      simd::first_lanes(w - 4 * qd.tx), o[q]);
        }
    }
}

} // namespace detail::winograd

/// Floats of scratch (transformed input and products) per group of samples: 64 MB, enough for
/// 20 of the paper network's 40 pairs at once with m = 2, whose GEMMs are then wide enough to
/// run near the kernel's peak (a quarter of it was 8–15 % slower; benchmarks/README.md).
inline constexpr std::int64_t winograd_budget = std::int64_t(1) << 24;

/// out = epilogue(conv3×3(in, weight)), stride 1, pad 1, one group, by Winograd F(M×M, 3×3)
/// (M = 4 needs a multiple of 4 tiles per row, winograd_tile). Samples are processed in equal
/// groups within winograd_budget; the transformed weights are made and packed at first use and
/// kept in `ws`; planning views are skipped.
template <int M>
void conv2d_winograd(View4<const float> in, View4<float> out, const float* weight, int cin,
                     int cout, const Epilogue& e, Workspace& ws) {
    namespace wg = detail::winograd;
    constexpr int products = (M + 2) * (M + 2);
    const int h = in.shape.h, w = in.shape.w;
    const int th = (h + M - 1) / M, tw = (w + M - 1) / M;
    SPVLOC_ASSERT(M == 2 || wg::winograd_quads_fit(w));
    const std::int64_t tiles = std::int64_t(th) * tw; // per sample
    const std::int64_t per_sample = products * (cin + cout) * tiles;
    // Equal groups (40 samples in two of 20, not 29 + 11): every group's GEMMs stay wide.
    const int most = int(std::clamp<std::int64_t>(winograd_budget / per_sample, 1, in.shape.n));
    const int groups = (in.shape.n + most - 1) / most;
    const int group = (in.shape.n + groups - 1) / groups;
    const std::int64_t group_tiles = group * tiles;

    WorkspaceScope scope(ws);
    float* v = ws.alloc(std::size_t(products * cin * group_tiles));
    float* m = ws.alloc(std::size_t(products * cout * group_tiles));
    const float* u = ws.derived(weight, M, [&] { return winograd_weights<M>(weight, cout, cin); });
    if (out.empty())
        return;
    std::array<const tensor::PackedA*, products> packed{};
    for (int xi = 0; xi < products; ++xi)
        packed[std::size_t(xi)] = ws.packed(u + std::int64_t(xi) * cout * cin, cout, cin);

    for (int n0 = 0; n0 < in.shape.n; n0 += group) {
        const int nb = std::min(group, in.shape.n - n0);
        const std::int64_t t_count = nb * tiles; // columns of this group's GEMMs
        const std::int64_t v_stride = cin * t_count, m_stride = cout * t_count; // per ξ
        const auto epilogue = [&](int b, int oc) {
            const float* res = e.residual.empty() ? nullptr : e.residual.plane(n0 + b, oc);
            apply_epilogue(out.plane(n0 + b, oc), std::int64_t(h) * w, oc, e, res);
        };
        if constexpr (M == 2) {
            // Bᵀ·d·B of every tile, V[ξ][c][t], `per` planes per task (wg::planes_per_vector).
            const int per = wg::planes_per_vector(tw);
            const int in_tasks = (cin + per - 1) / per;
            for_planes(std::int64_t(nb) * in_tasks, per * std::int64_t(h) * w,
                       [&](std::int64_t idx) {
                           const int b = int(idx / in_tasks), c = int(idx % in_tasks) * per;
                           const int count = std::min(per, cin - c);
                           float* vt = v + std::int64_t(c) * t_count + b * tiles;
                           wg::input_tiles(in.plane(n0 + b, c),
                                           count == 2 ? in.plane(n0 + b, c + 1) : nullptr, h, w, vt,
                                           vt + t_count, v_stride);
                       });
        } else {
            // Bᵀ·d·B of every tile, V[ξ][c][t], one channel per task.
            for_planes(cin, std::int64_t(nb) * h * w, [&](std::int64_t c) {
                for (std::int64_t t0 = 0; t0 < t_count; t0 += 16)
                    wg::input_columns(
                        wg::quads_of<const float>(t0, t_count, tiles, tw,
                                                  [&](int b) { return in.plane(n0 + b, int(c)); }),
                        h, w, v + c * t_count + t0, v_stride, t_count - t0);
            });
        }
        // The products M[ξ] = U[ξ]·V[ξ], one per task.
        parallel_for(0, products, [&](std::int64_t xi) {
            tensor::detail::gemm_serial(cout, 0, t_count, cin, u + xi * cout * cin, cin,
                                        tensor::GemmB{.data = v + xi * v_stride, .ld = t_count},
                                        m + xi * m_stride, t_count, false, ws.precision(),
                                        packed[std::size_t(xi)]);
        });
        // Aᵀ·M·A of every tile, then the epilogue, plane by plane.
        if constexpr (M == 2) {
            const int per = wg::planes_per_vector(tw);
            const int out_tasks = (cout + per - 1) / per;
            for_planes(std::int64_t(nb) * out_tasks, per * std::int64_t(h) * w,
                       [&](std::int64_t idx) {
                           const int b = int(idx / out_tasks), oc = int(idx % out_tasks) * per;
                           const int count = std::min(per, cout - oc);
                           const float* mt = m + std::int64_t(oc) * t_count + b * tiles;
                           wg::output_tiles(mt, count == 2 ? mt + t_count : nullptr, m_stride, h, w,
                                            out.plane(n0 + b, oc),
                                            count == 2 ? out.plane(n0 + b, oc + 1) : nullptr);
                           for (int k = 0; k < count; ++k)
                               epilogue(b, oc + k);
                       });
        } else {
            for_planes(cout, std::int64_t(nb) * h * w, [&](std::int64_t oc) {
                for (std::int64_t t0 = 0; t0 < t_count; t0 += 16)
                    wg::output_columns(
                        m + oc * t_count + t0, m_stride, t_count - t0,
                        wg::quads_of<float>(t0, t_count, tiles, tw,
                                            [&](int b) { return out.plane(n0 + b, int(oc)); }),
                        h, w);
                for (int b = 0; b < nb; ++b)
                    epilogue(b, int(oc));
            });
        }
    }
}

/// The tile size m of F(m×m, 3×3) for n samples of an h×w map: 4 where a tile row is a
/// multiple of 4 tiles (w ≤ 16 as on the pair stage's 7×15 maps, 29–32, …; other widths waste
/// lanes), its GEMMs have at least one panel of the blocked kernel's columns (64; narrower ones
/// run on Eigen's path, slower than F(2×2)'s four times wider ones) and multiply in fp32; else
/// 2. In bf16, F(4×4)'s larger transform coefficients (up to 5 in, 8 out) doubled the rounding
/// error of the operands (the paper network's x1 stage 1.4 → 2.7 %, against the 3 % bound).
[[nodiscard]] constexpr int winograd_tile(int n, int h, int w,
                                          tensor::GemmPrecision precision) noexcept {
    const std::int64_t columns = std::int64_t(n) * ((h + 3) / 4) * ((w + 3) / 4);
    return precision == tensor::GemmPrecision::fp32 && detail::winograd::winograd_quads_fit(w) &&
                   columns >= tensor::detail::avx512::nr
               ? 4
               : 2;
}

/// out = epilogue(conv3×3(in, weight)) by Winograd with the tile size winograd_tile picks;
/// planning reserves the scratch of either, since the precision may change after it.
inline void conv2d_winograd(View4<const float> in, View4<float> out, const float* weight, int cin,
                            int cout, const Epilogue& e, Workspace& ws) {
    if (ws.planning()) {
        conv2d_winograd<2>(in, out, weight, cin, cout, e, ws);
        conv2d_winograd<4>(in, out, weight, cin, cout, e, ws);
    } else if (winograd_tile(in.shape.n, in.shape.h, in.shape.w, ws.precision()) == 4) {
        conv2d_winograd<4>(in, out, weight, cin, cout, e, ws);
    } else {
        conv2d_winograd<2>(in, out, weight, cin, cout, e, ws);
    }
}
#endif

} // namespace spvloc::nn
