// SPDX-License-Identifier: Apache-2.0
/// @file Log and exp maps of unit quaternions in the reference's half-angle form.
///
/// The SPVLoc pose head regresses ℓ = arccos(w)·v/‖v‖ for q = (w, v), w ≥ 0 (reference
/// section 6): ‖ℓ‖ is half the rotation angle. exp maps back with θ = ‖ℓ‖,
/// q = (cos θ, sin θ·ℓ/θ). Quaternions are Hamilton, as Eigen and transforms3d use.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace spvloc::geometry {

/// q or −q, whichever has w ≥ 0 (the same rotation).
[[nodiscard]] inline Eigen::Quaterniond canonical_quaternion(const Eigen::Quaterniond& q) noexcept {
    return q.w() < 0.0 ? Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

/// Half-angle log map ℓ = arccos(w)·v/‖v‖ of the unit quaternion q, after flipping q to w ≥ 0;
/// ‖ℓ‖ ∈ [0, π/2]. Computed as atan2(‖v‖, w), which equals arccos(w) for unit q but keeps full
/// precision near the identity (arccos loses it below ≈1e-8 rad). The zero vector for v = 0.
[[nodiscard]] inline Eigen::Vector3d quaternion_log(const Eigen::Quaterniond& q) noexcept {
    const Eigen::Quaterniond c = canonical_quaternion(q.normalized());
    const double vn = c.vec().norm();
    if (vn == 0.0)
        return Eigen::Vector3d::Zero();
    return (std::atan2(vn, c.w()) / vn) * c.vec();
}

/// Inverse of quaternion_log: θ = ‖ℓ‖, q = (cos θ, sin θ·ℓ/θ), flipped to w ≥ 0 (as
/// `decode_pose_spvloc` does, so any ℓ the network outputs gives a valid rotation).
[[nodiscard]] inline Eigen::Quaterniond quaternion_exp(const Eigen::Vector3d& log_q) noexcept {
    const double theta = log_q.norm();
    // sin θ / θ; its Taylor series is exact to double precision below 1e-4.
    const double sinc = theta < 1e-4 ? 1.0 - theta * theta / 6.0 : std::sin(theta) / theta;
    const Eigen::Vector3d v = sinc * log_q;
    return canonical_quaternion(Eigen::Quaterniond(std::cos(theta), v.x(), v.y(), v.z()));
}

} // namespace spvloc::geometry
