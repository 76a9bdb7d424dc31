// SPDX-License-Identifier: Apache-2.0
/// @file Query camera orientation from yaw, pitch and roll, exactly as the reference samples
/// training and test queries (reference section 5, `Structured3DPlans_Perspective`).
///
/// In the "pano frame" P (x = world x, y = −world z, z = world y):
///   R1 = Rodrigues(y_P, yaw), R2 = Rodrigues(R1·x_P, pitch), R3 = Rodrigues(a, roll),
///   a = R2·R1·z_P (corrected roll) or R2·z_P (the ECCV paper / test CSV variant), R = R3·R2·R1.
/// The reference pose matrix is R_f = T·R·diag(1, −1, 1) with T = [[1,0,0],[0,0,1],[0,−1,0]]
/// (columns right, up, forward); the OpenCV world_from_camera rotation is therefore T·R.
/// Yaw 0 looks along +y, positive yaw turns towards +x, positive pitch looks up.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/geometry/pose.hpp>

namespace spvloc::geometry {

/// Which axis the roll turns about (`PERSP_FROM_PANO_CORRECT_ROLL`).
enum class RollAxis {
    corrected, ///< the camera's own forward axis R2·R1·z_P (reference default, training)
    paper,     ///< R2·z_P, whose effect depends on yaw (ECCV results and the test CSVs)
};

/// Yaw, pitch and roll of a query camera in radians (the test CSV stores integer degrees).
struct YawPitchRoll {
    double yaw_rad = 0.0;
    double pitch_rad = 0.0;
    double roll_rad = 0.0;
};

/// T: maps pano-frame P coordinates to world coordinates.
[[nodiscard]] inline Eigen::Matrix3d world_from_pano_frame() {
    Eigen::Matrix3d t;
    t << 1, 0, 0, 0, 0, 1, 0, -1, 0;
    return t;
}

/// World_from_camera rotation (OpenCV axes) of a query with the given yaw, pitch and roll.
[[nodiscard]] inline Eigen::Matrix3d query_rotation(const YawPitchRoll& ypr,
                                                    RollAxis roll_axis = RollAxis::corrected) {
    using Eigen::AngleAxisd;
    using Eigen::Matrix3d;
    using Eigen::Vector3d;
    // Unit vectors here are the P-frame axes x_P, y_P, z_P.
    const Matrix3d r1 = AngleAxisd(ypr.yaw_rad, Vector3d::UnitY()).toRotationMatrix();
    const Matrix3d r2 = AngleAxisd(ypr.pitch_rad, r1 * Vector3d::UnitX()).toRotationMatrix();
    const Vector3d axis = roll_axis == RollAxis::corrected ? Vector3d(r2 * r1 * Vector3d::UnitZ())
                                                           : Vector3d(r2 * Vector3d::UnitZ());
    const Matrix3d r3 = AngleAxisd(ypr.roll_rad, axis.normalized()).toRotationMatrix();
    return world_from_pano_frame() * (r3 * r2 * r1);
}

/// Query pose: camera at `position_m` (metres, world) oriented by query_rotation.
[[nodiscard]] inline Pose query_pose(const Eigen::Vector3d& position_m, const YawPitchRoll& ypr,
                                     RollAxis roll_axis = RollAxis::corrected) {
    return {query_rotation(ypr, roll_axis), position_m};
}

/// The yaw, pitch and roll of a world_from_camera pose in the corrected convention: the inverse
/// of query_rotation(…, RollAxis::corrected) for |pitch| < 90° (yaw_rad, pitch_rad, and the
/// turn of the right axis about the forward axis away from the horizontal, positive downwards).
[[nodiscard]] inline YawPitchRoll query_angles(const Pose& pose) {
    const Eigen::Vector3d f = pose.forward(), right = pose.right();
    Eigen::Vector3d level_right = f.cross(Eigen::Vector3d::UnitZ());
    if (level_right.norm() < 1e-12) // straight up or down: the roll is part of the yaw
        level_right = right;
    level_right.normalize();
    const Eigen::Vector3d level_up = level_right.cross(f);
    return {yaw_rad(pose), pitch_rad(pose),
            std::atan2(-right.dot(level_up), right.dot(level_right))};
}

} // namespace spvloc::geometry
