// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/geometry.hpp>

namespace g = spvloc::geometry;
using spvloc::deg_to_rad;

namespace {

/// Gaussian dots (angular sigma) at world directions, dot k in channel k % 3 so that
/// neighbouring dots do not blend: the pattern's value (0-255) in channel ch along ray d.
struct DotPattern {
    std::vector<Eigen::Vector3d> dots;
    double sigma_rad;

    [[nodiscard]] double value(const Eigen::Vector3d& d, int ch) const {
        double v = 0.0;
        for (std::size_t k = int(ch); k < dots.size(); k += 3) {
            const double a = std::acos(std::fmin(1.0, d.normalized().dot(dots[k].normalized())));
            v += 255.0 * std::exp(-0.5 * a * a / (sigma_rad * sigma_rad));
        }
        return std::fmin(255.0, v);
    }
};

/// The pattern as an equirectangular RGB image.
g::ImageU8 dot_panorama(int width, int height, const DotPattern& pattern) {
    g::ImageU8 img{width, height, 3, std::vector<std::uint8_t>(std::size_t(width * height * 3))};
    for (int r = 0; r < height; ++r)
        for (int c = 0; c < width; ++c)
            for (int ch = 0; ch < 3; ++ch)
                img.pixels[std::size_t((r * width + c) * 3 + ch)] = std::uint8_t(
                    std::lround(pattern.value(g::equirect_ray(c, r, width, height), ch)));
    return img;
}

/// The pattern seen directly by a pinhole camera (no panorama in between).
std::vector<double> dot_perspective(const g::Pose& pose, const g::PinholeCamera& cam,
                                    const DotPattern& pattern, int ch) {
    std::vector<double> out(std::size_t(cam.width() * cam.height()));
    for (int r = 0; r < cam.height(); ++r)
        for (int c = 0; c < cam.width(); ++c)
            out[std::size_t(r * cam.width() + c)] =
                pattern.value(g::world_ray(pose, cam, {double(c), double(r)}), ch);
    return out;
}

/// Intensity-weighted centroid, in a (2·half+1)² window around `guess`, of a width×height
/// image given as pixel(col, row).
template <class Pixel>
Eigen::Vector2d centroid(Pixel pixel, int width, int height, const Eigen::Vector2d& guess,
                         int half) {
    double sum = 0, sx = 0, sy = 0;
    const int gc = int(std::lround(guess.x())), gr = int(std::lround(guess.y()));
    for (int r = gr - half; r <= gr + half; ++r)
        for (int c = gc - half; c <= gc + half; ++c) {
            REQUIRE(r >= 0);
            REQUIRE(c >= 0);
            REQUIRE(r < height);
            REQUIRE(c < width);
            const double v = pixel(c, r);
            sum += v;
            sx += v * c;
            sy += v * r;
        }
    REQUIRE(sum > 0);
    return {sx / sum, sy / sum};
}

} // namespace

TEST_SUITE("geometry") {
    TEST_CASE("geometry/perspective_crop: bilinear sampling wraps at the seam, clamps rows") {
        // 4x2 single-channel panorama, column values 0, 40, 80, 120 in row 0, +100 in row 1.
        g::ImageU8 img{4, 2, 1, {0, 40, 80, 120, 100, 140, 180, 220}};
        float v = 0;
        g::sample_equirect_bilinear(img.view(), 1.0, 0.0, &v);
        CHECK(v == doctest::Approx(40.0));
        g::sample_equirect_bilinear(img.view(), 1.25, 0.0, &v);
        CHECK(v == doctest::Approx(50.0));
        g::sample_equirect_bilinear(img.view(), -0.5, 0.0, &v); // seam: between cols 3 and 0
        CHECK(v == doctest::Approx(60.0));
        g::sample_equirect_bilinear(img.view(), 3.5, 0.0, &v);
        CHECK(v == doctest::Approx(60.0));
        g::sample_equirect_bilinear(img.view(), 2.0, 0.5, &v);
        CHECK(v == doctest::Approx(130.0));
        g::sample_equirect_bilinear(img.view(), 2.0, -0.5, &v); // above row 0: clamped
        CHECK(v == doctest::Approx(80.0));
        g::sample_equirect_bilinear(img.view(), 2.0, 1.5, &v);
        CHECK(v == doctest::Approx(180.0));
    }

    TEST_CASE("geometry/perspective_crop: dots land where the pinhole projection says") {
        // Coarse panorama, fine crop: half a panorama pixel is about 2.7 crop pixels, so a
        // half-pixel convention error in the mapping (or the reference's (W - 1) scaling, which
        // is off by up to half a pixel near the seam) fails the bounds below.
        const DotPattern pattern{{{0.0, 1.0, 0.0},
                                  {0.3, 1.0, 0.1},
                                  {-0.35, 1.0, -0.2},
                                  {0.2, 1.0, -0.3},
                                  {0.0, -1.0, 0.05}, // around the seam (-y)
                                  {-0.3, -1.0, 0.2},
                                  {0.25, -1.0, -0.15},
                                  {1.0, 0.1, 0.25},
                                  {1.0, -0.3, -0.1}},
                                 deg_to_rad(1.0)};
        const g::ImageU8 pano = dot_panorama(256, 128, pattern);
        const auto cam = g::PinholeCamera::from_fov(deg_to_rad(60.0), 256, 192);

        struct View {
            g::YawPitchRoll ypr;
            g::RollAxis axis;
        };
        const View views[] = {
            {{0.0, 0.0, 0.0}, g::RollAxis::corrected},
            {{deg_to_rad(5.0), deg_to_rad(-7.0), deg_to_rad(9.0)}, g::RollAxis::corrected},
            {{deg_to_rad(180.0), deg_to_rad(4.0), deg_to_rad(-6.0)}, g::RollAxis::corrected},
            {{deg_to_rad(-170.0), deg_to_rad(8.0), deg_to_rad(10.0)}, g::RollAxis::paper},
            {{deg_to_rad(97.0), deg_to_rad(3.0), deg_to_rad(-10.0)}, g::RollAxis::paper},
        };
        int measured = 0;
        double worst_projection = 0.0; // crop centroid vs pinhole projection of the dot centre
        double worst_direct = 0.0;     // crop centroid vs centroid of the direct pinhole view
        for (const View& view : views) {
            const g::Pose pose = g::query_pose({0, 0, 0}, view.ypr, view.axis);
            const g::ImageU8 crop = g::perspective_crop(pano.view(), pose, cam);
            REQUIRE(crop.width == 256);
            REQUIRE(crop.height == 192);
            for (std::size_t k = 0; k < pattern.dots.size(); ++k) {
                const auto px = g::project_world_point(pose, cam, pattern.dots[k]);
                constexpr int half = 16; // ~4 sigma of a dot in crop pixels
                if (!px || px->x() < half + 1 || px->y() < half + 1 ||
                    px->x() > cam.width() - half - 2 || px->y() > cam.height() - half - 2)
                    continue;
                const int ch = int(k % 3);
                const Eigen::Vector2d c =
                    centroid([&](int col, int row) { return double(crop.at(col, row, ch)); },
                             crop.width, crop.height, *px, half);
                const std::vector<double> direct = dot_perspective(pose, cam, pattern, ch);
                const Eigen::Vector2d cd = centroid(
                    [&](int col, int row) { return direct[std::size_t(row * cam.width() + col)]; },
                    cam.width(), cam.height(), *px, half);
                worst_projection = std::fmax(worst_projection, (c - *px).norm());
                worst_direct = std::fmax(worst_direct, (c - cd).norm());
                ++measured;
            }
        }
        CHECK(measured >= 12);
        CHECK(worst_projection < 0.5);
        CHECK(worst_direct < 0.15);
        MESSAGE("dots measured: " << measured << ", worst centroid error vs projection "
                                  << worst_projection << " px, vs direct view " << worst_direct
                                  << " px");
    }

    TEST_CASE("geometry/perspective_crop: FoV overload, channels and validation") {
        g::ImageU8 grey{8, 4, 1, std::vector<std::uint8_t>(32, 77)};
        const g::Pose pose = g::query_pose({0, 0, 0}, {0.3, 0.1, 0.0});
        const g::ImageU8 out = g::perspective_crop(grey.view(), pose, deg_to_rad(90.0), 5, 7);
        CHECK(out.width == 7);
        CHECK(out.height == 5);
        CHECK(out.channels == 1);
        for (auto v : out.pixels)
            CHECK(v == 77);
        grey.pixels.pop_back();
        CHECK_THROWS_WITH_AS((void)g::perspective_crop(grey.view(), pose, 1.0, 5, 7),
                             doctest::Contains("needs 32 bytes, got 31"), spvloc::shape_error);
        grey.pixels.push_back(0);
        CHECK_THROWS_AS((void)g::perspective_crop(grey.view(), pose, 0.0, 5, 7),
                        spvloc::config_error);
    }
}
