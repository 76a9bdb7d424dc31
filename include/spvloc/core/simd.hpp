// SPDX-License-Identifier: Apache-2.0
/// @file AVX-512 helpers shared by the kernels of tensor/ (GEMM) and nn/ (epilogues,
/// Winograd, depth-wise).
#pragma once

#if defined(__AVX512F__)
#include <algorithm>
#include <cstdint>
#include <immintrin.h>

namespace spvloc::simd {

/// Mask of the first `n` of 16 float lanes: all 16 for n ≥ 16, none for n ≤ 0. The masked
/// loads and stores of a row tail use it.
[[nodiscard]] inline __mmask16 first_lanes(std::int64_t n) noexcept {
    return __mmask16((1u << std::clamp<std::int64_t>(n, 0, 16)) - 1u);
}

/// Lanes 2i + offset of the 32 floats (lo, hi): the even (offset 0) or odd (1) elements.
[[nodiscard]] inline __m512 deinterleave(__m512 lo, __m512 hi, int offset) noexcept {
    const __m512i even =
        _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    return _mm512_permutex2var_ps(lo, _mm512_add_epi32(even, _mm512_set1_epi32(offset)), hi);
}

} // namespace spvloc::simd
#endif
