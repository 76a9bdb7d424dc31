// SPDX-License-Identifier: Apache-2.0
/// @file Tensor: an owning, row-major float tensor on an xtensor container.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include <spvloc/core/error.hpp>
#include <spvloc/tensor/view.hpp>
#include <spvloc/tensor/xtensor_bridge.hpp>

namespace spvloc::tensor {

/// Owning tensor of rank `Rank` (row-major). Rank-4 tensors are NCHW and give kernel views.
template <class T, std::size_t Rank = 4> class Tensor {
  public:
    using value_type = T;
    using shape_type = std::array<std::size_t, Rank>;
    static constexpr std::size_t rank = Rank;

    Tensor() = default;
    /// Zero-initialised tensor of the given shape.
    explicit Tensor(const shape_type& shape) : data_(xtensor_type<T, Rank>::from_shape(shape)) {
        data_.fill(T(0));
    }
    /// Rank-4 tensor of an NCHW shape.
    explicit Tensor(Shape4 s) requires(Rank == 4)
        : Tensor(
              shape_type{std::size_t(s.n), std::size_t(s.c), std::size_t(s.h), std::size_t(s.w)}) {}

    /// Changes the shape; reallocates only when the element count grows or shrinks.
    void resize(const shape_type& shape) {
        if (shape != this->shape())
            data_.resize(shape);
    }
    void resize(Shape4 s) requires(Rank == 4) {
        resize(shape_type{std::size_t(s.n), std::size_t(s.c), std::size_t(s.h), std::size_t(s.w)});
    }

    [[nodiscard]] shape_type shape() const noexcept {
        shape_type s{};
        for (std::size_t i = 0; i < Rank; ++i)
            s[i] = data_.shape()[i];
        return s;
    }
    [[nodiscard]] std::size_t size() const noexcept { return data_.size(); }
    [[nodiscard]] T* data() noexcept { return data_.data(); }
    [[nodiscard]] const T* data() const noexcept { return data_.data(); }
    [[nodiscard]] std::span<T> span() noexcept { return {data_.data(), data_.size()}; }
    [[nodiscard]] std::span<const T> span() const noexcept { return {data_.data(), data_.size()}; }
    /// The xtensor container, for slicing and reference computations outside kernels.
    [[nodiscard]] xtensor_type<T, Rank>& xt() noexcept { return data_; }
    [[nodiscard]] const xtensor_type<T, Rank>& xt() const noexcept { return data_; }

    /// NCHW shape of a rank-4 tensor.
    [[nodiscard]] Shape4 shape4() const noexcept requires(Rank == 4) {
        auto s = shape();
        return {int(s[0]), int(s[1]), int(s[2]), int(s[3])};
    }
    [[nodiscard]] View4<T> view() noexcept requires(Rank == 4) { return {data(), shape4()}; }
    [[nodiscard]] View4<const T> view() const noexcept requires(Rank == 4) {
        return {data(), shape4()};
    }

  private:
    xtensor_type<T, Rank> data_;
};

} // namespace spvloc::tensor
