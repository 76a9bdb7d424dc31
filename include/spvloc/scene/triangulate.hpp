// SPDX-License-Identifier: Apache-2.0
/// @file Triangulation of planar polygons with holes and the scene's clipped/unclipped meshes.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/core/error.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::scene {

namespace detail {

/// Ear clipping with hole bridging on a circular doubly linked list. The algorithm follows
/// Held, "FIST: Fast industrial-strength triangulation of polygons" (2001) and the variant
/// popularised by mapbox/earcut: holes are bridged to the outer ring left to right, ears are
/// clipped, and stuck rings are cured of local self-intersections or split along a valid
/// diagonal. Input rings may have either orientation.
class EarClipper {
  public:
    /// Triangulates `outer` minus `holes` (2-D); returns triangles as indices into the
    /// concatenation outer, holes[0], holes[1], ...
    [[nodiscard]] std::vector<std::array<std::uint32_t, 3>>
    run(const std::vector<Eigen::Vector2d>& outer,
        const std::vector<std::vector<Eigen::Vector2d>>& holes) {
        std::uint32_t base = 0;
        Node* outer_node = ring(outer, base, true);
        base += std::uint32_t(outer.size());
        if (!outer_node || outer_node->next == outer_node->prev)
            return {};
        std::vector<Node*> queue;
        for (const auto& h : holes) {
            Node* list = ring(h, base, false);
            base += std::uint32_t(h.size());
            if (!list)
                continue;
            if (list == list->next)
                list->steiner = true;
            queue.push_back(leftmost(list));
        }
        std::sort(queue.begin(), queue.end(), [](const Node* a, const Node* b) {
            return a->x < b->x || (a->x == b->x && a->y < b->y);
        });
        for (Node* hole : queue)
            outer_node = eliminate_hole(hole, outer_node);
        clip(outer_node, 0);
        return std::move(triangles_);
    }

  private:
    struct Node {
        std::uint32_t i;
        double x, y;
        Node* prev = nullptr;
        Node* next = nullptr;
        bool steiner = false;
    };

    Node* insert(std::uint32_t i, const Eigen::Vector2d& p, Node* last) {
        Node* n = &nodes_.emplace_back(Node{i, p.x(), p.y()});
        if (!last) {
            n->prev = n->next = n;
        } else {
            n->next = last->next;
            n->prev = last;
            last->next->prev = n;
            last->next = n;
        }
        return n;
    }
    static void remove(Node* p) {
        p->next->prev = p->prev;
        p->prev->next = p->next;
    }
    static bool equals(const Node* a, const Node* b) { return a->x == b->x && a->y == b->y; }
    /// Negative for a left (counter-clockwise) turn p -> q -> r.
    static double area(const Node* p, const Node* q, const Node* r) {
        return (q->y - p->y) * (r->x - q->x) - (q->x - p->x) * (r->y - q->y);
    }

    /// Links a ring counter-clockwise (`ccw`) or clockwise, dropping a closing duplicate.
    Node* ring(const std::vector<Eigen::Vector2d>& pts, std::uint32_t base, bool ccw) {
        Node* last = nullptr;
        if (ccw == (signed_area_2d(pts) > 0)) {
            for (std::size_t k = 0; k < pts.size(); ++k)
                last = insert(base + std::uint32_t(k), pts[k], last);
        } else {
            for (std::size_t k = pts.size(); k-- > 0;)
                last = insert(base + std::uint32_t(k), pts[k], last);
        }
        if (last && equals(last, last->next)) {
            remove(last);
            last = last->next;
        }
        return last;
    }

    /// Removes duplicate and collinear points between start and end.
    static Node* filter(Node* start, Node* end = nullptr) {
        if (!start)
            return start;
        if (!end)
            end = start;
        Node* p = start;
        bool again = false;
        do {
            again = false;
            if (!p->steiner && (equals(p, p->next) || area(p->prev, p, p->next) == 0)) {
                remove(p);
                p = end = p->prev;
                if (p == p->next)
                    break;
                again = true;
            } else {
                p = p->next;
            }
        } while (again || p != end);
        return end;
    }

    void emit(const Node* a, const Node* b, const Node* c) {
        triangles_.push_back({a->i, b->i, c->i});
    }

    void clip(Node* ear, int pass) {
        if (!ear)
            return;
        Node* stop = ear;
        while (ear->prev != ear->next) {
            Node* prev = ear->prev;
            Node* next = ear->next;
            if (is_ear(ear)) {
                emit(prev, ear, next);
                remove(ear);
                ear = next->next;
                stop = next->next;
                continue;
            }
            ear = next;
            if (ear == stop) {
                if (pass == 0) {
                    clip(filter(ear), 1);
                } else if (pass == 1) {
                    clip(cure_local_intersections(filter(ear)), 2);
                } else {
                    split_clip(ear);
                }
                break;
            }
        }
    }

    static bool point_in_triangle(double ax, double ay, double bx, double by, double cx, double cy,
                                  double px, double py) {
        return (cx - px) * (ay - py) >= (ax - px) * (cy - py) &&
               (ax - px) * (by - py) >= (bx - px) * (ay - py) &&
               (bx - px) * (cy - py) >= (cx - px) * (by - py);
    }

    static bool is_ear(const Node* ear) {
        const Node* a = ear->prev;
        const Node* b = ear;
        const Node* c = ear->next;
        if (area(a, b, c) >= 0)
            return false; // reflex
        for (const Node* p = c->next; p != a; p = p->next)
            if (point_in_triangle(a->x, a->y, b->x, b->y, c->x, c->y, p->x, p->y) &&
                area(p->prev, p, p->next) >= 0)
                return false;
        return true;
    }

    Node* cure_local_intersections(Node* start) {
        Node* p = start;
        do {
            Node* a = p->prev;
            Node* b = p->next->next;
            if (!equals(a, b) && intersects(a, p, p->next, b) && locally_inside(a, b) &&
                locally_inside(b, a)) {
                emit(a, p, b);
                remove(p);
                remove(p->next);
                p = start = b;
            }
            p = p->next;
        } while (p != start);
        return filter(p);
    }

    void split_clip(Node* start) {
        Node* a = start;
        do {
            for (Node* b = a->next->next; b != a->prev; b = b->next) {
                if (a->i != b->i && is_valid_diagonal(a, b)) {
                    Node* c = split(a, b);
                    a = filter(a, a->next);
                    c = filter(c, c->next);
                    clip(a, 0);
                    clip(c, 0);
                    return;
                }
            }
            a = a->next;
        } while (a != start);
    }

    Node* eliminate_hole(Node* hole, Node* outer_node) {
        Node* bridge = find_hole_bridge(hole, outer_node);
        if (!bridge)
            return outer_node;
        Node* bridge_reverse = split(bridge, hole);
        filter(bridge_reverse, bridge_reverse->next);
        return filter(bridge, bridge->next);
    }

    /// David Eberly's hole bridge: cast a ray left from the hole's leftmost point.
    static Node* find_hole_bridge(const Node* hole, Node* outer_node) {
        Node* p = outer_node;
        const double hx = hole->x, hy = hole->y;
        double qx = -std::numeric_limits<double>::infinity();
        Node* m = nullptr;
        do {
            if (hy <= p->y && hy >= p->next->y && p->next->y != p->y) {
                const double x = p->x + (hy - p->y) * (p->next->x - p->x) / (p->next->y - p->y);
                if (x <= hx && x > qx) {
                    qx = x;
                    m = p->x < p->next->x ? p : p->next;
                    if (x == hx)
                        return m; // the hole touches the outer segment
                }
            }
            p = p->next;
        } while (p != outer_node);
        if (!m)
            return nullptr;
        const Node* stop = m;
        const double mx = m->x, my = m->y;
        double tan_min = std::numeric_limits<double>::infinity();
        p = m;
        do {
            if (hx >= p->x && p->x >= mx && hx != p->x &&
                point_in_triangle(hy < my ? hx : qx, hy, mx, my, hy < my ? qx : hx, hy, p->x,
                                  p->y)) {
                const double tan = std::abs(hy - p->y) / (hx - p->x);
                if (locally_inside(p, hole) &&
                    (tan < tan_min ||
                     (tan == tan_min &&
                      (p->x > m->x || (p->x == m->x && sector_contains_sector(m, p)))))) {
                    m = p;
                    tan_min = tan;
                }
            }
            p = p->next;
        } while (p != stop);
        return m;
    }

    static bool sector_contains_sector(const Node* m, const Node* p) {
        return area(m->prev, m, p->prev) < 0 && area(p->next, m, m->next) < 0;
    }
    static Node* leftmost(Node* start) {
        Node* p = start;
        Node* best = start;
        do {
            if (p->x < best->x || (p->x == best->x && p->y < best->y))
                best = p;
            p = p->next;
        } while (p != start);
        return best;
    }
    static int sign(double v) { return v > 0 ? 1 : v < 0 ? -1 : 0; }
    static bool on_segment(const Node* p, const Node* q, const Node* r) {
        return q->x <= std::max(p->x, r->x) && q->x >= std::min(p->x, r->x) &&
               q->y <= std::max(p->y, r->y) && q->y >= std::min(p->y, r->y);
    }
    static bool intersects(const Node* p1, const Node* q1, const Node* p2, const Node* q2) {
        const int o1 = sign(area(p1, q1, p2)), o2 = sign(area(p1, q1, q2));
        const int o3 = sign(area(p2, q2, p1)), o4 = sign(area(p2, q2, q1));
        if (o1 != o2 && o3 != o4)
            return true;
        return (o1 == 0 && on_segment(p1, p2, q1)) || (o2 == 0 && on_segment(p1, q2, q1)) ||
               (o3 == 0 && on_segment(p2, p1, q2)) || (o4 == 0 && on_segment(p2, q1, q2));
    }
    static bool intersects_polygon(const Node* a, const Node* b) {
        const Node* p = a;
        do {
            if (p->i != a->i && p->next->i != a->i && p->i != b->i && p->next->i != b->i &&
                intersects(p, p->next, a, b))
                return true;
            p = p->next;
        } while (p != a);
        return false;
    }
    static bool locally_inside(const Node* a, const Node* b) {
        return area(a->prev, a, a->next) < 0 ? area(a, b, a->next) >= 0 && area(a, a->prev, b) >= 0
                                             : area(a, b, a->prev) < 0 || area(a, a->next, b) < 0;
    }
    static bool middle_inside(const Node* a, const Node* b) {
        const Node* p = a;
        bool inside = false;
        const double px = (a->x + b->x) / 2, py = (a->y + b->y) / 2;
        do {
            if ((p->y > py) != (p->next->y > py) && p->next->y != p->y &&
                px < (p->next->x - p->x) * (py - p->y) / (p->next->y - p->y) + p->x)
                inside = !inside;
            p = p->next;
        } while (p != a);
        return inside;
    }
    static bool is_valid_diagonal(const Node* a, const Node* b) {
        return a->next->i != b->i && a->prev->i != b->i && !intersects_polygon(a, b) &&
               ((locally_inside(a, b) && locally_inside(b, a) && middle_inside(a, b) &&
                 (area(a->prev, a, b->prev) != 0 || area(a, b->prev, b) != 0)) ||
                (equals(a, b) && area(a->prev, a, a->next) > 0 && area(b->prev, b, b->next) > 0));
    }
    /// Splits the ring along the diagonal a-b into two rings; returns b's copy.
    Node* split(Node* a, Node* b) {
        Node* a2 = &nodes_.emplace_back(Node{a->i, a->x, a->y});
        Node* b2 = &nodes_.emplace_back(Node{b->i, b->x, b->y});
        Node* an = a->next;
        Node* bp = b->prev;
        a->next = b;
        b->prev = a;
        a2->next = an;
        an->prev = a2;
        b2->next = a2;
        a2->prev = b2;
        bp->next = b2;
        b2->prev = bp;
        return b2;
    }

    std::deque<Node> nodes_; // stable addresses
    std::vector<std::array<std::uint32_t, 3>> triangles_;
};

/// Twice the vector area of a 3-D loop (Newell's method); its norm is twice the loop's area.
[[nodiscard]] inline Eigen::Vector3d vector_area_x2(const std::vector<Eigen::Vector3d>& loop) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i = 0, n = loop.size(); i < n; ++i)
        sum += loop[i].cross(loop[(i + 1) % n]);
    return sum;
}

/// Whether two non-adjacent edges of a 2-D loop cross properly (touching does not count).
/// A point off an edge's line by under 1e-9 of its distance to the edge's start counts as on
/// the line (orientation 0): rotating a home puts collinear walls a rounding error off one
/// line, where the signs of the exact test (and FMA contraction) could make two disjoint
/// collinear edges "cross".
[[nodiscard]] inline bool loop_self_intersects(const std::vector<Eigen::Vector2d>& loop) {
    auto orient = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
        const Eigen::Vector2d ab = b - a, ac = c - a;
        const double v = ab.x() * ac.y() - ab.y() * ac.x();
        const double tolerance = 1e-9 * ab.norm() * ac.norm();
        return v > tolerance ? 1 : v < -tolerance ? -1 : 0;
    };
    const std::size_t n = loop.size();
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 2; j < n; ++j) {
            if (i == 0 && j == n - 1)
                continue;
            const auto &a = loop[i], &b = loop[(i + 1) % n], &c = loop[j], &d = loop[(j + 1) % n];
            const int o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a),
                      o4 = orient(c, d, b);
            if (o1 * o2 < 0 && o3 * o4 < 0)
                return true;
        }
    return false;
}

} // namespace detail

/// Area of a planar 3-D loop in square metres.
[[nodiscard]] inline double loop_area_m2(const std::vector<Eigen::Vector3d>& loop) {
    return 0.5 * detail::vector_area_x2(loop).norm();
}

/// Area of a polygon (outer minus holes) in square metres, independent of triangulation.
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

/// Triangulates `outer` minus `holes` lying on the plane n.x + offset_m = 0: projects by dropping
/// the axis of largest |n|, ear-clips (holes bridged), and lifts the points back onto the plane.
/// Throws format_error naming `what` (e.g. "plane 12") when the loops are degenerate or
/// self-intersecting, detected as a triangulated area that differs from the polygon's.
[[nodiscard]] inline PlanarTriangles
triangulate_planar(const std::vector<Eigen::Vector3d>& outer,
                   const std::vector<std::vector<Eigen::Vector3d>>& holes,
                   const Eigen::Vector3d& normal, double offset_m, const std::string& what) {
    if (outer.size() < 3)
        throw format_error(what + ": polygon has " + std::to_string(outer.size()) +
                           " vertices, needs at least 3");
    int drop = 0;
    normal.cwiseAbs().maxCoeff(&drop);
    if (std::abs(normal[drop]) < 1e-12)
        throw format_error(what + ": plane normal is zero");
    const int ax = (drop + 1) % 3, ay = (drop + 2) % 3;
    auto project = [&](const std::vector<Eigen::Vector3d>& loop) {
        std::vector<Eigen::Vector2d> out;
        out.reserve(loop.size());
        for (const auto& p : loop)
            out.emplace_back(p[ax], p[ay]);
        return out;
    };
    PlanarTriangles result;
    auto lift = [&](const Eigen::Vector2d& q) {
        Eigen::Vector3d p;
        p[ax] = q.x();
        p[ay] = q.y();
        p[drop] = -(offset_m + normal[ax] * q.x() + normal[ay] * q.y()) / normal[drop];
        return p;
    };
    std::vector<Eigen::Vector2d> outer2 = project(outer);
    std::vector<std::vector<Eigen::Vector2d>> holes2;
    for (const auto& p : outer2)
        result.vertices.push_back(lift(p));
    for (const auto& h : holes) {
        holes2.push_back(project(h));
        for (const auto& p : holes2.back())
            result.vertices.push_back(lift(p));
    }
    const double expected = std::abs(signed_area_2d(outer2)) - [&] {
        double s = 0.0;
        for (const auto& h : holes2)
            s += std::abs(signed_area_2d(h));
        return s;
    }();
    double scale = 0.0;
    for (const auto& p : outer2)
        scale = std::max(scale, p.cwiseAbs().maxCoeff());
    if (expected <= 1e-12 * std::max(1.0, scale * scale))
        throw format_error(what + ": degenerate polygon (zero area)");
    if (detail::loop_self_intersects(outer2) ||
        std::any_of(holes2.begin(), holes2.end(), detail::loop_self_intersects))
        throw format_error(what + ": self-intersecting loop");
    result.triangles = detail::EarClipper{}.run(outer2, holes2);
    double got = 0.0;
    std::vector<Eigen::Vector2d> all = outer2;
    for (const auto& h : holes2)
        all.insert(all.end(), h.begin(), h.end());
    for (auto& t : result.triangles) {
        const Eigen::Vector2d e1 = all[t[1]] - all[t[0]], e2 = all[t[2]] - all[t[0]];
        got += 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
        const Eigen::Vector3d& a = result.vertices[t[0]];
        if ((result.vertices[t[1]] - a).cross(result.vertices[t[2]] - a).dot(normal) < 0)
            std::swap(t[1], t[2]);
    }
    if (std::abs(got - expected) > 1e-6 * std::max(expected, 1e-6))
        throw format_error(what + ": self-intersecting or overlapping loops (triangulated area " +
                           std::to_string(got) + " vs polygon area " + std::to_string(expected) +
                           " in the projection)");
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
