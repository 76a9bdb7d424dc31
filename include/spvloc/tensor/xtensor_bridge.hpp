// SPDX-License-Identifier: Apache-2.0
/// @file The only header that includes xtensor; absorbs the 0.24 (flat) / 0.27 (foldered) split.
#pragma once

#if __has_include(<xtensor/containers/xtensor.hpp>)
#include <xtensor/containers/xtensor.hpp>
#else
#include <xtensor/xtensor.hpp>
#endif

namespace spvloc::tensor {

/// Owning, fixed-rank, row-major xtensor container used as the storage of spvloc tensors.
template <class T, std::size_t Rank>
using xtensor_type = xt::xtensor<T, Rank, xt::layout_type::row_major>;

} // namespace spvloc::tensor
