// SPDX-License-Identifier: Apache-2.0
/// @file WeightView: a named float32 tensor handed from a weight file to the network.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace spvloc::tensor {

/// Read-only float32 data plus its PyTorch shape; the memory belongs to the weight source.
struct WeightView {
    std::span<const float> data;
    std::span<const std::int64_t> shape;
};

/// "[a, b, c]" for error messages.
[[nodiscard]] inline std::string shape_string(std::span<const std::int64_t> shape) {
    std::string s = "[";
    for (std::size_t i = 0; i < shape.size(); ++i) {
        if (i)
            s += ", ";
        s += std::to_string(shape[i]);
    }
    return s + "]";
}

} // namespace spvloc::tensor
