// SPDX-License-Identifier: Apache-2.0
/// @file Example: generate a home and render what the localizer's references and queries look
/// like: a semantic reference panorama (own room only) and a photo-like RGB panorama.
///
///   example_render_panorama [SEED]   writes render_panorama_{semantic,rgb}.png
#include <cstdio>
#include <cstdlib>

#include <spvloc/io/image.hpp>
#include <spvloc/render.hpp>
#include <spvloc/scene/home_generator.hpp>

int main(int argc, char** argv) {
    const std::uint64_t seed = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 3;
    // A procedural home in metres, z up (Structured3D frame), with panorama positions.
    const spvloc::scene::Scene home = spvloc::scene::generate_home(seed, {.furnished = true});
    const Eigen::Vector3d at = home.panoramas.front().position_m;
    std::printf("home %llu: %zu rooms, panorama at (%.2f, %.2f, %.2f) m\n",
                static_cast<unsigned long long>(seed), home.rooms.size(), at.x(), at.y(), at.z());

    // Semantic panorama of the room containing `at`: class ids 0 void .. 5 window.
    const spvloc::render::SceneRenderer renderer(home);
    const spvloc::render::GBuffer g = renderer.panorama(at, 256, 128);
    int counts[spvloc::scene::semantic_class_count] = {};
    for (std::uint8_t id : g.semantic)
        ++counts[id];
    std::printf("classes: void %d, floor %d, ceiling %d, wall %d, door %d, window %d pixels\n",
                counts[0], counts[1], counts[2], counts[3], counts[4], counts[5]);
    spvloc::io::write_image("render_panorama_semantic.png", spvloc::render::colorize_semantic(g));

    // The same view as a photo-like RGB panorama of the whole (furnished) home.
    const spvloc::render::PhotoRenderer photos(home);
    spvloc::io::write_image("render_panorama_rgb.png", photos.panorama(at, 512, 256));
    std::printf("wrote render_panorama_semantic.png and render_panorama_rgb.png\n");
    return counts[3] > 0 ? 0 : 1; // a room panorama always shows walls
}
