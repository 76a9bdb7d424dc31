// SPDX-License-Identifier: Apache-2.0
/// @file SPVLoc's RetinaNet-style anchors on the 8×18 head grid and the box decoding of
/// `BBoxTransform` (reference section 3).
#pragma once

#include <array>
#include <cmath>
#include <vector>

namespace spvloc::nn {

/// Anchor layout: one pyramid level (stride 16), ratios × scales of a 20 px base size.
struct AnchorSpec {
    static constexpr int stride_px = 16;
    static constexpr int base_size_px = 20;
    static constexpr std::array<float, 5> ratios{0.4f, 0.6f, 0.8f, 1.0f, 1.2f};
    static constexpr std::array<int, 7> scales{1, 2, 3, 4, 5, 6, 7};
    static constexpr int per_location = int(ratios.size() * scales.size());
};

/// Anchors (x1, y1, x2, y2) in panorama pixels for a `grid_h`×`grid_w` map, ordered
/// n = (y·grid_w + x)·35 + a with a = ratio_index·7 + scale_index (the head's channel order).
[[nodiscard]] inline std::vector<std::array<float, 4>> make_anchors(int grid_h, int grid_w) {
    std::vector<std::array<float, 4>> out;
    out.reserve(std::size_t(grid_h) * std::size_t(grid_w) * AnchorSpec::per_location);
    for (int y = 0; y < grid_h; ++y)
        for (int x = 0; x < grid_w; ++x) {
            const double cx = (x + 0.5) * AnchorSpec::stride_px;
            const double cy = (y + 0.5) * AnchorSpec::stride_px;
            for (float r : AnchorSpec::ratios)
                for (int s : AnchorSpec::scales) {
                    const double w = AnchorSpec::base_size_px * s / std::sqrt(double(r));
                    const double h = AnchorSpec::base_size_px * s * std::sqrt(double(r));
                    out.push_back({float(cx - w / 2), float(cy - h / 2), float(cx + w / 2),
                                   float(cy + h / 2)});
                }
        }
    return out;
}

/// BBoxTransform: decodes deltas (dx, dy, dw, dh) against an anchor with std (0.1, 0.1, 0.2,
/// 0.2) into (x1, y1, x2, y2).
[[nodiscard]] inline std::array<float, 4> decode_box(const std::array<float, 4>& anchor,
                                                     const float* delta) noexcept {
    const float w = anchor[2] - anchor[0], h = anchor[3] - anchor[1];
    const float cx = anchor[0] + 0.5f * w, cy = anchor[1] + 0.5f * h;
    const float pcx = cx + delta[0] * 0.1f * w, pcy = cy + delta[1] * 0.1f * h;
    const float pw = std::exp(delta[2] * 0.2f) * w, ph = std::exp(delta[3] * 0.2f) * h;
    return {pcx - 0.5f * pw, pcy - 0.5f * ph, pcx + 0.5f * pw, pcy + 0.5f * ph};
}

} // namespace spvloc::nn
