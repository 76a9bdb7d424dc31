// SPDX-License-Identifier: Apache-2.0
/// @file Equirectangular panorama mapping between pixels and world rays (DESIGN.md section 3).
///
/// A W×H panorama is world-axis aligned. Pixel column c, row r has its centre at the
/// continuous coordinate (x, y) = (c, r) and looks along
///   u = 2π((x + 0.5)/W − 0.5),  v = π(0.5 − (y + 0.5)/H),
///   d = (cos v·sin u, cos v·cos u, sin v)   (world axes, z up).
/// Row 0 is up, the centre column looks along +y, column 3W/4 along +x, the seam along −y.
/// This is Structured3D's `coords_to_uv`/`uvs_to_rays`, reproduced by the reference renderer.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/assert.hpp>
#include <spvloc/core/error.hpp>
#include <spvloc/core/units.hpp>

namespace spvloc::geometry {

/// Longitude u (radians, [−π, π), growing from +y towards +x) and latitude v (radians,
/// [−π/2, π/2], positive up) of a panorama direction.
struct LonLat {
    double lon_rad = 0.0;
    double lat_rad = 0.0;
};

/// Longitude/latitude of the continuous pixel coordinate (x, y) of a width×height panorama;
/// pixel (c, r) has its centre at (c, r).
[[nodiscard]] inline LonLat equirect_lonlat(double x, double y, int width, int height) noexcept {
    SPVLOC_ASSERT(width > 0 && height > 0);
    return {2.0 * pi * ((x + 0.5) / width - 0.5), pi * (0.5 - (y + 0.5) / height)};
}

/// Unit world ray of a longitude/latitude.
[[nodiscard]] inline Eigen::Vector3d ray_from_lonlat(LonLat ll) noexcept {
    const double cv = std::cos(ll.lat_rad);
    return {cv * std::sin(ll.lon_rad), cv * std::cos(ll.lon_rad), std::sin(ll.lat_rad)};
}

/// Longitude/latitude of a non-zero direction (need not be unit length):
/// u = atan2(d_x, d_y), v = asin(d_z/|d|).
[[nodiscard]] inline LonLat lonlat_from_ray(const Eigen::Vector3d& d) noexcept {
    const double n = d.norm();
    SPVLOC_ASSERT(n > 0.0);
    // Clamp: rounding can push |d_z|/|d| a hair above 1 for vertical rays.
    const double s = std::fmax(-1.0, std::fmin(1.0, d.z() / n));
    return {std::atan2(d.x(), d.y()), std::asin(s)};
}

/// Unit world ray through the continuous pixel coordinate (x, y) of a width×height panorama.
[[nodiscard]] inline Eigen::Vector3d equirect_ray(double x, double y, int width,
                                                  int height) noexcept {
    return ray_from_lonlat(equirect_lonlat(x, y, width, height));
}

/// Continuous pixel coordinate (x, y) where direction d appears in a width×height panorama;
/// x lies in [−0.5, W − 0.5] (the seam is at x = −0.5 ≡ W − 0.5), y in [−0.5, H − 0.5].
/// Inverse of equirect_ray: the pixel centre (c, r) maps back to (c, r).
[[nodiscard]] inline Eigen::Vector2d equirect_pixel(const Eigen::Vector3d& d, int width,
                                                    int height) noexcept {
    SPVLOC_ASSERT(width > 0 && height > 0);
    const LonLat ll = lonlat_from_ray(d);
    return {(ll.lon_rad / (2.0 * pi) + 0.5) * width - 0.5, (0.5 - ll.lat_rad / pi) * height - 0.5};
}

/// Precomputed unit rays of every pixel centre of a width×height panorama (float, row-major),
/// for renderers that cast one ray per pixel.
class EquirectRayTable {
  public:
    /// Throws config_error unless width and height are positive.
    EquirectRayTable(int width, int height) : width_(width), height_(height) {
        if (width <= 0 || height <= 0)
            throw config_error("equirectangular ray table: size " + std::to_string(height) + "x" +
                               std::to_string(width) + " (HxW) must be positive");
        rays_.resize(std::size_t(width) * std::size_t(height));
        for (int r = 0; r < height; ++r)
            for (int c = 0; c < width; ++c)
                rays_[index(c, r)] = equirect_ray(c, r, width, height).cast<float>();
    }

    [[nodiscard]] int width() const noexcept { return width_; }
    [[nodiscard]] int height() const noexcept { return height_; }

    /// Ray of pixel (col, row).
    [[nodiscard]] const Eigen::Vector3f& at(int col, int row) const noexcept {
        SPVLOC_ASSERT(col >= 0 && col < width_ && row >= 0 && row < height_);
        return rays_[index(col, row)];
    }

    /// All rays, row-major: element row·W + col.
    [[nodiscard]] const std::vector<Eigen::Vector3f>& rays() const noexcept { return rays_; }

  private:
    [[nodiscard]] std::size_t index(int col, int row) const noexcept {
        return std::size_t(row) * std::size_t(width_) + std::size_t(col);
    }

    int width_;
    int height_;
    std::vector<Eigen::Vector3f> rays_;
};

} // namespace spvloc::geometry
