// SPDX-License-Identifier: Apache-2.0
/// @file Triangulation of planar polygons with holes and the scene's clipped/unclipped meshes.
/// Real annotations (Structured3D) have holes that touch or cross their wall's boundary,
/// collinear and duplicate vertices and sub-millimetre jitter. A polygon is read as the dataset
/// means it, its boundary minus the union of its holes, with GEOS (the geometry engine of
/// PostGIS and Shapely): snap-rounded Booleans on a 0.1 mm grid, then its constrained Delaunay
/// triangulation (docs/scenes.md says why GEOS).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <geos_c.h>
#include <map>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/core/error.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::scene {

/// Grid that polygon vertices snap to for clean-up and Booleans: the data is millimetres with
/// float noise (Structured3D jitters shared corners by 1e-4 mm), so detail under 0.1 mm is noise.
inline constexpr double polygon_snap_m = 1e-4;

/// Largest |coordinate| a polygon may have (1,000 km): far beyond any building.
inline constexpr double polygon_max_coordinate_m = 1e6;

namespace detail {

/// Twice the vector area of a 3-D loop (Newell's method); its norm is twice the loop's area.
[[nodiscard]] inline Eigen::Vector3d vector_area_x2(const std::vector<Eigen::Vector3d>& loop) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i = 0, n = loop.size(); i < n; ++i)
        sum += loop[i].cross(loop[(i + 1) % n]);
    return sum;
}

/// 2-D polygon operations through GEOS's reentrant C API: one context per instance, its errors
/// turned into format_error naming `what`. Remembers the first input point behind each grid
/// point, so that output vertices are the input's own (edges shared with other planes stay
/// shared exactly; only points a Boolean creates come from the grid).
class PlanarRegion {
    struct Deleter {
        GEOSContextHandle_t ctx;
        void operator()(GEOSGeometry* g) const { GEOSGeom_destroy_r(ctx, g); }
    };

  public:
    /// A GEOS geometry owned by this region's context.
    using Geometry = std::unique_ptr<GEOSGeometry, Deleter>;

    explicit PlanarRegion(std::string what) : what_(std::move(what)), ctx_(GEOS_init_r()) {
        GEOSContext_setErrorMessageHandler_r(
            ctx_.get(),
            [](const char* m, void* self) { static_cast<PlanarRegion*>(self)->error_ = m; }, this);
    }
    PlanarRegion(const PlanarRegion&) = delete; // the error handler holds `this`
    PlanarRegion& operator=(const PlanarRegion&) = delete;

    /// The area a loop encloses, snapped to the grid, as a valid (multi)polygon; null when
    /// nothing with area is left. Throws format_error for coordinates out of range and for a
    /// loop that crosses itself by more than a grid cell's sliver (a simple loop encloses its
    /// |signed area|, a bow tie the sum of its lobes rather than their difference).
    [[nodiscard]] Geometry enclosed(const std::vector<Eigen::Vector2d>& loop) {
        std::vector<double> xy;
        for (const Eigen::Vector2d& p : loop) {
            if (!p.allFinite() || p.cwiseAbs().maxCoeff() > polygon_max_coordinate_m)
                throw format_error(what_ + ": vertex coordinate out of range (|x| <= " +
                                   std::to_string(polygon_max_coordinate_m) + " m)");
            xy.insert(xy.end(), {p.x(), p.y()});
            originals_.emplace(key(p), p);
        }
        xy.insert(xy.end(), {loop.front().x(), loop.front().y()}); // GEOS rings are closed
        GEOSCoordSequence* seq =
            GEOSCoordSeq_copyFromBuffer_r(ctx_.get(), xy.data(), unsigned(xy.size() / 2), 0, 0);
        GEOSGeometry* ring = seq ? GEOSGeom_createLinearRing_r(ctx_.get(), seq) : nullptr;
        Geometry raw = own(ring ? GEOSGeom_createPolygon_r(ctx_.get(), ring, nullptr, 0) : nullptr);
        // GEOS refuses a loop that crosses itself by more than the grid (a TopologyException).
        GEOSGeometry* reduced = GEOSGeom_setPrecision_r(ctx_.get(), raw.get(), polygon_snap_m, 0);
        if (!reduced)
            throw format_error(what_ + ": self-intersecting loop (" + error_ + ")");
        Geometry snapped = own(reduced);
        if (std::abs(area(snapped) - area(raw)) > length(raw) * polygon_snap_m)
            throw format_error(what_ + ": self-intersecting loop");
        return empty(snapped) ? Geometry(nullptr, Deleter{ctx_.get()}) : std::move(snapped);
    }

    /// Triangles (indices into the returned points) covering `boundary` minus the union of
    /// `holes`, both made by enclosed().
    [[nodiscard]] std::pair<std::vector<Eigen::Vector2d>, std::vector<std::array<std::uint32_t, 3>>>
    triangulate_difference(const Geometry& boundary, const std::vector<Geometry>& holes) {
        Geometry region = own(GEOSGeom_clone_r(ctx_.get(), boundary.get()));
        for (const auto& h : holes)
            region = own(GEOSDifferencePrec_r(ctx_.get(), region.get(), h.get(), polygon_snap_m));
        const Geometry triangles =
            own(GEOSConstrainedDelaunayTriangulation_r(ctx_.get(), region.get()));
        std::vector<Eigen::Vector2d> points;
        std::map<std::pair<long long, long long>, std::uint32_t> index;
        std::vector<std::array<std::uint32_t, 3>> out;
        double covered = 0.0;
        for (int i = 0, n = GEOSGetNumGeometries_r(ctx_.get(), triangles.get()); i < n; ++i) {
            const GEOSGeometry* ring = GEOSGetExteriorRing_r(
                ctx_.get(), GEOSGetGeometryN_r(ctx_.get(), triangles.get(), i));
            std::array<double, 8> xy{};
            if (!ring || !GEOSCoordSeq_copyToBuffer_r(
                             ctx_.get(), GEOSGeom_getCoordSeq_r(ctx_.get(), ring), xy.data(), 0, 0))
                fail();
            std::array<std::uint32_t, 3>& tri = out.emplace_back();
            for (int c = 0; c < 3; ++c) {
                const Eigen::Vector2d p(xy[std::size_t(2 * c)], xy[std::size_t(2 * c + 1)]);
                const auto [it, added] = index.emplace(key(p), std::uint32_t(points.size()));
                if (added) {
                    const auto original = originals_.find(it->first);
                    points.push_back(original != originals_.end() ? original->second : p);
                }
                tri[std::size_t(c)] = it->second;
            }
            const Eigen::Vector2d e1 = points[tri[1]] - points[tri[0]],
                                  e2 = points[tri[2]] - points[tri[0]];
            covered += 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
        }
        // The triangles use the input's points, each within half a grid cell of its snapped one.
        if (std::abs(covered - area(region)) >
            1e-9 * area(region) + length(region) * polygon_snap_m)
            throw format_error(what_ + ": triangulated area " + std::to_string(covered) +
                               " m2 differs from the polygon's " + std::to_string(area(region)) +
                               " m2 in the projection");
        return {std::move(points), std::move(out)};
    }

  private:
    struct ContextDeleter {
        void operator()(GEOSContextHandle_t c) const { GEOS_finish_r(c); }
    };

    [[noreturn]] void fail() const {
        throw format_error(
            what_ + ": polygon operation failed: " + (error_.empty() ? "GEOS error" : error_));
    }
    /// Takes ownership of a GEOS result; null (an exception inside GEOS) becomes format_error.
    Geometry own(GEOSGeometry* g) const {
        if (!g)
            fail();
        return Geometry(g, Deleter{ctx_.get()});
    }
    double area(const Geometry& g) const {
        double a = 0.0;
        if (GEOSArea_r(ctx_.get(), g.get(), &a) != 1)
            fail();
        return a;
    }
    double length(const Geometry& g) const {
        double l = 0.0;
        if (GEOSLength_r(ctx_.get(), g.get(), &l) != 1)
            fail();
        return l;
    }
    bool empty(const Geometry& g) const { return GEOSisEmpty_r(ctx_.get(), g.get()) == 1; }
    static std::pair<long long, long long> key(const Eigen::Vector2d& p) {
        return {std::llround(p.x() / polygon_snap_m), std::llround(p.y() / polygon_snap_m)};
    }

    std::string what_;
    std::string error_;
    std::unique_ptr<std::remove_pointer_t<GEOSContextHandle_t>, ContextDeleter> ctx_;
    std::map<std::pair<long long, long long>, Eigen::Vector2d> originals_;
};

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
/// dropping the axis of largest |n|, snaps to the polygon_snap_m grid (duplicate and collinear
/// vertices and jitter go), takes the Boolean difference (holes may touch, cross or overlap
/// the boundary and each other) and triangulates it; vertices are lifted back onto the plane.
/// Holes that cover the whole boundary leave no triangles. Throws format_error naming `what`
/// (e.g. "plane 12") for a boundary without area, a loop that crosses itself, or coordinates
/// out of range.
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
    detail::PlanarRegion plane(what);
    auto enclosed = [&](const std::vector<Eigen::Vector3d>& loop) {
        std::vector<Eigen::Vector2d> flat;
        for (const auto& p : loop)
            flat.emplace_back(p[ax], p[ay]);
        return plane.enclosed(flat);
    };
    auto boundary = enclosed(outer);
    if (!boundary)
        throw format_error(what + ": degenerate polygon (zero area)");
    std::vector<detail::PlanarRegion::Geometry> cut;
    for (const auto& h : holes)
        if (h.size() >= 3)
            if (auto g = enclosed(h))
                cut.push_back(std::move(g));
    auto [points, triangles] = plane.triangulate_difference(boundary, cut);
    PlanarTriangles result;
    for (const auto& q : points) {
        Eigen::Vector3d p;
        p[ax] = q.x();
        p[ay] = q.y();
        p[drop] = -(offset_m + normal[ax] * q.x() + normal[ay] * q.y()) / normal[drop];
        result.vertices.push_back(p);
    }
    for (auto& t : triangles) {
        const Eigen::Vector3d& a = result.vertices[t[0]];
        if ((result.vertices[t[1]] - a).cross(result.vertices[t[2]] - a).dot(normal) < 0)
            std::swap(t[1], t[2]);
    }
    result.triangles = std::move(triangles);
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
