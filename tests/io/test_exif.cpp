// SPDX-License-Identifier: Apache-2.0
/// @file io/exif.hpp: the horizontal FoV from FocalLengthIn35mmFilm, from FocalLength with the
/// focal plane resolution, and nothing for files without them; the orientation tag.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/core/units.hpp>
#include <spvloc/io/exif.hpp>

#include "io/exif_jpeg.hpp"

using namespace spvloc;

TEST_SUITE("io") {
    TEST_CASE("EXIF: the FoV from the 35 mm equivalent, or the focal length and sensor") {
        const std::filesystem::path dir = SPVLOC_TEST_OUTPUT_DIR;
        const io::Image photo = io::make_image(400, 300, 3);

        // 26 mm equivalent (a phone's main camera): the full-frame diagonal maps to the photo's.
        testing::write_jpeg_with_exif(dir / "exif_35mm.jpg", photo, {.focal_35mm = 26});
        const auto a = io::exif_horizontal_fov((dir / "exif_35mm.jpg").string(), 400, 300);
        REQUIRE(a);
        const double focal_px = 500.0 * 26.0 / io::full_frame_diagonal_mm; // diagonal 500 px
        CHECK(a->hfov_deg == doctest::Approx(rad_to_deg(2 * std::atan(200.0 / focal_px))));
        CHECK(a->hfov_deg == doctest::Approx(67.3).epsilon(0.01)); // 79.5° diagonal, 4:3
        CHECK(a->source == "EXIF FocalLengthIn35mmFilm 26 mm");

        // 4.25 mm on a sensor of 4000 px at 648.3 px/mm (6.17 mm wide), written at 4000 px: the
        // photo is that image resized to 400 px. The resolution in pixels per inch (unit 2).
        testing::write_jpeg_with_exif(dir / "exif_sensor.jpg", photo,
                                      {.focal_mm = 4.25,
                                       .focal_plane_x_resolution = 648.3 * 25.4,
                                       .focal_plane_unit = 2,
                                       .pixel_x_dimension = 4000});
        const auto b = io::exif_horizontal_fov((dir / "exif_sensor.jpg").string(), 400, 300);
        REQUIRE(b);
        CHECK(b->hfov_deg ==
              doctest::Approx(rad_to_deg(2 * std::atan(6.17 / (2 * 4.25)))).epsilon(1e-3));
        CHECK(b->source.find("FocalLength 4.25 mm") != std::string::npos);
        // The same in pixels per centimetre, without PixelXDimension (then the stored width).
        testing::write_jpeg_with_exif(
            dir / "exif_cm.jpg", photo,
            {.focal_mm = 4.25, .focal_plane_x_resolution = 64.83, .focal_plane_unit = 3});
        const auto c = io::exif_horizontal_fov((dir / "exif_cm.jpg").string(), 400, 300);
        REQUIRE(c);
        CHECK(c->hfov_deg == doctest::Approx(rad_to_deg(2 * std::atan(200.0 / (4.25 * 6.483)))));

        // A focal length without the sensor, a photo without EXIF, a PNG, a missing file: nothing.
        testing::write_jpeg_with_exif(dir / "exif_focal_only.jpg", photo, {.focal_mm = 4.25});
        CHECK_FALSE(io::exif_horizontal_fov((dir / "exif_focal_only.jpg").string(), 400, 300));
        io::write_image((dir / "exif_none.jpg").string(), photo);
        CHECK_FALSE(io::exif_horizontal_fov((dir / "exif_none.jpg").string(), 400, 300));
        io::write_image((dir / "exif_none.png").string(), photo);
        CHECK_FALSE(io::exif_horizontal_fov((dir / "exif_none.png").string(), 400, 300));
        CHECK_FALSE(io::exif_horizontal_fov((dir / "no_such_photo.jpg").string(), 400, 300));
        // The photo still decodes.
        CHECK(io::read_image_rgb((dir / "exif_35mm.jpg").string()).width == 400);
    }

    TEST_CASE("EXIF: the orientation turns the photo upright, and the FoV is over its width") {
        // A 3 × 2 image with distinct pixels; each orientation against its definition (the stored
        // pixel that the upright one at column x, row y shows).
        io::Image stored = io::make_image(3, 2, 1);
        stored.pixels = {0, 1, 2, 3, 4, 5}; // rows: 0 1 2 / 3 4 5
        const std::vector<std::vector<std::uint8_t>> upright{
            {0, 1, 2, 3, 4, 5}, {2, 1, 0, 5, 4, 3}, {5, 4, 3, 2, 1, 0}, {3, 4, 5, 0, 1, 2},
            {0, 3, 1, 4, 2, 5}, {3, 0, 4, 1, 5, 2}, {5, 2, 4, 1, 3, 0}, {2, 5, 1, 4, 0, 3}};
        for (int o = 1; o <= 8; ++o) {
            CAPTURE(o);
            const io::Image u = io::apply_orientation(stored, o);
            CHECK(u.width == (o >= 5 ? 2 : 3));
            CHECK(u.height == (o >= 5 ? 3 : 2));
            CHECK(u.pixels == upright[std::size_t(o - 1)]);
        }
        CHECK(io::apply_orientation(stored, 0).pixels == stored.pixels); // invalid: as stored
        CHECK(io::apply_orientation(stored, 9).pixels == stored.pixels);

        // A portrait phone photo stored as landscape pixels (400 × 300) with orientation 6.
        const std::filesystem::path dir = SPVLOC_TEST_OUTPUT_DIR;
        io::Image photo = io::make_image(400, 300, 3);
        for (int y = 0; y < 300; ++y) // the stored left half bright: the upright top half
            std::fill_n(photo.pixels.begin() + std::ptrdiff_t(y) * 400 * 3, 200 * 3, 250);
        const auto path = (dir / "exif_portrait.jpg").string();
        testing::write_jpeg_with_exif(path, photo,
                                      {.focal_mm = 4.25,
                                       .focal_plane_x_resolution = 6483,
                                       .focal_plane_unit = 3,
                                       .pixel_x_dimension = 4000,
                                       .orientation = 6});
        CHECK(io::exif_orientation(path) == 6);
        const io::Image up = io::read_photo_rgb(path);
        REQUIRE(up.width == 300);
        REQUIRE(up.height == 400);
        CHECK(up.at(150, 50) > 200); // top (column 150, row 50)
        CHECK(up.at(150, 350) < 50); // bottom
        // The sensor's 4000 px (648.3 px/mm) run along the stored rows, which hold 400 px: the
        // focal length is 4.25 × 648.3 / 10 px, and the FoV spans the upright 300 px.
        const auto fov = io::exif_horizontal_fov(path, up.width, up.height);
        REQUIRE(fov);
        const double focal_px = 4.25 * 648.3 * 400.0 / 4000.0;
        CHECK(fov->hfov_deg == doctest::Approx(rad_to_deg(2 * std::atan(150.0 / focal_px))));
        // No tag, or a PNG: as stored.
        CHECK(io::exif_orientation((dir / "exif_none.png").string()) == 1);
        CHECK(io::read_photo_rgb((dir / "exif_35mm.jpg").string()).width == 400);
    }
}
