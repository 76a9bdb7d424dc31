// SPDX-License-Identifier: Apache-2.0
/// @file Fuzz target: zind_data.json bytes -> every floor converted to a Scene -> triangulation.
/// Only spvloc::error (and JSON that does not parse) are clean rejections.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include <spvloc/scene/triangulate.hpp>
#include <spvloc/scene/zind.hpp>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace spvloc::scene;
    const auto parsed = spvloc::fuzz::parse_json(data, size);
    if (!parsed)
        return 0; // the readers turn this into a format_error
    const nlohmann::json& doc = *parsed;
    try {
        for (const std::string& floor : zind_floor_names(doc, "zind_data.json")) {
            const ZindFloor converted = convert_zind_floor(doc, "zind_data.json", floor);
            (void)mesh_area_m2(triangulate(converted.scene).clipped);
        }
    } catch (const spvloc::error&) {
    }
    return 0;
}
