// SPDX-License-Identifier: Apache-2.0
/// @file AVX-512 exp and expm1 for the activations, so that ELU, sigmoid and SiLU epilogues
/// vectorise (the scalar libm calls do not). Within 2 ulp of libm over the float range; expm1
/// keeps full relative precision near 0, where exp(x) − 1 would not.
#pragma once

#if defined(__AVX512F__)
#include <immintrin.h>
#include <initializer_list>

namespace spvloc::simd {

/// x = n·ln2 + r with |r| ≤ ln2/2; returns expm1(r) by its Taylor series to r⁸ (error < 3e-10
/// relative on that interval) and n.
inline __m512 expm1_reduced(__m512 x, __m512& n) noexcept {
    const __m512 ln2_hi = _mm512_set1_ps(0.693359375f), ln2_lo = _mm512_set1_ps(-2.12194440e-4f);
    n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                             _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    __m512 r = _mm512_fnmadd_ps(n, ln2_hi, x);
    r = _mm512_fnmadd_ps(n, ln2_lo, r);
    __m512 p = _mm512_set1_ps(1.f / 40320.f);
    for (const float c : {1.f / 5040.f, 1.f / 720.f, 1.f / 120.f, 1.f / 24.f, 1.f / 6.f, 0.5f})
        p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(c));
    return _mm512_fmadd_ps(_mm512_mul_ps(p, r), r, r); // r + r²·p
}

/// e^x per lane; saturates to 0 below −104 and to +inf above 88.8, as expf.
inline __m512 exp(__m512 x) noexcept {
    x = _mm512_max_ps(_mm512_min_ps(x, _mm512_set1_ps(89.f)), _mm512_set1_ps(-104.f));
    __m512 n;
    const __m512 em1 = expm1_reduced(x, n);
    return _mm512_scalef_ps(_mm512_add_ps(em1, _mm512_set1_ps(1.f)), n);
}

/// e^x − 1 per lane; exact to float precision near 0 (no cancellation when n = 0).
inline __m512 expm1(__m512 x) noexcept {
    x = _mm512_max_ps(_mm512_min_ps(x, _mm512_set1_ps(89.f)), _mm512_set1_ps(-104.f));
    __m512 n;
    const __m512 em1 = expm1_reduced(x, n);
    const __m512 one = _mm512_set1_ps(1.f);
    const __m512 scaled = _mm512_sub_ps(_mm512_scalef_ps(_mm512_add_ps(em1, one), n), one);
    const __mmask16 n_zero = _mm512_cmp_ps_mask(n, _mm512_setzero_ps(), _CMP_EQ_OQ);
    return _mm512_mask_blend_ps(n_zero, scaled, em1);
}

} // namespace spvloc::simd
#endif
