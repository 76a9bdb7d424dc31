// SPDX-License-Identifier: Apache-2.0
/// @file Panorama queries (localize/panorama.hpp): pooling of the views' votes, turning an
/// equirectangular image, a turned panorama giving the same answer turned, refusals, and
/// panorama test sets (FoV 360).
#include <cmath>
#include <filesystem>
#include <numbers>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/data.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/testing/synthetic_weights.hpp>

using namespace spvloc;
using Mini = nn::MiniConfig;

TEST_SUITE("localize") {
    TEST_CASE("panorama votes: the place most views agree on wins, then distinct places") {
        const double d = std::numbers::pi / 180.0;
        localize::PanoramaOptions o;
        // Views 0-2 agree on (1, 1) at heading ≈ 179° (two of them across the ±180° seam);
        // view 3 votes alone, strongly, for (5, 5); view 0 also has a weak second vote there.
        const std::vector<localize::PanoramaVote> votes{
            {{1.0, 1.0, 1.4}, 178 * d, 0.5, 0}, {{1.2, 1.0, 1.4}, -178 * d, 0.5, 1},
            {{1.1, 1.1, 1.4}, 179 * d, 0.4, 2}, {{5.0, 5.0, 1.4}, 10 * d, 0.9, 3},
            {{5.1, 5.0, 1.4}, 12 * d, 0.1, 0},  {{1.05, 1.0, 1.4}, 90 * d, 0.45, 3}};
        const auto h = localize::pool_panorama_votes(votes, 4, o);
        REQUIRE(h.size() == 2); // every vote lies near one of the two places
        CHECK(h[0].agreeing_views == 3);
        CHECK(h[0].support == doctest::Approx(1.4)); // view 3's vote there points elsewhere
        CHECK(h[0].position_m.x() == doctest::Approx((0.5 * 1.0 + 0.5 * 1.2 + 0.4 * 1.1) / 1.4));
        CHECK(std::abs(std::remainder(h[0].heading_rad - pi, 2 * pi)) < 1.0 * d);
        CHECK(h[1].agreeing_views == 2);
        CHECK(h[1].support == doctest::Approx(1.0));
        CHECK(h[1].position_m.x() == doctest::Approx((0.9 * 5.0 + 0.1 * 5.1) / 1.0));
        // The centre view's pose: level, looking along the heading.
        const geometry::Pose pose = h[0].pose();
        CHECK(geometry::yaw_rad(pose) == doctest::Approx(h[0].heading_rad).epsilon(1e-9));
        CHECK(std::abs(geometry::pitch_rad(pose)) < 1e-12);
        CHECK(localize::pool_panorama_votes({}, 4, o).empty());
    }

    TEST_CASE("turning an equirectangular image: whole columns roll, and crops follow") {
        geometry::ImageU8 pano{64, 32, 3, {}};
        pano.pixels.resize(64 * 32 * 3);
        for (std::size_t i = 0; i < pano.pixels.size(); ++i)
            pano.pixels[i] = std::uint8_t((i * 37) % 251);
        // 8 columns of 64 are 45°: column c shows what column c + 8 showed.
        const geometry::ImageU8 turned = geometry::turn_equirect(pano.view(), pi / 4);
        for (int r = 0; r < 32; ++r)
            for (int c = 0; c < 64; ++c)
                CHECK(turned.at(c, r, 1) == pano.at((c + 8) % 64, r, 1));
        // A view of the turned image at yaw 0 is the original's at yaw 45°.
        const auto cam = geometry::PinholeCamera::from_fov(pi / 2, 16, 16);
        const auto a = geometry::perspective_crop(
            turned.view(), geometry::query_pose(Eigen::Vector3d::Zero(), {0, 0, 0}), cam);
        const auto b = geometry::perspective_crop(
            pano.view(), geometry::query_pose(Eigen::Vector3d::Zero(), {pi / 4, 0, 0}), cam);
        CHECK(a.pixels == b.pixels);
    }

    TEST_CASE("a panorama turned by a view's offset gives the same places, turned") {
        const scene::Scene home = scene::generate_home(5);
        const render::SceneRenderer renderer(home);
        const testing::SyntheticWeights weights = testing::random_weights<Mini>(3);
        nn::SpvlocNetwork<Mini> encoder(weights, 4);
        const localize::ReferenceSet refs =
            localize::prepare(home, renderer, encoder, localize::reference_grid, "fp-test");
        localize::Localizer<Mini> localizer(weights, refs, &renderer);
        const render::PhotoRenderer photos(home);
        const geometry::ImageU8 pano = photos.panorama(home.panoramas.front().position_m, 256, 128);
        localize::PanoramaOptions o;
        o.view_size_px = 64;
        const localize::PanoramaResult a = localize::localize_panorama(localizer, pano, o);
        CHECK(a.views.size() == 8);
        CHECK(a.votes.size() == 8 * 3);
        REQUIRE(!a.hypotheses.empty());
        CHECK(a.hypotheses.size() <= 3);
        CHECK(a.best().agreeing_views >= 1);
        // Turned by 45° (32 of 256 columns, one view): view k of the turned panorama is view
        // k + 1 of the original, so every vote is the same, its heading 45° more.
        const localize::PanoramaResult b =
            localize::localize_panorama(localizer, geometry::turn_equirect(pano.view(), pi / 4), o);
        REQUIRE(b.hypotheses.size() == a.hypotheses.size());
        for (std::size_t i = 0; i < a.hypotheses.size(); ++i) {
            CHECK((b.hypotheses[i].position_m - a.hypotheses[i].position_m).norm() < 1e-9);
            CHECK(std::abs(std::remainder(b.hypotheses[i].heading_rad -
                                              (a.hypotheses[i].heading_rad + pi / 4),
                                          2 * pi)) < 1e-6);
            CHECK(b.hypotheses[i].support == doctest::Approx(a.hypotheses[i].support));
        }
        // Refusals: not 2:1, bad options.
        geometry::ImageU8 square{128, 128, 3, std::vector<std::uint8_t>(128 * 128 * 3, 100)};
        CHECK_THROWS_WITH_AS(
            (void)localize::localize_panorama(localizer, square, o),
            doctest::Contains(
                "panorama: an equirectangular panorama is twice as wide as high, got 128x128"),
            config_error);
        o.views = 0;
        CHECK_THROWS_WITH_AS((void)localize::localize_panorama(localizer, pano, o),
                             doctest::Contains("views must lie in [1, 36]"), config_error);
    }

    TEST_CASE("panorama test sets: FoV 360 writes each panorama turned to a random heading") {
        namespace fs = std::filesystem;
        const fs::path dir = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "panorama_testset";
        fs::remove_all(dir);
        scene::Scene home = scene::generate_home(11);
        const render::PhotoRenderer photos(home);
        fs::create_directories(dir / "home");
        scene::write_scene(home, dir / "home");
        for (const scene::Panorama& p : home.panoramas) {
            const fs::path pano = dir / "home" / "2D_rendering" / p.id / "panorama" / "full";
            fs::create_directories(pano);
            io::write_image((pano / "rgb_rawlight.png").string(),
                            photos.panorama(p.position_m, 128, 64));
        }
        data::TestSetOptions o;
        o.fov_deg = {data::panorama_fov_deg};
        o.pitch_range_deg = o.roll_range_deg = 0;
        o.seed = 4;
        const std::vector<fs::path> scenes{dir / "home"};
        const auto summary = data::generate_test_set(scenes, dir / "set", o);
        CHECK(summary.queries == home.panoramas.size());
        const data::TestSet set = data::read_test_set(dir / "set");
        REQUIRE(set.queries.size() == home.panoramas.size());
        const scene::Scene back = scene::read_scene(dir / "home");
        for (std::size_t i = 0; i < set.queries.size(); ++i) {
            const data::TestQuery& q = set.queries[i];
            CHECK(q.fov_deg == 360.0);
            CHECK(q.pitch_deg == 0);
            CHECK(q.roll_deg == 0);
            CHECK(q.path.find("/panorama_query/full/") != std::string::npos);
            // The image is the source panorama turned to the row's heading.
            const io::Image image = io::read_image_rgb(set.image_path(i).string());
            const io::Image source = io::read_image_rgb(back.panoramas[i].rgb_path_full);
            CHECK(image.pixels ==
                  geometry::turn_equirect(source.view(), deg_to_rad(q.yaw_deg)).pixels);
        }
        o.pitch_range_deg = 10; // panorama queries are upright
        CHECK_THROWS_WITH_AS((void)data::generate_test_set(scenes, dir / "bad", o),
                             doctest::Contains("panorama queries (FoV 360) are upright"),
                             config_error);
        o.pitch_range_deg = 0;
        o.fov_deg = {90.0, 360.0};
        CHECK_THROWS_AS((void)data::generate_test_set(scenes, dir / "bad", o), config_error);
    }
}
