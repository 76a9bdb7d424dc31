// SPDX-License-Identifier: Apache-2.0
/// @file Semantic/depth/normal panoramas and perspective views of the two-room scene, checked
/// at known directions.
#include <doctest/doctest.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/render/scene_renderer.hpp>

#include "render/two_rooms.hpp"

namespace {

using spvloc::render::Channels;
using spvloc::render::Extent;
using spvloc::render::GBuffer;
using spvloc::render::SceneRenderer;

/// The pixel index of world direction d in a panorama.
std::size_t pixel_of(const Eigen::Vector3d& d, int w, int h) {
    const Eigen::Vector2d px = spvloc::geometry::equirect_pixel(d, w, h);
    const int c = (int(std::lround(px.x())) + w) % w;
    const int r = std::clamp(int(std::lround(px.y())), 0, h - 1);
    return std::size_t(r) * std::size_t(w) + std::size_t(c);
}

int semantic_towards(const GBuffer& g, const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
    return g.semantic[pixel_of(to - from, g.width, g.height)];
}

} // namespace

TEST_SUITE("render") {
    TEST_CASE("semantic panorama of the two-room scene at known directions") {
        const auto scene = spvloc::test::two_rooms();
        const SceneRenderer renderer(scene);
        const Eigen::Vector3d cam(2, 1.5, 1.3);
        const GBuffer room =
            renderer.panorama(cam, 256, 128, Extent::room, Channels{true, true, true});
        const GBuffer home = renderer.panorama(cam, 256, 128, Extent::home);
        REQUIRE(room.semantic.size() == 256u * 128u);

        CHECK(semantic_towards(room, cam, {4, 1.5, 1.0}) == 4); // door centre
        CHECK(semantic_towards(room, cam, {4, 1.1, 1.9}) == 4); // near a door corner
        CHECK(semantic_towards(room, cam, {1, 0, 1.5}) == 5);   // window centre
        CHECK(semantic_towards(room, cam, {1.4, 0, 1.1}) == 5);
        CHECK(semantic_towards(room, cam, {2.0, 0, 1.5}) == 3); // wall beside the window
        CHECK(semantic_towards(room, cam, {0, 1.5, 1.3}) == 3);
        CHECK(semantic_towards(room, cam, {4, 1.5, 2.3}) == 3); // above the door
        for (int c = 0; c < 256; ++c) {
            CHECK(room.semantic[std::size_t(c)] == 2);             // top row: ceiling
            CHECK(room.semantic[std::size_t(127 * 256 + c)] == 1); // bottom row: floor
        }
        // Through the open passage: nothing in the room-only render, room B's far wall in the home.
        const Eigen::Vector3d through(4, 2.55, 1.0);
        CHECK(semantic_towards(room, cam, through) == 0);
        CHECK(semantic_towards(home, cam, through) == 3);
        CHECK(room.depth_m[pixel_of(through - cam, 256, 128)] > 0.0f); // unclipped: wall closes it

        // Depth: straight along +x the wall x = 4 is 2 m away (pixel centre just off the axis).
        const std::size_t px = pixel_of({1, 0, 0}, 256, 128);
        const Eigen::Vector3f d = spvloc::geometry::EquirectRayTable(256, 128).rays()[px];
        CHECK(room.depth_m[px] == doctest::Approx(2.0 / d.x()).epsilon(1e-5));
        CHECK(room.normal[px].isApprox(Eigen::Vector3f(-1, 0, 0), 1e-5f));
        CHECK(room.normal[255 * 128].isApprox(Eigen::Vector3f(0, 0, 1), 1e-5f)); // floor faces up
        const double floor_d = room.depth_m[127 * 256];
        CHECK(floor_d == doctest::Approx(1.3).epsilon(1e-3)); // near the nadir
    }

    TEST_CASE("perspective views: the door straight ahead, errors on bad input") {
        const auto scene = spvloc::test::two_rooms();
        const SceneRenderer renderer(scene);
        // Yaw 90°: looking along +x at the door.
        const auto pose = spvloc::geometry::query_pose({2, 1.5, 1.0}, {spvloc::pi / 2, 0, 0});
        const auto cam = spvloc::geometry::PinholeCamera::from_fov(spvloc::deg_to_rad(60), 48, 32);
        const GBuffer g = renderer.perspective(pose, cam, Extent::room, Channels{true, true, true});
        REQUIRE(g.semantic.size() == 48u * 32u);
        CHECK(g.semantic[16 * 48 + 24] == 4);
        CHECK(g.semantic[31 * 48 + 24] == 4); // the door reaches the floor 2 m ahead
        CHECK(g.semantic[16 * 48 + 47] == 3); // right edge: wall beside the door
        CHECK(g.semantic[16 * 48 + 0] == 0);  // left edge: the open passage (room only)
        CHECK(g.depth_m[16 * 48 + 24] == doctest::Approx(2.0).epsilon(2e-3));
        CHECK(g.normal[16 * 48 + 24].isApprox(Eigen::Vector3f(-1, 0, 0), 1e-5f));
        // Pitch up 80°: ceiling in the centre.
        const auto up = spvloc::geometry::query_pose({2, 1.5, 1.0}, {0, spvloc::deg_to_rad(80), 0});
        CHECK(renderer.perspective(up, cam).semantic[16 * 48 + 24] == 2);
        const auto down =
            spvloc::geometry::query_pose({2, 1.5, 1.0}, {0, spvloc::deg_to_rad(-60), 0});
        CHECK(renderer.perspective(down, cam).semantic[16 * 48 + 24] == 1);

        CHECK_THROWS_AS((void)renderer.panorama({9, 1, 1}), spvloc::config_error);
        CHECK_THROWS_AS((void)renderer.panorama({2, 1, 3.5}), spvloc::config_error);
        CHECK_THROWS_AS((void)renderer.panorama({2, 1, 1}, 0, 128), spvloc::config_error);
        CHECK_THROWS_AS((void)spvloc::geometry::PinholeCamera::from_fov(spvloc::pi, 8, 8),
                        spvloc::config_error);
    }
}
