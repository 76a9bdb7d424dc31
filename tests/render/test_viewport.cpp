// SPDX-License-Identifier: Apache-2.0
/// @file Viewport ground truth: masks and seam-aware boxes.
#include <doctest/doctest.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/render/viewport.hpp>

#include "render/two_rooms.hpp"

namespace {

using spvloc::render::viewport_box;
using spvloc::render::ViewportBox;

std::vector<std::uint8_t> columns_mask(const std::vector<int>& cols, int w, int h, int r0, int r1) {
    std::vector<std::uint8_t> m(std::size_t(w) * std::size_t(h), 0);
    for (int r = r0; r <= r1; ++r)
        for (int c : cols)
            m[std::size_t(r) * std::size_t(w) + std::size_t(c)] = 1;
    return m;
}

} // namespace

TEST_SUITE("render") {
    TEST_CASE("viewport_box: inclusive indices, seam split only at a large gap touching both "
              "borders") {
        const int w = 256, h = 128;
        CHECK(viewport_box(std::vector<std::uint8_t>(w * h, 0), w, h) == ViewportBox{});
        CHECK(viewport_box(columns_mask({10, 11, 40}, w, h, 5, 9), w, h) ==
              ViewportBox{10, 5, 40, 9});
        // Crosses the seam: columns 250..255 and 0..2 -> x1 = 250, x2 = 2 + 256.
        std::vector<int> seam{0, 1, 2};
        for (int c = 250; c < 256; ++c)
            seam.push_back(c);
        CHECK(viewport_box(columns_mask(seam, w, h, 30, 60), w, h) ==
              ViewportBox{250, 30, 258, 60});
        // Touches both borders but every gap is <= 6 px: no split.
        std::vector<int> dotted;
        for (int c = 0; c < 256; c += 6)
            dotted.push_back(c);
        dotted.push_back(255);
        CHECK(viewport_box(columns_mask(dotted, w, h, 0, 0), w, h) == ViewportBox{0, 0, 255, 0});
        // The split is at the largest gap (107 -> 254), not the first one above 6 px.
        CHECK(viewport_box(columns_mask({0, 1, 100, 107, 254}, w, h, 2, 2), w, h) ==
              ViewportBox{254, 2, 107 + 256, 2});
        // Near only one border: no split even with a big gap.
        CHECK(viewport_box(columns_mask({1, 200}, w, h, 2, 2), w, h) == ViewportBox{1, 2, 200, 2});
        // Column 253 is not "> W - 3": no split.
        CHECK(viewport_box(columns_mask({0, 253}, w, h, 2, 2), w, h) == ViewportBox{0, 2, 253, 2});
        CHECK_THROWS_AS((void)viewport_box({1, 0}, 4, 4), spvloc::shape_error);
    }

    TEST_CASE("close_panorama_mask fills holes and wraps around the seam") {
        const int w = 16, h = 8;
        std::vector<std::uint8_t> m(w * h, 0);
        for (int r = 2; r <= 5; ++r)
            for (int c :
                 {14, 15, 0, 1}) // crosses the seam, with a one-pixel hole at column 0 row 3
                m[std::size_t(r * w + c)] = !(r == 3 && c == 0);
        const auto closed = spvloc::render::close_panorama_mask(m, w, h, 2);
        CHECK(closed[3 * w + 0] == 1); // hole closed across the seam
        for (int r = 2; r <= 5; ++r)
            for (int c : {14, 15, 0, 1})
                CHECK(closed[std::size_t(r * w + c)] == 1);
        CHECK(closed[3 * w + 8] == 0);
        CHECK(closed[0 * w + 0] == 0);
    }

    TEST_CASE("viewport truth of the two-room scene, including a seam-crossing view") {
        const auto scene = spvloc::test::two_rooms();
        const spvloc::render::SceneRenderer renderer(scene);
        const auto cam = spvloc::geometry::PinholeCamera::from_fov(spvloc::deg_to_rad(90), 64, 64);
        const Eigen::Vector3d pano(2.0, 1.5, 1.3);

        // Looking along +x from the panorama position: the mask is centred on column 3W/4 = 192
        // and spans ~90° = 64 columns.
        const auto east = spvloc::geometry::query_pose(pano, {spvloc::pi / 2, 0, 0});
        const auto v = spvloc::render::viewport_truth(renderer, east, cam, pano);
        REQUIRE_FALSE(v.empty());
        CHECK(v.box.x1 == doctest::Approx(160).epsilon(0.02));
        CHECK(v.box.x2 == doctest::Approx(223).epsilon(0.02));
        CHECK(v.mask[64 * 256 + 192] == 1);
        CHECK(v.mask[64 * 256 + 64] == 0);
        CHECK(v.mask[0] == 0); // the ceiling straight up is outside a level 90° view

        // Looking along -y: the view crosses the seam; x2 >= W and the box is ~64 wide.
        const auto south =
            spvloc::geometry::query_pose({2.2, 1.7, 1.2}, {spvloc::pi, spvloc::deg_to_rad(5), 0});
        const auto s = spvloc::render::viewport_truth(renderer, south, cam, pano);
        CHECK(s.box.x2 >= 256);
        CHECK(s.box.x1 > 128);
        CHECK(s.box.x2 - s.box.x1 == doctest::Approx(64).epsilon(0.15));
        CHECK(s.mask[64 * 256 + 0] == 1);
        CHECK(s.mask[64 * 256 + 255] == 1);
        CHECK(s.mask[64 * 256 + 128] == 0);

        // A different room: empty mask, zero box.
        const auto other = spvloc::geometry::query_pose({5.5, 1.5, 1.3}, {0, 0, 0});
        const auto o = spvloc::render::viewport_truth(renderer, other, cam, pano);
        CHECK(o.empty());
        CHECK(o.box == ViewportBox{});
        CHECK_THROWS_AS((void)spvloc::render::viewport_truth(renderer, east, cam, {20, 1, 1}),
                        spvloc::config_error);
    }
}
