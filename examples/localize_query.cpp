// SPDX-License-Identifier: Apache-2.0
/// @file Example: localize a photo in a building model with a trained network: generate a home,
/// render a photo-like query at a pose the localizer is not told, prepare the references
/// (render + encode once), localize, and compare with the hidden truth.
///
///   example_localize_query [MODEL]   default models/spvloc-mini.safetensors (or ../models/)
#include <cstdio>
#include <filesystem>
#include <string>

#include <spvloc/geometry/metrics.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/home_generator.hpp>

int main(int argc, char** argv) {
    namespace loc = spvloc::localize;
    std::string model = argc > 1 ? argv[1] : "models/spvloc-mini.safetensors";
    if (argc <= 1 && !std::filesystem::exists(model))
        model = "../models/spvloc-mini.safetensors";

    // The building model and a query photo from a pose we keep to ourselves.
    const spvloc::scene::Scene home = spvloc::scene::generate_home(21);
    const spvloc::geometry::Pose truth = spvloc::geometry::query_pose(
        home.panoramas.front().position_m, {spvloc::deg_to_rad(40.0), 0.0, 0.0});
    const double fov_rad = spvloc::deg_to_rad(90.0);
    const auto camera = spvloc::geometry::PinholeCamera::from_fov(fov_rad, 256, 192);
    const spvloc::geometry::ImageU8 photo =
        spvloc::render::PhotoRenderer(home).perspective(truth, camera);
    std::printf("home: %zu rooms; query photo %dx%d, horizontal FoV 90 deg\n", home.rooms.size(),
                photo.width, photo.height);

    if (!std::filesystem::exists(model)) {
        std::printf("no trained model at '%s' (models/spvloc-mini.safetensors is not shipped "
                    "yet): stopping before localization, nothing was estimated\n",
                    model.c_str());
        return 0;
    }
    // The way in: the weights (any shipped architecture) and the building; the references, one
    // semantic panorama per grid point, are rendered and encoded once (`spvloc prepare` caches
    // them on disk, BuildingLocalizer::from_cache reads them back).
    auto localizer = loc::BuildingLocalizer::from_scene(model, home, loc::room_grid);
    // The best measured pipeline: the top 3 at distinct places, each verified by rendering the
    // model at its pose (a default-constructed LocalizeOptions is the paper's protocol).
    const loc::LocalizeResult result =
        localizer.localize(photo, camera, loc::recommended_options());

    const auto& p = result.pose.position_m();
    const auto e = spvloc::geometry::pose_error(result.pose, truth);
    std::printf("%d references; estimate (%.2f, %.2f, %.2f) m, yaw %.1f deg; confidence %.2f%s; "
                "error %.2f m, %.1f deg; %.1f ms\n",
                localizer.references().size(), p.x(), p.y(), p.z(),
                spvloc::rad_to_deg(spvloc::geometry::yaw_rad(result.pose)), result.confidence,
                result.ambiguous ? " (ambiguous)" : "", e.translation_m, e.rotation_deg,
                result.timing.total_ms);
    return 0;
}
