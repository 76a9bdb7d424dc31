// SPDX-License-Identifier: Apache-2.0
/// @file PNG/JPG reading and writing through stb (link spvloc::image_io). Decoding always gives
/// 8-bit RGB: grayscale is replicated, alpha dropped, 16-bit PNGs reduced to 8 bits.
///
/// stb's implementation is compiled into Debian's libstb; this header only declares its API.
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <spvloc/core/error.hpp>
#include <spvloc/core/file.hpp>
#include <spvloc/geometry/perspective_crop.hpp>

namespace spvloc::io {

/// An 8-bit interleaved image, rows top to bottom (the geometry module's type, shared with
/// perspective crops and the renderers).
using Image = geometry::ImageU8;

/// A zero-filled image; throws shape_error naming `what` for a non-positive size or channel
/// count outside 1..4.
[[nodiscard]] inline Image make_image(int width, int height, int channels,
                                      const std::string& what = "image") {
    if (width <= 0 || height <= 0 || channels < 1 || channels > 4)
        throw shape_error(what + ": size " + std::to_string(height) + "x" + std::to_string(width) +
                          "x" + std::to_string(channels) + " (HxWxC) is not a valid image");
    Image img{width, height, channels, {}};
    img.pixels.assign(std::size_t(width) * std::size_t(height) * std::size_t(channels), 0);
    return img;
}

/// The largest image read_image_rgb decodes (134 MP, 402 MB as RGB): a few bytes of PNG or JPEG
/// header can declare gigapixels, and decoding would allocate them before noticing anything.
inline constexpr std::uint64_t max_image_pixels = std::uint64_t(1) << 27;

/// Throws format_error when a PNG file declares a chunk longer than the bytes that follow it:
/// stb would first allocate the declared size (up to 4 GB) and only then notice the truncation.
inline void check_png_chunks(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), {});
    static constexpr unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (bytes.size() < 8 || !std::equal(signature, signature + 8, bytes.begin()))
        return;
    for (std::size_t at = 8; at + 8 <= bytes.size();) {
        const std::uint64_t length = (std::uint64_t(bytes[at]) << 24) | (bytes[at + 1] << 16) |
                                     (bytes[at + 2] << 8) | bytes[at + 3];
        if (at + 12 + length > bytes.size())
            throw format_error(path + ": PNG chunk at byte " + std::to_string(at) + " declares " +
                               std::to_string(length) + " bytes, more than the file holds");
        at += 12 + length;
    }
}

/// Decodes a PNG/JPG/BMP/... file to 8-bit RGB. Throws io_error naming the file when it cannot
/// be read or decoded, and format_error when it has no pixels or a PNG chunk is truncated.
[[nodiscard]] inline Image read_image_rgb(const std::string& path) {
    int w = 0, h = 0, c = 0;
    if (!stbi_info(path.c_str(), &w, &h, &c)) {
        const char* why = stbi_failure_reason();
        throw io_error(path + ": cannot read image (" + (why ? why : "unknown reason") + ")");
    }
    if (w <= 0 || h <= 0)
        throw format_error(path + ": image has no pixels (" + std::to_string(h) + "x" +
                           std::to_string(w) + ")");
    if (std::uint64_t(w) * std::uint64_t(h) > max_image_pixels)
        throw format_error(path + ": image is " + std::to_string(h) + "x" + std::to_string(w) +
                           ", more than the " + std::to_string(max_image_pixels / 1000000) +
                           " megapixels spvloc reads");
    check_png_chunks(path);
    // stbi_load converts 16-bit to 8-bit and any channel count to the requested 3.
    unsigned char* data = stbi_load(path.c_str(), &w, &h, &c, 3);
    if (!data) {
        const char* why = stbi_failure_reason();
        throw io_error(path + ": cannot decode image (" + (why ? why : "unknown reason") + ")");
    }
    Image img{w, h, 3, std::vector<std::uint8_t>(data, data + std::size_t(w) * std::size_t(h) * 3)};
    stbi_image_free(data);
    return img;
}

/// Writes an image as PNG, or JPG (quality 95) when the path ends in .jpg/.jpeg. Throws
/// shape_error for an inconsistent image and io_error naming the file when writing fails.
inline void write_image(const std::string& path, const Image& img) {
    if (img.width <= 0 || img.height <= 0 || img.channels < 1 || img.channels > 4 ||
        img.pixels.size() !=
            std::size_t(img.width) * std::size_t(img.height) * std::size_t(img.channels))
        throw shape_error(path + ": cannot write a " + std::to_string(img.height) + "x" +
                          std::to_string(img.width) + "x" + std::to_string(img.channels) +
                          " image from " + std::to_string(img.pixels.size()) + " bytes");
    const auto ends_with = [&](const std::string& suffix) {
        if (path.size() < suffix.size())
            return false;
        for (std::size_t i = 0; i < suffix.size(); ++i)
            if (std::tolower(static_cast<unsigned char>(path[path.size() - suffix.size() + i])) !=
                suffix[i])
                return false;
        return true;
    };
    const bool jpg = ends_with(".jpg") || ends_with(".jpeg");
    std::string bytes; // encoded in memory, then written atomically
    const auto append = [](void* context, void* data, int size) {
        static_cast<std::string*>(context)->append(static_cast<const char*>(data),
                                                   std::size_t(size));
    };
    const int ok = jpg ? stbi_write_jpg_to_func(append, &bytes, img.width, img.height, img.channels,
                                                img.pixels.data(), 95)
                       : stbi_write_png_to_func(append, &bytes, img.width, img.height, img.channels,
                                                img.pixels.data(), img.width * img.channels);
    if (!ok)
        throw io_error(path + ": cannot encode image");
    write_file_atomic(path, bytes);
}

} // namespace spvloc::io
