// SPDX-License-Identifier: Apache-2.0
/// @file Pinhole camera (OpenCV axes: x right, y down, z forward) from a horizontal FoV or
/// from K, with projection helpers for viewport ground truth.
///
/// Pixel coordinates are continuous with pixel (c, r) centred at (c, r) (OpenCV), so a centred
/// camera has c = ((W − 1)/2, (H − 1)/2) and the image spans [−0.5, W − 0.5] × [−0.5, H − 0.5].
#pragma once

#include <cmath>
#include <optional>
#include <string>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/geometry/pose.hpp>

namespace spvloc::geometry {

/// Focal length in pixels of a full horizontal FoV over `width` pixels:
/// f_px = (W/2)/tan(fov/2). Throws config_error unless fov ∈ (0, π) and width > 0.
[[nodiscard]] inline double focal_px_from_fov(double hfov_rad, int width) {
    if (!(hfov_rad > 0.0 && hfov_rad < pi))
        throw config_error("pinhole camera: horizontal FoV " + std::to_string(hfov_rad) +
                           " rad must lie in (0, pi)");
    if (width <= 0)
        throw config_error("pinhole camera: image width " + std::to_string(width) +
                           " must be positive");
    return 0.5 * width / std::tan(0.5 * hfov_rad);
}

/// Pinhole intrinsics with square or non-square pixels and no skew.
class PinholeCamera {
  public:
    /// Centred camera with square pixels from the full horizontal FoV (radians) and image size.
    /// Throws config_error unless fov ∈ (0, π) and width, height > 0.
    [[nodiscard]] static PinholeCamera from_fov(double hfov_rad, int width, int height) {
        const double f = focal_px_from_fov(hfov_rad, width);
        check_size(width, height);
        return {f, f, 0.5 * (width - 1), 0.5 * (height - 1), width, height};
    }

    /// From a 3×3 pixel intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (OpenCV).
    /// Throws config_error for non-positive focal lengths, skew, a bad last row or size.
    [[nodiscard]] static PinholeCamera from_k(const Eigen::Matrix3d& k, int width, int height) {
        check_size(width, height);
        if (!k.allFinite() || !(k(0, 0) > 0.0) || !(k(1, 1) > 0.0))
            throw config_error("pinhole camera: K focal lengths fx=" + std::to_string(k(0, 0)) +
                               ", fy=" + std::to_string(k(1, 1)) + " must be positive");
        if (k(0, 1) != 0.0 || k(1, 0) != 0.0 || k(2, 0) != 0.0 || k(2, 1) != 0.0 || k(2, 2) != 1.0)
            throw config_error("pinhole camera: K must have zero skew and last row (0, 0, 1)");
        return {k(0, 0), k(1, 1), k(0, 2), k(1, 2), width, height};
    }

    /// The same camera for its image resized by `scale` to width × height: f' = f · scale and,
    /// pixel centres being at integers, c' = (c + ½) · scale − ½.
    [[nodiscard]] PinholeCamera scaled(double scale, int width, int height) const {
        check_size(width, height);
        return {fx_ * scale, fy_ * scale, (cx_ + 0.5) * scale - 0.5, (cy_ + 0.5) * scale - 0.5,
                width,       height};
    }

    [[nodiscard]] double fx() const noexcept { return fx_; }
    [[nodiscard]] double fy() const noexcept { return fy_; }
    [[nodiscard]] double cx() const noexcept { return cx_; }
    [[nodiscard]] double cy() const noexcept { return cy_; }
    [[nodiscard]] int width() const noexcept { return width_; }
    [[nodiscard]] int height() const noexcept { return height_; }

    /// Pixel intrinsic matrix K (OpenCV).
    [[nodiscard]] Eigen::Matrix3d k() const {
        Eigen::Matrix3d m;
        m << fx_, 0.0, cx_, 0.0, fy_, cy_, 0.0, 0.0, 1.0;
        return m;
    }

    /// Full horizontal FoV in radians, from the left to the right image edge.
    [[nodiscard]] double horizontal_fov_rad() const {
        return std::atan((cx_ + 0.5) / fx_) + std::atan((width_ - 0.5 - cx_) / fx_);
    }
    /// Full vertical FoV in radians, from the top to the bottom image edge.
    [[nodiscard]] double vertical_fov_rad() const {
        return std::atan((cy_ + 0.5) / fy_) + std::atan((height_ - 0.5 - cy_) / fy_);
    }

    /// The reference's normalised-device K (section 6):
    /// diag(1/tan(xfov_half), 1/tan(yfov_half)·H/W, 1), i.e. diag(2fx/W, 2fy/W, 1), for a
    /// centred camera; for the synthetic square crops this is diag(1/tan(fov/2) twice, 1).
    [[nodiscard]] Eigen::Matrix3d reference_ndc_k() const {
        return Eigen::Vector3d(2.0 * fx_ / width_, 2.0 * fy_ / width_, 1.0).asDiagonal();
    }

    /// Pixel coordinate of a camera-frame point (OpenCV axes); requires p.z() ≠ 0.
    [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const noexcept {
        return {fx_ * p_camera.x() / p_camera.z() + cx_, fy_ * p_camera.y() / p_camera.z() + cy_};
    }

    /// Camera-frame ray (z = 1, not normalised) through the pixel coordinate.
    [[nodiscard]] Eigen::Vector3d unproject(const Eigen::Vector2d& pixel) const noexcept {
        return {(pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_, 1.0};
    }

    /// True when the pixel coordinate lies inside the image, [−0.5, W − 0.5) × [−0.5, H − 0.5).
    [[nodiscard]] bool contains(const Eigen::Vector2d& pixel) const noexcept {
        return pixel.x() >= -0.5 && pixel.x() < width_ - 0.5 && pixel.y() >= -0.5 &&
               pixel.y() < height_ - 0.5;
    }

  private:
    PinholeCamera(double fx, double fy, double cx, double cy, int width, int height)
        : fx_(fx), fy_(fy), cx_(cx), cy_(cy), width_(width), height_(height) {}

    static void check_size(int width, int height) {
        if (width <= 0 || height <= 0)
            throw config_error("pinhole camera: image size " + std::to_string(height) + "x" +
                               std::to_string(width) + " (HxW) must be positive");
    }

    double fx_, fy_, cx_, cy_;
    int width_, height_;
};

/// Points closer than this to the camera plane (metres along the optical axis) count as
/// behind it.
inline constexpr double min_depth_m = 1e-9;

/// True when a camera-frame point lies in front of the camera (z > min_depth_m).
[[nodiscard]] inline bool in_front(const Eigen::Vector3d& p_camera) noexcept {
    return p_camera.z() > min_depth_m;
}

/// True when the world point lies in front of the camera at `pose`.
[[nodiscard]] inline bool in_front(const Pose& pose, const Eigen::Vector3d& p_world) {
    return in_front(pose.to_camera(p_world));
}

/// Pixel coordinate of a world point seen by a camera at `pose`, or nothing when the point is
/// behind the camera. The result may lie outside the image; test with contains().
[[nodiscard]] inline std::optional<Eigen::Vector2d>
project_world_point(const Pose& pose, const PinholeCamera& camera, const Eigen::Vector3d& p_world) {
    const Eigen::Vector3d p = pose.to_camera(p_world);
    if (!in_front(p))
        return std::nullopt;
    return camera.project(p);
}

/// Pixel coordinate of a world point when it is in front of the camera and inside the image.
[[nodiscard]] inline std::optional<Eigen::Vector2d>
project_into_image(const Pose& pose, const PinholeCamera& camera, const Eigen::Vector3d& p_world) {
    auto px = project_world_point(pose, camera, p_world);
    if (px && !camera.contains(*px))
        return std::nullopt;
    return px;
}

/// Unit world-frame ray of a pixel coordinate of a camera at `pose`.
[[nodiscard]] inline Eigen::Vector3d world_ray(const Pose& pose, const PinholeCamera& camera,
                                               const Eigen::Vector2d& pixel) {
    return (pose.rotation() * camera.unproject(pixel)).normalized();
}

} // namespace spvloc::geometry
