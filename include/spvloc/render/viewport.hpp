// SPDX-License-Identifier: Apache-2.0
/// @file Viewport ground truth: which pixels of a reference panorama a query camera sees (the
/// reference's `project_pano_to_persp_mask_pano`, section 5) and its seam-aware bounding box
/// (`calculate_bb` with correction 5 of official-spvloc.md).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/render/scene_renderer.hpp>

namespace spvloc::render {

/// A box in panorama pixels, inclusive indices. A box crossing the seam has x2 ≥ W (x2 − W is
/// the last column after wrapping). The zero box (all 0) stands for "nothing visible".
struct ViewportBox {
    int x1 = 0, y1 = 0, x2 = 0, y2 = 0;
    bool operator==(const ViewportBox&) const = default;
};

/// Binary viewport mask of a width×height panorama (row-major, 0/1) and its box.
struct Viewport {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> mask;
    ViewportBox box;
    [[nodiscard]] bool empty() const {
        return std::none_of(mask.begin(), mask.end(), [](std::uint8_t m) { return m != 0; });
    }
};

/// Parameters of the ground truth (reference defaults).
struct ViewportOptions {
    int width = 256;                    ///< panorama width
    int height = 128;                   ///< panorama height
    float occlusion_tolerance_m = 0.2f; ///< |query depth − distance| must stay within this
    int closing_iterations = 2;         ///< 3×3 binary closing iterations
};

/// The reference's `calculate_bb` with correction 5: rows y1..y2 span the mask; columns are the
/// min/max mask columns unless the mask touches both borders (a column < 3 and one > W − 3)
/// and the largest gap between consecutive distinct mask columns exceeds 6 px, in which case
/// the box wraps: x1 = first column right of the gap, x2 = last column left of it + W.
/// An empty mask gives the zero box.
[[nodiscard]] inline ViewportBox viewport_box(const std::vector<std::uint8_t>& mask, int width,
                                              int height) {
    if (width <= 0 || height <= 0 || mask.size() != std::size_t(width) * std::size_t(height))
        throw shape_error("viewport_box: mask of " + std::to_string(mask.size()) +
                          " pixels for a " + std::to_string(height) + "x" + std::to_string(width) +
                          " panorama");
    std::vector<std::uint8_t> col_used(std::size_t(width), 0);
    int y1 = height, y2 = -1;
    for (int r = 0; r < height; ++r)
        for (int c = 0; c < width; ++c)
            if (mask[std::size_t(r) * std::size_t(width) + std::size_t(c)]) {
                col_used[std::size_t(c)] = 1;
                y1 = std::min(y1, r);
                y2 = std::max(y2, r);
            }
    std::vector<int> cols;
    for (int c = 0; c < width; ++c)
        if (col_used[std::size_t(c)])
            cols.push_back(c);
    if (cols.empty())
        return {};
    ViewportBox box{cols.front(), y1, cols.back(), y2};
    if (cols.front() < 3 && cols.back() > width - 3 && cols.size() > 1) {
        std::size_t at = 0;
        int gap = 0;
        for (std::size_t i = 0; i + 1 < cols.size(); ++i)
            if (cols[i + 1] - cols[i] > gap) {
                gap = cols[i + 1] - cols[i];
                at = i;
            }
        if (gap > 6) {
            box.x1 = cols[at + 1];
            box.x2 = cols[at] + width;
        }
    }
    return box;
}

/// Binary closing with a 3×3 structuring element, `iterations` times (dilations then erosions,
/// scipy's binary_closing), on the mask padded by 2 px: wrapped horizontally (the panorama is
/// periodic), zero above and below. Returns the unpadded result.
[[nodiscard]] inline std::vector<std::uint8_t>
close_panorama_mask(const std::vector<std::uint8_t>& mask, int width, int height, int iterations) {
    constexpr int pad = 2;
    const int pw = width + 2 * pad, ph = height + 2 * pad;
    std::vector<std::uint8_t> a(std::size_t(pw) * std::size_t(ph), 0), b(a.size());
    const auto at = [pw](std::vector<std::uint8_t>& v, int c, int r) -> std::uint8_t& {
        return v[std::size_t(r) * std::size_t(pw) + std::size_t(c)];
    };
    for (int r = 0; r < height; ++r)
        for (int c = -pad; c < width + pad; ++c)
            at(a, c + pad, r + pad) = mask[std::size_t(r) * std::size_t(width) +
                                           std::size_t((c % width + width) % width)];
    // One 3×3 step; outside the padded array counts as 0 (scipy's border_value).
    const auto step = [&](bool dilate) {
        for (int r = 0; r < ph; ++r)
            for (int c = 0; c < pw; ++c) {
                bool any = false, all = true;
                for (int dr = -1; dr <= 1; ++dr)
                    for (int dc = -1; dc <= 1; ++dc) {
                        const int rr = r + dr, cc = c + dc;
                        const bool v = rr >= 0 && rr < ph && cc >= 0 && cc < pw && at(a, cc, rr);
                        any |= v;
                        all &= v;
                    }
                at(b, c, r) = std::uint8_t(dilate ? any : all);
            }
        a.swap(b);
    };
    for (int i = 0; i < iterations; ++i)
        step(true);
    for (int i = 0; i < iterations; ++i)
        step(false);
    std::vector<std::uint8_t> out(mask.size());
    for (int r = 0; r < height; ++r)
        for (int c = 0; c < width; ++c)
            out[std::size_t(r) * std::size_t(width) + std::size_t(c)] = at(a, c + pad, r + pad);
    return out;
}

/// Viewport of a query camera (pose, intrinsics) in the reference panorama at `panorama_m`.
/// Every panorama pixel is lifted by its depth (panorama of its own room), projected into the
/// query camera and kept when it lands in the image, in front of the camera, and within the
/// tolerance of the query's own depth at that pixel (a render of the query's room only).
/// Then close_panorama_mask and viewport_box. A panorama in another room than the query gets
/// an empty mask and the zero box. Throws config_error for positions outside the model.
///
/// Pixel lookup: the nearest query pixel (OpenCV centres); the reference's
/// trunc((x_ndc + 1)/2·W + 0.5) is the same up to a half-pixel shift.
[[nodiscard]] inline Viewport viewport_truth(const SceneRenderer& renderer,
                                             const geometry::Pose& query,
                                             const geometry::PinholeCamera& camera,
                                             const Eigen::Vector3d& panorama_m,
                                             const ViewportOptions& options = {}) {
    Viewport out;
    out.width = options.width;
    out.height = options.height;
    const int query_room = renderer.room_of(query.position_m());
    const int pano_room = renderer.room_of(panorama_m);
    out.mask.assign(std::size_t(options.width) * std::size_t(options.height), 0);
    if (query_room != pano_room)
        return out;
    const Channels depth_only{false, true, false};
    const GBuffer pano =
        renderer.panorama(panorama_m, options.width, options.height, Extent::room, depth_only);
    const GBuffer view = renderer.perspective(query, camera, Extent::room, depth_only);
    const geometry::EquirectRayTable table(options.width, options.height);
    for (int r = 0; r < options.height; ++r)
        for (int c = 0; c < options.width; ++c) {
            const std::size_t i = std::size_t(r) * std::size_t(options.width) + std::size_t(c);
            const float d = pano.depth_m[i];
            if (!(d > 0.0f))
                continue;
            const Eigen::Vector3d p = panorama_m + double(d) * table.at(c, r).cast<double>();
            const auto px = geometry::project_into_image(query, camera, p);
            if (!px)
                continue;
            const int qc = std::clamp(int(std::floor(px->x() + 0.5)), 0, camera.width() - 1);
            const int qr = std::clamp(int(std::floor(px->y() + 0.5)), 0, camera.height() - 1);
            const float qd =
                view.depth_m[std::size_t(qr) * std::size_t(camera.width()) + std::size_t(qc)];
            const double dist = (p - query.position_m()).norm();
            if (qd > 0.0f && std::abs(double(qd) - dist) <= options.occlusion_tolerance_m)
                out.mask[i] = 1;
        }
    out.mask =
        close_panorama_mask(out.mask, options.width, options.height, options.closing_iterations);
    out.box = viewport_box(out.mask, options.width, options.height);
    return out;
}

} // namespace spvloc::render
