// SPDX-License-Identifier: Apache-2.0
/// @file Building scenes from loops: canonical polygon form, plane fitting, extruded walls.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/core/error.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/scene/triangulate.hpp>

namespace spvloc::scene {

namespace detail {

/// Lexicographic order of points quantised to 1 µm, so that a round trip through millimetre
/// text (which perturbs the last bits) keeps the order.
inline bool point_less(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    for (int k = 0; k < 3; ++k) {
        const long long qa = std::llround(a[k] * 1e6), qb = std::llround(b[k] * 1e6);
        if (qa != qb)
            return qa < qb;
    }
    return false;
}

/// Rotates a loop to start at its smallest point and orients it counter-clockwise seen from
/// the side `normal` points to.
inline void canonicalize_loop(std::vector<Eigen::Vector3d>& loop, const Eigen::Vector3d& normal) {
    if (loop.size() < 3)
        return;
    if (vector_area_x2(loop).dot(normal) < 0)
        std::reverse(loop.begin(), loop.end());
    const auto first = std::min_element(loop.begin(), loop.end(), point_less);
    std::rotate(loop.begin(), first, loop.end());
}

} // namespace detail

/// Brings a polygon into the canonical form readers and generators share: every loop starts
/// at its smallest vertex and winds counter-clockwise around the normal; holes (with their
/// hole_fill entries) are sorted by first vertex. Makes read/write round trips exact.
inline void canonicalize(Polygon& poly) {
    detail::canonicalize_loop(poly.outer, poly.normal);
    poly.hole_fill.resize(poly.holes.size(), -1);
    for (auto& h : poly.holes)
        detail::canonicalize_loop(h, poly.normal);
    std::vector<std::size_t> order(poly.holes.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return detail::point_less(poly.holes[a][0], poly.holes[b][0]);
    });
    std::vector<std::vector<Eigen::Vector3d>> holes;
    std::vector<int> fill;
    for (std::size_t k : order) {
        holes.push_back(std::move(poly.holes[k]));
        fill.push_back(poly.hole_fill[k]);
    }
    poly.holes = std::move(holes);
    poly.hole_fill = std::move(fill);
}

/// The plane through a loop (Newell normal, unit length, pointing so that the loop winds
/// counter-clockwise around it): returns {normal, offset_m} with n.x + offset_m = 0.
[[nodiscard]] inline std::pair<Eigen::Vector3d, double>
fit_plane(const std::vector<Eigen::Vector3d>& loop) {
    const Eigen::Vector3d n = detail::vector_area_x2(loop).normalized();
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : loop)
        centroid += p;
    centroid /= double(loop.size());
    return {n, -n.dot(centroid)};
}

/// A hole of a wall: its loop (3-D, on the wall plane) and the door/window polygon index that
/// fills it, or -1 for an open passage.
struct WallHole {
    std::vector<Eigen::Vector3d> loop;
    int fill = -1;
};

/// The corners of a vertical rectangle over the segment p0 -> p1 (xy, metres) from z0_m to z1_m.
[[nodiscard]] inline std::vector<Eigen::Vector3d>
vertical_rectangle(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, double z0_m, double z1_m) {
    return {{p0.x(), p0.y(), z0_m},
            {p1.x(), p1.y(), z0_m},
            {p1.x(), p1.y(), z1_m},
            {p0.x(), p0.y(), z1_m}};
}

/// The normal pointing to the left of the horizontal direction a -> b.
[[nodiscard]] inline Eigen::Vector3d left_normal(const Eigen::Vector2d& a,
                                                 const Eigen::Vector2d& b) {
    const Eigen::Vector2d d = (b - a).normalized();
    return {-d.y(), d.x(), 0.0};
}

/// Incrementally builds a Scene; polygon i gets plane_id i.
class SceneBuilder {
  public:
    /// Adds a polygon with the given semantic class; the plane is given by `normal` (unit),
    /// the offset follows from the loop's centroid. Returns its index.
    int add_polygon(SemanticClass semantic, std::vector<Eigen::Vector3d> outer,
                    const Eigen::Vector3d& normal,
                    std::vector<std::vector<Eigen::Vector3d>> holes = {},
                    std::vector<int> hole_fill = {}) {
        Polygon poly;
        poly.plane_id = int(scene_.polygons.size());
        poly.semantic = semantic;
        poly.normal = normal;
        Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
        for (const auto& p : outer)
            centroid += p;
        poly.offset_m = -normal.dot(centroid / double(outer.size()));
        poly.outer = std::move(outer);
        poly.holes = std::move(holes);
        poly.hole_fill = std::move(hole_fill);
        canonicalize(poly);
        scene_.polygons.push_back(std::move(poly));
        return scene_.polygons.back().plane_id;
    }

    /// A horizontal polygon at height z_m over the xy loop: floor (normal +z) or ceiling (-z).
    int add_horizontal(SemanticClass semantic, const std::vector<Eigen::Vector2d>& loop,
                       double z_m) {
        std::vector<Eigen::Vector3d> pts;
        for (const auto& p : loop)
            pts.emplace_back(p.x(), p.y(), z_m);
        const Eigen::Vector3d n(0.0, 0.0, semantic == SemanticClass::ceiling ? -1.0 : 1.0);
        return add_polygon(semantic, std::move(pts), n);
    }

    /// A vertical wall from a to b (xy) between z = 0 and height_m; its normal points to the
    /// left of a->b (the room side for a counter-clockwise room outline).
    int add_wall(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double height_m,
                 const std::vector<WallHole>& holes = {}) {
        std::vector<std::vector<Eigen::Vector3d>> loops;
        std::vector<int> fill;
        for (const auto& h : holes) {
            loops.push_back(h.loop);
            fill.push_back(h.fill);
        }
        return add_polygon(SemanticClass::wall, vertical_rectangle(a, b, 0.0, height_m),
                           left_normal(a, b), std::move(loops), std::move(fill));
    }

    /// A door or window polygon (the loop of the hole it fills) and its Opening entry.
    int add_opening(SemanticClass semantic, std::vector<Eigen::Vector3d> loop,
                    const Eigen::Vector3d& normal) {
        const int index = add_polygon(semantic, std::move(loop), normal);
        scene_.openings.push_back(
            {int(scene_.openings.size()) + opening_id_base, semantic, {index}});
        return index;
    }

    /// Another face of opening `opening` (an index into scene().openings): a door seen from the
    /// next room lies on that room's wall, but it is one door, counted once.
    int add_opening_face(int opening, std::vector<Eigen::Vector3d> loop,
                         const Eigen::Vector3d& normal) {
        Opening& o = scene_.openings.at(std::size_t(opening));
        const int index = add_polygon(o.semantic, std::move(loop), normal);
        o.polygon_indices.push_back(index);
        return index;
    }

    /// Adds a room over the given polygons; its floor_xy is the outline of its first floor.
    int add_room(int id, std::string type, std::vector<int> polygon_indices) {
        Room room;
        room.id = id;
        room.type = std::move(type);
        room.polygon_indices = std::move(polygon_indices);
        for (int pi : room.polygon_indices)
            if (scene_.polygons[std::size_t(pi)].semantic == SemanticClass::floor) {
                room.floor_xy = loop_xy(scene_.polygons[std::size_t(pi)].outer);
                break;
            }
        scene_.rooms.push_back(std::move(room));
        return int(scene_.rooms.size()) - 1;
    }

    [[nodiscard]] Scene& scene() { return scene_; }
    [[nodiscard]] Scene take() { return std::move(scene_); }

    /// Semantics IDs of openings start here so they never collide with room IDs.
    int opening_id_base = 1000;

  private:
    Scene scene_;
};

} // namespace spvloc::scene
