// SPDX-License-Identifier: Apache-2.0
/// @file A generated home written as a Structured3D scene folder with RGB panoramas, as the
/// dataset ships them: what `spvloc synth` writes and the test sets are cropped from.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include <spvloc/io/image.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::data {

/// Writes `scene` to `folder` (scene::write_scene) and, for every panorama position, its RGB
/// panoramas (1024×512, as Structured3D's), furnished and empty, at scene::panorama_rgb_path
/// (sensor-noise seed 7919 · i + 1 for panorama i). `log` receives a line per step.
inline void write_generated_home(const scene::Scene& scene, const std::filesystem::path& folder,
                                 const std::function<void(const std::string&)>& log = {}) {
    scene::write_scene(scene, folder);
    if (log)
        log("rgb panoramas");
    const render::PhotoRenderer renderer(scene);
    for (std::size_t i = 0; i < scene.panoramas.size(); ++i) {
        const scene::Panorama& pano = scene.panoramas[i];
        render::PhotoOptions options;
        options.seed = std::uint64_t(i) * 7919u + 1;
        for (const bool furnished : {true, false}) {
            options.furnished = furnished;
            const std::filesystem::path path = scene::panorama_rgb_path(folder, pano, furnished);
            std::filesystem::create_directories(path.parent_path());
            io::write_image(path.string(), renderer.panorama(pano.position_m, 1024, 512, options));
        }
    }
}

} // namespace spvloc::data
