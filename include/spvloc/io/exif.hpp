// SPDX-License-Identifier: Apache-2.0
/// @file A photo's horizontal field of view from its EXIF data, through Debian's libexif (link
/// spvloc::image_io): `FocalLengthIn35mmFilm` (the 35 mm equivalent, defined on the diagonal),
/// else `FocalLength` with the sensor's `FocalPlaneXResolution` and its unit. The FoV is over the
/// stored pixel width, the image as stb decodes it (EXIF orientation is not applied to either).
#pragma once

#include <cmath>
#include <cstdio>
#include <libexif/exif-data.h>
#include <memory>
#include <optional>
#include <string>

#include <spvloc/core/units.hpp>

namespace spvloc::io {

/// The diagonal of the 36 × 24 mm frame that 35 mm equivalent focal lengths refer to.
inline constexpr double full_frame_diagonal_mm = 43.2666;

/// A field of view read from EXIF and what it was computed from (for the user to check).
struct ExifFov {
    double hfov_deg = 0.0;
    std::string source; ///< e.g. "EXIF FocalLengthIn35mmFilm 26 mm"
};

/// The horizontal FoV of a width × height photo from the EXIF data of the file at `path`, or
/// nothing when the file has no EXIF (PNG, stripped JPEG) or no usable focal length.
[[nodiscard]] inline std::optional<ExifFov> exif_horizontal_fov(const std::string& path, int width,
                                                                int height) {
    if (width <= 0 || height <= 0)
        return std::nullopt;
    const std::unique_ptr<ExifData, decltype(&exif_data_unref)> data(
        exif_data_new_from_file(path.c_str()), &exif_data_unref);
    if (!data)
        return std::nullopt;
    const ExifByteOrder order = exif_data_get_byte_order(data.get());
    const auto entry = [&](ExifTag tag, ExifFormat format) -> const ExifEntry* {
        const ExifEntry* e = exif_content_get_entry(data->ifd[EXIF_IFD_EXIF], tag);
        return e && e->format == format && e->components >= 1 && e->data ? e : nullptr;
    };
    const auto rational = [&](const ExifEntry* e) {
        const ExifRational r = exif_get_rational(e->data, order);
        return r.denominator ? double(r.numerator) / double(r.denominator) : 0.0;
    };
    const auto hfov = [&](double focal_px) {
        return rad_to_deg(2.0 * std::atan(width / (2.0 * focal_px)));
    };
    if (const ExifEntry* e = entry(EXIF_TAG_FOCAL_LENGTH_IN_35MM_FILM, EXIF_FORMAT_SHORT)) {
        const double f35 = exif_get_short(e->data, order);
        if (f35 > 0.0) {
            // The equivalent focal length scales the full-frame diagonal to the photo's.
            const double focal_px = std::hypot(width, height) * f35 / full_frame_diagonal_mm;
            return ExifFov{hfov(focal_px),
                           "EXIF FocalLengthIn35mmFilm " + std::to_string(int(f35)) + " mm"};
        }
    }
    const ExifEntry* focal = entry(EXIF_TAG_FOCAL_LENGTH, EXIF_FORMAT_RATIONAL);
    const ExifEntry* resolution = entry(EXIF_TAG_FOCAL_PLANE_X_RESOLUTION, EXIF_FORMAT_RATIONAL);
    if (!focal || !resolution)
        return std::nullopt;
    // FocalPlaneXResolution: sensor pixels per unit (2 inch, the default; 3 cm), counted at the
    // PixelXDimension the camera wrote (the stored width when absent).
    double unit_mm = 25.4;
    if (const ExifEntry* u = entry(EXIF_TAG_FOCAL_PLANE_RESOLUTION_UNIT, EXIF_FORMAT_SHORT))
        unit_mm = exif_get_short(u->data, order) == 3 ? 10.0 : 25.4;
    double written_width = width;
    if (const ExifEntry* w32 = entry(EXIF_TAG_PIXEL_X_DIMENSION, EXIF_FORMAT_LONG))
        written_width = exif_get_long(w32->data, order);
    else if (const ExifEntry* w16 = entry(EXIF_TAG_PIXEL_X_DIMENSION, EXIF_FORMAT_SHORT))
        written_width = exif_get_short(w16->data, order);
    const double focal_mm = rational(focal), px_per_mm = rational(resolution) / unit_mm;
    if (!(focal_mm > 0.0 && px_per_mm > 0.0 && written_width > 0.0))
        return std::nullopt;
    const double focal_px = focal_mm * px_per_mm * (width / written_width);
    char text[96];
    std::snprintf(text, sizeof text, "EXIF FocalLength %.2f mm, FocalPlaneXResolution %.1f px/mm",
                  focal_mm, px_per_mm);
    return ExifFov{hfov(focal_px), text};
}

} // namespace spvloc::io
