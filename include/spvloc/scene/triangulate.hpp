// SPDX-License-Identifier: Apache-2.0
/// @file Triangulation of planar polygons with holes and the scene's clipped/unclipped meshes.
/// Real annotations (Structured3D) have holes that touch or cross their wall's boundary,
/// collinear and duplicate vertices and sub-millimetre jitter. A polygon is read as the dataset
/// means it, its boundary minus the union of its holes: Clipper does the clean-up and the
/// Boolean on a 0.1 mm integer grid, and CGAL's constrained Delaunay triangulation, with exact
/// predicates, triangulates the result (docs/scenes.md says why these two).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <list>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <polyclipping/clipper.hpp>

#include <spvloc/core/error.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::scene {

/// Grid that polygon vertices snap to before clean-up and Booleans: the data is millimetres with
/// float noise (Structured3D jitters shared corners by 1e-4 mm), so detail under 0.1 mm is noise.
inline constexpr double polygon_snap_m = 1e-4;

/// Largest |coordinate| a polygon may have (1,000 km): far beyond any building, well inside the
/// integer range of the snapped grid.
inline constexpr double polygon_max_coordinate_m = 1e6;

namespace detail {

/// Twice the vector area of a 3-D loop (Newell's method); its norm is twice the loop's area.
[[nodiscard]] inline Eigen::Vector3d vector_area_x2(const std::vector<Eigen::Vector3d>& loop) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i = 0, n = loop.size(); i < n; ++i)
        sum += loop[i].cross(loop[(i + 1) % n]);
    return sum;
}

/// 2-D loops on the snapped integer grid, remembering the first input point behind each grid
/// point so that output vertices are the input's own (edges shared with other planes stay
/// shared exactly; only points the Boolean creates come from the grid).
class SnappedLoops {
  public:
    explicit SnappedLoops(const std::string& what) : what_(what) {}

    /// The loop on the grid, counter-clockwise, with duplicate, collinear and spike vertices
    /// removed (Clipper's CleanPolygon, within 1.5 grid cells); empty when nothing with area is
    /// left.
    /// Throws format_error for non-finite or out-of-range coordinates and for a loop that
    /// crosses itself by more than a grid cell's sliver.
    ClipperLib::Path snap(const std::vector<Eigen::Vector2d>& loop) {
        ClipperLib::Path path;
        path.reserve(loop.size());
        for (const auto& p : loop) {
            if (!p.allFinite() || p.cwiseAbs().maxCoeff() > polygon_max_coordinate_m)
                throw format_error(what_ + ": vertex coordinate out of range (|x| <= " +
                                   std::to_string(polygon_max_coordinate_m) + " m)");
            const ClipperLib::IntPoint q(ClipperLib::cInt(std::llround(p.x() / polygon_snap_m)),
                                         ClipperLib::cInt(std::llround(p.y() / polygon_snap_m)));
            originals_.emplace(std::make_pair(q.X, q.Y), p);
            path.push_back(q);
        }
        ClipperLib::CleanPolygon(path, 1.5);
        if (path.size() < 3 || ClipperLib::Area(path) == 0.0)
            return {};
        if (ClipperLib::Area(path) < 0) // counter-clockwise, so that overlapping holes add up
            std::reverse(path.begin(), path.end());
        // A simple loop covers |signed area|; a crossing one covers more (a bow tie: the sum of
        // its lobes against their difference). A grid cell along the boundary is rounding.
        ClipperLib::Paths covered;
        ClipperLib::SimplifyPolygon(path, covered, ClipperLib::pftNonZero);
        double area = 0.0, perimeter = 0.0;
        for (const auto& c : covered)
            area += ClipperLib::Area(c);
        for (std::size_t i = 0; i < path.size(); ++i) {
            const auto &a = path[i], &b = path[(i + 1) % path.size()];
            perimeter += std::hypot(double(b.X - a.X), double(b.Y - a.Y));
        }
        if (std::abs(std::abs(area) - std::abs(ClipperLib::Area(path))) > perimeter)
            throw format_error(what_ + ": self-intersecting loop");
        return path;
    }

    /// The input point behind a grid point, or the grid point itself (a new intersection).
    [[nodiscard]] Eigen::Vector2d point(const ClipperLib::IntPoint& q) const {
        const auto it = originals_.find({q.X, q.Y});
        return it != originals_.end() ? it->second
                                      : Eigen::Vector2d(double(q.X), double(q.Y)) * polygon_snap_m;
    }

  private:
    std::string what_;
    std::map<std::pair<ClipperLib::cInt, ClipperLib::cInt>, Eigen::Vector2d> originals_;
};

/// Triangles (indices into the returned points) covering the region bounded by `rings`, which
/// do not cross or touch (Clipper's strictly simple output): a constrained Delaunay
/// triangulation of their edges whose faces are kept where they lie inside an odd number of
/// rings (the nesting walk of CGAL's polygon-triangulation example).
[[nodiscard]] inline std::pair<std::vector<Eigen::Vector2d>,
                               std::vector<std::array<std::uint32_t, 3>>>
triangulate_rings(const std::vector<std::vector<Eigen::Vector2d>>& rings) {
    using K = CGAL::Exact_predicates_inexact_constructions_kernel;
    using Vb = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, K>;
    using Fb = CGAL::Constrained_triangulation_face_base_2<
        K, CGAL::Triangulation_face_base_with_info_2<int, K>>;
    using Cdt = CGAL::Constrained_Delaunay_triangulation_2<
        K, CGAL::Triangulation_data_structure_2<Vb, Fb>, CGAL::Exact_predicates_tag>;
    Cdt cdt;
    for (const auto& ring : rings)
        for (std::size_t k = 0; k < ring.size(); ++k)
            cdt.insert_constraint(K::Point_2(ring[k].x(), ring[k].y()),
                                  K::Point_2(ring[(k + 1) % ring.size()].x(),
                                             ring[(k + 1) % ring.size()].y()));
    std::vector<Eigen::Vector2d> points;
    for (auto v : cdt.finite_vertex_handles()) {
        v->info() = std::uint32_t(points.size());
        points.emplace_back(v->point().x(), v->point().y());
    }
    // Nesting level of each face: 0 outside, +1 across each constrained edge.
    for (auto f : cdt.all_face_handles())
        f->info() = -1;
    std::list<Cdt::Edge> border;
    auto flood = [&](Cdt::Face_handle start, int level) {
        std::list<Cdt::Face_handle> queue{start};
        while (!queue.empty()) {
            const auto f = queue.front();
            queue.pop_front();
            if (f->info() != -1)
                continue;
            f->info() = level;
            for (int i = 0; i < 3; ++i) {
                const auto n = f->neighbor(i);
                if (n->info() != -1)
                    continue;
                if (cdt.is_constrained({f, i}))
                    border.emplace_back(f, i);
                else
                    queue.push_back(n);
            }
        }
    };
    flood(cdt.infinite_face(), 0);
    while (!border.empty()) {
        const auto [f, i] = border.front();
        border.pop_front();
        if (f->neighbor(i)->info() == -1)
            flood(f->neighbor(i), f->info() + 1);
    }
    std::vector<std::array<std::uint32_t, 3>> triangles;
    for (auto f : cdt.finite_face_handles())
        if (f->info() % 2 == 1)
            triangles.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
    return {std::move(points), std::move(triangles)};
}

} // namespace detail

/// Area of a planar 3-D loop in square metres.
[[nodiscard]] inline double loop_area_m2(const std::vector<Eigen::Vector3d>& loop) {
    return 0.5 * detail::vector_area_x2(loop).norm();
}

/// Area of a polygon (outer minus holes) in square metres, independent of triangulation.
/// Holes are assumed inside the boundary and disjoint (true of built and generated scenes).
[[nodiscard]] inline double polygon_area_m2(const Polygon& poly, bool with_holes = true) {
    double area = loop_area_m2(poly.outer);
    if (with_holes)
        for (const auto& h : poly.holes)
            area -= loop_area_m2(h);
    return area;
}

/// A triangulated planar region: vertices on the plane and triangles wound counter-clockwise
/// seen from the side the plane normal points to.
struct PlanarTriangles {
    std::vector<Eigen::Vector3d> vertices;
    std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// Triangulates `outer` minus the union of `holes` on the plane n.x + offset_m = 0: projects by
/// dropping the axis of largest |n|, snaps to the polygon_snap_m grid, cleans each loop, takes
/// the Boolean difference (holes may touch, cross or overlap the boundary and each other) and
/// triangulates it; vertices are lifted back onto the plane. Holes that cover the whole
/// boundary leave no triangles. Throws format_error naming `what` (e.g. "plane 12") for a
/// boundary without area, a loop that crosses itself, or coordinates out of range.
[[nodiscard]] inline PlanarTriangles
triangulate_planar(const std::vector<Eigen::Vector3d>& outer,
                   const std::vector<std::vector<Eigen::Vector3d>>& holes,
                   const Eigen::Vector3d& normal, double offset_m, const std::string& what) {
    if (outer.size() < 3)
        throw format_error(what + ": polygon has " + std::to_string(outer.size()) +
                           " vertices, needs at least 3");
    int drop = 0;
    normal.cwiseAbs().maxCoeff(&drop);
    if (!normal.allFinite() || std::abs(normal[drop]) < 1e-12)
        throw format_error(what + ": plane normal is zero");
    const int ax = (drop + 1) % 3, ay = (drop + 2) % 3;
    detail::SnappedLoops grid(what);
    auto snap = [&](const std::vector<Eigen::Vector3d>& loop) {
        std::vector<Eigen::Vector2d> flat;
        flat.reserve(loop.size());
        for (const auto& p : loop)
            flat.emplace_back(p[ax], p[ay]);
        return grid.snap(flat);
    };
    const ClipperLib::Path boundary = snap(outer);
    if (boundary.empty())
        throw format_error(what + ": degenerate polygon (zero area)");
    ClipperLib::Paths cut;
    for (const auto& h : holes)
        if (ClipperLib::Path p = snap(h); !p.empty())
            cut.push_back(std::move(p));
    ClipperLib::Clipper clipper;
    clipper.StrictlySimple(true);
    clipper.AddPath(boundary, ClipperLib::ptSubject, true);
    clipper.AddPaths(cut, ClipperLib::ptClip, true);
    ClipperLib::Paths region;
    clipper.Execute(ClipperLib::ctDifference, region, ClipperLib::pftNonZero,
                    ClipperLib::pftNonZero);
    std::vector<std::vector<Eigen::Vector2d>> rings;
    double expected = 0.0; // in grid cells
    for (const auto& ring : region) {
        expected += ClipperLib::Area(ring);
        auto& r = rings.emplace_back();
        for (const auto& q : ring)
            r.push_back(grid.point(q));
    }
    auto [points, triangles] = detail::triangulate_rings(rings);
    PlanarTriangles result;
    for (const auto& q : points) {
        Eigen::Vector3d p;
        p[ax] = q.x();
        p[ay] = q.y();
        p[drop] = -(offset_m + normal[ax] * q.x() + normal[ay] * q.y()) / normal[drop];
        result.vertices.push_back(p);
    }
    double got = 0.0;
    for (auto& t : triangles) {
        const Eigen::Vector2d e1 = points[t[1]] - points[t[0]], e2 = points[t[2]] - points[t[0]];
        got += 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
        const Eigen::Vector3d& a = result.vertices[t[0]];
        if ((result.vertices[t[1]] - a).cross(result.vertices[t[2]] - a).dot(normal) < 0)
            std::swap(t[1], t[2]);
    }
    result.triangles = std::move(triangles);
    // The triangles cover the region up to the input points' distance from their grid points.
    expected *= polygon_snap_m * polygon_snap_m;
    double perimeter = 0.0;
    for (const auto& r : rings)
        for (std::size_t k = 0; k < r.size(); ++k)
            perimeter += (r[(k + 1) % r.size()] - r[k]).norm();
    if (std::abs(got - std::abs(expected)) > 1e-9 * std::abs(expected) + perimeter * polygon_snap_m)
        throw format_error(what + ": triangulated area " + std::to_string(got) +
                           " m2 differs from the polygon's " + std::to_string(std::abs(expected)) +
                           " m2 in the projection");
    return result;
}

/// Which geometry a mesh holds (reference section 9).
enum class MeshKind {
    clipped,   ///< semantics: walls with door/window holes cut out, holes filled with their class
    unclipped, ///< depth and normals: walls without holes, no door/window polygons
};

/// For each polygon, the index of the first room listing it, or -1.
[[nodiscard]] inline std::vector<int> polygon_rooms(const Scene& scene) {
    std::vector<int> rooms(scene.polygons.size(), -1);
    for (std::size_t r = 0; r < scene.rooms.size(); ++r)
        for (int pi : scene.rooms[r].polygon_indices)
            if (pi >= 0 && std::size_t(pi) < rooms.size() && rooms[std::size_t(pi)] < 0)
                rooms[std::size_t(pi)] = int(r);
    return rooms;
}

namespace detail {

inline bool is_opening_class(SemanticClass c) {
    return c == SemanticClass::door || c == SemanticClass::window;
}

inline void append(TriangleMesh& mesh, const PlanarTriangles& tris, SemanticClass semantic,
                   int room, int polygon) {
    const auto base = std::uint32_t(mesh.positions.size());
    for (const auto& v : tris.vertices)
        mesh.positions.push_back(v.cast<float>());
    for (const auto& t : tris.triangles) {
        mesh.triangles.push_back({base + t[0], base + t[1], base + t[2]});
        mesh.semantic.push_back(semantic);
        mesh.room.push_back(room);
        mesh.polygon.push_back(polygon);
    }
}

inline std::string plane_name(const Polygon& poly, int index) {
    return "plane " + std::to_string(poly.plane_id >= 0 ? poly.plane_id : index);
}

/// Appends polygon `pi`: cut (clipped) or whole (unclipped); `fill_holes` adds each filled
/// hole back as a polygon of its filler's class.
inline void append_polygon(TriangleMesh& mesh, const Scene& scene, int pi, int room, MeshKind kind,
                           bool fill_holes) {
    const Polygon& poly = scene.polygons[std::size_t(pi)];
    if (poly.outer.empty())
        return;
    const std::string name = plane_name(poly, pi);
    if (kind == MeshKind::unclipped) {
        append(mesh, triangulate_planar(poly.outer, {}, poly.normal, poly.offset_m, name),
               poly.semantic, room, pi);
        return;
    }
    append(mesh, triangulate_planar(poly.outer, poly.holes, poly.normal, poly.offset_m, name),
           poly.semantic, room, pi);
    if (!fill_holes)
        return;
    for (std::size_t h = 0; h < poly.holes.size(); ++h) {
        const int fill = h < poly.hole_fill.size() ? poly.hole_fill[h] : -1;
        if (fill < 0)
            continue;
        append(mesh,
               triangulate_planar(poly.holes[h], {}, poly.normal, poly.offset_m,
                                  name + " hole " + std::to_string(h)),
               scene.polygons[std::size_t(fill)].semantic, room, fill);
    }
}

} // namespace detail

/// The whole home as one mesh. Clipped: every non-door/window polygon with its holes cut out,
/// plus every door/window polygon as itself. Unclipped: non-door/window polygons without holes.
/// Per-triangle room is the first room listing the polygon (-1 for doors, windows, outwalls).
[[nodiscard]] inline TriangleMesh home_mesh(const Scene& scene, MeshKind kind) {
    TriangleMesh mesh;
    const std::vector<int> rooms = polygon_rooms(scene);
    for (std::size_t i = 0; i < scene.polygons.size(); ++i) {
        const bool opening = detail::is_opening_class(scene.polygons[i].semantic);
        if (opening && kind == MeshKind::unclipped)
            continue;
        detail::append_polygon(mesh, scene, int(i), rooms[i], kind, false);
    }
    return mesh;
}

/// One room's mesh (what a reference panorama of that room renders, reference section 9).
/// Clipped: the room's polygons with holes cut out, each door/window hole filled with its
/// class (open passages stay open). Unclipped: the room's polygons without holes.
[[nodiscard]] inline TriangleMesh room_mesh(const Scene& scene, int room_index, MeshKind kind) {
    if (room_index < 0 || std::size_t(room_index) >= scene.rooms.size())
        throw config_error("room_mesh: room index " + std::to_string(room_index) +
                           " out of range (scene has " + std::to_string(scene.rooms.size()) +
                           " rooms)");
    TriangleMesh mesh;
    for (int pi : scene.rooms[std::size_t(room_index)].polygon_indices) {
        if (kind == MeshKind::unclipped &&
            detail::is_opening_class(scene.polygons[std::size_t(pi)].semantic))
            continue;
        detail::append_polygon(mesh, scene, pi, room_index, kind, true);
    }
    return mesh;
}

/// Both whole-home meshes.
struct SceneMeshes {
    TriangleMesh clipped;
    TriangleMesh unclipped;
};

/// Triangulates the whole home (clipped for semantics, unclipped for depth and normals).
[[nodiscard]] inline SceneMeshes triangulate(const Scene& scene) {
    return {home_mesh(scene, MeshKind::clipped), home_mesh(scene, MeshKind::unclipped)};
}

/// Total area of a mesh's triangles in square metres (double accumulation).
[[nodiscard]] inline double mesh_area_m2(const TriangleMesh& mesh) {
    double area = 0.0;
    for (const auto& t : mesh.triangles) {
        const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>();
        area += 0.5 * (mesh.positions[t[1]].cast<double>() - a)
                          .cross(mesh.positions[t[2]].cast<double>() - a)
                          .norm();
    }
    return area;
}

} // namespace spvloc::scene
