// SPDX-License-Identifier: Apache-2.0
#include <cmath>

#include <doctest/doctest.h>

#include <spvloc/geometry.hpp>

namespace g = spvloc::geometry;
using spvloc::deg_to_rad;

namespace {

g::YawPitchRoll ypr_deg(double yaw, double pitch, double roll) {
    return {deg_to_rad(yaw), deg_to_rad(pitch), deg_to_rad(roll)};
}

bool near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-12) {
    return (a - b).norm() < tol;
}

} // namespace

TEST_SUITE("geometry") {
    TEST_CASE("geometry/query_rotation: yaw, pitch and roll directions") {
        const g::Pose level = g::query_pose({1, 2, 1.4}, ypr_deg(0, 0, 0));
        CHECK(near(level.forward(), Eigen::Vector3d::UnitY()));
        CHECK(near(level.right(), Eigen::Vector3d::UnitX()));
        CHECK(near(level.up(), Eigen::Vector3d::UnitZ()));
        CHECK(level.position_m() == Eigen::Vector3d(1, 2, 1.4));

        const g::Pose yaw90 = g::query_pose({0, 0, 0}, ypr_deg(90, 0, 0));
        CHECK(near(yaw90.forward(), Eigen::Vector3d::UnitX()));
        CHECK(near(yaw90.right(), -Eigen::Vector3d::UnitY()));
        CHECK(near(yaw90.up(), Eigen::Vector3d::UnitZ()));
        CHECK(g::yaw_rad(yaw90) == doctest::Approx(spvloc::pi / 2));
        CHECK(near(g::query_pose({0, 0, 0}, ypr_deg(-90, 0, 0)).forward(),
                   -Eigen::Vector3d::UnitX()));

        const g::Pose up = g::query_pose({0, 0, 0}, ypr_deg(0, 10, 0));
        CHECK(up.forward().z() == doctest::Approx(std::sin(deg_to_rad(10))));
        CHECK(g::pitch_rad(up) == doctest::Approx(deg_to_rad(10)));
        CHECK(near(up.right(), Eigen::Vector3d::UnitX()));

        // Positive roll turns the right axis downwards (about the forward axis).
        const g::Pose rolled = g::query_pose({0, 0, 0}, ypr_deg(0, 0, 10));
        CHECK(near(rolled.forward(), Eigen::Vector3d::UnitY()));
        CHECK(rolled.right().z() == doctest::Approx(-std::sin(deg_to_rad(10))));
    }

    TEST_CASE("geometry/query_rotation: corrected roll keeps yaw and pitch") {
        for (double yaw : {-180.0, -123.0, -45.0, 0.0, 17.0, 90.0, 179.0})
            for (double pitch : {-10.0, 0.0, 9.0})
                for (double roll : {-10.0, 0.0, 7.0}) {
                    const g::Pose p = g::query_pose({0, 0, 0}, ypr_deg(yaw, pitch, roll));
                    CHECK(g::is_rotation_matrix(p.rotation(), 1.0, 1e-12));
                    CHECK(std::remainder(g::yaw_rad(p) - deg_to_rad(yaw), 2 * spvloc::pi) ==
                          doctest::Approx(0.0).epsilon(1e-12));
                    CHECK(g::pitch_rad(p) == doctest::Approx(deg_to_rad(pitch)));
                    // query_angles inverts it.
                    const g::YawPitchRoll back = g::query_angles(p);
                    CHECK(std::remainder(back.yaw_rad - deg_to_rad(yaw), 2 * spvloc::pi) ==
                          doctest::Approx(0.0).epsilon(1e-12));
                    CHECK(back.pitch_rad == doctest::Approx(deg_to_rad(pitch)));
                    CHECK(back.roll_rad == doctest::Approx(deg_to_rad(roll)).epsilon(1e-9));
                }
    }

    TEST_CASE("geometry/query_rotation: the two roll variants agree at yaw 0 only") {
        for (double pitch : {-10.0, 0.0, 5.0}) {
            const auto a = g::query_rotation(ypr_deg(0, pitch, 8), g::RollAxis::corrected);
            const auto b = g::query_rotation(ypr_deg(0, pitch, 8), g::RollAxis::paper);
            CHECK((a - b).norm() < 1e-12);
        }
        // At yaw 90 the paper's roll axis is world +y, the camera's side axis: "roll" tilts
        // the view up or down instead.
        const g::Pose corrected =
            g::query_pose({0, 0, 0}, ypr_deg(90, 0, 10), g::RollAxis::corrected);
        const g::Pose paper = g::query_pose({0, 0, 0}, ypr_deg(90, 0, 10), g::RollAxis::paper);
        CHECK(near(corrected.forward(), Eigen::Vector3d::UnitX()));
        CHECK(std::abs(paper.forward().z()) == doctest::Approx(std::sin(deg_to_rad(10))));
        CHECK((corrected.rotation() - paper.rotation()).norm() > 0.1);
        // Without roll both variants are the same for any yaw.
        CHECK((g::query_rotation(ypr_deg(63, -7, 0), g::RollAxis::paper) -
               g::query_rotation(ypr_deg(63, -7, 0), g::RollAxis::corrected))
                  .norm() < 1e-12);
    }

    TEST_CASE("geometry/query_rotation: reference matrix R_f = T R diag(1,-1,1)") {
        // Written out for yaw 30, pitch 0, roll 0: forward (sin 30, cos 30, 0), up +z.
        const g::Pose p = g::query_pose({0.5, 0.25, 1.5}, ypr_deg(30, 0, 0));
        const Eigen::Matrix4d m = g::reference_matrix_from_pose(p);
        const double s = 0.5, c = std::sqrt(3.0) / 2;
        Eigen::Matrix3d expected;
        expected << c, 0, s, -s, 0, c, 0, 1, 0;
        CHECK((m.topLeftCorner<3, 3>() - expected).norm() < 1e-12);
        CHECK((m.topRightCorner<3, 1>() - Eigen::Vector3d(500, 250, 1500)).norm() < 1e-9);
    }
}
