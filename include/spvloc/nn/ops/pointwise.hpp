// SPDX-License-Identifier: Apache-2.0
/// @file Activations, BatchNorm inference affine, residual add, broadcasts and the epilogue that
/// convolutions fuse into their output pass.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <spvloc/core/parallel.hpp>
#include <spvloc/core/simd.hpp>
#include <spvloc/nn/ops/simd_math.hpp>
#include <spvloc/tensor/view.hpp>

namespace spvloc::nn {

using tensor::Shape4;
using tensor::View4;

/// Elementwise non-linearities of the SPVLoc graph (ELU with alpha = 1, as torch's default).
enum class Activation { none, relu, silu, elu, sigmoid, tanh };

/// act(x), with PyTorch's formulas.
template <Activation A> [[nodiscard]] inline float activate(float x) noexcept {
    if constexpr (A == Activation::relu)
        return x > 0.f ? x : 0.f;
    else if constexpr (A == Activation::silu)
        return x / (1.f + std::exp(-x));
    else if constexpr (A == Activation::elu)
        return x > 0.f ? x : std::expm1(x);
    else if constexpr (A == Activation::sigmoid)
        return 1.f / (1.f + std::exp(-x));
    else if constexpr (A == Activation::tanh)
        return std::tanh(x);
    else
        return x;
}

/// Where a residual is added relative to the activation.
enum class Residual {
    before_act, ///< act(conv + x): ResNet's BasicBlock
    after_act   ///< act(conv) + x: torchvision's (Fused)MBConv, whose block ends in its act
};

/// What a convolution or linear layer does to each output value v of channel c, in order:
/// v += bias[c]; the residual (before or after) v = act(v); v = v * scale[c] + shift[c] (the
/// BatchNorm that SPVLoc's ConvBlock applies after its ELU). Null pointers / empty views skip
/// a step.
struct Epilogue {
    const float* bias = nullptr;
    View4<const float> residual{};
    Activation act = Activation::none;
    const float* scale = nullptr;
    const float* shift = nullptr;
    Residual residual_order = Residual::before_act;
};

/// Calls fn(i) for the `count` planes of `plane_size` elements each; in parallel only when
/// the total is big enough to pay for a parallel loop, in chunks of at least ~16K elements.
template <class Fn> void for_planes(std::int64_t count, std::int64_t plane_size, Fn&& fn) {
    constexpr std::int64_t min_parallel = std::int64_t(1) << 15, min_chunk = std::int64_t(1) << 14;
    if (count * plane_size < min_parallel || count == 1) {
        for (std::int64_t i = 0; i < count; ++i)
            fn(i);
        return;
    }
    parallel_for(0, count, fn,
                 std::max<std::int64_t>(1, min_chunk / std::max<std::int64_t>(plane_size, 1)));
}

namespace detail {
#if defined(__AVX512F__)
/// True for the activations with a 16-lane form (tanh stays scalar: only the layout head's
/// three output channels use it).
template <Activation A> inline constexpr bool has_vector_form = A != Activation::tanh;

/// act(x) on 16 lanes, the same formulas as activate<A>.
template <Activation A> [[nodiscard]] inline __m512 activate_lanes(__m512 x) noexcept {
    const __m512 zero = _mm512_setzero_ps(), one = _mm512_set1_ps(1.f);
    if constexpr (A == Activation::relu)
        return _mm512_max_ps(x, zero);
    else if constexpr (A == Activation::silu)
        return _mm512_div_ps(x, _mm512_add_ps(one, simd::exp(_mm512_sub_ps(zero, x))));
    else if constexpr (A == Activation::elu)
        return _mm512_mask_blend_ps(_mm512_cmp_ps_mask(x, zero, _CMP_GT_OQ),
                                    simd::expm1(_mm512_min_ps(x, zero)), x);
    else if constexpr (A == Activation::sigmoid)
        return _mm512_div_ps(one, _mm512_add_ps(one, simd::exp(_mm512_sub_ps(zero, x))));
    else
        return x;
}
#endif

template <Activation A>
inline void epilogue_plane(float* v, std::int64_t count, float bias, const float* residual,
                           bool residual_after, const float* scale, const float* shift) noexcept {
    const float s = scale ? *scale : 1.f;
    const float t = shift ? *shift : 0.f;
    const float* before = residual_after ? nullptr : residual;
    const float* after = residual_after ? residual : nullptr;
    std::int64_t i = 0;
#if defined(__AVX512F__)
    if constexpr (has_vector_form<A>) {
        const __m512 vb = _mm512_set1_ps(bias), vs = _mm512_set1_ps(s), vt = _mm512_set1_ps(t);
        for (; i < count; i += 16) {
            const __mmask16 m = simd::first_lanes(count - i);
            __m512 x = _mm512_add_ps(_mm512_maskz_loadu_ps(m, v + i), vb);
            if (before)
                x = _mm512_add_ps(x, _mm512_maskz_loadu_ps(m, before + i));
            x = activate_lanes<A>(x);
            if (after)
                x = _mm512_add_ps(x, _mm512_maskz_loadu_ps(m, after + i));
            _mm512_mask_storeu_ps(v + i, m, _mm512_fmadd_ps(x, vs, vt));
        }
    }
#endif
    for (; i < count; ++i) {
        float x = v[i] + bias;
        if (before)
            x += before[i];
        x = activate<A>(x);
        if (after)
            x += after[i];
        v[i] = x * s + t;
    }
}
} // namespace detail

/// Applies `e` to a `count`-element run of channel `c` (residual run `res`, may be null).
inline void apply_epilogue(float* v, std::int64_t count, int c, const Epilogue& e,
                           const float* res) noexcept {
    const float b = e.bias ? e.bias[c] : 0.f;
    const float* sc = e.scale ? e.scale + c : nullptr;
    const float* sh = e.shift ? e.shift + c : nullptr;
    const bool ra = e.residual_order == Residual::after_act;
    switch (e.act) {
    case Activation::none:
        detail::epilogue_plane<Activation::none>(v, count, b, res, ra, sc, sh);
        break;
    case Activation::relu:
        detail::epilogue_plane<Activation::relu>(v, count, b, res, ra, sc, sh);
        break;
    case Activation::silu:
        detail::epilogue_plane<Activation::silu>(v, count, b, res, ra, sc, sh);
        break;
    case Activation::elu:
        detail::epilogue_plane<Activation::elu>(v, count, b, res, ra, sc, sh);
        break;
    case Activation::sigmoid:
        detail::epilogue_plane<Activation::sigmoid>(v, count, b, res, ra, sc, sh);
        break;
    case Activation::tanh:
        detail::epilogue_plane<Activation::tanh>(v, count, b, res, ra, sc, sh);
        break;
    }
}

/// Applies `e` in place to every plane of `x` (parallel over planes).
inline void apply_epilogue(View4<float> x, const Epilogue& e) noexcept {
    if (x.empty())
        return;
    const int c = x.shape.c;
    for_planes(std::int64_t(x.shape.n) * c, x.shape.plane(), [&](std::int64_t i) {
        const int n = int(i / c), ch = int(i % c);
        const float* res = e.residual.empty() ? nullptr : e.residual.plane(n, ch);
        apply_epilogue(x.plane(n, ch), x.shape.plane(), ch, e, res);
    });
}

/// out = act(in) elementwise, then the optional per-channel affine of `e` (in may equal out).
inline void pointwise(View4<const float> in, View4<float> out, const Epilogue& e) noexcept {
    if (out.empty())
        return;
    SPVLOC_ASSERT(in.shape == out.shape);
    const int c = out.shape.c;
    for_planes(std::int64_t(out.shape.n) * c, out.shape.plane(), [&](std::int64_t i) {
        const int n = int(i / c), ch = int(i % c);
        const float* src = in.plane(n, ch);
        float* dst = out.plane(n, ch);
        if (src != dst)
            for (std::int64_t k = 0; k < out.shape.plane(); ++k)
                dst[k] = src[k];
        const float* res = e.residual.empty() ? nullptr : e.residual.plane(n, ch);
        apply_epilogue(dst, out.shape.plane(), ch, e, res);
    });
}

/// The broadcast operations of the correlation module.
enum class Broadcast { mul, sub };

/// out[n,c,:,:] = in[n,c,:,:] (*|-) vec[c] for a per-channel vector shared by every sample.
inline void broadcast_channels(View4<const float> in, const float* vec, Broadcast op,
                               View4<float> out) noexcept {
    if (out.empty())
        return;
    SPVLOC_ASSERT(in.shape == out.shape);
    const int c = out.shape.c;
    for_planes(std::int64_t(out.shape.n) * c, out.shape.plane(), [&](std::int64_t i) {
        const int n = int(i / c), ch = int(i % c);
        const float* src = in.plane(n, ch);
        float* dst = out.plane(n, ch);
        const float v = vec[ch];
        if (op == Broadcast::mul)
            for (std::int64_t k = 0; k < out.shape.plane(); ++k)
                dst[k] = src[k] * v;
        else
            for (std::int64_t k = 0; k < out.shape.plane(); ++k)
                dst[k] = src[k] - v;
    });
}

/// out = a + b elementwise (shapes equal).
inline void add(View4<const float> a, View4<const float> b, View4<float> out) noexcept {
    if (out.empty())
        return;
    SPVLOC_ASSERT(a.shape == out.shape && b.shape == out.shape);
    const int c = out.shape.c;
    for_planes(std::int64_t(out.shape.n) * c, out.shape.plane(), [&](std::int64_t i) {
        const int n = int(i / c), ch = int(i % c);
        const float* pa = a.plane(n, ch);
        const float* pb = b.plane(n, ch);
        float* po = out.plane(n, ch);
        for (std::int64_t k = 0; k < out.shape.plane(); ++k)
            po[k] = pa[k] + pb[k];
    });
}

/// Copies `in` into `out` (same shape; either may be a channel slice).
inline void copy(View4<const float> in, View4<float> out) noexcept {
    if (out.empty())
        return;
    SPVLOC_ASSERT(in.shape == out.shape);
    const int c = out.shape.c;
    for_planes(std::int64_t(out.shape.n) * c, out.shape.plane(), [&](std::int64_t i) {
        const int n = int(i / c), ch = int(i % c);
        const float* src = in.plane(n, ch);
        float* dst = out.plane(n, ch);
        for (std::int64_t k = 0; k < out.shape.plane(); ++k)
            dst[k] = src[k];
    });
}

} // namespace spvloc::nn
