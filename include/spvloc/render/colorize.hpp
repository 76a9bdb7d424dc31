// SPDX-License-Identifier: Apache-2.0
/// @file Colour coding of semantic, depth and normal images for viewing and documentation.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>

#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/render/scene_renderer.hpp>

namespace spvloc::render {

/// RGB colour of each semantic id: 0 void black, 1 floor orange, 2 ceiling pale yellow, 3 wall
/// grey, 4 door blue, 5 window green.
inline constexpr std::array<std::array<std::uint8_t, 3>, scene::semantic_class_count>
    semantic_palette{{{0, 0, 0},
                      {214, 150, 62},
                      {240, 235, 140},
                      {170, 170, 170},
                      {40, 110, 220},
                      {60, 200, 90}}};

/// Semantic ids as palette colours (ids beyond the palette are drawn magenta).
[[nodiscard]] inline geometry::ImageU8 colorize_semantic(const GBuffer& g) {
    geometry::ImageU8 img{g.width, g.height, 3, std::vector<std::uint8_t>(g.semantic.size() * 3)};
    for (std::size_t i = 0; i < g.semantic.size(); ++i) {
        const std::uint8_t id = g.semantic[i];
        const std::array<std::uint8_t, 3> c = id < semantic_palette.size()
                                                  ? semantic_palette[id]
                                                  : std::array<std::uint8_t, 3>{255, 0, 255};
        std::copy(c.begin(), c.end(), img.pixels.begin() + std::ptrdiff_t(3 * i));
    }
    return img;
}

/// Depth as grey levels: black at 0 m, white at `max_depth_m` and beyond; no hit is black.
[[nodiscard]] inline geometry::ImageU8 colorize_depth(const GBuffer& g, float max_depth_m = 10.0f) {
    geometry::ImageU8 img{g.width, g.height, 1, std::vector<std::uint8_t>(g.depth_m.size())};
    for (std::size_t i = 0; i < g.depth_m.size(); ++i)
        img.pixels[i] =
            std::uint8_t(std::clamp(g.depth_m[i] / max_depth_m, 0.0f, 1.0f) * 255.0f + 0.5f);
    return img;
}

/// World normals encoded as RGB = (n·0.5 + 0.5)·255; no hit is black.
[[nodiscard]] inline geometry::ImageU8 colorize_normal(const GBuffer& g) {
    geometry::ImageU8 img{g.width, g.height, 3, std::vector<std::uint8_t>(g.normal.size() * 3, 0)};
    for (std::size_t i = 0; i < g.normal.size(); ++i)
        if (g.normal[i].squaredNorm() > 0.0f)
            for (int ch = 0; ch < 3; ++ch)
                img.pixels[3 * i + std::size_t(ch)] = std::uint8_t(
                    std::clamp(g.normal[i][ch] * 0.5f + 0.5f, 0.0f, 1.0f) * 255.0f + 0.5f);
    return img;
}

} // namespace spvloc::render
