// SPDX-License-Identifier: Apache-2.0
/// @file Fuzz target: annotation_3d.json bytes -> Scene -> triangulation -> written JSON, which
/// must parse again. Only spvloc::error (and JSON that does not parse) are clean rejections; any
/// other exception, a crash or a sanitizer report is a finding.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/triangulate.hpp>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace spvloc::scene;
    const auto parsed = spvloc::fuzz::parse_json(data, size);
    if (!parsed)
        return 0; // the readers turn this into a format_error
    const nlohmann::json& doc = *parsed;
    Scene scene;
    try {
        scene = parse_annotation(doc, "fuzz.json");
    } catch (const spvloc::error&) {
        return 0;
    }
    const SceneMeshes meshes = triangulate(scene);
    (void)mesh_area_m2(meshes.clipped);
    (void)scene_bounds(scene);
    // What we write, we must read back.
    (void)parse_annotation(annotation_json(scene), "fuzz-roundtrip.json");
    return 0;
}
