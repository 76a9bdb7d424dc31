// SPDX-License-Identifier: Apache-2.0
#include <cmath>

#include <doctest/doctest.h>

#include <spvloc/geometry.hpp>

namespace g = spvloc::geometry;

namespace {

/// Max pixel error of pixel → ray → pixel over every pixel centre of a width×height panorama,
/// with the seam wrap taken into account (x = −0.5 ≡ W − 0.5).
double max_round_trip_error(int width, int height) {
    double worst = 0.0;
    for (int r = 0; r < height; ++r)
        for (int c = 0; c < width; ++c) {
            const Eigen::Vector3d d = g::equirect_ray(c, r, width, height);
            REQUIRE(d.norm() == doctest::Approx(1.0).epsilon(1e-12));
            const Eigen::Vector2d p = g::equirect_pixel(d, width, height);
            double dx = std::abs(p.x() - c);
            dx = std::fmin(dx, std::abs(dx - width));
            worst = std::fmax(worst, std::fmax(dx, std::abs(p.y() - r)));
        }
    return worst;
}

} // namespace

TEST_SUITE("geometry") {
    TEST_CASE("geometry/equirect: pixel -> ray -> pixel round trip over every pixel") {
        CHECK(max_round_trip_error(256, 128) < 1e-9);
        CHECK(max_round_trip_error(37, 19) < 1e-9);
        CHECK(max_round_trip_error(1, 1) < 1e-9);
    }

    TEST_CASE("geometry/equirect: ray -> pixel -> ray round trip on random directions") {
        std::uint64_t state = 12345;
        auto uniform = [&] {
            state = state * 6364136223846793005ULL + 1442695040888963407ULL;
            return double(state >> 11) / double(1ULL << 53) * 2.0 - 1.0;
        };
        for (int i = 0; i < 1000; ++i) {
            const Eigen::Vector3d d = Eigen::Vector3d(uniform(), uniform(), uniform()).normalized();
            const Eigen::Vector2d p = g::equirect_pixel(d, 256, 128);
            CHECK(p.x() >= -0.5);
            CHECK(p.x() <= 255.5);
            CHECK(p.y() >= -0.5);
            CHECK(p.y() <= 127.5);
            CHECK((g::equirect_ray(p.x(), p.y(), 256, 128) - d).norm() < 1e-12);
        }
    }

    TEST_CASE("geometry/equirect: known directions") {
        constexpr int w = 256, h = 128;
        // The edge between the two centre columns (x = W/2 - 0.5) on the horizon looks along +y.
        const Eigen::Vector3d centre = g::equirect_ray(w / 2 - 0.5, h / 2 - 0.5, w, h);
        CHECK((centre - Eigen::Vector3d::UnitY()).norm() < 1e-12);
        CHECK((g::equirect_ray(3 * w / 4 - 0.5, h / 2 - 0.5, w, h) - Eigen::Vector3d::UnitX())
                  .norm() < 1e-12);
        CHECK((g::equirect_ray(w / 4 - 0.5, h / 2 - 0.5, w, h) + Eigen::Vector3d::UnitX()).norm() <
              1e-12);
        CHECK((g::equirect_ray(-0.5, h / 2 - 0.5, w, h) + Eigen::Vector3d::UnitY()).norm() < 1e-12);
        // Pixel column W/2 (its centre) is half a pixel right of +y: towards +x.
        const Eigen::Vector3d c_half = g::equirect_ray(w / 2, h / 2 - 0.5, w, h);
        CHECK(c_half.x() > 0.0);
        CHECK(std::atan2(c_half.x(), c_half.y()) == doctest::Approx(spvloc::pi / w));
        // Row 0 looks up, the last row down; the top edge is the zenith.
        CHECK(g::equirect_ray(10, 0, w, h).z() > 0.999);
        CHECK(g::equirect_ray(10, h - 1, w, h).z() < -0.999);
        CHECK(g::equirect_ray(10, -0.5, w, h).z() == doctest::Approx(1.0));
        const Eigen::Vector2d px = g::equirect_pixel(Eigen::Vector3d::UnitX(), w, h);
        CHECK(px.x() == doctest::Approx(3 * w / 4 - 0.5));
        CHECK(px.y() == doctest::Approx(h / 2 - 0.5));
        const Eigen::Vector2d py = g::equirect_pixel(Eigen::Vector3d(0, 5, 0), w, h);
        CHECK(py.x() == doctest::Approx(w / 2 - 0.5));
        const g::LonLat ll = g::lonlat_from_ray(Eigen::Vector3d(1, 0, 1));
        CHECK(ll.lon_rad == doctest::Approx(spvloc::pi / 2));
        CHECK(ll.lat_rad == doctest::Approx(spvloc::pi / 4));
    }

    TEST_CASE("geometry/equirect: ray table matches equirect_ray and validates its size") {
        const g::EquirectRayTable table(32, 16);
        CHECK(table.rays().size() == 32 * 16);
        for (int r = 0; r < 16; ++r)
            for (int c = 0; c < 32; ++c)
                CHECK((table.at(c, r).cast<double>() - g::equirect_ray(c, r, 32, 16)).norm() <
                      1e-6);
        CHECK(table.rays()[std::size_t(3 * 32 + 5)] == table.at(5, 3));
        CHECK_THROWS_AS(g::EquirectRayTable(0, 16), spvloc::config_error);
        CHECK_THROWS_WITH_AS(g::EquirectRayTable(32, -1), doctest::Contains("-1x32"),
                             spvloc::config_error);
    }
}
