// SPDX-License-Identifier: Apache-2.0
/// @file A photo as its camera meant it, through Debian's libexif (link spvloc::image_io): the
/// EXIF orientation (phones store portrait photos as landscape pixels plus a tag) and the
/// horizontal field of view from `FocalLengthIn35mmFilm` (the 35 mm equivalent, defined on the
/// diagonal), else `FocalLength` with the sensor's `FocalPlaneXResolution` and its unit.
#pragma once

#include <cmath>
#include <cstdio>
#include <libexif/exif-data.h>
#include <memory>
#include <optional>
#include <string>

#include <spvloc/core/units.hpp>
#include <spvloc/io/image.hpp>

namespace spvloc::io {

/// The diagonal of the 36 × 24 mm frame that 35 mm equivalent focal lengths refer to.
inline constexpr double full_frame_diagonal_mm = 43.2666;

/// A field of view read from EXIF and what it was computed from (for the user to check).
struct ExifFov {
    double hfov_deg = 0.0;
    std::string source; ///< e.g. "EXIF FocalLengthIn35mmFilm 26 mm"
};

namespace detail {
using Data = std::unique_ptr<ExifData, decltype(&exif_data_unref)>;

/// The file's EXIF data, null when it has none (PNG, stripped JPEG, missing file).
inline Data load(const std::string& path) {
    return Data(exif_data_new_from_file(path.c_str()), &exif_data_unref);
}

/// The Orientation tag (IFD0) of loaded EXIF data: 1..8, 1 when absent or invalid.
inline int orientation(const Data& data) {
    if (!data)
        return 1;
    const ExifEntry* e = exif_content_get_entry(data->ifd[EXIF_IFD_0], EXIF_TAG_ORIENTATION);
    if (!e || e->format != EXIF_FORMAT_SHORT || e->components < 1 || !e->data)
        return 1;
    const int value = exif_get_short(e->data, exif_data_get_byte_order(data.get()));
    return value >= 1 && value <= 8 ? value : 1;
}
} // namespace detail

/// The EXIF orientation of the file at `path` (TIFF tag 274): 1 upright, 2 mirrored, 3 turned
/// 180°, 4 flipped, 5 transposed, 6 to be turned 90° clockwise, 7 transversed, 8 to be turned
/// 90° anticlockwise; 1 when the file has no (valid) tag.
[[nodiscard]] inline int exif_orientation(const std::string& path) {
    return detail::orientation(detail::load(path));
}

/// The upright image of `stored` pixels with EXIF orientation `orientation` (1..8; others are
/// taken as 1). Orientations 5..8 swap width and height.
[[nodiscard]] inline Image apply_orientation(const Image& stored, int orientation) {
    if (orientation < 2 || orientation > 8)
        return stored;
    const int w = stored.width, h = stored.height, c = stored.channels;
    const bool swap = orientation >= 5;
    Image out = make_image(swap ? h : w, swap ? w : h, c);
    for (int y = 0; y < out.height; ++y)
        for (int x = 0; x < out.width; ++x) {
            int sx = x, sy = y; // orientation 1
            switch (orientation) {
            case 2:
                sx = w - 1 - x;
                break;
            case 3:
                sx = w - 1 - x, sy = h - 1 - y;
                break;
            case 4:
                sy = h - 1 - y;
                break;
            case 5:
                sx = y, sy = x;
                break;
            case 6:
                sx = y, sy = h - 1 - x;
                break;
            case 7:
                sx = w - 1 - y, sy = h - 1 - x;
                break;
            case 8:
                sx = w - 1 - y, sy = x;
                break;
            }
            const std::size_t from = (std::size_t(sy) * std::size_t(w) + std::size_t(sx)) * c;
            const std::size_t to = (std::size_t(y) * std::size_t(out.width) + std::size_t(x)) * c;
            std::copy_n(stored.pixels.begin() + std::ptrdiff_t(from), c,
                        out.pixels.begin() + std::ptrdiff_t(to));
        }
    return out;
}

/// A photo as it is meant to be seen: read_image_rgb turned upright by its EXIF orientation.
/// Throws what read_image_rgb throws.
[[nodiscard]] inline Image read_photo_rgb(const std::string& path) {
    return apply_orientation(read_image_rgb(path), exif_orientation(path));
}

/// The horizontal FoV of the upright photo at `path` (width × height as read_photo_rgb gives
/// it) from its EXIF data, or nothing when the file has no EXIF (PNG, stripped JPEG) or no
/// usable focal length. The sensor's resolution tags count along the stored rows, which an
/// orientation of 5..8 turns into the photo's columns.
[[nodiscard]] inline std::optional<ExifFov> exif_horizontal_fov(const std::string& path, int width,
                                                                int height) {
    if (width <= 0 || height <= 0)
        return std::nullopt;
    const detail::Data data = detail::load(path);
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
    const int stored_width = detail::orientation(data) >= 5 ? height : width;
    double written_width = stored_width;
    if (const ExifEntry* w32 = entry(EXIF_TAG_PIXEL_X_DIMENSION, EXIF_FORMAT_LONG))
        written_width = exif_get_long(w32->data, order);
    else if (const ExifEntry* w16 = entry(EXIF_TAG_PIXEL_X_DIMENSION, EXIF_FORMAT_SHORT))
        written_width = exif_get_short(w16->data, order);
    const double focal_mm = rational(focal), px_per_mm = rational(resolution) / unit_mm;
    if (!(focal_mm > 0.0 && px_per_mm > 0.0 && written_width > 0.0))
        return std::nullopt;
    const double focal_px = focal_mm * px_per_mm * (stored_width / written_width);
    char text[96];
    std::snprintf(text, sizeof text, "EXIF FocalLength %.2f mm, FocalPlaneXResolution %.1f px/mm",
                  focal_mm, px_per_mm);
    return ExifFov{hfov(focal_px), text};
}

} // namespace spvloc::io
