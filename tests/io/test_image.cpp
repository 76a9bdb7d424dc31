// SPDX-License-Identifier: Apache-2.0
/// @file PNG/JPG round trips and errors of io/image.hpp.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/io/image.hpp>

TEST_SUITE("io") {
    TEST_CASE("image write/read round trip, grayscale conversion and errors naming the file") {
        const std::string dir = SPVLOC_TEST_OUTPUT_DIR;
        spvloc::io::Image rgb = spvloc::io::make_image(5, 3, 3);
        for (std::size_t i = 0; i < rgb.pixels.size(); ++i)
            rgb.pixels[i] = std::uint8_t(i * 7);
        spvloc::io::write_image(dir + "/io_rgb.png", rgb);
        const auto back = spvloc::io::read_image_rgb(dir + "/io_rgb.png");
        CHECK(back.width == 5);
        CHECK(back.height == 3);
        CHECK(back.pixels == rgb.pixels);

        spvloc::io::Image gray = spvloc::io::make_image(4, 2, 1);
        gray.pixels = {0, 50, 100, 150, 200, 250, 10, 20};
        spvloc::io::write_image(dir + "/io_gray.png", gray);
        const auto g = spvloc::io::read_image_rgb(dir + "/io_gray.png");
        REQUIRE(g.channels == 3);
        CHECK(g.at(1, 0, 0) == 50);
        CHECK(g.at(1, 0, 2) == 50);

        spvloc::io::write_image(dir + "/io_rgb.jpg", rgb);
        CHECK(spvloc::io::read_image_rgb(dir + "/io_rgb.jpg").width == 5);

        const std::string bad = dir + "/io_not_an_image.png";
        std::ofstream(bad) << "hello";
        try {
            (void)spvloc::io::read_image_rgb(bad);
            FAIL("no exception");
        } catch (const spvloc::io_error& e) {
            CHECK(std::string(e.what()).find(bad) != std::string::npos);
        }
        CHECK_THROWS_AS((void)spvloc::io::read_image_rgb(dir + "/missing.png"), spvloc::io_error);
        CHECK_THROWS_AS((void)spvloc::io::make_image(0, 3, 3), spvloc::shape_error);
        spvloc::io::Image broken = rgb;
        broken.pixels.resize(broken.pixels.size() - 1);
        CHECK_THROWS_AS(spvloc::io::write_image(dir + "/x.png", broken), spvloc::shape_error);
    }

    TEST_CASE("a header declaring more pixels than spvloc reads is refused before decoding") {
        // A 45-byte PNG whose IHDR declares 12000x12000 RGB (144 MP): stb would allocate 432 MB
        // (it refuses only images over 1 GB itself).
        const std::string path = std::string(SPVLOC_TEST_OUTPUT_DIR) + "/io_huge_header.png";
        const unsigned char png[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0,    13,
                                     'I',  'H', 'D', 'R', 0,    0,    0x2e, 0xe0, 0, 0, 0x2e, 0xe0,
                                     8,    2,   0,   0,   0,    0,    0,    0,    0, 0, 0,    0,
                                     0,    'I', 'E', 'N', 'D',  0,    0,    0,    0};
        std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(png), sizeof png);
        CHECK_THROWS_WITH_AS(
            (void)spvloc::io::read_image_rgb(path),
            doctest::Contains("io_huge_header.png: image is 12000x12000, more than "
                              "the 134 megapixels spvloc reads"),
            spvloc::format_error);
    }

    TEST_CASE(
        "empty IDAT chunks are dropped before stb decodes a PNG, and huge files are refused") {
        const std::string dir = SPVLOC_TEST_OUTPUT_DIR;
        spvloc::io::Image rgb = spvloc::io::make_image(6, 4, 3);
        for (std::size_t i = 0; i < rgb.pixels.size(); ++i)
            rgb.pixels[i] = std::uint8_t(i * 11);
        spvloc::io::write_image(dir + "/io_idat.png", rgb);
        std::ifstream in(dir + "/io_idat.png", std::ios::binary);
        std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
        // After the signature (8) and IHDR (25): an empty IDAT chunk (length 0, type, CRC) as a
        // valid encoder may write it; stb copied it from a null buffer.
        const char empty_idat[] = {0, 0, 0, 0, 'I', 'D', 'A', 'T', 0x35, char(0xaf), 0x06, 0x1e};
        bytes.insert(bytes.begin() + 33, empty_idat, empty_idat + sizeof empty_idat);
        std::ofstream(dir + "/io_idat_empty.png", std::ios::binary)
            .write(bytes.data(), bytes.size());
        CHECK(spvloc::io::read_image_rgb(dir + "/io_idat_empty.png").pixels == rgb.pixels);

        // The fuzzer's input: a 16-bit header, then only an empty IDAT.
        CHECK_THROWS_WITH_AS((void)spvloc::io::read_image_rgb(
                                 SPVLOC_TEST_DATA_DIR "/regressions/image/png_empty_idat.png"),
                             doctest::Contains("png_empty_idat.png: cannot decode image"),
                             spvloc::io_error);

        // A sparse file just over the limit is refused before anything is read.
        const std::string huge = dir + "/io_huge_file.png";
        std::ofstream(huge).put('x');
        std::filesystem::resize_file(huge, spvloc::io::max_image_file_bytes + 1);
        CHECK_THROWS_WITH_AS((void)spvloc::io::read_image_rgb(huge),
                             doctest::Contains("io_huge_file.png: image file is 1073741825 bytes, "
                                               "more than the 1 GiB spvloc reads"),
                             spvloc::format_error);
        std::filesystem::remove(huge);
        CHECK_THROWS_WITH_AS((void)spvloc::io::read_image_rgb(dir),
                             doctest::Contains("cannot read image"), spvloc::io_error);
    }
}
