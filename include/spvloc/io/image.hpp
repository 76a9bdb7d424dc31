// SPDX-License-Identifier: Apache-2.0
/// @file PNG/JPG reading and writing through stb (link spvloc::image_io). Decoding always gives
/// 8-bit RGB: grayscale is replicated, alpha dropped, 16-bit PNGs reduced to 8 bits.
///
/// stb's implementation is compiled into Debian's libstb; this header only declares its API.
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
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

/// The largest image file read_image_rgb reads into memory (1 GiB: an uncompressed 16-bit RGB
/// PNG of max_image_pixels is 0.8 GB).
inline constexpr std::uintmax_t max_image_file_bytes = std::uintmax_t(1) << 30;

/// Checks a PNG's chunk lengths against the bytes that follow them and drops empty IDAT chunks,
/// in place; leaves other formats alone. Throws format_error naming the byte offset of a chunk
/// longer than the file: stb would first allocate the declared size (up to 4 GB) and only then
/// notice the truncation. Empty IDAT chunks are valid PNG, but stb copies a leading one from a
/// null buffer (undefined behaviour, found by fuzzing); without them the image is the same.
inline void sanitize_png_chunks(const std::string& path, std::vector<unsigned char>& bytes) {
    static constexpr unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (bytes.size() < 8 || !std::equal(signature, signature + 8, bytes.begin()))
        return;
    for (std::size_t at = 8; at + 8 <= bytes.size();) {
        const std::uint64_t length = (std::uint64_t(bytes[at]) << 24) | (bytes[at + 1] << 16) |
                                     (bytes[at + 2] << 8) | bytes[at + 3];
        const std::uint64_t end = at + 12 + length; // length, type, data, CRC
        if (end > bytes.size())
            throw format_error(path + ": PNG chunk at byte " + std::to_string(at) + " declares " +
                               std::to_string(length) + " bytes, more than the file holds");
        if (length == 0 && std::equal(bytes.begin() + at + 4, bytes.begin() + at + 8, "IDAT"))
            bytes.erase(bytes.begin() + at, bytes.begin() + end);
        else
            at = end;
    }
}

/// stb's reason for its last failure, or "unknown reason" where it gives none.
[[nodiscard]] inline std::string stb_failure() {
    const char* why = stbi_failure_reason();
    return why && *why ? why : "unknown reason";
}

/// Decodes a PNG/JPG/BMP/... file to 8-bit RGB. Throws io_error naming the file when it cannot
/// be read or decoded, and format_error when it has no pixels, more than max_image_pixels or a
/// truncated PNG chunk. The file is read once and decoded from memory.
[[nodiscard]] inline Image read_image_rgb(const std::string& path) {
    std::error_code ec;
    const std::uintmax_t file_bytes = std::filesystem::file_size(path, ec);
    std::ifstream in(path, std::ios::binary);
    if (ec || !in)
        throw io_error(path + ": cannot read image (cannot open a file there)");
    if (file_bytes > max_image_file_bytes)
        throw format_error(path + ": image file is " + std::to_string(file_bytes) +
                           " bytes, more than the " + std::to_string(max_image_file_bytes >> 30) +
                           " GiB spvloc reads");
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), {});
    sanitize_png_chunks(path, bytes);
    const int size = int(bytes.size());
    int w = 0, h = 0, c = 0;
    if (!stbi_info_from_memory(bytes.data(), size, &w, &h, &c)) {
        throw io_error(path + ": cannot read image (" + stb_failure() + ")");
    }
    if (w <= 0 || h <= 0)
        throw format_error(path + ": image has no pixels (" + std::to_string(h) + "x" +
                           std::to_string(w) + ")");
    if (std::uint64_t(w) * std::uint64_t(h) > max_image_pixels)
        throw format_error(path + ": image is " + std::to_string(h) + "x" + std::to_string(w) +
                           ", more than the " + std::to_string(max_image_pixels / 1000000) +
                           " megapixels spvloc reads");
    // stbi_load converts 16-bit to 8-bit and any channel count to the requested 3.
    unsigned char* data = stbi_load_from_memory(bytes.data(), size, &w, &h, &c, 3);
    if (!data) {
        throw io_error(path + ": cannot decode image (" + stb_failure() + ")");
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
