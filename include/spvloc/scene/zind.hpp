// SPDX-License-Identifier: Apache-2.0
/// @file Zillow Indoor Dataset (ZInD) tours converted to Structured3D-frame scenes, as the
/// reference's zind_to_s3d does (reference section 9).
#pragma once

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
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
#include <spvloc/scene/triangulate.hpp>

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

/// The Structured3D room type of a ZInD room label ("primary bedroom" -> "bedroom", "half
/// bath" -> "bathroom", "hallway" -> "corridor", ...); "undefined" for labels it does not know.
/// The first matching keyword wins, so "bedroom closet" is a store room.
[[nodiscard]] inline std::string s3d_room_type(std::string label) {
    std::transform(label.begin(), label.end(), label.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    static const std::vector<std::pair<std::vector<const char*>, const char*>> keywords{
        {{"closet", "storage", "pantry", "wardrobe"}, "store room"},
        {{"bath", "toilet", "powder", "shower", "restroom", "wc"}, "bathroom"},
        {{"bed", "nursery", "guest"}, "bedroom"},
        {{"kitchen"}, "kitchen"},
        {{"dining"}, "dining room"},
        {{"laundry", "utility", "mechanical"}, "laundry room"},
        {{"hall", "corridor", "entry", "foyer", "stair", "mudroom", "vestibule"}, "corridor"},
        {{"office"}, "office"},
        {{"garden", "yard"}, "garden"}, // before "den"
        {{"study", "den", "library"}, "study"},
        {{"garage"}, "garage"},
        {{"basement", "cellar"}, "basement"},
        {{"balcony", "porch", "patio", "deck", "terrace"}, "balcony"},
        {{"living", "family", "great room", "sunroom", "loft", "recreation", "media", "game"},
         "living room"}};
    for (const auto& [words, type] : keywords)
        for (const char* w : words)
            if (label.find(w) != std::string::npos)
                return type;
    return "undefined";
}

/// ZInD scales (scale_meters_per_coordinate, floor_plan_transformation.scale) accepted: finite,
/// positive and far from 0 and infinity, so that every converted coordinate is a sane length.
inline constexpr double zind_min_scale = 1e-6, zind_max_scale = 1e6;

/// Doors of two rooms whose midpoints lie this close (wall thickness and annotation error),
/// on parallel walls and of similar width, are one door seen from both sides.
inline constexpr double zind_same_door_m = 0.5;

/// The floor names of a tour (keys of `merger`), sorted.
[[nodiscard]] inline std::vector<std::string> zind_floor_names(const nlohmann::json& doc,
                                                               const std::string& path) {
    const detail::Reader r(path);
    const nlohmann::json& merger = r.get(doc, "merger", "");
    if (!merger.is_object())
        r.fail("merger", "expected an object of floors");
    if (merger.empty())
        r.fail("merger", "has no floors");
    std::vector<std::string> names;
    for (const auto& [key, value] : merger.items())
        names.push_back(key);
    std::sort(names.begin(), names.end());
    return names;
}

/// Converts floor `floor_name` of a zind_data.json document (reference section 9):
/// coordinates scaled by scale_meters_per_coordinate x floor_plan_transformation.scale,
/// rotated and translated by floor_plan_transformation, x mirrored; primary panoramas'
/// layout_raw outlines extruded from 0 to ceiling_height as partial rooms; doors and windows
/// become rectangles cut out of the wall they lie on and filled by their own polygon
/// (a door annotated from both rooms it joins is one door with a face in each);
/// `openings` become open holes. Rooms are ZInD's own grouping: the partial rooms of one
/// complete_room are one room (an open-plan area), typed by s3d_room_type of its primary
/// panoramas' most frequent label. ZInD has no floor height: every floor lies at z = 0,
/// camera_height below its cameras. Every panorama (primary or not) gives a Panorama at
/// (x, y, camera_height). Refused with format_error naming the field: a scale outside
/// [zind_min_scale, zind_max_scale], a duplicate or self-intersecting layout, a ceiling at or
/// below the floor, a floor without rooms. Deviation: no global bounding box ("bb") planes.
[[nodiscard]] inline ZindFloor convert_zind_floor(const nlohmann::json& doc,
                                                  const std::string& path,
                                                  const std::string& floor_name) {
    using nlohmann::json;
    const detail::Reader r(path);
    const json& scales = r.get(doc, "scale_meters_per_coordinate", "");
    const json& scale_v = r.get(scales, floor_name, "scale_meters_per_coordinate");
    if (scale_v.is_null())
        r.fail("scale_meters_per_coordinate." + floor_name, "is null (floor has no scale)");
    auto scale = [&](const nlohmann::json& v, const std::string& where) {
        const double x = r.number(v, where);
        if (!(x >= zind_min_scale && x <= zind_max_scale))
            r.fail(where, "scale " + std::to_string(x) + " outside [" +
                              std::to_string(zind_min_scale) + ", " +
                              std::to_string(zind_max_scale) + "]");
        return x;
    };
    const double m_per_unit = scale(scale_v, "scale_meters_per_coordinate." + floor_name);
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
        std::string complete_room; ///< ZInD's grouping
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
                const double s = scale(r.get(fpt, "scale", fw), fw + ".scale");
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
                room.complete_room = complete_name;
                room.height_m =
                    r.number(r.get(pano, "ceiling_height", where), where + ".ceiling_height") *
                    z_scale;
                if (pano.contains("label") && pano["label"].is_string())
                    room.label = pano["label"].get<std::string>();
                const std::string lw = where + ".layout_raw";
                const json& layout = r.get(pano, "layout_raw", where);
                const json& verts = r.array(layout, "vertices", lw);
                for (std::size_t k = 0; k < verts.size(); ++k) {
                    const std::string vw = detail::at(lw + ".vertices", k);
                    if (!verts[k].is_array() || verts[k].size() != 2)
                        r.fail(vw, "expected [x, y]");
                    room.outline.push_back(to_world(
                        {r.number(verts[k][0], vw + "[0]"), r.number(verts[k][1], vw + "[1]")}));
                }
                if (room.outline.size() < 3)
                    r.fail(lw + ".vertices", "a room needs at least 3 vertices");
                if (room.height_m < 0.05)
                    r.fail(where + ".ceiling_height", "ceiling at or below the floor");
                for (std::size_t k = 0; k < room.outline.size(); ++k)
                    if ((room.outline[k] - room.outline[(k + 1) % room.outline.size()]).norm() <
                        1e-3)
                        r.fail(detail::at(lw + ".vertices", (k + 1) % room.outline.size()),
                               "duplicate vertex (within 1 mm of the previous one)");
                std::vector<Eigen::Vector3d> floor3;
                for (const auto& v : room.outline)
                    floor3.emplace_back(v.x(), v.y(), 0.0);
                try {
                    (void)triangulate_planar(floor3, {}, {0, 0, 1}, 0.0, "layout");
                } catch (const format_error& e) {
                    r.fail(lw + ".vertices", e.what());
                }
                for (const char* kind : {"doors", "windows", "openings"}) {
                    if (!layout.contains(kind))
                        continue;
                    const json& list = r.array(layout, kind, lw);
                    const std::string kw = lw + "." + kind;
                    if (list.size() % 3 != 0)
                        r.fail(kw, "expected triplets (left point, right point, [bottom, top])");
                    auto point = [&](std::size_t k) {
                        if (!list[k].is_array() || list[k].size() != 2)
                            r.fail(detail::at(kw, k), "expected 2 numbers");
                        return Eigen::Vector2d(r.number(list[k][0], detail::at(kw, k)),
                                               r.number(list[k][1], detail::at(kw, k)));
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

    if (partials.empty())
        r.fail("merger." + floor_name, "has no primary panorama with a layout_raw (no rooms)");
    // ZInD's grouping: one room per complete room, in order of appearance.
    std::map<std::string, int> room_of_complete;
    for (const auto& room : partials)
        room_of_complete.emplace(room.complete_room, int(room_of_complete.size()));

    SceneBuilder builder;
    std::vector<std::vector<int>> room_polygons(room_of_complete.size());
    std::vector<std::vector<std::string>> room_labels(room_of_complete.size());
    struct PlacedDoor {
        int opening, room;
        Eigen::Vector2d mid, direction;
        double width;
        bool matched = false;
    };
    std::vector<PlacedDoor> placed;
    for (std::size_t k = 0; k < partials.size(); ++k) {
        PartialRoom& room = partials[k];
        const int room_index = room_of_complete.at(room.complete_room);
        room_labels[std::size_t(room_index)].push_back(room.label);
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
                int fill = -1;
                if (semantic == SemanticClass::window) {
                    fill = builder.add_opening(semantic, loop, left_normal(a, b));
                } else if (semantic == SemanticClass::door) {
                    const Eigen::Vector2d mid = a + d * (0.5 * (s0 + s1));
                    auto same =
                        std::find_if(placed.begin(), placed.end(), [&](const PlacedDoor& o) {
                            return !o.matched && o.room != room_index &&
                                   (o.mid - mid).norm() < zind_same_door_m &&
                                   std::abs(o.width - (s1 - s0)) < zind_same_door_m &&
                                   std::abs(o.direction.dot(d)) > 0.95;
                        });
                    if (same != placed.end()) {
                        same->matched = true;
                        fill = builder.add_opening_face(same->opening, loop, left_normal(a, b));
                    } else {
                        fill = builder.add_opening(semantic, loop, left_normal(a, b));
                        placed.push_back({int(builder.scene().openings.size()) - 1, room_index, mid,
                                          d, s1 - s0});
                    }
                }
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
        auto& list = room_polygons[std::size_t(room_index)];
        list.insert(list.end(), polys.begin(), polys.end());
    }
    for (std::size_t i = 0; i < room_polygons.size(); ++i) {
        // The most frequent label of the complete room's primary panoramas (ties: the first).
        const auto& labels = room_labels[i];
        const auto label = std::max_element(labels.begin(), labels.end(), [&](auto& a, auto& b) {
            return std::count(labels.begin(), labels.end(), a) <
                   std::count(labels.begin(), labels.end(), b);
        });
        builder.add_room(int(i), s3d_room_type(*label), room_polygons[i]);
    }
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
