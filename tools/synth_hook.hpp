// SPDX-License-Identifier: Apache-2.0
/// @file Post-steps of `spvloc synth`: other modules (the renderer) register work that runs on
/// the written scene folder, e.g. RGB panoramas into 2D_rendering/<id>/panorama/.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <spvloc/scene/scene.hpp>

namespace spvloc::cli {

/// One post-step: receives the generated scene and the folder it was written to (the folder
/// already holds annotation_3d.json, bbox_3d.json, appearance.json and camera_xyz.txt).
using SynthStep = std::function<void(const scene::Scene&, const std::filesystem::path&)>;

/// Registered post-steps by name, run in name order after the folder is written.
inline std::vector<std::pair<std::string, SynthStep>>& synth_steps() {
    static std::vector<std::pair<std::string, SynthStep>> steps;
    return steps;
}

/// Registers a post-step from a static object in any tools/commands/*.cpp:
/// `const spvloc::cli::SynthStepRegistrar r{"rgb panoramas", [](auto& scene, auto& dir) {...}};`
struct SynthStepRegistrar {
    SynthStepRegistrar(std::string name, SynthStep step) {
        synth_steps().emplace_back(std::move(name), std::move(step));
    }
};

} // namespace spvloc::cli
