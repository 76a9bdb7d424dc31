// SPDX-License-Identifier: Apache-2.0
/// @file The one way in: a Localizer prepares its references with its own network and moves
/// to another scene without a new network; BuildingLocalizer does the same from a weight file
/// (and keeps the previous scene when a new one fails); LocalizerBackend drives it through a
/// test set; check_options names every option as its caller calls it.
#include <algorithm>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/builder.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/testing/synthetic_weights.hpp>

using namespace spvloc;
using Mini = nn::MiniConfig;

namespace {

const std::filesystem::path out_dir =
    std::filesystem::path(SPVLOC_TEST_OUTPUT_DIR) / "building_localizer";

const testing::SyntheticWeights& weights() {
    static const testing::SyntheticWeights w = testing::random_weights<Mini>(11);
    return w;
}

/// The weights as a file (BuildingLocalizer reads files).
std::filesystem::path weight_file() {
    static const std::filesystem::path path = [] {
        std::filesystem::create_directories(out_dir);
        const auto p = out_dir / "mini.safetensors";
        weights().write(p);
        return p;
    }();
    return path;
}

/// A 128×128 photo of `home` from `at`, looking along +x.
geometry::ImageU8 photo(const scene::Scene& home, const Eigen::Vector3d& at) {
    return render::PhotoRenderer(home).perspective(
        geometry::query_pose(at, {pi / 2, 0, 0}),
        geometry::PinholeCamera::from_fov(pi / 2, 128, 128));
}

const geometry::PinholeCamera camera = geometry::PinholeCamera::from_fov(pi / 2, 128, 128);

/// Scores and candidate rotations of two results are the same, positions to 1 µm (a cache
/// stores reference positions as float32).
void check_same(const localize::LocalizeResult& a, const localize::LocalizeResult& b) {
    REQUIRE(a.scores.size() == b.scores.size());
    for (std::size_t i = 0; i < a.scores.size(); ++i)
        CHECK(a.scores[i] == b.scores[i]);
    REQUIRE(a.candidates.size() == b.candidates.size());
    for (std::size_t i = 0; i < a.candidates.size(); ++i) {
        CHECK(a.candidates[i].pose.rotation() == b.candidates[i].pose.rotation());
        CHECK((a.candidates[i].pose.position_m() - b.candidates[i].pose.position_m()).norm() <
              1e-6);
    }
}

} // namespace

TEST_SUITE("localize") {
    TEST_CASE("a Localizer prepares with its own network and moves to another scene") {
        const scene::Scene home_a = scene::generate_home(5), home_b = scene::generate_home(6);
        const render::SceneRenderer renderer_a(home_a), renderer_b(home_b);
        localize::Localizer<Mini> loc(weights());
        CHECK_THROWS_WITH_AS((void)loc.references(), doctest::Contains("no references yet"),
                             config_error);
        const auto img = photo(home_a, home_a.panoramas.front().position_m);
        CHECK_THROWS_WITH_AS((void)loc.localize(img, camera),
                             doctest::Contains("no references yet"), config_error);

        const auto refs_a = loc.prepare_references(renderer_a, localize::room_grid, "fp");
        nn::SpvlocNetwork<Mini> other(weights());
        const auto expected =
            localize::prepare(home_a, renderer_a, other, localize::room_grid, "fp");
        REQUIRE(refs_a.features.size() == expected.features.size());
        CHECK(std::equal(refs_a.features.span().begin(), refs_a.features.span().end(),
                         expected.features.span().begin()));
        CHECK(refs_a.positions_m == expected.positions_m);

        loc.use_references(refs_a, &renderer_a);
        const auto options = localize::recommended_options();
        check_same(loc.localize(img, camera, options),
                   localize::Localizer<Mini>(weights(), refs_a, &renderer_a)
                       .localize(img, camera, options));

        // The same network and workspace, another scene: as a fresh Localizer there.
        const auto refs_b = loc.prepare_references(renderer_b, localize::reference_grid, "fp");
        loc.use_references(refs_b, &renderer_b);
        CHECK(&loc.references() == &refs_b);
        const auto img_b = photo(home_b, home_b.panoramas.front().position_m);
        check_same(loc.localize(img_b, camera, options),
                   localize::Localizer<Mini>(weights(), refs_b, &renderer_b)
                       .localize(img_b, camera, options));
    }

    TEST_CASE("BuildingLocalizer: a scene in memory, use_scene, and a failed scene kept out") {
        const scene::Scene home_a = scene::generate_home(5), home_b = scene::generate_home(6);
        auto building =
            localize::BuildingLocalizer::from_scene(weight_file(), home_a, localize::room_grid);
        REQUIRE(building.scene() != nullptr);
        CHECK(building.scene()->rooms.size() == home_a.rooms.size());
        const int refs_a = building.references().size();
        CHECK(refs_a > 0);
        CHECK(building.references().model_fingerprint ==
              localize::model_fingerprint(building.weights()));
        const auto img = photo(home_a, home_a.panoramas.front().position_m);
        const auto first = building.localize(img, camera);

        // A scene without floors (so without a reference grid) is refused; the old one stays.
        scene::SceneBuilder b;
        const int wall = b.add_wall({0, 0}, {3, 0}, 2.5);
        const int ceiling =
            b.add_horizontal(scene::SemanticClass::ceiling, {{0, 0}, {3, 0}, {3, 3}, {0, 3}}, 2.5);
        b.add_room(1, "room", {wall, ceiling});
        CHECK_THROWS_WITH_AS(
            building.use_scene(b.scene(), localize::reference_grid, {}, "no_floor"),
            doctest::Contains("no_floor: scene has no room with a floor polygon"), config_error);
        CHECK(building.references().size() == refs_a);
        check_same(building.localize(img, camera), first);

        building.use_scene(home_b, localize::reference_grid);
        CHECK(building.scene()->rooms.size() == home_b.rooms.size());
        CHECK(building.references().grid.scheme == localize::GridScheme::global);
    }

    TEST_CASE("a user-supplied grid policy places the references; a cache keeps it as listed") {
        /// A policy of the user's: one reference per room, the first of its per-room lattice.
        struct OnePerRoom {
            [[nodiscard]] std::vector<localize::GridPoint> points(const scene::Scene& s) const {
                std::vector<localize::GridPoint> out;
                for (const auto& p : localize::make_grid(s, localize::room_grid))
                    if (out.empty() || out.back().room != p.room)
                        out.push_back(p);
                return out;
            }
            [[nodiscard]] localize::GridSpec spec() const { return localize::ListedGrid::spec(); }
        };
        static_assert(localize::ReferenceGrid<OnePerRoom>);
        const scene::Scene home = scene::generate_home(5);
        auto building = localize::BuildingLocalizer::from_scene(weight_file(), home, OnePerRoom{});
        const localize::ReferenceSet& refs = building.references();
        CHECK(refs.size() == int(home.rooms.size()));
        CHECK(refs.grid.scheme == localize::GridScheme::listed);
        const auto cache = out_dir / "one_per_room.cache";
        localize::write_reference_cache(cache, refs);
        CHECK(localize::read_reference_cache(cache).grid == localize::ListedGrid::spec());
        auto from_cache = localize::BuildingLocalizer::from_cache(weight_file(), cache, false);
        const auto img = photo(home, home.panoramas.front().position_m);
        check_same(from_cache.localize(img, camera), building.localize(img, camera));

        // The same positions as a ListedGrid give the same references.
        const std::vector<Eigen::Vector3d> positions = refs.positions_m;
        building.use_scene(home, localize::ListedGrid{OnePerRoom{}.points(home)});
        CHECK(building.references().positions_m == positions);
        CHECK(building.references().grid.scheme == localize::GridScheme::listed);
    }

    TEST_CASE("LocalizerBackend evaluates a test set with one network, scene after scene") {
        const scene::Scene home = scene::generate_home(7);
        scene::write_scene(home, out_dir / "backend_home");
        localize::LocalizerBackend backend(weight_file(), localize::room_grid,
                                           localize::recommended_options(), {});
        const auto positions = backend.prepare(out_dir / "backend_home");
        CHECK(positions == backend.localizer().references().positions_m);
        const auto at = home.panoramas.front().position_m;
        CHECK(backend.room_at(at.x(), at.y()) == scene::room_at(home, at.x(), at.y()));
        const auto answer = backend.localize(photo(home, at), pi / 2);
        CHECK(answer.poses.size() == 3);
        CHECK(answer.signals.size() == 3);
        for (const auto& s : answer.signals)
            CHECK(s.verification >= 0.0);

        localize::LocalizeOptions bad;
        bad.top_n = 0;
        CHECK_THROWS_WITH_AS(
            localize::LocalizerBackend(weight_file(), localize::room_grid, bad, {}),
            doctest::Contains("top_n must be at least 1, got 0"), config_error);
    }

    TEST_CASE("check_options names each option as its caller calls it") {
        const localize::OptionNames flags{
            "--top",    "--refine",       "--refine-candidates", "--candidate-spacing",
            "--verify", "--verify-weight"};
        struct Row {
            localize::OptionOverrides overrides;
            const char* field_message;
            const char* flag_message;
        };
        const std::vector<Row> rows{
            {{.top_n = 0}, "top_n must be at least 1, got 0", "--top must be at least 1, got 0"},
            {{.refine_iterations = -1},
             "refine_iterations must be >= 0, got -1",
             "--refine must be >= 0, got -1"},
            {{.refine_iterations = 1, .refine_candidates = 4},
             "refine_candidates must be in [1, top_n = 3], got 4",
             "--refine-candidates must be in [1, --top = 3], got 4"},
            {{.refine_candidates = 2},
             "refine_candidates must be 1 without refinement",
             "--refine-candidates must be 1 without refinement (it re-ranks by refinement, and "
             "--refine is 0)"},
            {{.candidate_spacing_m = -1.0},
             "candidate_spacing_m must be a finite distance",
             "--candidate-spacing must be a finite distance in metres >= 0"},
            {{.candidate_spacing_m = std::numeric_limits<double>::infinity()},
             "candidate_spacing_m must be",
             "--candidate-spacing must be"},
            {{.verify_candidates = 4},
             "verify_candidates must be in [0, top_n = 3], got 4",
             "--verify must be in [0, --top = 3], got 4"},
            {{.verify_weight = std::numeric_limits<double>::quiet_NaN()},
             "verify_weight must be a finite weight >= 0",
             "--verify-weight must be a finite"},
        };
        for (const Row& row : rows) {
            CAPTURE(row.flag_message);
            CHECK_THROWS_WITH_AS((void)localize::apply_overrides({}, row.overrides),
                                 doctest::Contains(row.field_message), config_error);
            CHECK_THROWS_WITH_AS((void)localize::apply_overrides({}, row.overrides, flags),
                                 doctest::Contains(row.flag_message), config_error);
        }
        // A smaller top keeps no more verified candidates than it keeps; unset keeps the base.
        const auto o = localize::apply_overrides(localize::recommended_options(), {.top_n = 2});
        CHECK(o.top_n == 2);
        CHECK(o.verify_candidates == 2);
        CHECK(o.candidate_spacing_m == 1.0);
        CHECK(localize::pipeline_key(
                  localize::apply_overrides(localize::recommended_options(), {})) ==
              localize::pipeline_key(localize::recommended_options()));
    }
}
