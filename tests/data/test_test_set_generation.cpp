// SPDX-License-Identifier: Apache-2.0
/// @file Test-set synthesis: the valid-yaw rule, the semantic filter, determinism per seed, and
/// that every crop re-projects at the pose its CSV row describes (the RGB panoramas here are
/// colour-coded semantic panoramas, so a crop can be compared pixel by pixel with the semantic
/// view rendered at the row's pose).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <doctest/doctest.h>

#include <spvloc/data/test_set_generation.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/render/colorize.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/scene/s3d.hpp>

namespace {

namespace fs = std::filesystem;
using spvloc::data::TestSetOptions;

std::string read_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

/// A generated home written as a scene folder whose "RGB" panoramas (full and empty) are its
/// room-only semantic panoramas in palette colours, 256×512.
fs::path semantic_scene_folder(std::uint64_t seed) {
    const fs::path dir =
        fs::path(SPVLOC_TEST_OUTPUT_DIR) / "evaluation" / ("home_" + std::to_string(seed));
    if (fs::exists(dir / "annotation_3d.json"))
        return dir;
    const spvloc::scene::Scene scene = spvloc::scene::generate_home(seed);
    spvloc::scene::write_scene(scene, dir);
    const spvloc::render::SceneRenderer renderer(scene);
    for (const auto& pano : scene.panoramas) {
        const auto img =
            spvloc::render::colorize_semantic(renderer.panorama(pano.position_m, 512, 256));
        for (const char* level : {"full", "empty"}) {
            const fs::path p = spvloc::scene::panorama_dir(dir, pano) / level;
            fs::create_directories(p);
            spvloc::io::write_image((p / "rgb_rawlight.png").string(), img);
        }
    }
    return dir;
}

/// Class of a palette colour (nearest palette entry).
std::uint8_t class_of(const std::uint8_t* rgb) {
    int best = 0, best_d = 1 << 30;
    for (std::size_t c = 0; c < spvloc::render::semantic_palette.size(); ++c) {
        int d = 0;
        for (int k = 0; k < 3; ++k) {
            const int e = int(rgb[k]) - int(spvloc::render::semantic_palette[c][std::size_t(k)]);
            d += e * e;
        }
        if (d < best_d) {
            best_d = d;
            best = int(c);
        }
    }
    return std::uint8_t(best);
}

} // namespace

TEST_SUITE("data") {
    TEST_CASE("test set: valid yaws face into the room") {
        // Two-room test scene: room A is x ∈ [0, 4], y ∈ [0, 3] m.
        const auto scene =
            spvloc::scene::read_scene(fs::path(SPVLOC_TEST_DATA_DIR) / "scene" / "two_rooms");
        const spvloc::render::SceneRenderer renderer(scene);
        // Near the x = 0 wall, every direction with a −x component ends within 1.6 m, every
        // direction towards +x beyond 3.5 m.
        const auto yaws = spvloc::data::facing_yaws_deg(renderer, {0.5, 1.5, 1.4});
        REQUIRE(!yaws.empty());
        CHECK(yaws.size() < 250);
        for (int yaw : yaws) {
            CHECK(yaw >= -180);
            CHECK(yaw < 180);
            CHECK(std::sin(spvloc::deg_to_rad(yaw)) > 0.0); // yaw 90 looks along +x
        }
        // At the room centre of a 4 × 3 m room the long axis (±x, yaw ±90) wins.
        const auto centre = spvloc::data::facing_yaws_deg(renderer, {2.0, 1.5, 1.4});
        CHECK(std::find(centre.begin(), centre.end(), 90) != centre.end());
        CHECK(std::find(centre.begin(), centre.end(), 0) == centre.end());
        CHECK_THROWS_AS((void)spvloc::data::facing_yaws_deg(renderer, {-5, 1, 1.4}),
                        spvloc::config_error);
    }

    TEST_CASE("test set: the semantic filter") {
        TestSetOptions o;
        std::vector<std::uint8_t> view(1000, 3); // all wall
        CHECK_FALSE(spvloc::data::passes_view_filter(view, o.filter));
        std::fill(view.begin(), view.begin() + 300, 1);
        std::fill(view.begin() + 300, view.begin() + 600, 2);
        CHECK(spvloc::data::passes_view_filter(view, o.filter)); // floor, ceiling, wall
        std::fill(view.begin(), view.begin() + 50, 0);           // 5 % void: rejected
        CHECK_FALSE(spvloc::data::passes_view_filter(view, o.filter));
        view[49] = 1; // 4.9 % void
        CHECK(spvloc::data::passes_view_filter(view, o.filter));
        // A class needs more than 0.2 % of the pixels to count.
        std::vector<std::uint8_t> thin(1000, 3);
        std::fill(thin.begin(), thin.begin() + 500, 1);
        std::fill(thin.begin() + 500, thin.begin() + 502, 4); // 0.2 % door
        CHECK_FALSE(spvloc::data::passes_view_filter(thin, o.filter));
        thin[502] = 4;
        CHECK(spvloc::data::passes_view_filter(thin, o.filter));
    }

    TEST_CASE("test set: same seed, same files; crops re-project at their CSV pose") {
        const fs::path scene = semantic_scene_folder(424242);
        const fs::path root = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "evaluation" / "synth";
        fs::remove_all(root);
        TestSetOptions o;
        o.image_size = 96;
        o.seed = 7;
        o.per_pano = 2;
        o.fov_deg = {90.0};
        o.furniture = spvloc::data::FurnitureLevel::both;
        const std::vector<fs::path> scenes{scene};
        std::vector<std::string> log;
        const auto s1 = spvloc::data::generate_test_set(
            scenes, root / "a", o, [&](const std::string& line) { log.push_back(line); });
        const auto s2 = spvloc::data::generate_test_set(scenes, root / "b", o);
        REQUIRE(s1.queries > 0);
        CHECK(s2.queries == s1.queries);
        CHECK(s1.queries == 2 * s1.samples); // full and empty
        CHECK(log.size() == 1);
        const std::string csv_a = read_file(root / "a" / "testset.csv");
        CHECK(csv_a == read_file(root / "b" / "testset.csv"));
        CHECK(read_file(root / "a" / "testset.json") == read_file(root / "b" / "testset.json"));

        const auto set = spvloc::data::read_test_set(root / "a");
        REQUIRE(set.queries.size() == s1.queries);
        CHECK(set.image_size == 96);
        CHECK(set.roll_axis == spvloc::geometry::RollAxis::corrected);
        for (std::size_t i = 0; i < set.queries.size(); ++i) {
            CHECK(read_file(set.image_path(i)) ==
                  read_file(root / "b" / fs::path(set.queries[i].path) / "rgb_rawlight.png"));
            CHECK(set.scene_path(i) == fs::absolute(scene).lexically_normal());
        }

        o.seed = 8;
        (void)spvloc::data::generate_test_set(scenes, root / "c", o);
        CHECK(read_file(root / "c" / "testset.csv") != csv_a);

        const auto home = spvloc::scene::read_scene(scene);
        const spvloc::render::SceneRenderer renderer(home);
        for (auto roll_axis :
             {spvloc::geometry::RollAxis::corrected, spvloc::geometry::RollAxis::paper}) {
            o.seed = 9;
            o.roll_axis = roll_axis;
            o.furniture = spvloc::data::FurnitureLevel::full;
            o.per_pano = 1;
            o.fov_deg = {60.0, 100.0};
            const fs::path dir =
                root / (roll_axis == spvloc::geometry::RollAxis::paper ? "paper" : "corr");
            (void)spvloc::data::generate_test_set(scenes, dir, o);
            const auto checked = spvloc::data::read_test_set(dir);
            CHECK(checked.roll_axis == roll_axis);
            REQUIRE(!checked.queries.empty());
            bool tilted = false;
            double sum_right = 0.0, sum_shifted = 0.0, sum_other = 0.0;
            for (std::size_t i = 0; i < checked.queries.size(); ++i) {
                const auto& q = checked.queries[i];
                CAPTURE(q.path);
                CHECK(q.furniture == "full");
                CHECK(std::abs(q.pitch_deg) <= 10);
                CHECK(std::abs(q.roll_deg) <= 10);
                tilted = tilted || q.pitch_deg != 0 || q.roll_deg != 0;
                const auto pose = spvloc::data::ground_truth_pose(q, checked.roll_axis);
                const auto camera = spvloc::geometry::PinholeCamera::from_fov(
                    spvloc::deg_to_rad(q.fov_deg), 96, 96);
                const auto view = renderer.perspective(pose, camera);
                if (q.fov_deg == 60.0)
                    CHECK(spvloc::data::passes_view_filter(view.semantic, o.filter));
                const auto crop = spvloc::io::read_image_rgb(checked.image_path(i).string());
                REQUIRE(crop.width == 96);
                const auto agreement = [&](const std::vector<std::uint8_t>& semantic) {
                    std::size_t agree = 0;
                    for (std::size_t p = 0; p < semantic.size(); ++p)
                        agree += class_of(&crop.pixels[3 * p]) == semantic[p];
                    return double(agree) / double(semantic.size());
                };
                const double right = agreement(view.semantic);
                CHECK(right > 0.97); // only pixels at class edges (bilinear blends) may differ
                // Control: the same check at a pose 4° off in yaw, or with the other roll
                // convention, agrees less.
                auto off = q;
                off.yaw_deg += 4;
                const double shifted = agreement(
                    renderer.perspective(spvloc::data::ground_truth_pose(off, roll_axis), camera)
                        .semantic);
                const auto other_axis = roll_axis == spvloc::geometry::RollAxis::paper
                                            ? spvloc::geometry::RollAxis::corrected
                                            : spvloc::geometry::RollAxis::paper;
                const double other = agreement(
                    renderer.perspective(spvloc::data::ground_truth_pose(q, other_axis), camera)
                        .semantic);
                sum_right += right;
                sum_shifted += shifted;
                sum_other += other;
                // camera_pose.txt (S3D perspective format) holds the same pose.
                std::ifstream in(checked.image_path(i).parent_path() / "camera_pose.txt");
                std::string line;
                std::getline(in, line);
                const auto s3d = spvloc::geometry::parse_s3d_camera_pose(line);
                const auto from_file = spvloc::geometry::pose_from_s3d_camera(s3d);
                CHECK(from_file.rotation().isApprox(pose.rotation(), 1e-9));
                // The CSV keeps the position to 1 µm (3 decimals of mm).
                CHECK((from_file.position_m() - pose.position_m()).norm() < 1e-6);
                CHECK(s3d.xfov_half_rad == doctest::Approx(spvloc::deg_to_rad(q.fov_deg) / 2));
            }
            CHECK(tilted);
            const double n = double(checked.queries.size());
            CHECK(sum_shifted / n < sum_right / n - 0.03);
            CHECK(sum_other / n < sum_right / n - 0.03);
        }
    }

    TEST_CASE("test set: bad options and inputs are refused") {
        const fs::path root = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "evaluation" / "bad";
        const fs::path two_rooms = fs::path(SPVLOC_TEST_DATA_DIR) / "scene" / "two_rooms";
        const std::vector<fs::path> scenes{two_rooms};
        TestSetOptions o;
        o.fov_deg = {190.0};
        CHECK_THROWS_WITH_AS(spvloc::data::generate_test_set(scenes, root, o),
                             doctest::Contains("FoV 190"), spvloc::config_error);
        o.fov_deg = {};
        CHECK_THROWS_AS(spvloc::data::generate_test_set(scenes, root, o), spvloc::config_error);
        o = {};
        o.per_pano = 0;
        CHECK_THROWS_AS(spvloc::data::generate_test_set(scenes, root, o), spvloc::config_error);
        o = {};
        o.pitch_range_deg = -1;
        CHECK_THROWS_AS(spvloc::data::generate_test_set(scenes, root, o), spvloc::config_error);
        o = {};
        const std::vector<fs::path> missing{root / "no_scene"};
        CHECK_THROWS_WITH_AS(spvloc::data::generate_test_set(missing, root, o),
                             doctest::Contains("not a scene folder"), spvloc::io_error);
        // two_rooms has a full panorama only: asking for empty ones leaves nothing to crop.
        o.furniture = spvloc::data::FurnitureLevel::empty;
        CHECK_THROWS_WITH_AS(spvloc::data::generate_test_set(scenes, root, o),
                             doctest::Contains("no query"), spvloc::config_error);
    }
}
