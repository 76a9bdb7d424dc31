// SPDX-License-Identifier: Apache-2.0
/// @file A hand-built two-room scene for the render tests.
///
/// Room A: x ∈ [0, 4], y ∈ [0, 3]; room B: x ∈ [4, 7], y ∈ [0, 3]; both 2.6 m high. The shared
/// wall x = 4 (one wall polygon per room) has a door y ∈ [1, 2], z ∈ [0, 2] filled by one door
/// polygon, and an open passage y ∈ [2.3, 2.8], z ∈ [0, 2]. Room A's wall y = 0 has a window
/// x ∈ [0.5, 1.5], z ∈ [1, 2].
#pragma once

#include <spvloc/scene/builder.hpp>

namespace spvloc::test {

inline scene::Scene two_rooms() {
    using Eigen::Vector2d;
    using Eigen::Vector3d;
    using scene::SemanticClass;
    scene::SceneBuilder b;
    const double h = 2.6;
    const auto rect_xy = [](double x0, double y0, double x1, double y1) {
        return std::vector<Vector2d>{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    };
    const auto wall_rect = [](Vector2d p0, Vector2d p1, double z0, double z1) {
        return scene::vertical_rectangle(p0, p1, z0, z1);
    };
    const int door =
        b.add_opening(SemanticClass::door, wall_rect({4, 1}, {4, 2}, 0, 2), Vector3d::UnitX());
    const int window = b.add_opening(SemanticClass::window, wall_rect({0.5, 0}, {1.5, 0}, 1, 2),
                                     Vector3d::UnitY());
    const scene::WallHole door_hole{wall_rect({4, 1}, {4, 2}, 0, 2), door};
    const scene::WallHole passage{wall_rect({4, 2.3}, {4, 2.8}, 0, 2), -1};
    const scene::WallHole window_hole{wall_rect({0.5, 0}, {1.5, 0}, 1, 2), window};

    std::vector<int> a{b.add_horizontal(SemanticClass::floor, rect_xy(0, 0, 4, 3), 0),
                       b.add_horizontal(SemanticClass::ceiling, rect_xy(0, 0, 4, 3), h),
                       b.add_wall({0, 0}, {4, 0}, h, {window_hole}),
                       b.add_wall({4, 0}, {4, 3}, h, {door_hole, passage}),
                       b.add_wall({4, 3}, {0, 3}, h),
                       b.add_wall({0, 3}, {0, 0}, h),
                       door,
                       window};
    b.add_room(1, "living room", a);
    std::vector<int> r{b.add_horizontal(SemanticClass::floor, rect_xy(4, 0, 7, 3), 0),
                       b.add_horizontal(SemanticClass::ceiling, rect_xy(4, 0, 7, 3), h),
                       b.add_wall({4, 0}, {7, 0}, h),
                       b.add_wall({7, 0}, {7, 3}, h),
                       b.add_wall({7, 3}, {4, 3}, h),
                       b.add_wall({4, 3}, {4, 0}, h, {door_hole, passage}),
                       door};
    b.add_room(2, "bedroom", r);
    return b.take();
}

} // namespace spvloc::test
