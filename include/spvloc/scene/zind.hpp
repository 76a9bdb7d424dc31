// SPDX-License-Identifier: Apache-2.0
/// @file Zillow Indoor Dataset (ZInD) tours converted to Structured3D-frame scenes, as the
/// reference's zind_to_s3d does (reference section 9).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <spvloc/core/error.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/scene/builder.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::scene {

/// A panorama of the converted floor with what is needed to re-rotate its image.
struct ZindPanorama {
    std::string id;          ///< Panorama::id of the scene (image file stem)
    std::string image_path;  ///< relative to the tour folder ("panos/....jpg")
    double rotation_deg = 0; ///< floor_plan_transformation.rotation
};

/// One converted floor.
struct ZindFloor {
    std::string name; ///< "floor_01", ...
    Scene scene;
    std::vector<ZindPanorama> panoramas; ///< same order as scene.panoramas
};

/// Is `image_path` relative and free of ".." components, so that it cannot name a file outside
/// the tour folder (convert-zind reads the image it names)?
[[nodiscard]] inline bool is_inside_tour(const std::string& image_path) {
    const std::filesystem::path p(image_path);
    if (p.empty() || p.has_root_path()) // "/x", and "C:x" or "C:\\x" on Windows
        return false;
    return std::none_of(p.begin(), p.end(),
                        [](const std::filesystem::path& c) { return c == ".."; });
}

/// The floor names of a tour (keys of `merger`), sorted.
[[nodiscard]] inline std::vector<std::string> zind_floor_names(const nlohmann::json& doc,
                                                               const std::string& path) {
    const s3d_detail::Reader r(path);
    const nlohmann::json& merger = r.get(doc, "merger", "");
    if (!merger.is_object())
        r.fail("merger", "expected an object of floors");
    std::vector<std::string> names;
    for (const auto& [key, value] : merger.items())
        names.push_back(key);
    std::sort(names.begin(), names.end());
    return names;
}

/// Converts floor `floor_name` of a zind_data.json document (reference section 9):
/// coordinates scaled by scale_meters_per_coordinate x floor_plan_transformation.scale,
/// rotated and translated by floor_plan_transformation, x mirrored; primary panoramas'
/// layout_raw outlines extruded from 0 to ceiling_height as rooms (type "office"); doors and
/// windows become rectangles cut out of the wall they lie on and filled by their own polygon;
/// `openings` become open holes, and rooms sharing an opening are fused into one room.
/// Every panorama (primary or not) gives a Panorama at (x, y, camera_height).
/// Deviation: no global bounding box ("bb") planes are added.
[[nodiscard]] inline ZindFloor convert_zind_floor(const nlohmann::json& doc,
                                                  const std::string& path,
                                                  const std::string& floor_name) {
    using nlohmann::json;
    const s3d_detail::Reader r(path);
    const json& scales = r.get(doc, "scale_meters_per_coordinate", "");
    const json& scale_v = r.get(scales, floor_name, "scale_meters_per_coordinate");
    if (scale_v.is_null())
        r.fail("scale_meters_per_coordinate." + floor_name, "is null (floor has no scale)");
    const double m_per_unit = r.number(scale_v, "scale_meters_per_coordinate." + floor_name);
    const json& floor = r.get(r.get(doc, "merger", ""), floor_name, "merger");

    struct Triplet {
        Eigen::Vector2d a, b;
        double z0_m, z1_m;
    };
    struct PartialRoom {
        std::vector<Eigen::Vector2d> outline;
        double height_m = 0;
        std::vector<Triplet> doors, windows, openings;
        std::string label;
    };
    std::vector<PartialRoom> partials;
    ZindFloor out;
    out.name = floor_name;

    for (const auto& [complete_name, complete] : floor.items()) {
        for (const auto& [partial_name, partial] : complete.items()) {
            for (const auto& [pano_name, pano] : partial.items()) {
                const std::string where = "merger." + floor_name + "." + complete_name + "." +
                                          partial_name + "." + pano_name;
                const json& fpt = r.get(pano, "floor_plan_transformation", where);
                const std::string fw = where + ".floor_plan_transformation";
                const double rot_deg = r.number(r.get(fpt, "rotation", fw), fw + ".rotation");
                const double s = r.number(r.get(fpt, "scale", fw), fw + ".scale");
                const json& tj = r.get(fpt, "translation", fw);
                if (!tj.is_array() || tj.size() != 2)
                    r.fail(fw + ".translation", "expected 2 numbers");
                const Eigen::Vector2d t(r.number(tj[0], fw + ".translation[0]"),
                                        r.number(tj[1], fw + ".translation[1]"));
                const double cam_h =
                    r.number(r.get(pano, "camera_height", where), where + ".camera_height");
                const double c = std::cos(deg_to_rad(rot_deg)), sn = std::sin(deg_to_rad(rot_deg));
                // ZInD's row-vector transform (coords . R) * scale + t, then metres, x mirrored.
                auto to_world = [&](const Eigen::Vector2d& p) {
                    const Eigen::Vector2d g(p.x() * c - p.y() * sn, p.x() * sn + p.y() * c);
                    const Eigen::Vector2d gl = g * s + t;
                    return Eigen::Vector2d(-gl.x() * m_per_unit, gl.y() * m_per_unit);
                };
                const double z_scale = s * m_per_unit;
                Panorama p;
                const std::string image =
                    r.string(r.get(pano, "image_path", where), where + ".image_path");
                if (!is_inside_tour(image))
                    r.fail(where + ".image_path",
                           "'" + image + "' is not a relative path inside the tour folder");
                std::string stem = image.substr(image.find_last_of('/') + 1);
                stem = stem.substr(0, stem.find_last_of('.'));
                p.id = stem;
                const Eigen::Vector2d xy = to_world({0, 0});
                p.position_m = {xy.x(), xy.y(), cam_h * z_scale};
                out.scene.panoramas.push_back(p);
                out.panoramas.push_back({stem, image, rot_deg});

                const bool primary = pano.contains("is_primary") &&
                                     pano["is_primary"].is_boolean() &&
                                     pano["is_primary"].get<bool>();
                if (!primary)
                    continue;
                PartialRoom room;
                room.height_m =
                    r.number(r.get(pano, "ceiling_height", where), where + ".ceiling_height") *
                    z_scale;
                if (pano.contains("label") && pano["label"].is_string())
                    room.label = pano["label"].get<std::string>();
                const std::string lw = where + ".layout_raw";
                const json& layout = r.get(pano, "layout_raw", where);
                const json& verts = r.array(layout, "vertices", lw);
                for (std::size_t k = 0; k < verts.size(); ++k) {
                    const std::string vw = s3d_detail::at(lw + ".vertices", k);
                    if (!verts[k].is_array() || verts[k].size() != 2)
                        r.fail(vw, "expected [x, y]");
                    room.outline.push_back(to_world(
                        {r.number(verts[k][0], vw + "[0]"), r.number(verts[k][1], vw + "[1]")}));
                }
                if (room.outline.size() < 3)
                    r.fail(lw + ".vertices", "a room needs at least 3 vertices");
                for (const char* kind : {"doors", "windows", "openings"}) {
                    if (!layout.contains(kind))
                        continue;
                    const json& list = r.array(layout, kind, lw);
                    const std::string kw = lw + "." + kind;
                    if (list.size() % 3 != 0)
                        r.fail(kw, "expected triplets (left point, right point, [bottom, top])");
                    auto point = [&](std::size_t k) {
                        if (!list[k].is_array() || list[k].size() != 2)
                            r.fail(s3d_detail::at(kw, k), "expected 2 numbers");
                        return Eigen::Vector2d(r.number(list[k][0], s3d_detail::at(kw, k)),
                                               r.number(list[k][1], s3d_detail::at(kw, k)));
                    };
                    for (std::size_t k = 0; k < list.size(); k += 3) {
                        const Eigen::Vector2d zz = point(k + 2);
                        // Bottom and top are relative to the camera; + camera height puts the floor
                        // at 0.
                        Triplet tr{to_world(point(k)), to_world(point(k + 1)),
                                   (zz.x() + cam_h) * z_scale, (zz.y() + cam_h) * z_scale};
                        (std::string(kind) == "doors"     ? room.doors
                         : std::string(kind) == "windows" ? room.windows
                                                          : room.openings)
                            .push_back(tr);
                    }
                }
                partials.push_back(std::move(room));
            }
        }
    }

    // Fuse partial rooms that share an opening (midpoints within 10 cm).
    std::vector<int> parent(partials.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto root = [&](int v) {
        while (parent[std::size_t(v)] != v)
            v = parent[std::size_t(v)];
        return v;
    };
    for (std::size_t a = 0; a < partials.size(); ++a)
        for (std::size_t b = a + 1; b < partials.size(); ++b)
            for (const auto& oa : partials[a].openings)
                for (const auto& ob : partials[b].openings)
                    if ((0.5 * (oa.a + oa.b) - 0.5 * (ob.a + ob.b)).norm() < 0.1)
                        parent[std::size_t(root(int(b)))] = root(int(a));

    SceneBuilder builder;
    std::map<int, std::vector<int>> fused; // root -> polygons
    std::map<int, int> fused_order;
    for (std::size_t k = 0; k < partials.size(); ++k) {
        PartialRoom& room = partials[k];
        if (signed_area_2d(room.outline) < 0)
            std::reverse(room.outline.begin(), room.outline.end());
        const std::size_t n = room.outline.size();
        std::vector<std::vector<WallHole>> holes(n);
        auto cut = [&](const Triplet& tr, SemanticClass semantic) {
            for (std::size_t e = 0; e < n; ++e) {
                const Eigen::Vector2d a = room.outline[e], b = room.outline[(e + 1) % n];
                const double len = (b - a).norm();
                const Eigen::Vector2d d = (b - a) / len;
                auto off = [&](const Eigen::Vector2d& p) {
                    const Eigen::Vector2d q = p - a;
                    return std::abs(d.x() * q.y() - d.y() * q.x());
                };
                if (off(tr.a) > 0.05 || off(tr.b) > 0.05)
                    continue;
                double s0 = (tr.a - a).dot(d), s1 = (tr.b - a).dot(d);
                if (s0 > s1)
                    std::swap(s0, s1);
                if (s1 < -0.05 || s0 > len + 0.05)
                    continue;
                const double margin = std::min(0.02, len / 4);
                s0 = std::clamp(s0, margin, len - margin);
                s1 = std::clamp(s1, margin, len - margin);
                double z0 = std::max(0.0, tr.z0_m), z1 = std::min(room.height_m - 0.02, tr.z1_m);
                if (z0 < 0.01)
                    z0 = 0.0;
                if (s1 - s0 < 0.05 || z1 - z0 < 0.05)
                    return;
                auto loop = vertical_rectangle(a + d * s0, a + d * s1, z0, z1);
                const int fill = semantic == SemanticClass::void_
                                     ? -1
                                     : builder.add_opening(semantic, loop, left_normal(a, b));
                holes[e].push_back({std::move(loop), fill});
                return;
            }
        };
        for (const auto& tr : room.doors)
            cut(tr, SemanticClass::door);
        for (const auto& tr : room.windows)
            cut(tr, SemanticClass::window);
        for (const auto& tr : room.openings)
            cut(tr, SemanticClass::void_);
        std::vector<int> polys;
        polys.push_back(builder.add_horizontal(SemanticClass::floor, room.outline, 0.0));
        polys.push_back(
            builder.add_horizontal(SemanticClass::ceiling, room.outline, room.height_m));
        for (std::size_t e = 0; e < n; ++e)
            polys.push_back(builder.add_wall(room.outline[e], room.outline[(e + 1) % n],
                                             room.height_m, holes[e]));
        const int rt = root(int(k));
        fused_order.emplace(rt, int(fused_order.size()));
        auto& list = fused[rt];
        list.insert(list.end(), polys.begin(), polys.end());
    }
    std::vector<std::pair<int, int>> order(fused_order.begin(), fused_order.end());
    std::sort(order.begin(), order.end(), [](auto x, auto y) { return x.second < y.second; });
    for (const auto& [rt, index] : order)
        builder.add_room(index, "office", fused[rt]);
    Scene& scene = builder.scene();
    scene.panoramas = out.scene.panoramas;
    out.scene = builder.take();
    return out;
}

/// Re-rotates an equirectangular image (row-major, interleaved channels) about the vertical
/// axis by `rotation_deg`, so that a ZInD panorama faces the Structured3D frame: world
/// longitude u = local longitude + rotation, i.e. output column c samples input column
/// c - rotation/360 * width (wrapping, linear interpolation between columns).
[[nodiscard]] inline std::vector<std::uint8_t> rotate_panorama_yaw(const std::uint8_t* pixels,
                                                                   int width, int height,
                                                                   int channels,
                                                                   double rotation_deg) {
    std::vector<std::uint8_t> out(std::size_t(width) * std::size_t(height) * std::size_t(channels));
    const double shift = rotation_deg / 360.0 * width;
    for (int c = 0; c < width; ++c) {
        double src = std::fmod(c - shift, double(width));
        if (src < 0)
            src += width;
        const int c0 = int(std::floor(src)) % width, c1 = (c0 + 1) % width;
        const double f = src - std::floor(src);
        for (int row = 0; row < height; ++row)
            for (int k = 0; k < channels; ++k) {
                const std::size_t base = std::size_t(row) * std::size_t(width);
                const double v =
                    (1 - f) *
                        pixels[(base + std::size_t(c0)) * std::size_t(channels) + std::size_t(k)] +
                    f * pixels[(base + std::size_t(c1)) * std::size_t(channels) + std::size_t(k)];
                out[(base + std::size_t(c)) * std::size_t(channels) + std::size_t(k)] =
                    std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
            }
    }
    return out;
}

} // namespace spvloc::scene
