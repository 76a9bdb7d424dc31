// SPDX-License-Identifier: Apache-2.0
/// @file Reference grids (reference section 7): where the reference panoramas of a scene are
/// rendered. The global grid covers the scene's bounding box with a regular lattice and keeps the
/// points that fall on a room floor; the per-room grid (the reference's "advanced" sampling, used
/// by its demo) samples each room's floor shrunk away from the walls and gives every room at
/// least one reference. Heights are absolute (z = 1.4 m by default).
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::localize {

/// Which lattice the reference positions come from.
enum class GridScheme : std::uint8_t {
    global, ///< scene-wide lattice, points on some room floor (reference default)
    rooms,  ///< per room, inside the floor shrunk by the inset (reference "advanced" grid)
    listed, ///< positions the caller lists (ListedGrid); no lattice
};

/// "global", "rooms" or "listed".
[[nodiscard]] inline std::string_view grid_scheme_name(GridScheme s) noexcept {
    return s == GridScheme::global ? "global" : s == GridScheme::rooms ? "rooms" : "listed";
}

/// Parses "global" or "rooms" (a lattice, as the CLI's --grid names it), and "listed" too with
/// `listed_too` (a reference cache's record); throws config_error naming the text otherwise.
[[nodiscard]] inline GridScheme parse_grid_scheme(std::string_view text, bool listed_too = false) {
    if (text == "global")
        return GridScheme::global;
    if (text == "rooms")
        return GridScheme::rooms;
    if (listed_too && text == "listed")
        return GridScheme::listed;
    throw config_error(std::string("grid scheme must be 'global' or 'rooms'") +
                       (listed_too ? " (or 'listed')" : "") + ", got '" + std::string(text) + "'");
}

/// One reference position.
struct GridPoint {
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    int room = -1; ///< index into Scene::rooms
};

/// A lattice grid (global or per room), in integer millimetres so that it is a structural type
/// (usable as a constant) and compares exactly in cache files. It is a ReferenceGrid: the grid
/// the CLI's flags choose at run time.
struct GridSpec {
    GridScheme scheme = GridScheme::global;
    int step_mm = 1200;   ///< lattice step (TEST.POSE_SAMPLE_STEP)
    int height_mm = 1400; ///< absolute camera height z (TEST.CAMERA_HEIGHT)
    int inset_mm = 200;   ///< rooms scheme: distance kept from the walls
    friend constexpr bool operator==(const GridSpec&, const GridSpec&) = default;

    /// make_grid(scene, *this).
    [[nodiscard]] std::vector<GridPoint> points(const scene::Scene& scene) const;
    [[nodiscard]] constexpr GridSpec spec() const noexcept { return *this; }
};

/// A grid policy: where the reference panoramas of a scene go. A value of the policy type holds
/// its runtime parameters; `points(scene)` gives the positions (each on its room's floor) and
/// `spec()` what a reference cache records of it (GridSpec: the scheme and its parameters).
/// GridSpec (the global and per-room lattices) and ListedGrid (positions the caller lists) are
/// the shipped ones; localize::prepare and Localizer::prepare_references take any.
template <class G>
concept ReferenceGrid = requires(const G& grid, const scene::Scene& scene) {
    { grid.points(scene) } -> std::convertible_to<std::vector<GridPoint>>;
    { grid.spec() } -> std::convertible_to<GridSpec>;
};

/// The reference's evaluation grid: global, 1.2 m step, z = 1.4 m.
inline constexpr GridSpec reference_grid{};
/// The reference demo's grid: per room, 1.2 m step, 0.2 m from the walls, z = 1.4 m.
inline constexpr GridSpec room_grid{GridScheme::rooms, 1200, 1400, 200};

/// Runtime overrides of a compile-time GridSpec (command-line options); unset fields keep it.
struct GridOverrides {
    std::optional<GridScheme> scheme;
    std::optional<double> step_m;
    std::optional<double> height_m;
    std::optional<double> inset_m;
};

/// `spec` with the overrides applied (metres rounded to millimetres). Throws config_error for a
/// step below 1 cm, a negative inset or a non-finite value, naming the field.
[[nodiscard]] inline GridSpec apply_overrides(GridSpec spec, const GridOverrides& o) {
    const auto to_mm = [](double m, const char* what, double min_m) {
        if (!std::isfinite(m) || m < min_m || m > 1e4)
            throw config_error(std::string("grid ") + what + " " + std::to_string(m) +
                               " m is out of range [" + std::to_string(min_m) + ", 10000] m");
        return int(std::lround(m * 1e3));
    };
    if (o.scheme)
        spec.scheme = *o.scheme;
    if (o.step_m)
        spec.step_mm = to_mm(*o.step_m, "step", 0.01);
    if (o.height_m)
        spec.height_mm = to_mm(*o.height_m, "height", -1e4);
    if (o.inset_m)
        spec.inset_mm = to_mm(*o.inset_m, "inset", 0.0);
    return spec;
}

namespace detail {

/// The floor loops of a room (outer boundaries and holes) in the xy plane.
inline std::vector<std::vector<Eigen::Vector2d>> floor_loops(const scene::Scene& scene, int room) {
    std::vector<std::vector<Eigen::Vector2d>> loops;
    for (int pi : scene.rooms[std::size_t(room)].polygon_indices) {
        const scene::Polygon& poly = scene.polygons[std::size_t(pi)];
        if (poly.semantic != scene::SemanticClass::floor)
            continue;
        loops.push_back(scene::loop_xy(poly.outer));
        for (const auto& h : poly.holes)
            loops.push_back(scene::loop_xy(h));
    }
    return loops;
}

/// Highest floor vertex and lowest ceiling vertex of a room (z, metres): a camera between them is
/// inside it. No ceiling: +inf.
inline std::pair<double, double> floor_to_ceiling(const scene::Scene& scene, int room) {
    double floor_z = -std::numeric_limits<double>::infinity();
    double ceiling_z = std::numeric_limits<double>::infinity();
    for (int pi : scene.rooms[std::size_t(room)].polygon_indices) {
        const scene::Polygon& poly = scene.polygons[std::size_t(pi)];
        for (const auto& p : poly.outer) {
            if (poly.semantic == scene::SemanticClass::floor)
                floor_z = std::max(floor_z, p.z());
            else if (poly.semantic == scene::SemanticClass::ceiling)
                ceiling_z = std::min(ceiling_z, p.z());
        }
    }
    return {floor_z, ceiling_z};
}

/// Distance from p to the segment ab.
inline double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                               const Eigen::Vector2d& b) {
    const Eigen::Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    return (a + t * ab - p).norm();
}

/// The most lattice positions one grid may test (a 1.2 km square at the default 1.2 m step): a
/// floor plan kilometres wide would otherwise run for hours or exhaust memory.
inline constexpr double max_lattice_positions = 1e6;

/// Throws config_error when a lattice of steps `step_x_m` × `step_y_m` over `width_m` × `depth_m`
/// has more than max_lattice_positions positions, naming the sizes.
inline void check_lattice(double width_m, double depth_m, double step_x_m, double step_y_m) {
    const double n =
        std::ceil(std::max(width_m, 0.0) / step_x_m) * std::ceil(std::max(depth_m, 0.0) / step_y_m);
    if (!(n <= max_lattice_positions))
        throw config_error("grid: a " + std::to_string(std::min(step_x_m, step_y_m)) +
                           " m lattice over " + std::to_string(width_m) + " x " +
                           std::to_string(depth_m) + " m is " + std::to_string(n) +
                           " positions, more than the " +
                           std::to_string(long(max_lattice_positions)) +
                           " a grid may test (a larger --grid-step, or a smaller scene)");
}

/// Smallest distance from p to any edge of the loops.
inline double wall_distance(const std::vector<std::vector<Eigen::Vector2d>>& loops,
                            const Eigen::Vector2d& p) {
    double d = std::numeric_limits<double>::infinity();
    for (const auto& loop : loops)
        for (std::size_t i = 0, n = loop.size(); i < n; ++i)
            d = std::min(d, segment_distance(p, loop[i], loop[(i + 1) % n]));
    return d;
}

} // namespace detail

/// Whether any room of the scene has a floor polygon.
[[nodiscard]] inline bool has_floors(const scene::Scene& scene) {
    for (int r = 0; r < int(scene.rooms.size()); ++r)
        if (!detail::floor_loops(scene, r).empty())
            return true;
    return false;
}

/// The reference's global grid: x = min_x + 0.6 m, + step, … while x < max_x + 0.6 m (same for
/// y), over the xy bounds of every room polygon's vertices; a point is kept when it lies on a
/// room floor and gets the highest such room index (scene::room_at). z = height.
[[nodiscard]] inline std::vector<GridPoint> global_grid(const scene::Scene& scene,
                                                        const GridSpec& spec) {
    double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
    double max_x = -min_x, max_y = -min_x;
    for (const auto& room : scene.rooms)
        for (int pi : room.polygon_indices)
            for (const auto& p : scene.polygons[std::size_t(pi)].outer) {
                min_x = std::min(min_x, p.x());
                max_x = std::max(max_x, p.x());
                min_y = std::min(min_y, p.y());
                max_y = std::max(max_y, p.y());
            }
    std::vector<GridPoint> out;
    if (!(min_x <= max_x))
        return out;
    // In millimetres, as the reference's np.arange over integer mm.
    const double x0 = std::round(min_x * 1e3) + 600.0, x1 = std::round(max_x * 1e3) + 600.0;
    const double y0 = std::round(min_y * 1e3) + 600.0, y1 = std::round(max_y * 1e3) + 600.0;
    detail::check_lattice((x1 - x0) * 1e-3, (y1 - y0) * 1e-3, spec.step_mm * 1e-3,
                          spec.step_mm * 1e-3);
    for (double x = x0; x < x1; x += spec.step_mm)
        for (double y = y0; y < y1; y += spec.step_mm) {
            const int room = scene::room_at(scene, x * 1e-3, y * 1e-3);
            if (room >= 0)
                out.push_back({{x * 1e-3, y * 1e-3, spec.height_mm * 1e-3}, room});
        }
    return out;
}

/// Reference positions of one room for the per-room grid: the floor shrunk inward by
/// min(inset, half the smaller extent − 1 mm); a lattice of step min(extent/2, step) per axis
/// from the shrunk bounding box's minimum; points inside the floor and at least the inset away
/// from every floor edge. When none survive, the interior point farthest from the walls
/// (searched on a 2 cm lattice). Empty only for a room without floor.
[[nodiscard]] inline std::vector<GridPoint> room_grid_points(const scene::Scene& scene, int room,
                                                             const GridSpec& spec) {
    const auto loops = detail::floor_loops(scene, room);
    std::vector<GridPoint> out;
    if (loops.empty())
        return out;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector2d hi = -lo;
    for (const auto& loop : loops)
        for (const auto& p : loop) {
            lo = lo.cwiseMin(p);
            hi = hi.cwiseMax(p);
        }
    const Eigen::Vector2d extent = hi - lo;
    const double inset =
        std::max(0.0, std::min(spec.inset_mm * 1e-3, 0.5 * extent.minCoeff() - 1e-3));
    const Eigen::Vector2d slo = lo.array() + inset, shi = hi.array() - inset;
    const Eigen::Vector2d sext = (shi - slo).cwiseMax(0.0);
    const double z = spec.height_mm * 1e-3;
    const auto usable = [&](const Eigen::Vector2d& p) {
        return scene::room_contains(scene, room, p.x(), p.y()) &&
               detail::wall_distance(loops, p) >= inset - 1e-9;
    };
    if (sext.x() > 0.0 && sext.y() > 0.0) {
        const double sx = std::min(0.5 * sext.x(), spec.step_mm * 1e-3);
        const double sy = std::min(0.5 * sext.y(), spec.step_mm * 1e-3);
        detail::check_lattice(sext.x(), sext.y(), sx, sy);
        for (int i = 0; slo.x() + i * sx < shi.x() - 1e-9; ++i)
            for (int j = 0; slo.y() + j * sy < shi.y() - 1e-9; ++j) {
                const Eigen::Vector2d p(slo.x() + i * sx, slo.y() + j * sy);
                if (usable(p))
                    out.push_back({{p.x(), p.y(), z}, room});
            }
    }
    if (!out.empty())
        return out;
    double best = -1.0;
    Eigen::Vector2d best_p = 0.5 * (lo + hi);
    // A 2 cm search, coarser for floors too large for max_lattice_positions of them.
    const double fine_m =
        std::max(0.02, std::sqrt(extent.x() * extent.y() / detail::max_lattice_positions));
    for (double x = lo.x() + 0.5 * fine_m; x < hi.x(); x += fine_m)
        for (double y = lo.y() + 0.5 * fine_m; y < hi.y(); y += fine_m) {
            const Eigen::Vector2d p(x, y);
            if (!scene::room_contains(scene, room, x, y))
                continue;
            const double d = detail::wall_distance(loops, p);
            if (d > best) {
                best = d;
                best_p = p;
            }
        }
    if (best < 0.0)
        return out; // floor too small for the 2 cm search: no interior point found
    out.push_back({{best_p.x(), best_p.y(), z}, room});
    return out;
}

/// The per-room grid of every room, rooms in scene order.
[[nodiscard]] inline std::vector<GridPoint> per_room_grid(const scene::Scene& scene,
                                                          const GridSpec& spec) {
    std::vector<GridPoint> out;
    for (int r = 0; r < int(scene.rooms.size()); ++r) {
        const auto pts = room_grid_points(scene, r, spec);
        out.insert(out.end(), pts.begin(), pts.end());
    }
    return out;
}

/// Reference positions of `spec`: the lattice points whose height lies strictly between their
/// room's floor and ceiling. Throws config_error when the scene has no room with a floor or the
/// grid keeps no point (a step larger than the whole scene, or a height below every floor or
/// above every ceiling, for instance).
[[nodiscard]] inline std::vector<GridPoint> make_grid(const scene::Scene& scene,
                                                      const GridSpec& spec) {
    if (spec.scheme == GridScheme::listed)
        throw config_error("a listed grid has no lattice: its positions are the caller's "
                           "(ListedGrid)");
    if (spec.step_mm <= 0)
        throw config_error("grid step " + std::to_string(spec.step_mm) + " mm must be positive");
    if (!has_floors(scene))
        throw config_error("scene has no room with a floor polygon: no reference grid possible");
    auto pts =
        spec.scheme == GridScheme::global ? global_grid(scene, spec) : per_room_grid(scene, spec);
    const double z = spec.height_mm * 1e-3;
    std::vector<bool> room_holds_z(scene.rooms.size());
    for (std::size_t r = 0; r < room_holds_z.size(); ++r) {
        const auto [floor_z, ceiling_z] = detail::floor_to_ceiling(scene, int(r));
        room_holds_z[r] = z > floor_z && z < ceiling_z;
    }
    std::vector<GridPoint> inside;
    for (const GridPoint& p : pts)
        if (room_holds_z[std::size_t(p.room)])
            inside.push_back(p);
    if (!pts.empty() && inside.empty())
        throw config_error("grid height " + std::to_string(z) +
                           " m lies outside every room: below its floor or above its ceiling "
                           "(the height is absolute z, like the scene's coordinates)");
    pts = std::move(inside);
    if (pts.empty())
        throw config_error(
            "the " + std::string(grid_scheme_name(spec.scheme)) + " grid with step " +
            std::to_string(spec.step_mm) +
            " mm keeps no point on a room floor; use a smaller step or --grid rooms");
    return pts;
}

inline std::vector<GridPoint> GridSpec::points(const scene::Scene& scene) const {
    return make_grid(scene, *this);
}

/// Throws config_error naming `what` unless `p` lies on the floor of its room of `scene`,
/// strictly between that floor and its ceiling: a reference anywhere else would be rendered
/// from inside a wall or another room.
inline void check_grid_point(const scene::Scene& scene, const GridPoint& p,
                             const std::string& what) {
    const Eigen::Vector3d& x = p.position_m;
    const auto at = [&] {
        return what + " at (" + std::to_string(x.x()) + ", " + std::to_string(x.y()) + ", " +
               std::to_string(x.z()) + ") m";
    };
    if (!x.allFinite() || p.room < 0)
        throw config_error(at() + " is not on the floor of any room of the scene");
    if (p.room >= int(scene.rooms.size()) || !scene::room_contains(scene, p.room, x.x(), x.y()))
        throw config_error(at() + " is not on the floor of its room " + std::to_string(p.room) +
                           " of the scene");
    const auto [floor_z, ceiling_z] = detail::floor_to_ceiling(scene, p.room);
    if (!(x.z() > floor_z && x.z() < ceiling_z))
        throw config_error(at() + " is not between the floor (" + std::to_string(floor_z) +
                           " m) and the ceiling (" + std::to_string(ceiling_z) +
                           " m) of its room " + std::to_string(p.room));
}

/// A user-supplied grid: the positions the caller lists (surveyed spots, the places a robot can
/// reach), each with its room (or -1: the room whose floor contains it), checked against the
/// scene (check_grid_point). Recorded as the scheme "listed".
struct ListedGrid {
    std::vector<GridPoint> positions;

    [[nodiscard]] std::vector<GridPoint> points(const scene::Scene& scene) const {
        if (positions.empty())
            throw config_error("listed grid: no position given");
        std::vector<GridPoint> points = positions;
        for (std::size_t i = 0; i < points.size(); ++i) {
            GridPoint& p = points[i];
            if (p.room < 0 && p.position_m.allFinite())
                p.room = scene::room_at(scene, p.position_m.x(), p.position_m.y());
            check_grid_point(scene, p, "listed grid: position " + std::to_string(i));
        }
        return points;
    }
    [[nodiscard]] static constexpr GridSpec spec() noexcept {
        return {GridScheme::listed, 0, 0, 0};
    }
};

static_assert(ReferenceGrid<GridSpec> && ReferenceGrid<ListedGrid>);

} // namespace spvloc::localize
