// SPDX-License-Identifier: Apache-2.0
/// @file The ray-casting core shared by the panorama and perspective renderers: one closest-hit
/// ray per pixel from a shared origin, in 8×8-pixel packets, tile rows split over threads.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/render/bvh.hpp>

namespace spvloc::render {

/// Packet tile edge in pixels (a packet is tile_size × tile_size rays). 8×8 (the packet limit)
/// rather than 4×4: 128×256 panoramas 1.5× faster (benchmarks/compare_embree.sh, 1 thread).
inline constexpr int tile_size = 8;

/// Casts the ray of every pixel of a width×height image from `origin`; `directions` is
/// row-major (element row·width + col) and need not be unit length (distances are then in units
/// of |d|). Writes the closest hit of each pixel into `hits` (same layout). Directions of zero
/// length get no hit.
inline void cast_image(const Bvh& bvh, const Eigen::Vector3f& origin,
                       std::span<const Eigen::Vector3f> directions, int width, int height,
                       std::span<Hit> hits) {
    if (width <= 0 || height <= 0)
        throw shape_error("ray casting: image size " + std::to_string(height) + "x" +
                          std::to_string(width) + " (HxW) must be positive");
    const std::size_t pixels = std::size_t(width) * std::size_t(height);
    if (directions.size() != pixels || hits.size() != pixels)
        throw shape_error("ray casting: " + std::to_string(directions.size()) + " directions and " +
                          std::to_string(hits.size()) + " hits for a " + std::to_string(height) +
                          "x" + std::to_string(width) + " image");
    constexpr int n = tile_size * tile_size;
    const int tile_rows = (height + tile_size - 1) / tile_size;
    parallel_for(0, tile_rows, [&](std::int64_t tr) {
        const int r0 = int(tr) * tile_size;
        for (int c0 = 0; c0 < width; c0 += tile_size) {
            alignas(64) float dx[n], dy[n], dz[n], t_max[n];
            Hit out[n];
            for (int k = 0; k < n; ++k) {
                const int r = r0 + k / tile_size, c = c0 + k % tile_size;
                const bool inside = r < height && c < width;
                const Eigen::Vector3f& d =
                    directions[std::size_t(std::min(r, height - 1)) * std::size_t(width) +
                               std::size_t(std::min(c, width - 1))];
                dx[k] = d.x();
                dy[k] = d.y();
                dz[k] = d.z();
                const bool usable = inside && d.squaredNorm() > 0.0f;
                t_max[k] = usable ? std::numeric_limits<float>::infinity() : 0.0f;
            }
            bvh.intersect_packet<n>(origin, dx, dy, dz, t_max, 0.0f, out);
            for (int k = 0; k < n; ++k) {
                const int r = r0 + k / tile_size, c = c0 + k % tile_size;
                if (r < height && c < width)
                    hits[std::size_t(r) * std::size_t(width) + std::size_t(c)] = out[k];
            }
        }
    });
}

} // namespace spvloc::render
