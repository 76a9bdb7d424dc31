// SPDX-License-Identifier: Apache-2.0
/// @file io/exif.hpp: the horizontal FoV from FocalLengthIn35mmFilm, from FocalLength with the
/// focal plane resolution, and nothing for files without them.
#include <cmath>
#include <filesystem>

#include <doctest/doctest.h>

#include <spvloc/core/units.hpp>
#include <spvloc/io/exif.hpp>

#include "io/exif_jpeg.hpp"

using namespace spvloc;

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
