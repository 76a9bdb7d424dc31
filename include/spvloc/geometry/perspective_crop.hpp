// SPDX-License-Identifier: Apache-2.0
/// @file Perspective crops of equirectangular images (the reference's
/// `pano2persp_from_rotation`, section 5, but with the exact pixel-centre mapping of
/// equirect.hpp, so a feature lands where the pinhole projection puts it).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/assert.hpp>
#include <spvloc/core/error.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>

namespace spvloc::geometry {

/// Read-only view of an 8-bit image: rows top to bottom, pixels interleaved, tightly packed
/// (pixels.size() == width·height·channels).
struct ImageViewU8 {
    std::span<const std::uint8_t> pixels;
    int width = 0;
    int height = 0;
    int channels = 3;

    /// Throws shape_error naming `what` when the size fields and the buffer disagree.
    void validate(const std::string& what) const {
        if (width <= 0 || height <= 0 || channels <= 0 ||
            pixels.size() != std::size_t(width) * std::size_t(height) * std::size_t(channels))
            throw shape_error(
                what + ": " + std::to_string(height) + "x" + std::to_string(width) + "x" +
                std::to_string(channels) + " (HxWxC) image needs " +
                std::to_string(std::max(0, width) * std::max(0, height) * std::max(0, channels)) +
                " bytes, got " + std::to_string(pixels.size()));
    }
};

/// An owned 8-bit interleaved image (HxWxC, row-major).
struct ImageU8 {
    int width = 0;
    int height = 0;
    int channels = 3;
    std::vector<std::uint8_t> pixels;

    [[nodiscard]] ImageViewU8 view() const noexcept { return {pixels, width, height, channels}; }
    /// Channel ch of pixel (col, row).
    [[nodiscard]] std::uint8_t at(int col, int row, int ch = 0) const noexcept {
        return pixels[(std::size_t(row) * std::size_t(width) + std::size_t(col)) *
                          std::size_t(channels) +
                      std::size_t(ch)];
    }
};

/// Bilinear sample of an equirectangular image at the continuous pixel coordinate (x, y)
/// (pixel (c, r) centred at (c, r)); columns wrap around the seam, rows clamp at the poles.
/// Writes `image.channels` floats (0–255) to `out`.
inline void sample_equirect_bilinear(const ImageViewU8& image, double x, double y,
                                     float* out) noexcept {
    SPVLOC_ASSERT(image.width > 0 && image.height > 0);
    const double fx = std::floor(x);
    const double fy = std::floor(y);
    const float ax = float(x - fx);
    const float ay = float(y - fy);
    const int w = image.width;
    const int h = image.height;
    auto wrap = [w](long c) { return int(((c % w) + w) % w); };
    auto clamp_row = [h](long r) { return int(r < 0 ? 0 : (r >= h ? h - 1 : r)); };
    const int c0 = wrap(long(fx));
    const int c1 = wrap(long(fx) + 1);
    const int r0 = clamp_row(long(fy));
    const int r1 = clamp_row(long(fy) + 1);
    const std::size_t ch = std::size_t(image.channels);
    auto px = [&](int c, int r) {
        return image.pixels.data() + (std::size_t(r) * std::size_t(w) + std::size_t(c)) * ch;
    };
    const std::uint8_t* p00 = px(c0, r0);
    const std::uint8_t* p01 = px(c1, r0);
    const std::uint8_t* p10 = px(c0, r1);
    const std::uint8_t* p11 = px(c1, r1);
    for (std::size_t k = 0; k < ch; ++k) {
        const float top = float(p00[k]) + ax * (float(p01[k]) - float(p00[k]));
        const float bottom = float(p10[k]) + ax * (float(p11[k]) - float(p10[k]));
        out[k] = top + ay * (bottom - top);
    }
}

/// Perspective view of an equirectangular image (world-axis aligned, any channel count) seen by
/// a camera with the orientation of `pose` (its position is ignored) and intrinsics `camera`;
/// the output has the camera's size and the image's channels. Bilinear, wrapping at the seam,
/// rows parallel over parallel_for. Throws shape_error for an inconsistent image view.
[[nodiscard]] inline ImageU8 perspective_crop(const ImageViewU8& equirect, const Pose& pose,
                                              const PinholeCamera& camera) {
    equirect.validate("perspective crop: equirectangular image");
    ImageU8 out{camera.width(), camera.height(), equirect.channels, {}};
    const std::size_t ch = std::size_t(equirect.channels);
    out.pixels.resize(std::size_t(out.width) * std::size_t(out.height) * ch);
    const Eigen::Matrix3d r = pose.rotation();
    parallel_for(0, out.height, [&](std::int64_t row) {
        std::vector<float> value(ch);
        for (int col = 0; col < out.width; ++col) {
            const Eigen::Vector3d d = r * camera.unproject({double(col), double(row)});
            const Eigen::Vector2d p = equirect_pixel(d, equirect.width, equirect.height);
            sample_equirect_bilinear(equirect, p.x(), p.y(), value.data());
            std::uint8_t* dst = out.pixels.data() +
                                (std::size_t(row) * std::size_t(out.width) + std::size_t(col)) * ch;
            for (std::size_t k = 0; k < ch; ++k)
                dst[k] = std::uint8_t(std::lround(std::fmin(255.0f, std::fmax(0.0f, value[k]))));
        }
    });
    return out;
}

/// Perspective crop with a centred square-pixel camera of full horizontal FoV `hfov_rad` and
/// size height×width (the reference crops 256×256 for training, 320×320 for the test sets).
/// Throws config_error for a FoV outside (0, π) or a non-positive size.
[[nodiscard]] inline ImageU8 perspective_crop(const ImageViewU8& equirect, const Pose& pose,
                                              double hfov_rad, int height, int width) {
    return perspective_crop(equirect, pose, PinholeCamera::from_fov(hfov_rad, width, height));
}

/// The equirectangular image `pano` turned so that its centre column looks `yaw_rad` further
/// (positive towards +x, as query yaws): column c of the result shows what column
/// c + yaw/2π · width of `pano` shows. Same size; bilinear between columns.
[[nodiscard]] inline ImageU8 turn_equirect(const ImageViewU8& pano, double yaw_rad) {
    pano.validate("panorama");
    ImageU8 out{pano.width, pano.height, pano.channels, {}};
    out.pixels.resize(pano.pixels.size());
    const double shift = yaw_rad / (2.0 * std::numbers::pi) * pano.width;
    std::vector<float> value(std::size_t(pano.channels));
    for (int r = 0; r < pano.height; ++r)
        for (int c = 0; c < pano.width; ++c) {
            sample_equirect_bilinear(pano, c + shift, r, value.data());
            for (int k = 0; k < pano.channels; ++k)
                out.pixels[(std::size_t(r) * std::size_t(pano.width) + std::size_t(c)) *
                               std::size_t(pano.channels) +
                           std::size_t(k)] =
                    std::uint8_t(std::lround(std::clamp(value[std::size_t(k)], 0.0f, 255.0f)));
        }
    return out;
}

} // namespace spvloc::geometry
