// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <limits>

#include <doctest/doctest.h>

#include <spvloc/geometry.hpp>

namespace g = spvloc::geometry;

TEST_SUITE("geometry") {
    TEST_CASE("geometry/pinhole: camera from horizontal FoV") {
        const auto cam = g::PinholeCamera::from_fov(spvloc::deg_to_rad(90.0), 256, 256);
        CHECK(cam.fx() == doctest::Approx(128.0));
        CHECK(cam.fy() == doctest::Approx(128.0));
        CHECK(cam.cx() == 127.5);
        CHECK(cam.cy() == 127.5);
        CHECK(g::focal_px_from_fov(spvloc::deg_to_rad(60.0), 320) ==
              doctest::Approx(160.0 / std::tan(spvloc::deg_to_rad(30.0))));
        // A ray at 45 degrees hits the right image edge x = W - 0.5.
        const Eigen::Vector2d edge = cam.project({1.0, 0.0, 1.0});
        CHECK(edge.x() == doctest::Approx(255.5));
        CHECK(edge.y() == doctest::Approx(127.5));
        CHECK(cam.horizontal_fov_rad() == doctest::Approx(spvloc::pi / 2));
        CHECK((cam.reference_ndc_k() - Eigen::Matrix3d::Identity()).norm() < 1e-12);
        CHECK(cam.contains({-0.5, 0.0}));
        CHECK(!cam.contains({255.5, 0.0}));
        CHECK(!cam.contains({0.0, -0.6}));
    }

    TEST_CASE("geometry/pinhole: reference normalised-device K on a non-square image") {
        const double fov = spvloc::deg_to_rad(60.0);
        const auto cam = g::PinholeCamera::from_fov(fov, 320, 240);
        const double yfov_half = 0.5 * cam.vertical_fov_rad();
        CHECK(std::tan(yfov_half) == doctest::Approx(120.0 / cam.fy()));
        const Eigen::Matrix3d ndc = cam.reference_ndc_k();
        CHECK(ndc(0, 0) == doctest::Approx(1.0 / std::tan(fov / 2)));
        CHECK(ndc(1, 1) == doctest::Approx(1.0 / std::tan(yfov_half) * 240.0 / 320.0));
        CHECK(ndc(2, 2) == 1.0);
        // The reference's projection col = ((ndc_x * x / z) + 1) / 2 * W in edge coordinates
        // is our pixel-centre coordinate plus 0.5.
        const Eigen::Vector3d p(0.3, -0.2, 1.7);
        const Eigen::Vector2d px = cam.project(p);
        CHECK((ndc(0, 0) * p.x() / p.z() + 1.0) / 2.0 * 320.0 == doctest::Approx(px.x() + 0.5));
        CHECK((ndc(1, 1) * 320.0 / 240.0 * p.y() / p.z() + 1.0) / 2.0 * 240.0 ==
              doctest::Approx(px.y() + 0.5));
    }

    TEST_CASE("geometry/pinhole: a resized image's camera sees every point at the resized pixel") {
        const auto cam = g::PinholeCamera::from_fov(1.1, 320, 240);
        const auto half = cam.scaled(0.4, 128, 96);
        CHECK(half.width() == 128);
        CHECK(half.horizontal_fov_rad() == doctest::Approx(1.1));
        for (const Eigen::Vector3d& p :
             {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-1, 1, 3)}) {
            const Eigen::Vector2d a = cam.project(p), b = half.project(p);
            CHECK(b.x() == doctest::Approx((a.x() + 0.5) * 0.4 - 0.5));
            CHECK(b.y() == doctest::Approx((a.y() + 0.5) * 0.4 - 0.5));
        }
    }

    TEST_CASE("geometry/pinhole: camera from K, project/unproject round trip") {
        Eigen::Matrix3d k;
        k << 300.0, 0.0, 161.0, 0.0, 310.0, 118.5, 0.0, 0.0, 1.0;
        const auto cam = g::PinholeCamera::from_k(k, 320, 240);
        CHECK(cam.k() == k);
        for (double x : {-0.5, 0.0, 100.25, 319.5})
            for (double y : {-0.5, 17.0, 239.5}) {
                const Eigen::Vector3d ray = cam.unproject({x, y});
                CHECK(ray.z() == 1.0);
                const Eigen::Vector2d back = cam.project(2.5 * ray);
                CHECK(back.x() == doctest::Approx(x));
                CHECK(back.y() == doctest::Approx(y));
            }
        CHECK(cam.horizontal_fov_rad() ==
              doctest::Approx(std::atan(161.5 / 300.0) + std::atan(158.5 / 300.0)));
    }

    TEST_CASE("geometry/pinhole: validation names the bad value") {
        CHECK_THROWS_WITH_AS((void)g::PinholeCamera::from_fov(0.0, 256, 256),
                             doctest::Contains("FoV 0.000000 rad"), spvloc::config_error);
        CHECK_THROWS_AS((void)g::PinholeCamera::from_fov(spvloc::pi, 256, 256),
                        spvloc::config_error);
        CHECK_THROWS_AS((void)g::PinholeCamera::from_fov(-1.0, 256, 256), spvloc::config_error);
        CHECK_THROWS_AS(
            (void)g::PinholeCamera::from_fov(std::numeric_limits<double>::quiet_NaN(), 256, 256),
            spvloc::config_error);
        CHECK_THROWS_WITH_AS((void)g::PinholeCamera::from_fov(1.0, 0, 256),
                             doctest::Contains("width 0"), spvloc::config_error);
        CHECK_THROWS_WITH_AS((void)g::PinholeCamera::from_fov(1.0, 256, -3),
                             doctest::Contains("-3x256"), spvloc::config_error);
        CHECK_NOTHROW((void)g::PinholeCamera::from_fov(spvloc::pi - 1e-6, 1, 1));
        Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
        k(0, 0) = -5.0;
        CHECK_THROWS_WITH_AS((void)g::PinholeCamera::from_k(k, 10, 10), doctest::Contains("fx=-5"),
                             spvloc::config_error);
        k(0, 0) = 5.0;
        k(0, 1) = 0.1;
        CHECK_THROWS_AS((void)g::PinholeCamera::from_k(k, 10, 10), spvloc::config_error);
    }

    TEST_CASE("geometry/pinhole: world point projection and in-front test") {
        // Camera at (0,0,1.5) looking along +y, z up.
        const g::Pose pose =
            g::query_pose({0.0, 0.0, 1.5}, {0.0, 0.0, 0.0}, g::RollAxis::corrected);
        const auto cam = g::PinholeCamera::from_fov(spvloc::deg_to_rad(90.0), 200, 100);
        const auto centre = g::project_world_point(pose, cam, {0.0, 4.0, 1.5});
        REQUIRE(centre.has_value());
        CHECK(centre->x() == doctest::Approx(99.5));
        CHECK(centre->y() == doctest::Approx(49.5));
        // Up and right in the world are up (smaller row) and right (larger column) in the image.
        const auto ur = g::project_world_point(pose, cam, {1.0, 4.0, 2.0});
        REQUIRE(ur.has_value());
        CHECK(ur->x() == doctest::Approx(99.5 + 100.0 * 0.25));
        CHECK(ur->y() == doctest::Approx(49.5 - 100.0 * 0.125));
        CHECK(g::in_front(pose, {0.0, 0.1, 0.0}));
        CHECK(!g::in_front(pose, {0.0, -0.1, 1.5}));
        CHECK(!g::project_world_point(pose, cam, {3.0, -1.0, 1.5}).has_value());
        CHECK(g::project_world_point(pose, cam, {30.0, 1.0, 1.5}).has_value());
        CHECK(!g::project_into_image(pose, cam, {30.0, 1.0, 1.5}).has_value());
        CHECK(g::project_into_image(pose, cam, {0.0, 4.0, 1.5}).has_value());
        const Eigen::Vector3d ray = g::world_ray(pose, cam, *ur);
        CHECK((ray - Eigen::Vector3d(1.0, 4.0, 0.5).normalized()).norm() < 1e-12);
    }
}
