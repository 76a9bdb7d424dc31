// SPDX-License-Identifier: Apache-2.0
/// @file The building model: semantic planar polygons, rooms, openings, panoramas, furniture.
/// Lengths are metres (files are millimetres; readers and writers convert).
#pragma once

#include <array>
#include <cstdint>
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
};

/// A room: a semantic region of planes with a floor polygon used for room look-up.
struct Room {
    int id = -1;                          ///< Structured3D semantics ID
    std::string type;                     ///< "living room", "bedroom", "office", ...
    std::vector<int> polygon_indices;     ///< into Scene::polygons (floor, ceiling, walls)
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
    std::string id;                ///< folder name under 2D_rendering/
    Eigen::Vector3d position_m;    ///< camera_xyz.txt, converted to metres
    std::string rgb_path_full;     ///< furnished RGB panorama, empty when absent
    std::string rgb_path_empty;    ///< empty-room RGB panorama, empty when absent
};

/// Furniture as a Structured3D object box (bbox_3d.json): centroid, axes (rows), half sizes.
struct ObjectBox {
    int id = -1;
    std::string category;
    Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
    Eigen::Matrix3d basis = Eigen::Matrix3d::Identity(); ///< rows are the box axes
    Eigen::Vector3d half_size_m = Eigen::Vector3d::Zero();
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

} // namespace spvloc::scene
