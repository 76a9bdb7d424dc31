// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/geometry.hpp>

namespace g = spvloc::geometry;

namespace {

Eigen::Matrix3d axis_angle(const Eigen::Vector3d& axis, double angle_rad) {
    return Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
}

/// A few rotations: identity, generic, near 180 degrees, exactly 180 degrees.
std::vector<Eigen::Matrix3d> sample_rotations() {
    return {Eigen::Matrix3d::Identity(),
            axis_angle({0.3, -0.5, 0.8}, 1.1),
            axis_angle({1, 2, 3}, -2.5),
            axis_angle({0, 0, 1}, spvloc::pi - 1e-7),
            axis_angle({0.6, 0.0, 0.8}, spvloc::pi),
            axis_angle({-0.2, 0.9, 0.1}, 1e-9)};
}

double rotation_distance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    return (a - b).cwiseAbs().maxCoeff();
}

} // namespace

TEST_SUITE("geometry") {
    TEST_CASE("geometry/pose: axes, transforms and isometry") {
        // Camera at (1,2,1.5) looking along +y with z up: right = +x, down = -z.
        Eigen::Matrix3d r;
        r << Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY();
        const g::Pose pose(r, {1.0, 2.0, 1.5});
        CHECK(g::is_rotation_matrix(pose.rotation()));
        CHECK(pose.up() == Eigen::Vector3d::UnitZ());
        const Eigen::Vector3d p_cam = pose.to_camera({1.0, 5.0, 2.5});
        CHECK((p_cam - Eigen::Vector3d(0.0, -1.0, 3.0)).norm() < 1e-12);
        CHECK((pose.to_world(p_cam) - Eigen::Vector3d(1.0, 5.0, 2.5)).norm() < 1e-12);
        const g::Pose back(pose.world_from_camera());
        CHECK(rotation_distance(back.rotation(), r) == 0.0);
        CHECK((pose.camera_from_world() * Eigen::Vector3d(1.0, 5.0, 2.5) - p_cam).norm() < 1e-12);
        CHECK(g::yaw_rad(pose) == doctest::Approx(0.0));
        CHECK(pose.quaternion().w() >= 0.0);
        CHECK(rotation_distance(pose.quaternion().toRotationMatrix(), r) < 1e-12);
    }

    TEST_CASE("geometry/pose: OpenCV <-> mirrored reference matrix <-> camera_pose.txt") {
        for (const Eigen::Matrix3d& r : sample_rotations()) {
            const g::Pose pose(r, {1.25, -3.5, 1.4});
            const Eigen::Matrix4d m = g::reference_matrix_from_pose(pose);
            CHECK(m.topLeftCorner<3, 3>().determinant() == doctest::Approx(-1.0));
            CHECK((m.col(1).head<3>() - pose.up()).norm() < 1e-15);
            CHECK((m.col(2).head<3>() - pose.forward()).norm() < 1e-15);
            CHECK((m.col(3).head<3>() - Eigen::Vector3d(1250.0, -3500.0, 1400.0)).norm() < 1e-9);
            const g::Pose from_m = g::pose_from_reference_matrix(m);
            CHECK(rotation_distance(from_m.rotation(), r) < 1e-15);
            CHECK((from_m.position_m() - pose.position_m()).norm() < 1e-12);

            const g::S3dCameraPose row = g::s3d_camera_from_pose(pose, 0.5, 0.4);
            const g::S3dCameraPose parsed =
                g::parse_s3d_camera_pose(g::format_s3d_camera_pose(row));
            CHECK(parsed.position_mm == row.position_mm);
            CHECK(parsed.forward == row.forward);
            CHECK(parsed.up == row.up);
            CHECK(parsed.xfov_half_rad == 0.5);
            CHECK(parsed.yfov_half_rad == 0.4);
            CHECK(parsed.last == 1.0);
            const g::Pose from_row = g::pose_from_s3d_camera(parsed);
            CHECK(rotation_distance(from_row.rotation(), r) < 1e-12);
            CHECK((from_row.position_m() - pose.position_m()).norm() < 1e-12);
        }
    }

    TEST_CASE("geometry/pose: camera_pose.txt line as Structured3D writes it") {
        // Forward along +x, up tilted (not orthogonal to forward): U = f x up, V = -(f x U).
        const g::S3dCameraPose c = g::parse_s3d_camera_pose(
            "1000 2000 1500\t1 0 0 0.3 0 1 0.785398163 0.6 1\r\n", "scene/camera_pose.txt");
        const g::Pose pose = g::pose_from_s3d_camera(c);
        CHECK((pose.forward() - Eigen::Vector3d::UnitX()).norm() < 1e-12);
        CHECK((pose.right() - Eigen::Vector3d(0, -1, 0)).norm() < 1e-12);
        CHECK((pose.up() - Eigen::Vector3d::UnitZ()).norm() < 1e-12);
        CHECK((pose.position_m() - Eigen::Vector3d(1.0, 2.0, 1.5)).norm() < 1e-12);
        CHECK(g::yaw_rad(pose) == doctest::Approx(spvloc::pi / 2));
        CHECK_THROWS_WITH_AS((void)g::parse_s3d_camera_pose("1 2 3", "a/camera_pose.txt"),
                             doctest::Contains("a/camera_pose.txt: camera pose line has 3 values"),
                             spvloc::format_error);
        CHECK_THROWS_AS((void)g::parse_s3d_camera_pose("1 2 3 4 5 6 7 8 9 10 11 x"),
                        spvloc::format_error);
        CHECK_THROWS_AS((void)g::parse_s3d_camera_pose("1 2 3 4 5 6 7 8 9 10 11 12 13"),
                        spvloc::format_error);
        g::S3dCameraPose bad = c;
        bad.up = bad.forward * 2.0;
        CHECK_THROWS_AS((void)g::pose_from_s3d_camera(bad), spvloc::format_error);
        Eigen::Matrix4d proper = Eigen::Matrix4d::Identity();
        CHECK_THROWS_AS((void)g::pose_from_reference_matrix(proper), spvloc::format_error);
    }

    TEST_CASE("geometry/quaternion: half-angle log/exp round trip") {
        for (const Eigen::Matrix3d& r : sample_rotations()) {
            const Eigen::Quaterniond q = g::canonical_quaternion(Eigen::Quaterniond(r));
            const Eigen::Vector3d l = g::quaternion_log(q);
            CHECK(l.norm() <= spvloc::pi / 2 + 1e-15);
            const Eigen::Quaterniond back = g::quaternion_exp(l);
            CHECK(back.w() >= 0.0);
            CHECK(rotation_distance(back.toRotationMatrix(), r) < 1e-12);
            if (q.w() > 1e-6) // away from the w = 0 sign ambiguity the vector itself round trips
                CHECK((g::quaternion_log(back) - l).norm() < 1e-12);
        }
        // The log is half the rotation angle times the axis.
        const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 2).normalized();
        const Eigen::Vector3d l = g::quaternion_log(Eigen::Quaterniond(axis_angle(axis, 0.8)));
        CHECK((l - 0.4 * axis).norm() < 1e-12);
        // arccos(w) form of the reference, at a generic angle.
        const Eigen::Quaterniond q(axis_angle(axis, 2.0));
        CHECK(l.norm() ==
              doctest::Approx(std::acos(Eigen::Quaterniond(axis_angle(axis, 0.8)).w())));
        CHECK(g::quaternion_log(q).norm() == doctest::Approx(std::acos(q.w())));
        // Near identity keeps full precision: 1e-9 rad gives 5e-10 along the axis.
        const Eigen::Vector3d tiny = g::quaternion_log(Eigen::Quaterniond(axis_angle(axis, 1e-9)));
        CHECK((tiny - 0.5e-9 * axis).norm() < 1e-20);
        CHECK(g::quaternion_log(Eigen::Quaterniond::Identity()) == Eigen::Vector3d::Zero());
        CHECK(g::quaternion_exp(Eigen::Vector3d::Zero()).isApprox(Eigen::Quaterniond::Identity()));
        // Near 180 degrees: the negative-w representative is flipped before the log.
        const Eigen::Quaterniond near_pi(axis_angle(axis, spvloc::pi - 1e-6));
        const Eigen::Quaterniond neg(-near_pi.w(), -near_pi.x(), -near_pi.y(), -near_pi.z());
        CHECK((g::quaternion_log(neg) - g::quaternion_log(near_pi)).norm() < 1e-15);
        CHECK(g::quaternion_log(near_pi).norm() == doctest::Approx(spvloc::pi / 2 - 0.5e-6));
        // exp of a log longer than pi/2 (possible network output) still gives w >= 0.
        CHECK(g::quaternion_exp(Eigen::Vector3d(2.0, 0.0, 0.0)).w() >= 0.0);
    }

    TEST_CASE("geometry/pose: network rotation target encodes and decodes the pose") {
        for (const Eigen::Matrix3d& r : sample_rotations()) {
            const g::Pose pose(r, {2.0, 3.0, 1.4});
            const Eigen::Quaterniond q = g::network_rotation_quaternion(pose);
            CHECK(q.w() >= 0.0);
            // R_w2c = (OpenGL camera-to-world)^T with OpenGL axes [right, up, back].
            Eigen::Matrix3d gl;
            gl << pose.right(), pose.up(), -pose.forward();
            CHECK(rotation_distance(q.toRotationMatrix(), gl.transpose()) < 1e-12);
            const Eigen::Vector3d target = g::network_rotation_target(pose);
            const g::Pose decoded = g::pose_from_network(target, {1.0, 1.0, 1.4}, {1.0, 2.0, 0.0});
            CHECK(rotation_distance(decoded.rotation(), r) < 1e-12);
            CHECK((decoded.position_m() - pose.position_m()).norm() < 1e-12);
        }
        // Camera looking along +y, z up: OpenGL cam-to-world = [x, z, -y]; a +90 deg turn
        // about x, so R_w2c is -90 deg about x: log = (-pi/4, 0, 0).
        Eigen::Matrix3d r;
        r << Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY();
        const Eigen::Vector3d target = g::network_rotation_target(g::Pose(r, {0, 0, 0}));
        CHECK((target - Eigen::Vector3d(-spvloc::pi / 4, 0, 0)).norm() < 1e-12);
    }
}
