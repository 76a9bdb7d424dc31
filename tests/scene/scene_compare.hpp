// SPDX-License-Identifier: Apache-2.0
/// @file Test helper: field-by-field Scene comparison with a length tolerance.
#pragma once

#include <cmath>
#include <string>

#include <spvloc/scene/scene.hpp>

namespace spvloc::scene::testing {

/// Empty when equal (lengths within tol_m, everything else exact), else the first difference.
inline std::string scene_difference(const Scene& a, const Scene& b, double tol_m = 1e-9) {
    auto near = [&](const auto& x, const auto& y) {
        return (x - y).cwiseAbs().maxCoeff() <= tol_m;
    };
    auto loops_equal = [&](const std::vector<Eigen::Vector3d>& x,
                           const std::vector<Eigen::Vector3d>& y) {
        if (x.size() != y.size())
            return false;
        for (std::size_t i = 0; i < x.size(); ++i)
            if (!near(x[i], y[i]))
                return false;
        return true;
    };
    if (a.polygons.size() != b.polygons.size())
        return "polygon count";
    for (std::size_t i = 0; i < a.polygons.size(); ++i) {
        const Polygon &p = a.polygons[i], &q = b.polygons[i];
        const std::string at = "polygon " + std::to_string(i) + ": ";
        if (p.plane_id != q.plane_id || p.semantic != q.semantic)
            return at + "id/semantic";
        if (!near(p.normal, q.normal) || std::abs(p.offset_m - q.offset_m) > tol_m)
            return at + "plane";
        if (!loops_equal(p.outer, q.outer))
            return at + "outer";
        if (p.holes.size() != q.holes.size() || p.hole_fill != q.hole_fill)
            return at + "holes";
        for (std::size_t h = 0; h < p.holes.size(); ++h)
            if (!loops_equal(p.holes[h], q.holes[h]))
                return at + "hole loop";
    }
    if (a.rooms.size() != b.rooms.size())
        return "room count";
    for (std::size_t r = 0; r < a.rooms.size(); ++r) {
        const Room &x = a.rooms[r], &y = b.rooms[r];
        if (x.id != y.id || x.type != y.type || x.polygon_indices != y.polygon_indices ||
            x.floor_xy.size() != y.floor_xy.size())
            return "room " + std::to_string(r);
        for (std::size_t k = 0; k < x.floor_xy.size(); ++k)
            if (!near(x.floor_xy[k], y.floor_xy[k]))
                return "room floor " + std::to_string(r);
    }
    if (a.openings.size() != b.openings.size())
        return "opening count";
    for (std::size_t o = 0; o < a.openings.size(); ++o)
        if (a.openings[o].id != b.openings[o].id ||
            a.openings[o].semantic != b.openings[o].semantic ||
            a.openings[o].polygon_indices != b.openings[o].polygon_indices)
            return "opening " + std::to_string(o);
    if (a.panoramas.size() != b.panoramas.size())
        return "panorama count";
    for (std::size_t k = 0; k < a.panoramas.size(); ++k)
        if (a.panoramas[k].id != b.panoramas[k].id ||
            !near(a.panoramas[k].position_m, b.panoramas[k].position_m))
            return "panorama " + std::to_string(k);
    if (a.objects.size() != b.objects.size())
        return "object count";
    for (std::size_t k = 0; k < a.objects.size(); ++k) {
        const ObjectBox &x = a.objects[k], &y = b.objects[k];
        if (x.id != y.id || x.category != y.category || !near(x.centroid_m, y.centroid_m) ||
            !near(x.half_size_m, y.half_size_m) || !near(x.basis, y.basis))
            return "object " + std::to_string(k);
    }
    const Appearance &u = a.appearance, &v = b.appearance;
    if (u.present != v.present || u.rooms.size() != v.rooms.size() ||
        u.lights.size() != v.lights.size())
        return "appearance";
    auto same_material = [&](const Material& m, const Material& n) {
        return m.kind == n.kind && m.albedo == n.albedo &&
               m.albedo_secondary == n.albedo_secondary &&
               std::abs(m.pattern_scale_m - n.pattern_scale_m) < 1e-6f &&
               m.roughness == n.roughness;
    };
    if (!same_material(u.wall_default, v.wall_default) ||
        !same_material(u.floor_default, v.floor_default) ||
        !same_material(u.ceiling_default, v.ceiling_default) || !same_material(u.door, v.door) ||
        !same_material(u.window, v.window))
        return "appearance defaults";
    for (std::size_t k = 0; k < u.rooms.size(); ++k)
        if (u.rooms[k].room_id != v.rooms[k].room_id ||
            !same_material(u.rooms[k].wall, v.rooms[k].wall) ||
            !same_material(u.rooms[k].floor, v.rooms[k].floor) ||
            !same_material(u.rooms[k].ceiling, v.rooms[k].ceiling))
            return "appearance room " + std::to_string(k);
    for (std::size_t k = 0; k < u.lights.size(); ++k)
        if (!near(u.lights[k].position_m, v.lights[k].position_m) ||
            u.lights[k].color != v.lights[k].color ||
            u.lights[k].intensity != v.lights[k].intensity || u.lights[k].room != v.lights[k].room)
            return "light " + std::to_string(k);
    return {};
}

} // namespace spvloc::scene::testing
