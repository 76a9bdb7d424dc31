// SPDX-License-Identifier: Apache-2.0
/// @file Reference grids (global and per room) and query preprocessing.
#include <cmath>

#include <doctest/doctest.h>

#include <spvloc/localize/grid.hpp>
#include <spvloc/localize/preprocess.hpp>
#include <spvloc/scene/home_generator.hpp>

#include "render/two_rooms.hpp"

using namespace spvloc;
using localize::GridScheme;
using localize::GridSpec;

TEST_SUITE("localize") {
    TEST_CASE("global grid follows the reference lattice on the two-room scene") {
        const scene::Scene s = test::two_rooms();
        const auto pts = localize::make_grid(s, localize::reference_grid);
        // x = 0.6 + 1.2k < 7.6, y = 0.6 + 1.2k < 3.6; y = 3.0 lies on the outline (outside).
        REQUIRE(pts.size() == 12);
        for (const auto& p : pts) {
            CHECK(p.position_m.z() == doctest::Approx(1.4));
            CHECK(p.room == (p.position_m.x() < 4.0 ? 0 : 1));
            const double kx = (p.position_m.x() - 0.6) / 1.2, ky = (p.position_m.y() - 0.6) / 1.2;
            CHECK(std::abs(kx - std::round(kx)) < 1e-9);
            CHECK(std::abs(ky - std::round(ky)) < 1e-9);
        }
        CHECK(pts.front().position_m.x() == doctest::Approx(0.6));
        CHECK(pts.back().position_m.x() == doctest::Approx(6.6));
    }

    TEST_CASE("per-room grid keeps the inset and covers every room") {
        const scene::Scene s = test::two_rooms();
        const auto pts = localize::make_grid(s, localize::room_grid);
        // Room A: shrunk box [0.2, 3.8] x [0.2, 2.8], step 1.2 -> 3 x 3; room B: [4.2, 6.8] x
        // [0.2, 2.8], step min(2.6/2, 1.2) = 1.2 -> 3 x 3.
        int in_a = 0, in_b = 0;
        for (const auto& p : pts) {
            (p.room == 0 ? in_a : in_b)++;
            CHECK(scene::room_contains(s, p.room, p.position_m.x(), p.position_m.y()));
            const double x0 = p.room == 0 ? 0.0 : 4.0, x1 = p.room == 0 ? 4.0 : 7.0;
            CHECK(p.position_m.x() - x0 >= 0.2 - 1e-9);
            CHECK(x1 - p.position_m.x() >= 0.2 - 1e-9);
            CHECK(p.position_m.y() >= 0.2 - 1e-9);
            CHECK(3.0 - p.position_m.y() >= 0.2 - 1e-9);
        }
        CHECK(in_a == 9);
        CHECK(in_b == 9);
    }

    TEST_CASE("runtime overrides change a grid") {
        const scene::Scene s = test::two_rooms();
        localize::GridOverrides o;
        o.step_m = 0.6;
        o.height_m = 1.6;
        const auto pts = localize::apply_overrides(localize::reference_grid, o).points(s);
        CHECK(pts.size() > 12);
        CHECK(pts.front().position_m.z() == doctest::Approx(1.6));
        const GridSpec spec = localize::apply_overrides(localize::reference_grid, o);
        CHECK(spec.step_mm == 600);
        CHECK(spec.height_mm == 1600);
        CHECK(spec.scheme == GridScheme::global);
        o.step_m = 0.0;
        CHECK_THROWS_AS((void)localize::apply_overrides(localize::reference_grid, o), config_error);
    }

    TEST_CASE(
        "small rooms: the inset shrinks to half the extent; else the farthest interior point") {
        scene::SceneBuilder b;
        // 0.3 x 0.2 m: inset min(0.2, 0.1 - 0.001) keeps a lattice of 2 x 2 points.
        const int f1 = b.add_horizontal(scene::SemanticClass::floor,
                                        {{0, 0}, {0.3, 0}, {0.3, 0.2}, {0, 0.2}}, 0.0);
        b.add_room(1, "closet", {f1});
        // A thin right triangle (legs 2 and 0.3 m): no lattice point keeps the inset, so the
        // point farthest from the walls is taken, the incircle centre (r, r), r = 0.1388 m.
        const int f2 =
            b.add_horizontal(scene::SemanticClass::floor, {{5, 0}, {7, 0}, {5, 0.3}}, 0.0);
        b.add_room(2, "nook", {f2});
        const scene::Scene s = b.take();
        const auto pts = localize::make_grid(s, localize::room_grid);
        REQUIRE(pts.size() == 5);
        for (int i = 0; i < 4; ++i) {
            CHECK(pts[std::size_t(i)].room == 0);
            CHECK(pts[std::size_t(i)].position_m.y() >= 0.099 - 1e-9);
            CHECK(pts[std::size_t(i)].position_m.y() <= 0.101 + 1e-9);
        }
        CHECK(pts[4].room == 1);
        CHECK(pts[4].position_m.x() == doctest::Approx(5.1388).epsilon(0.003));
        CHECK(pts[4].position_m.y() == doctest::Approx(0.1388).epsilon(0.15));
    }

    TEST_CASE("every room of generated homes gets a reference in the per-room grid") {
        for (std::uint64_t seed : {1u, 7u, 42u}) {
            const scene::Scene s = scene::generate_home(seed);
            const auto pts = localize::make_grid(s, localize::room_grid);
            std::vector<int> count(s.rooms.size(), 0);
            for (const auto& p : pts) {
                count[std::size_t(p.room)]++;
                CHECK(scene::room_contains(s, p.room, p.position_m.x(), p.position_m.y()));
            }
            for (std::size_t r = 0; r < s.rooms.size(); ++r)
                CHECK_MESSAGE(count[r] >= 1, "seed " << seed << " room " << r);
            const auto global = localize::make_grid(s, localize::reference_grid);
            for (const auto& p : global)
                CHECK(scene::room_at(s, p.position_m.x(), p.position_m.y()) == p.room);
        }
    }

    TEST_CASE("a scene without floors is refused") {
        scene::SceneBuilder b;
        const int w = b.add_wall({0, 0}, {1, 0}, 2.0);
        b.add_room(1, "room", {w});
        CHECK_THROWS_WITH_AS((void)localize::make_grid(b.scene(), localize::reference_grid),
                             doctest::Contains("no room with a floor"), config_error);
    }

    TEST_CASE("a grid too large to test is refused with its size, in both schemes") {
        // A 2 km square room: (2000 / 1.2)^2 = 2.8 million lattice positions.
        scene::SceneBuilder b;
        const int f = b.add_horizontal(scene::SemanticClass::floor,
                                       {{0, 0}, {2000, 0}, {2000, 2000}, {0, 2000}}, 0.0);
        b.add_room(1, "hangar", {f});
        for (const auto scheme : {localize::GridScheme::global, localize::GridScheme::rooms}) {
            localize::GridSpec spec = localize::reference_grid;
            spec.scheme = scheme;
            CHECK_THROWS_WITH_AS((void)localize::make_grid(b.scene(), spec),
                                 doctest::Contains("more than the 1000000 a grid may test"),
                                 config_error);
            spec.step_mm = 5000; // 400 x 400 positions: fine
            CHECK(!localize::make_grid(b.scene(), spec).empty());
        }
    }

    TEST_CASE("a grid below every floor or above every ceiling is refused") {
        scene::SceneBuilder b;
        const std::vector<Eigen::Vector2d> square{{0, 0}, {4, 0}, {4, 4}, {0, 4}};
        const int f = b.add_horizontal(scene::SemanticClass::floor, square, 0.0);
        const int c = b.add_horizontal(scene::SemanticClass::ceiling, square, 2.6);
        b.add_room(1, "room", {f, c});
        localize::GridSpec spec = localize::reference_grid;
        CHECK(!localize::make_grid(b.scene(), spec).empty()); // z = 1.4 m
        for (const int height_mm : {-5000, 0, 2600, 4000}) {
            spec.height_mm = height_mm;
            CHECK_THROWS_WITH_AS((void)localize::make_grid(b.scene(), spec),
                                 doctest::Contains("lies outside every room"), config_error);
        }
    }

    TEST_CASE("a listed grid gives the caller's positions, each checked against the scene") {
        const scene::Scene s = test::two_rooms(); // rooms [0, 4] and [4, 7] x [0, 3], 2.6 m high
        const localize::ListedGrid listed{{{{1.0, 1.0, 1.4}, 0}, {{5.5, 2.0, 1.2}, 1}}};
        const auto pts = listed.points(s);
        REQUIRE(pts.size() == 2);
        CHECK(pts[1].position_m == Eigen::Vector3d(5.5, 2.0, 1.2));
        CHECK(pts[1].room == 1);
        // Room -1: the room whose floor contains the position.
        const auto found = localize::ListedGrid{{{{5.5, 2.0, 1.2}, -1}, {{1.0, 1.0, 1.4}, -1}}};
        CHECK(found.points(s)[0].room == 1);
        CHECK(found.points(s)[1].room == 0);
        CHECK(listed.spec().scheme == GridScheme::listed);
        CHECK(localize::grid_scheme_name(GridScheme::listed) == "listed");
        struct Bad {
            localize::GridPoint point;
            const char* message;
        };
        for (const Bad& bad : {
                 Bad{{{5.5, 2.0, 1.4}, 0}, "position 0 at (5.5"}, // in room 1, said room 0
                 Bad{{{1.0, 1.0, 1.4}, 2}, "not on the floor of its room 2"},
                 Bad{{{1.0, 1.0, -0.5}, 0}, "is not between the floor"},
                 Bad{{{1.0, 1.0, 9.0}, 0}, "is not between the floor"},
                 Bad{{{std::nan(""), 1.0, 1.4}, 0}, "not on the floor"},
                 Bad{{{9.0, 1.0, 1.4}, -1}, "position 0 at (9.0"}, // outside every room
                 Bad{{{9.0, 1.0, 1.4}, -1}, "is not on the floor of any room"},
             }) {
            CAPTURE(bad.message);
            CHECK_THROWS_WITH_AS((void)localize::ListedGrid{{bad.point}}.points(s),
                                 doctest::Contains(bad.message), config_error);
        }
        CHECK_THROWS_WITH_AS((void)localize::ListedGrid{}.points(s),
                             doctest::Contains("no position given"), config_error);
        // A listed grid has no lattice to make; the CLI's --grid cannot name it, a cache can.
        CHECK_THROWS_WITH_AS((void)localize::make_grid(s, listed.spec()),
                             doctest::Contains("has no lattice"), config_error);
        CHECK_THROWS_AS((void)localize::parse_grid_scheme("listed"), config_error);
        CHECK(localize::parse_grid_scheme("listed", true) == GridScheme::listed);
        static_assert(localize::ReferenceGrid<GridSpec> &&
                      localize::ReferenceGrid<localize::ListedGrid>);
        static_assert(!localize::ReferenceGrid<int>);
    }

    TEST_CASE("antialiased resize weights match PIL's triangle filter") {
        // Downscaling by 2: taps (1, 3, 3, 1)/8 around each output centre, clipped at the border.
        const auto t = localize::resample_taps(8, 4);
        REQUIRE(t.count[1] == 4);
        CHECK(t.first[1] == 1);
        CHECK(t.weights[std::size_t(t.max_taps) + 0] == doctest::Approx(1.0 / 8));
        CHECK(t.weights[std::size_t(t.max_taps) + 1] == doctest::Approx(3.0 / 8));
        CHECK(t.weights[std::size_t(t.max_taps) + 2] == doctest::Approx(3.0 / 8));
        CHECK(t.weights[std::size_t(t.max_taps) + 3] == doctest::Approx(1.0 / 8));
        CHECK(t.first[0] == 0);
        CHECK(t.count[0] == 3); // (3, 3, 1)/7
        CHECK(t.weights[0] == doctest::Approx(3.0 / 7));
        // Upscaling: plain bilinear (half-pixel centres).
        const auto u = localize::resample_taps(2, 4);
        CHECK(u.weights[std::size_t(u.max_taps) * 1 + 0] == doctest::Approx(0.75));
    }

    TEST_CASE("query preprocessing pads to a centred square, resizes and normalises") {
        // A 4x2 (WxH) white image becomes a 4x4 square: rows 0 and 3 padded (0 in network units).
        geometry::ImageU8 img{4, 2, 3, std::vector<std::uint8_t>(4 * 2 * 3, 255)};
        const auto t = localize::preprocess_query(img, 4);
        const auto s = t.shape4();
        CHECK(s == tensor::Shape4{1, 3, 4, 4});
        const float white_r = (1.0f - localize::imagenet_mean[0]) / localize::imagenet_std[0];
        CHECK(t.data()[0] == doctest::Approx(0.0));
        CHECK(t.data()[4 + 1] == doctest::Approx(white_r));
        CHECK(t.data()[12 + 3] == doctest::Approx(0.0));
        // A constant image stays constant through the resize.
        geometry::ImageU8 grey{50, 50, 3, std::vector<std::uint8_t>(50 * 50 * 3, 128)};
        const auto g = localize::preprocess_query(grey, 16);
        const float v = (128 / 255.0f - localize::imagenet_mean[2]) / localize::imagenet_std[2];
        for (int i = 0; i < 16 * 16; ++i)
            REQUIRE(g.data()[2 * 256 + i] == doctest::Approx(v).epsilon(1e-5));
        CHECK_THROWS_AS((void)localize::preprocess_query(geometry::ImageU8{}, 16), shape_error);
        // Padding a portrait photo widens its horizontal FoV for the network.
        const auto cam = geometry::PinholeCamera::from_fov(pi / 2, 100, 200);
        CHECK(localize::padded_camera(cam).horizontal_fov_rad() > pi / 2 + 0.5);
    }

    TEST_CASE("per-image query normalisation standardises the photo and ignores its exposure") {
        // A 40x24 (WxH) textured photo: padded to 40x40, resized to 20x20 (photo rows 4..15).
        geometry::ImageU8 img{40, 24, 3, std::vector<std::uint8_t>(40 * 24 * 3)};
        for (std::size_t i = 0; i < img.pixels.size(); ++i)
            img.pixels[i] = std::uint8_t(40 + (i * 37 + i / 7) % 150);
        geometry::ImageU8 brighter = img; // exposure x 1.3 and a blue cast
        for (std::size_t i = 0; i < brighter.pixels.size(); ++i)
            brighter.pixels[i] =
                std::uint8_t(std::lround(img.pixels[i] * 1.3 + (i % 3 == 2 ? 12.0 : 0.0)));
        const auto per_image = nn::QueryNormalization::per_image;
        const auto a = localize::preprocess_query(img, 20, per_image);
        const auto b = localize::preprocess_query(brighter, 20, per_image);
        const auto at = [](const tensor::Tensor<float>& t, int ch, int r, int c) {
            return double(t.data()[(std::size_t(ch) * 20 + std::size_t(r)) * 20 + std::size_t(c)]);
        };
        for (int ch = 0; ch < 3; ++ch) {
            double sum = 0, sum_sq = 0;
            for (int r = 4; r < 16; ++r)
                for (int c = 0; c < 20; ++c) {
                    sum += at(a, ch, r, c);
                    sum_sq += at(a, ch, r, c) * at(a, ch, r, c);
                }
            CHECK(std::abs(sum / 240) < 1e-5);
            CHECK(std::sqrt(sum_sq / 240) == doctest::Approx(1.0).epsilon(1e-4));
            CHECK(std::abs(at(a, ch, 0, 7)) < 0.01); // padding: the photo's mean colour, ≈ 0
        }
        const auto mean_abs_diff = [](const tensor::Tensor<float>& x,
                                      const tensor::Tensor<float>& y) {
            double d = 0;
            for (std::size_t i = 0; i < x.size(); ++i)
                d += std::abs(x.data()[i] - y.data()[i]);
            return d / double(x.size());
        };
        CHECK(mean_abs_diff(a, b) < 0.02);
        // ImageNet normalisation sees the exposure change.
        CHECK(mean_abs_diff(localize::preprocess_query(img, 20),
                            localize::preprocess_query(brighter, 20)) > 0.2);
        // A portrait photo (resized along its longer side first) gives the transpose of the
        // landscape photo it is the transpose of.
        geometry::ImageU8 tall{24, 40, 3, std::vector<std::uint8_t>(40 * 24 * 3)};
        for (int r = 0; r < 24; ++r)
            for (int c = 0; c < 40; ++c)
                for (int ch = 0; ch < 3; ++ch)
                    tall.pixels[(std::size_t(c) * 24 + std::size_t(r)) * 3 + std::size_t(ch)] =
                        img.at(c, r, ch);
        for (const auto normalization : {nn::QueryNormalization::imagenet, per_image}) {
            const auto wide_t = localize::preprocess_query(img, 20, normalization);
            const auto tall_t = localize::preprocess_query(tall, 20, normalization);
            double worst = 0;
            for (int ch = 0; ch < 3; ++ch)
                for (int r = 0; r < 20; ++r)
                    for (int c = 0; c < 20; ++c)
                        worst =
                            std::max(worst, std::abs(at(wide_t, ch, r, c) - at(tall_t, ch, c, r)));
            CHECK(worst < 1e-5);
        }
        // A flat photo becomes 0, not amplified noise.
        geometry::ImageU8 flat{8, 8, 3, std::vector<std::uint8_t>(8 * 8 * 3, 200)};
        const auto zeros = localize::preprocess_query(flat, 8, per_image);
        for (const float v : zeros.span())
            REQUIRE(std::abs(v) < 1e-4f);
        // The weight file's metadata names the normalisation.
        CHECK(nn::query_normalization_of(std::nullopt, "w") == nn::QueryNormalization::imagenet);
        CHECK(nn::query_normalization_of("per_image", "w") == per_image);
        CHECK_THROWS_WITH_AS((void)nn::query_normalization_of("gray", "weights 'm.safetensors'"),
                             doctest::Contains("weights 'm.safetensors': metadata "
                                               "'query_normalization' is 'gray'"),
                             config_error);
    }
}
