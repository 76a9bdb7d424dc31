// SPDX-License-Identifier: Apache-2.0
/// @file Camera pose (world_from_camera, OpenCV axes, metres) and its conversions to the
/// reference's mirrored [right, up, forward] matrices, Structured3D camera_pose.txt rows and
/// the SPVLoc network's rotation target (reference section 6).
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <system_error>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/core/error.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/geometry/quaternion.hpp>

namespace spvloc::geometry {

/// Rigid camera pose: maps camera coordinates to world coordinates (world_from_camera).
/// Camera axes follow OpenCV: x right, y down, z forward. World is Structured3D's, z up,
/// in metres. The rotation's columns are the camera's right, down and forward directions
/// in world coordinates; the translation is the camera centre.
class Pose {
  public:
    /// The identity: camera at the origin looking along world +z with x right.
    Pose() = default;

    /// From a proper rotation (det +1, orthonormal to ~1e-6; checked by
    /// is_rotation_matrix where inputs are untrusted) and the camera centre in metres.
    Pose(const Eigen::Matrix3d& world_from_camera_rotation, const Eigen::Vector3d& position_m)
        : rotation_(world_from_camera_rotation), position_m_(position_m) {}

    /// From an Eigen isometry (world_from_camera).
    explicit Pose(const Eigen::Isometry3d& world_from_camera)
        : rotation_(world_from_camera.linear()), position_m_(world_from_camera.translation()) {}

    /// Rotation taking camera axes to world axes; columns right, down, forward.
    [[nodiscard]] const Eigen::Matrix3d& rotation() const noexcept { return rotation_; }
    /// Camera centre in world coordinates, metres.
    [[nodiscard]] const Eigen::Vector3d& position_m() const noexcept { return position_m_; }

    [[nodiscard]] Eigen::Vector3d right() const { return rotation_.col(0); }
    [[nodiscard]] Eigen::Vector3d down() const { return rotation_.col(1); }
    [[nodiscard]] Eigen::Vector3d up() const { return -rotation_.col(1); }
    [[nodiscard]] Eigen::Vector3d forward() const { return rotation_.col(2); }

    /// Rotation as a unit quaternion (w ≥ 0), world_from_camera.
    [[nodiscard]] Eigen::Quaterniond quaternion() const {
        return canonical_quaternion(Eigen::Quaterniond(rotation_).normalized());
    }

    /// world_from_camera as an Eigen isometry.
    [[nodiscard]] Eigen::Isometry3d world_from_camera() const {
        Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
        t.linear() = rotation_;
        t.translation() = position_m_;
        return t;
    }
    /// camera_from_world as an Eigen isometry.
    [[nodiscard]] Eigen::Isometry3d camera_from_world() const {
        return world_from_camera().inverse();
    }

    /// A world point (metres) in camera coordinates (OpenCV axes, metres).
    [[nodiscard]] Eigen::Vector3d to_camera(const Eigen::Vector3d& p_world) const {
        return rotation_.transpose() * (p_world - position_m_);
    }
    /// A camera point (OpenCV axes, metres) in world coordinates.
    [[nodiscard]] Eigen::Vector3d to_world(const Eigen::Vector3d& p_camera) const {
        return rotation_ * p_camera + position_m_;
    }

    /// Same pose moved to another camera centre.
    [[nodiscard]] Pose with_position(const Eigen::Vector3d& position_m) const {
        return {rotation_, position_m};
    }

  private:
    Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
    Eigen::Vector3d position_m_ = Eigen::Vector3d::Zero();
};

/// True when m is orthonormal to `tol` (‖mᵀm − I‖∞) and det(m) has the sign `det_sign`
/// (+1 for rotations, −1 for the reference's mirrored frames).
[[nodiscard]] inline bool is_rotation_matrix(const Eigen::Matrix3d& m, double det_sign = 1.0,
                                             double tol = 1e-6) {
    if (!m.allFinite())
        return false;
    const double ortho = (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    return ortho <= tol && std::abs(m.determinant() - det_sign) <= 10.0 * tol;
}

/// diag(1, −1, 1): flips the camera's y axis between OpenCV (down) and OpenGL/reference (up).
[[nodiscard]] inline Eigen::Matrix3d flip_y() {
    return Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
}

/// The reference's 4×4 pose matrix (`parse_camera_info`, `decode_pose_spvloc`): the 3×3
/// block has columns [right, up, forward] in world coordinates (a reflection, det −1) and
/// the translation is the camera centre in millimetres.
[[nodiscard]] inline Eigen::Matrix4d reference_matrix_from_pose(const Pose& pose) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = pose.rotation() * flip_y();
    m.topRightCorner<3, 1>() = pose.position_m() * 1e3;
    return m;
}

/// Pose from the reference's mirrored 4×4 matrix (see reference_matrix_from_pose).
/// Throws format_error when the 3×3 block is not an orthonormal reflection.
[[nodiscard]] inline Pose pose_from_reference_matrix(const Eigen::Matrix4d& m) {
    const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
    if (!is_rotation_matrix(r, -1.0, 1e-5))
        throw format_error("reference pose matrix: 3x3 block must be an orthonormal "
                           "[right, up, forward] frame with determinant -1, got determinant " +
                           std::to_string(r.determinant()));
    return {r * flip_y(), m.topRightCorner<3, 1>() * 1e-3};
}

/// diag(1, −1, −1): converts camera axes between OpenCV [right, down, forward] and OpenGL
/// [right, up, back] (its own inverse).
[[nodiscard]] inline Eigen::Matrix3d flip_yz() {
    return Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
}

/// Camera-to-world rotation in OpenGL camera axes [right, up, back] (pyrender, the
/// reference's mask projection): the OpenCV rotation with columns 1 and 2 negated.
[[nodiscard]] inline Eigen::Matrix3d opengl_world_from_camera(const Pose& pose) {
    return pose.rotation() * flip_yz();
}

/// One row of a Structured3D perspective `camera_pose.txt`:
/// t(3) in mm, forward(3), up(3), half horizontal FoV, half vertical FoV (radians), 1.
struct S3dCameraPose {
    Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
    Eigen::Vector3d forward = Eigen::Vector3d::UnitY();
    Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    double xfov_half_rad = pi / 4.0;
    double yfov_half_rad = pi / 4.0;
    double last = 1.0; ///< the trailing value (1 in every file seen)
};

/// Parses the 12 whitespace-separated numbers of a camera_pose.txt line; `source` names the
/// file in errors. Throws format_error on a missing, extra or non-numeric value.
[[nodiscard]] inline S3dCameraPose
parse_s3d_camera_pose(std::string_view line, std::string_view source = "camera_pose.txt") {
    std::array<double, 12> v{};
    std::size_t count = 0;
    const char* p = line.data();
    const char* end = line.data() + line.size();
    while (true) {
        while (p != end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n' || *p == ','))
            ++p;
        if (p == end)
            break;
        if (count == v.size())
            throw format_error(std::string(source) + ": more than 12 values in camera pose line");
        const auto [next, ec] = std::from_chars(p, end, v[count]);
        if (ec != std::errc())
            throw format_error(std::string(source) + ": value " + std::to_string(count + 1) +
                               " of the camera pose line is not a number");
        p = next;
        ++count;
    }
    if (count != v.size())
        throw format_error(std::string(source) + ": camera pose line has " + std::to_string(count) +
                           " values, expected 12");
    S3dCameraPose c;
    c.position_mm = {v[0], v[1], v[2]};
    c.forward = {v[3], v[4], v[5]};
    c.up = {v[6], v[7], v[8]};
    c.xfov_half_rad = v[9];
    c.yfov_half_rad = v[10];
    c.last = v[11];
    return c;
}

/// The camera_pose.txt line (12 numbers, space separated, full double precision).
[[nodiscard]] inline std::string format_s3d_camera_pose(const S3dCameraPose& c) {
    const std::array<double, 12> v{c.position_mm.x(), c.position_mm.y(), c.position_mm.z(),
                                   c.forward.x(),     c.forward.y(),     c.forward.z(),
                                   c.up.x(),          c.up.y(),          c.up.z(),
                                   c.xfov_half_rad,   c.yfov_half_rad,   c.last};
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i) {
        std::array<char, 32> buf{};
        const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v[i]);
        if (i)
            out += ' ';
        out.append(buf.data(), res.ptr);
    }
    return out;
}

/// Pose of a camera_pose.txt row as `parse_camera_info` builds it: U = normalize(f × up),
/// V = −(f × U), with f = normalize(forward); the reference matrix is [U, V, f], so the
/// OpenCV rotation is [U, −V, f]. Throws format_error for a zero forward or up ∥ forward.
[[nodiscard]] inline Pose pose_from_s3d_camera(const S3dCameraPose& c) {
    const double fn = c.forward.norm();
    const Eigen::Vector3d fxu = c.forward.cross(c.up);
    if (!(fn > 0.0) || !(fxu.norm() > 1e-9 * fn * c.up.norm()) || !c.position_mm.allFinite())
        throw format_error("camera_pose.txt: forward must be non-zero and not parallel to up");
    const Eigen::Vector3d f = c.forward / fn;
    const Eigen::Vector3d u = fxu.normalized();
    const Eigen::Vector3d v = -f.cross(u);
    Eigen::Matrix3d r;
    r << u, -v, f;
    return {r, c.position_mm * 1e-3};
}

/// camera_pose.txt row of a pose (forward = reference column 2, up = reference column 1,
/// as `dataset_from_csv.py` writes them) with the given half FoVs in radians.
[[nodiscard]] inline S3dCameraPose s3d_camera_from_pose(const Pose& pose, double xfov_half_rad,
                                                        double yfov_half_rad) {
    S3dCameraPose c;
    c.position_mm = pose.position_m() * 1e3;
    c.forward = pose.forward();
    c.up = pose.up();
    c.xfov_half_rad = xfov_half_rad;
    c.yfov_half_rad = yfov_half_rad;
    return c;
}

/// The network's rotation target as a quaternion (w first, w ≥ 0): the absolute
/// world-to-camera rotation R_w2c = (OpenGL camera-to-world)ᵀ, as `transforms3d.mat2quat`.
[[nodiscard]] inline Eigen::Quaterniond network_rotation_quaternion(const Pose& pose) {
    const Eigen::Matrix3d w2c = opengl_world_from_camera(pose).transpose();
    return canonical_quaternion(Eigen::Quaterniond(w2c).normalized());
}

/// The network's rotation target: half-angle log of network_rotation_quaternion (3 floats).
[[nodiscard]] inline Eigen::Vector3d network_rotation_target(const Pose& pose) {
    return quaternion_log(network_rotation_quaternion(pose));
}

/// Decodes a pose-head output like `decode_pose_spvloc`: rotation from the half-angle log
/// quaternion, position = reference panorama position + predicted offset (metres, world axes).
[[nodiscard]] inline Pose pose_from_network(const Eigen::Vector3d& log_quaternion,
                                            const Eigen::Vector3d& panorama_position_m,
                                            const Eigen::Vector3d& delta_position_m) {
    const Eigen::Matrix3d w2c = quaternion_exp(log_quaternion).toRotationMatrix();
    // w2c is the OpenGL world-to-camera rotation; its transpose has columns [right, up, back].
    return {w2c.transpose() * flip_yz(), panorama_position_m + delta_position_m};
}

/// Yaw of the pose in radians, atan2(f_x, f_y) of the forward axis: 0 looking along +y,
/// +π/2 along +x; the same angle as the panorama longitude (reference section 6).
[[nodiscard]] inline double yaw_rad(const Pose& pose) {
    const Eigen::Vector3d f = pose.forward();
    return std::atan2(f.x(), f.y());
}

/// Pitch of the pose in radians, asin(f_z) of the forward axis: positive looking up.
[[nodiscard]] inline double pitch_rad(const Pose& pose) {
    return std::asin(std::fmax(-1.0, std::fmin(1.0, pose.forward().z())));
}

} // namespace spvloc::geometry
