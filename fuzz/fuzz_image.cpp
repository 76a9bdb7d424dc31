// SPDX-License-Identifier: Apache-2.0
/// @file Fuzz target: image file bytes (PNG, JPG, BMP, ...) -> read_image_rgb. stb is compiled
/// into this target (stb_impl.cpp) so that the decoder itself is instrumented. Only
/// spvloc::error is a clean rejection; a decoded image must hold width x height x 3 bytes.
#include <cstddef>
#include <cstdint>

#include <spvloc/io/image.hpp>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto path = spvloc::fuzz::scratch_file(data, size, ".img");
    try {
        const spvloc::io::Image img = spvloc::io::read_image_rgb(path.string());
        if (img.channels != 3 || img.width <= 0 || img.height <= 0 ||
            img.pixels.size() != std::size_t(img.width) * std::size_t(img.height) * 3)
            __builtin_trap();
    } catch (const spvloc::error&) {
    }
    return 0;
}
