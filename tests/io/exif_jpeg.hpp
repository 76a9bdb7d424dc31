// SPDX-License-Identifier: Apache-2.0
/// @file Test photos with EXIF: a JPEG (stb) with an APP1 segment that libexif builds from the
/// given focal-length tags, as cameras and phones write them.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <libexif/exif-data.h>
#include <optional>
#include <string>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/io/image.hpp>

namespace spvloc::testing {

/// The EXIF tags of a test photo; absent ones are not written.
struct ExifTags {
    std::optional<std::uint16_t> focal_35mm = std::nullopt;        ///< FocalLengthIn35mmFilm, mm
    std::optional<double> focal_mm = std::nullopt;                 ///< FocalLength
    std::optional<double> focal_plane_x_resolution = std::nullopt; ///< pixels per unit
    std::optional<std::uint16_t> focal_plane_unit = std::nullopt;  ///< 2 inch, 3 cm
    std::optional<std::uint32_t> pixel_x_dimension = std::nullopt; ///< PixelXDimension
    std::optional<std::uint16_t> orientation = std::nullopt;       ///< Orientation (IFD0)
};

/// Writes `image` as a JPEG at `path` with an EXIF segment holding `tags`.
inline void write_jpeg_with_exif(const std::filesystem::path& path, const io::Image& image,
                                 const ExifTags& tags) {
    const std::filesystem::path plain = path.string() + ".plain.jpg";
    io::write_image(plain.string(), image);
    std::ifstream in(plain, std::ios::binary);
    const std::vector<char> jpeg((std::istreambuf_iterator<char>(in)), {});
    std::filesystem::remove(plain);

    ExifData* data = exif_data_new();
    const ExifByteOrder order = EXIF_BYTE_ORDER_INTEL;
    exif_data_set_byte_order(data, order);
    ExifMem* mem = exif_mem_new_default();
    const auto add = [&](ExifTag tag, ExifFormat format, unsigned size,
                         ExifIfd ifd = EXIF_IFD_EXIF) {
        ExifEntry* e = exif_entry_new_mem(mem);
        e->data = static_cast<unsigned char*>(exif_mem_alloc(mem, size));
        e->size = size;
        e->tag = tag;
        e->format = format;
        e->components = 1;
        exif_content_add_entry(data->ifd[ifd], e);
        exif_entry_unref(e);
        return e->data;
    };
    const auto rational = [](double v) {
        return ExifRational{std::uint32_t(v * 1000.0 + 0.5), 1000};
    };
    if (tags.focal_35mm)
        exif_set_short(add(EXIF_TAG_FOCAL_LENGTH_IN_35MM_FILM, EXIF_FORMAT_SHORT, 2), order,
                       *tags.focal_35mm);
    if (tags.focal_mm)
        exif_set_rational(add(EXIF_TAG_FOCAL_LENGTH, EXIF_FORMAT_RATIONAL, 8), order,
                          rational(*tags.focal_mm));
    if (tags.focal_plane_x_resolution)
        exif_set_rational(add(EXIF_TAG_FOCAL_PLANE_X_RESOLUTION, EXIF_FORMAT_RATIONAL, 8), order,
                          rational(*tags.focal_plane_x_resolution));
    if (tags.focal_plane_unit)
        exif_set_short(add(EXIF_TAG_FOCAL_PLANE_RESOLUTION_UNIT, EXIF_FORMAT_SHORT, 2), order,
                       *tags.focal_plane_unit);
    if (tags.pixel_x_dimension)
        exif_set_long(add(EXIF_TAG_PIXEL_X_DIMENSION, EXIF_FORMAT_LONG, 4), order,
                      *tags.pixel_x_dimension);
    if (tags.orientation)
        exif_set_short(add(EXIF_TAG_ORIENTATION, EXIF_FORMAT_SHORT, 2, EXIF_IFD_0), order,
                       *tags.orientation);
    unsigned char* segment = nullptr;
    unsigned int length = 0;
    exif_data_save_data(data, &segment, &length); // starts with "Exif\0\0"
    exif_data_unref(data);
    exif_mem_unref(mem);
    if (!segment || length + 2 > 0xFFFF)
        throw io_error("write_jpeg_with_exif: libexif wrote no segment");
    std::ofstream out(path, std::ios::binary);
    const unsigned size = length + 2;
    const char app1[] = {char(0xFF), char(0xD8),      char(0xFF),
                         char(0xE1), char(size >> 8), char(size & 0xFF)};
    out.write(app1, sizeof app1);
    out.write(reinterpret_cast<const char*>(segment), std::streamsize(length));
    out.write(jpeg.data() + 2, std::streamsize(jpeg.size() - 2)); // stb's JPEG after its SOI
    std::free(segment);
}

} // namespace spvloc::testing
