// SPDX-License-Identifier: Apache-2.0
/// @file NCHW shapes and non-owning views (pointer + shape + batch stride) that kernels run on.
#pragma once

#include <compare>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <type_traits>

#include <spvloc/core/assert.hpp>

namespace spvloc::tensor {

/// Shape of a batch of CHW feature maps (sizes in elements).
struct Shape4 {
    int n = 1; ///< batch (panoramas, queries)
    int c = 1; ///< channels
    int h = 1; ///< rows
    int w = 1; ///< columns

    friend constexpr bool operator==(const Shape4&, const Shape4&) = default;
    /// Elements of one channel plane.
    [[nodiscard]] constexpr std::int64_t plane() const noexcept { return std::int64_t(h) * w; }
    /// Elements of one sample.
    [[nodiscard]] constexpr std::int64_t chw() const noexcept { return plane() * c; }
    /// Elements of the whole batch.
    [[nodiscard]] constexpr std::int64_t numel() const noexcept { return chw() * n; }
    /// "(n,c,h,w)" for error messages.
    /// (Appends only: GCC 12 warns a false -Wrestrict for `"(" + std::string&&`.)
    [[nodiscard]] std::string str() const {
        std::string s(1, '(');
        for (const int v : {n, c, h, w})
            s.append(std::to_string(v)).push_back(',');
        s.back() = ')';
        return s;
    }
};

/// Non-owning view of an NCHW float tensor. Within a sample, channels, rows and columns are
/// contiguous (channel stride = h*w); samples are `batch_stride` elements apart, so a channel
/// slice of a wider tensor (DenseNet concatenation) is a view as well. A view whose data is null
/// is shape-only: kernels skip it, which is how a network plans its workspace without computing.
template <class T> struct View4 {
    T* data = nullptr;
    Shape4 shape{};
    std::int64_t batch_stride = 0;

    constexpr View4() = default;
    constexpr View4(T* d, Shape4 s) noexcept : data(d), shape(s), batch_stride(s.chw()) {}
    constexpr View4(T* d, Shape4 s, std::int64_t bs) noexcept
        : data(d), shape(s), batch_stride(bs) {}
    /// Read-only conversion.
    template <class U>
    requires(std::is_same_v<const U, T> &&
             !std::is_same_v<U, T>) constexpr View4(const View4<U>& o) noexcept
        : data(o.data), shape(o.shape), batch_stride(o.batch_stride) {}

    /// True for a planning (shape-only) view.
    [[nodiscard]] constexpr bool empty() const noexcept { return data == nullptr; }
    /// Pointer to channel plane (n, c).
    [[nodiscard]] T* plane(int n, int c) const noexcept {
        return data + n * batch_stride + std::int64_t(c) * shape.plane();
    }
    /// Pointer to sample n.
    [[nodiscard]] T* sample(int n) const noexcept { return data + n * batch_stride; }
    /// True when the samples follow each other without gaps.
    [[nodiscard]] constexpr bool contiguous() const noexcept {
        return batch_stride == shape.chw() || shape.n == 1;
    }
    /// Channels [c0, c0 + count) of every sample.
    [[nodiscard]] View4 channels(int c0, int count) const noexcept {
        SPVLOC_ASSERT(c0 >= 0 && c0 + count <= shape.c);
        return {data ? data + std::int64_t(c0) * shape.plane() : nullptr,
                {shape.n, count, shape.h, shape.w},
                batch_stride};
    }
    /// Samples [n0, n0 + count).
    [[nodiscard]] View4 batch(int n0, int count) const noexcept {
        SPVLOC_ASSERT(n0 >= 0 && n0 + count <= shape.n);
        return {data ? data + n0 * batch_stride : nullptr,
                {count, shape.c, shape.h, shape.w},
                batch_stride};
    }
    /// The same memory read with another shape (samples must be contiguous).
    [[nodiscard]] View4 reshaped(Shape4 s) const noexcept {
        SPVLOC_ASSERT(contiguous() && s.numel() == shape.numel());
        return {data, s};
    }
};

} // namespace spvloc::tensor
