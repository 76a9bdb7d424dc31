// SPDX-License-Identifier: Apache-2.0
/// @file Fuzz target: reference-cache bytes -> read_reference_cache -> check_reference_cache.
/// Only spvloc::error is a clean rejection; an accepted cache must be self-consistent.
#include <cstddef>
#include <cstdint>

#include <spvloc/localize/reference_cache.hpp>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace spvloc::localize;
    const auto path = spvloc::fuzz::scratch_file(data, size, ".cache");
    try {
        const ReferenceSet refs = read_reference_cache(path);
        if (refs.rooms.size() != refs.positions_m.size() ||
            std::size_t(refs.features.shape()[0]) != refs.positions_m.size())
            __builtin_trap();
        check_reference_cache(
            refs, {refs.architecture, refs.model_fingerprint, refs.scene_fingerprint, refs.grid});
    } catch (const spvloc::error&) {
    }
    return 0;
}
