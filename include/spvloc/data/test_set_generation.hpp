// SPDX-License-Identifier: Apache-2.0
/// @file Test-set generation (`spvloc testset`): perspective queries cropped from the RGB
/// panoramas of scene folders, as the reference's `generate_test_dataset.py` builds them
/// (reference section 8): the valid-yaw rule facing into the room (data/view_rules.hpp), random
/// integer pitch/roll, the test-set view filter with up to 10 attempts, 320×320 crops, written in
/// the format of data/test_set.hpp.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <random>
#include <span>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include <spvloc/core/error.hpp>
#include <spvloc/core/file.hpp>
#include <spvloc/core/rng.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/data/test_set.hpp>
#include <spvloc/data/view_rules.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::data {

/// Which RGB panoramas queries are cropped from.
enum class FurnitureLevel {
    full,  ///< rgb_rawlight of panorama/full
    empty, ///< rgb_rawlight of panorama/empty
    both,  ///< one query of each, with the same pose
};

/// Options of generate_test_set (`spvloc testset`). Defaults follow the reference's
/// `generate_test_dataset.py` and its `full_90_10_10` test set.
struct TestSetOptions {
    std::vector<double> fov_deg{90.0}; ///< one image per FoV, same pose; filter at the smallest
    int pitch_range_deg = 10;          ///< pitch = random integer in [−range, range]
    int roll_range_deg = 10;           ///< roll = random integer in [−range, range]
    std::uint64_t seed = 0;            ///< with the scene order, fixes every query
    int per_pano = 1;                  ///< poses sampled per panorama
    FurnitureLevel furniture = FurnitureLevel::full;
    geometry::RollAxis roll_axis = geometry::RollAxis::corrected; ///< paper: the ECCV variant
    int image_size = 320;                 ///< square query images (the reference's test crops)
    int max_attempts = 10;                ///< poses tried per sample before it is dropped
    ViewFilter filter = test_view_filter; ///< what a pose's semantic view must pass
};

/// What generate_test_set did.
struct TestSetSummary {
    std::size_t queries = 0;           ///< rows written (samples × FoVs × furniture levels)
    std::size_t samples = 0;           ///< accepted poses
    std::size_t rejected_samples = 0;  ///< poses that failed the filter max_attempts times
    std::size_t panoramas = 0;         ///< panoramas that gave at least one query
    std::size_t skipped_panoramas = 0; ///< without the RGB image asked for, or outside the model
};

namespace detail {

/// The folder-name text of a FoV ("90", "67.5").
inline std::string fov_text(double fov_deg) {
    return number_text(fov_deg, 6);
}

/// A reproducible 64-bit seed from the run seed and a sample's indices (std::seed_seq's
/// algorithm is fixed by the standard).
inline std::uint64_t sample_seed(std::uint64_t seed, std::size_t scene, std::size_t pano, int k) {
    std::seed_seq seq{std::uint32_t(seed), std::uint32_t(seed >> 32), std::uint32_t(scene),
                      std::uint32_t(pano), std::uint32_t(k)};
    std::array<std::uint32_t, 2> out{};
    seq.generate(out.begin(), out.end());
    return (std::uint64_t(out[0]) << 32) | out[1];
}

/// The most queries cut from one panorama (each is an image file).
inline constexpr int max_per_pano = 1000;

inline void validate(const TestSetOptions& o) {
    if (o.fov_deg.empty())
        throw config_error("test set: at least one FoV is needed");
    for (double f : o.fov_deg)
        check_fov_deg(f, "test set");
    const bool panoramas =
        std::find(o.fov_deg.begin(), o.fov_deg.end(), panorama_fov_deg) != o.fov_deg.end();
    if (panoramas && (o.fov_deg.size() != 1 || o.pitch_range_deg != 0 || o.roll_range_deg != 0))
        throw config_error("test set: panorama queries (FoV 360) are upright and alone: no other "
                           "FoV, pitch and roll ranges 0");
    if (o.pitch_range_deg < 0 || o.pitch_range_deg > 89 || o.roll_range_deg < 0 ||
        o.roll_range_deg > 180)
        throw config_error("test set: pitch range must lie in [0, 89] and roll range in "
                           "[0, 180] degrees, got " +
                           std::to_string(o.pitch_range_deg) + " and " +
                           std::to_string(o.roll_range_deg));
    if (o.per_pano < 1 || o.per_pano > max_per_pano)
        throw config_error("test set: per-pano count must lie in [1, " +
                           std::to_string(max_per_pano) + "], got " + std::to_string(o.per_pano));
    if (o.image_size < 8 || o.image_size > 4096)
        throw config_error("test set: image size must lie in [8, 4096], got " +
                           std::to_string(o.image_size));
    if (o.max_attempts < 1)
        throw config_error("test set: at least one attempt per sample is needed");
}

} // namespace detail

/// Builds a test set in `out` from Structured3D scene folders with RGB panoramas: for every
/// panorama and k < per_pano, a pose at the panorama position with a valid yaw and random
/// integer pitch/roll, tried up to max_attempts times until the room-only semantic view (at the
/// smallest FoV) passes options.filter; then one crop per FoV and furniture level, written
/// with its camera_pose.txt, and the rows to testset.csv and testset.json. Deterministic for a
/// given seed and scene list. `log` receives one line per scene. Throws config_error for bad
/// options or when no query could be made, io_error/format_error naming unreadable inputs.
inline TestSetSummary generate_test_set(std::span<const std::filesystem::path> scene_folders,
                                        const std::filesystem::path& out,
                                        const TestSetOptions& options,
                                        const std::function<void(const std::string&)>& log = {}) {
    namespace fs = std::filesystem;
    detail::validate(options);
    if (scene_folders.empty())
        throw config_error("test set: no scene folders given");
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec)
        throw io_error(out.string() + ": cannot create folder: " + ec.message());
    const double min_fov_deg = *std::min_element(options.fov_deg.begin(), options.fov_deg.end());
    const bool panoramas = min_fov_deg == panorama_fov_deg;
    const geometry::PinholeCamera check_camera = geometry::PinholeCamera::from_fov(
        deg_to_rad(panoramas ? 90.0 : min_fov_deg), options.image_size, options.image_size);
    std::vector<std::string> furniture_levels;
    if (options.furniture != FurnitureLevel::empty)
        furniture_levels.push_back("full");
    if (options.furniture != FurnitureLevel::full)
        furniture_levels.push_back("empty");

    TestSetSummary summary;
    std::vector<TestQuery> rows;
    std::vector<std::string> labels;
    for (std::size_t s = 0; s < scene_folders.size(); ++s) {
        const fs::path& folder = scene_folders[s];
        if (!fs::is_directory(folder, ec))
            throw io_error(folder.string() +
                           ": not a scene folder (a test set needs the RGB panoramas of a "
                           "Structured3D scene folder)");
        const scene::Scene scene = scene::read_scene(folder);
        const render::SceneRenderer renderer(scene);
        std::string label = fs::absolute(folder).lexically_normal().filename().string();
        if (label.empty())
            label = "scene";
        while (std::find(labels.begin(), labels.end(), label) != labels.end())
            label += "_" + std::to_string(s);
        labels.push_back(label);
        fs::path scene_ref = fs::relative(fs::absolute(folder), fs::absolute(out), ec);
        if (ec || scene_ref.empty())
            scene_ref = fs::absolute(folder).lexically_normal();
        const std::size_t rows_before = rows.size();
        std::size_t skipped = 0;
        for (std::size_t p = 0; p < scene.panoramas.size(); ++p) {
            const scene::Panorama& pano = scene.panoramas[p];
            std::vector<std::pair<std::string, io::Image>> sources;
            for (const std::string& level : furniture_levels) {
                const std::string& rgb = level == "full" ? pano.rgb_path_full : pano.rgb_path_empty;
                if (!rgb.empty())
                    sources.emplace_back(level, io::read_image_rgb(rgb));
            }
            std::vector<int> yaws;
            if (sources.size() == furniture_levels.size()) {
                try {
                    yaws = facing_yaws_deg(renderer, pano.position_m);
                } catch (const config_error&) {
                    yaws.clear(); // the panorama lies outside every room
                }
            }
            if (yaws.empty()) {
                ++skipped;
                continue;
            }
            bool used = false;
            for (int k = 0; k < options.per_pano; ++k) {
                Rng rng(detail::sample_seed(options.seed, s, p, k));
                std::optional<geometry::YawPitchRoll> accepted;
                std::array<int, 3> angles{};
                for (int attempt = 0; attempt < options.max_attempts && !accepted; ++attempt) {
                    angles = {rng.pick(yaws),
                              rng.integer(-options.pitch_range_deg, options.pitch_range_deg),
                              rng.integer(-options.roll_range_deg, options.roll_range_deg)};
                    const geometry::YawPitchRoll ypr{deg_to_rad(angles[0]), deg_to_rad(angles[1]),
                                                     deg_to_rad(angles[2])};
                    if (panoramas) { // any heading: the panorama sees every way
                        angles[0] = rng.integer(-180, 179);
                        accepted = geometry::YawPitchRoll{deg_to_rad(angles[0]), 0.0, 0.0};
                        break;
                    }
                    const render::GBuffer view = renderer.perspective(
                        geometry::query_pose(pano.position_m, ypr, options.roll_axis),
                        check_camera);
                    if (passes_view_filter(view.semantic, options.filter))
                        accepted = ypr;
                }
                if (!accepted) {
                    ++summary.rejected_samples;
                    continue;
                }
                ++summary.samples;
                used = true;
                const geometry::Pose pose =
                    geometry::query_pose(pano.position_m, *accepted, options.roll_axis);
                for (double fov : options.fov_deg) {
                    for (const auto& [level, rgb] : sources) {
                        TestQuery q;
                        q.furniture = level;
                        q.fov_deg = fov;
                        q.yaw_deg = angles[0];
                        q.pitch_deg = angles[1];
                        q.roll_deg = angles[2];
                        q.pitch_range_deg = options.pitch_range_deg;
                        q.roll_range_deg = options.roll_range_deg;
                        q.position_mm = pano.position_m * 1e3;
                        q.scene = scene_ref.generic_string();
                        q.path =
                            label + "/" + std::string(scene::renderings_folder) + "/" + pano.id +
                            (panoramas ? "/panorama_query/" + level
                                       : "/perspective/" + level + "_" + detail::fov_text(fov) +
                                             "_" + std::to_string(options.pitch_range_deg) + "_" +
                                             std::to_string(options.roll_range_deg)) +
                            "/" + std::to_string(k);
                        const fs::path dir = out / fs::path(q.path);
                        fs::create_directories(dir, ec);
                        if (ec)
                            throw io_error(dir.string() +
                                           ": cannot create folder: " + ec.message());
                        if (panoramas) { // the whole panorama, turned to the heading
                            io::write_image(
                                (dir / "rgb_rawlight.png").string(),
                                geometry::turn_equirect(rgb.view(), deg_to_rad(angles[0])));
                        } else {
                            const double half = deg_to_rad(fov) / 2.0;
                            io::write_image(
                                (dir / "rgb_rawlight.png").string(),
                                geometry::perspective_crop(rgb.view(), pose, deg_to_rad(fov),
                                                           options.image_size, options.image_size));
                            write_file_atomic(
                                dir / "camera_pose.txt",
                                geometry::format_s3d_camera_pose(
                                    geometry::s3d_camera_from_pose(pose, half, half)) +
                                    "\n");
                        }
                        rows.push_back(std::move(q));
                    }
                }
            }
            summary.panoramas += used;
        }
        summary.skipped_panoramas += skipped;
        if (log)
            log(folder.string() + ": " + std::to_string(scene.panoramas.size()) + " panoramas (" +
                std::to_string(skipped) + " skipped), " +
                std::to_string(rows.size() - rows_before) + " queries");
    }
    summary.queries = rows.size();
    if (rows.empty())
        throw config_error("test set: no query passed the filter in " +
                           std::to_string(scene_folders.size()) +
                           " scene(s); do the scene folders hold RGB panoramas of the furniture "
                           "level asked for?");
    write_file_atomic(out / "testset.csv", test_set_csv(rows));
    nlohmann::ordered_json meta;
    meta["format"] = "spvloc-testset";
    meta["version"] = 1;
    meta["roll_axis"] = detail::roll_axis_name(options.roll_axis);
    meta["image_size"] = options.image_size;
    meta["seed"] = options.seed;
    meta["fov_deg"] = options.fov_deg;
    meta["pitch_range_deg"] = options.pitch_range_deg;
    meta["roll_range_deg"] = options.roll_range_deg;
    meta["per_pano"] = options.per_pano;
    meta["max_attempts"] = options.max_attempts;
    meta["scenes"] = labels;
    meta["queries"] = summary.queries;
    meta["rejected_samples"] = summary.rejected_samples;
    write_file_atomic(out / "testset.json", meta.dump(2) + "\n");
    return summary;
}

} // namespace spvloc::data
