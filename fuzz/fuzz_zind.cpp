// SPDX-License-Identifier: Apache-2.0
/// @file Fuzz target: zind_data.json bytes -> every floor converted to a Scene -> triangulation.
/// Only spvloc::error (and JSON that does not parse) are clean rejections.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include <spvloc/scene/triangulate.hpp>
#include <spvloc/scene/zind.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace spvloc::scene;
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(data, data + size);
    } catch (const nlohmann::json::exception&) {
        return 0;
    }
    try {
        for (const std::string& floor : zind_floor_names(doc, "zind_data.json")) {
            const ZindFloor converted = convert_zind_floor(doc, "zind_data.json", floor);
            (void)mesh_area_m2(triangulate(converted.scene).clipped);
        }
    } catch (const spvloc::error&) {
    }
    return 0;
}
