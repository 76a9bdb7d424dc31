// SPDX-License-Identifier: Apache-2.0
/// @file Fuzz target: safetensors bytes -> SafeTensors; every tensor it accepts is read in full
/// (so that a view past the buffer trips AddressSanitizer). Only spvloc::error is a clean
/// rejection.
#include <cstddef>
#include <cstdint>

#include <spvloc/io/safetensors.hpp>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto path = spvloc::fuzz::scratch_file(data, size, ".safetensors");
    try {
        const spvloc::io::SafeTensors st(path);
        volatile float sink = 0.0f;
        for (const std::string& name : st.names()) {
            const auto view = st.find(name);
            std::int64_t count = 1;
            for (const auto d : view->shape)
                count *= d;
            if (count != std::int64_t(view->data.size()))
                __builtin_trap(); // the shape must describe exactly the data served
            for (const float v : view->data)
                sink = sink + v;
        }
        (void)st.metadata("architecture");
    } catch (const spvloc::error&) {
    }
    return 0;
}
