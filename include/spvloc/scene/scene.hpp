// SPDX-License-Identifier: Apache-2.0
/// @file The building model: semantic planar polygons, rooms, openings, panoramas, furniture.
/// Lengths are metres (files are millimetres; readers and writers convert).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace spvloc::scene {

/// Semantic class ids used by the renderers and the network (reference section 5).
enum class SemanticClass : std::uint8_t {
    void_ = 0, ///< no hit
    floor = 1,
    ceiling = 2,
    wall = 3,
    door = 4,
    window = 5,
};

inline constexpr int semantic_class_count = 6;

/// A planar polygon of the model: outer boundary and holes (door/window cut-outs of walls),
/// as read from one Structured3D plane. Points lie on n.x + offset = 0 (metres).
struct Polygon {
    int plane_id = -1;                            ///< index into annotation_3d.json planes
    SemanticClass semantic = SemanticClass::wall; ///< class of the surface
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
    double offset_m = 0.0;
    std::vector<Eigen::Vector3d> outer;              ///< boundary loop
    std::vector<std::vector<Eigen::Vector3d>> holes; ///< door/window loops cut out of a wall
    /// Per hole: index into Scene::polygons of the door/window polygon that fills it in the
    /// clipped geometry, or -1 for an open passage (a hole nothing fills: rooms see through).
    std::vector<int> hole_fill;
};

/// A room: a semantic region of planes with a floor polygon used for room look-up.
struct Room {
    int id = -1;                           ///< Structured3D semantics ID
    std::string type;                      ///< "living room", "bedroom", "office", ...
    std::vector<int> polygon_indices;      ///< into Scene::polygons (floor, ceiling, walls)
    std::vector<Eigen::Vector2d> floor_xy; ///< floor outline in the xy plane (metres)
};

/// A door or window as Structured3D stores it (semantic entry of type door/window).
struct Opening {
    int id = -1;
    SemanticClass semantic = SemanticClass::door;
    std::vector<int> polygon_indices;
};

/// A captured (or synthesised) panorama of the scene folder.
struct Panorama {
    std::string id;             ///< folder name under 2D_rendering/
    Eigen::Vector3d position_m; ///< camera_xyz.txt, converted to metres
    std::string rgb_path_full;  ///< furnished RGB panorama, empty when absent
    std::string rgb_path_empty; ///< empty-room RGB panorama, empty when absent
};

/// Furniture as a Structured3D object box (bbox_3d.json): centroid, axes (rows), half sizes.
struct ObjectBox {
    int id = -1;
    std::string category;
    Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
    Eigen::Matrix3d basis = Eigen::Matrix3d::Identity(); ///< rows are the box axes
    Eigen::Vector3d half_size_m = Eigen::Vector3d::Zero();
};

/// A surface material of the appearance sidecar. `kind` is one of "paint", "wallpaper",
/// "plaster", "wood", "tile", "carpet", "stone"; patterned kinds alternate `albedo` and
/// `albedo_secondary` with period `pattern_scale_m` (stripes, planks, tiles).
struct Material {
    std::string kind = "paint";
    Eigen::Vector3f albedo = Eigen::Vector3f(0.8f, 0.8f, 0.78f); ///< sRGB in [0, 1]
    Eigen::Vector3f albedo_secondary = Eigen::Vector3f(0.7f, 0.7f, 0.68f);
    float pattern_scale_m = 0.2f;
    float roughness = 0.8f; ///< 0 mirror-like .. 1 matte
};

/// A point light of the appearance sidecar (world metres).
struct Light {
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    Eigen::Vector3f color = Eigen::Vector3f::Ones(); ///< linear RGB
    float intensity = 1.0f;                          ///< relative power; the renderer scales it
    int room = -1;                                   ///< index into Scene::rooms, -1 if none
};

/// Materials of one room (Room::id identifies it).
struct RoomAppearance {
    int room_id = -1;
    Material wall, floor, ceiling;
};

/// How a home looks: per-room materials and lights (`appearance.json` beside
/// annotation_3d.json). A scene without the file has `present == false` and the defaults.
struct Appearance {
    bool present = false;
    Material wall_default;
    Material floor_default{"wood", Eigen::Vector3f(0.55f, 0.4f, 0.28f),
                           Eigen::Vector3f(0.48f, 0.34f, 0.22f), 0.15f, 0.6f};
    Material ceiling_default{"plaster", Eigen::Vector3f(0.92f, 0.92f, 0.9f),
                             Eigen::Vector3f(0.9f, 0.9f, 0.88f), 0.5f, 0.9f};
    Material door{"wood", Eigen::Vector3f(0.6f, 0.45f, 0.3f), Eigen::Vector3f(0.5f, 0.38f, 0.25f),
                  0.1f, 0.5f};
    Material window{"paint", Eigen::Vector3f(0.75f, 0.85f, 0.95f),
                    Eigen::Vector3f(0.95f, 0.95f, 0.95f), 0.05f, 0.1f};
    std::vector<RoomAppearance> rooms;
    std::vector<Light> lights;

    /// The materials of the room with Structured3D id `room_id`, or the defaults.
    [[nodiscard]] RoomAppearance for_room(int room_id) const {
        for (const auto& r : rooms)
            if (r.room_id == room_id)
                return r;
        return {room_id, wall_default, floor_default, ceiling_default};
    }
};

/// Indexed triangle mesh (float positions, metres) with one semantic class and room per face.
/// The renderer's input; it knows nothing of planes or files.
struct TriangleMesh {
    std::vector<Eigen::Vector3f> positions;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    std::vector<SemanticClass> semantic; ///< per triangle
    std::vector<std::int32_t> room;      ///< per triangle: index into Scene::rooms, -1 if none
    std::vector<std::int32_t> polygon;   ///< per triangle: index into Scene::polygons
};

/// A whole building model as read from a scene folder (Structured3D layout) or generated.
/// `polygons[i]` is plane i of annotation_3d.json (plane_id == i).
struct Scene {
    std::vector<Polygon> polygons;
    std::vector<Room> rooms;
    std::vector<Opening> openings;
    std::vector<Panorama> panoramas;
    std::vector<ObjectBox> objects; ///< furniture (bbox_3d.json), may be empty
    Appearance appearance;
    std::vector<std::string> warnings; ///< non-fatal issues met while reading (skipped parts)
};

/// Axis-aligned bounds (metres).
struct Bounds {
    Eigen::Vector3d min_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d max_m = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
    [[nodiscard]] bool empty() const { return (min_m.array() > max_m.array()).any(); }
    void extend(const Eigen::Vector3d& p) {
        min_m = min_m.cwiseMin(p);
        max_m = max_m.cwiseMax(p);
    }
};

/// Bounds of every polygon vertex of the scene.
[[nodiscard]] inline Bounds scene_bounds(const Scene& scene) {
    Bounds b;
    for (const auto& poly : scene.polygons)
        for (const auto& p : poly.outer)
            b.extend(p);
    return b;
}

/// Signed area of a 2-D loop (positive when counter-clockwise), shoelace formula.
[[nodiscard]] inline double signed_area_2d(const std::vector<Eigen::Vector2d>& loop) {
    double twice = 0.0;
    for (std::size_t i = 0, n = loop.size(); i < n; ++i) {
        const auto& a = loop[i];
        const auto& b = loop[(i + 1) % n];
        twice += a.x() * b.y() - a.y() * b.x();
    }
    return 0.5 * twice;
}

/// Even-odd point-in-polygon test in 2-D (points on the boundary may go either way).
[[nodiscard]] inline bool point_in_loop_2d(const std::vector<Eigen::Vector2d>& loop,
                                           const Eigen::Vector2d& p) {
    bool inside = false;
    for (std::size_t i = 0, n = loop.size(), j = n - 1; i < n; j = i++) {
        const auto& a = loop[i];
        const auto& b = loop[j];
        if ((a.y() > p.y()) != (b.y() > p.y()) &&
            p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
            inside = !inside;
    }
    return inside;
}

/// The xy projection of a 3-D loop.
[[nodiscard]] inline std::vector<Eigen::Vector2d>
loop_xy(const std::vector<Eigen::Vector3d>& loop) {
    std::vector<Eigen::Vector2d> out;
    out.reserve(loop.size());
    for (const auto& p : loop)
        out.emplace_back(p.x(), p.y());
    return out;
}

/// Whether (x, y) (metres) lies on a floor polygon of room `room_index` (outer minus holes),
/// the reference's `projects_onto_floor`.
[[nodiscard]] inline bool room_contains(const Scene& scene, int room_index, double x, double y) {
    const Eigen::Vector2d p(x, y);
    for (int pi : scene.rooms[std::size_t(room_index)].polygon_indices) {
        const Polygon& poly = scene.polygons[std::size_t(pi)];
        if (poly.semantic != SemanticClass::floor || !point_in_loop_2d(loop_xy(poly.outer), p))
            continue;
        if (std::none_of(poly.holes.begin(), poly.holes.end(),
                         [&](const auto& h) { return point_in_loop_2d(loop_xy(h), p); }))
            return true;
    }
    return false;
}

/// Index of the room whose floor contains (x, y) (metres), the highest index when several do
/// (as the reference's grid does), or -1 when none does.
[[nodiscard]] inline int room_at(const Scene& scene, double x, double y) {
    for (int r = int(scene.rooms.size()) - 1; r >= 0; --r)
        if (room_contains(scene, r, x, y))
            return r;
    return -1;
}

/// Floor area of a room in square metres (its floor polygons, holes subtracted).
[[nodiscard]] inline double room_floor_area_m2(const Scene& scene, int room_index) {
    double area = 0.0;
    for (int pi : scene.rooms[std::size_t(room_index)].polygon_indices) {
        const Polygon& poly = scene.polygons[std::size_t(pi)];
        if (poly.semantic != SemanticClass::floor)
            continue;
        area += std::abs(signed_area_2d(loop_xy(poly.outer)));
        for (const auto& h : poly.holes)
            area -= std::abs(signed_area_2d(loop_xy(h)));
    }
    return area;
}

} // namespace spvloc::scene
