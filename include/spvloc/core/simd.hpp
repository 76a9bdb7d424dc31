// SPDX-License-Identifier: Apache-2.0
/// @file AVX-512 helpers shared by the kernels of tensor/ (GEMM) and nn/ (epilogues).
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

} // namespace spvloc::simd
#endif
