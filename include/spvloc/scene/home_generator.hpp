// SPDX-License-Identifier: Apache-2.0
/// @file Procedural homes: orthogonal floor plans with corridors, doors, open passages,
/// windows, furniture boxes, panorama positions and an appearance, deterministic per seed.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/core/assert.hpp>
#include <spvloc/core/rng.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/scene/builder.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::scene {

/// Options of the home generator.
struct SynthOptions {
    bool furnished = false; ///< place furniture boxes (bbox_3d.json)
    int min_rooms = 1;
    int max_rooms = 10;
};

namespace detail {

struct Rect {
    double x0, y0, x1, y1;
    [[nodiscard]] double w() const { return x1 - x0; }
    [[nodiscard]] double h() const { return y1 - y0; }
    [[nodiscard]] double area() const { return w() * h(); }
};

inline constexpr double min_room_side_m = 1.9;

/// Guillotine subdivision of `rect` into `count` leaves (largest first, along the long side).
inline void subdivide(Rng& rng, const Rect& rect, int count, std::vector<Rect>& out) {
    std::vector<Rect> leaves{rect};
    while (int(leaves.size()) < count) {
        std::sort(leaves.begin(), leaves.end(),
                  [](const Rect& a, const Rect& b) { return a.area() > b.area(); });
        bool split = false;
        for (std::size_t k = 0; k < leaves.size() && !split; ++k) {
            const Rect r = leaves[k];
            const bool along_x = r.w() >= r.h();
            for (int attempt = 0; attempt < 2 && !split; ++attempt) {
                const bool vertical = attempt == 0 ? along_x : !along_x;
                const double len = vertical ? r.w() : r.h();
                if (len < 2 * min_room_side_m)
                    continue;
                const double lo = std::max(0.3, min_room_side_m / len);
                const double t = rng.uniform(lo, 1.0 - lo);
                // Cut positions on a 5 cm raster keep walls of neighbouring rooms aligned.
                const double cut = std::round(((vertical ? r.x0 : r.y0) + t * len) * 20.0) / 20.0;
                Rect a = r, b = r;
                if (vertical)
                    a.x1 = b.x0 = cut;
                else
                    a.y1 = b.y0 = cut;
                leaves.erase(leaves.begin() + std::ptrdiff_t(k));
                leaves.push_back(a);
                leaves.push_back(b);
                split = true;
            }
        }
        if (!split)
            break;
    }
    out.insert(out.end(), leaves.begin(), leaves.end());
}

/// A unit edge of a room's boundary on the cell grid, room on its left.
struct GridEdge {
    int i0, j0, i1, j1;
    int neighbour; ///< room on the other side, -1 outside
};

/// The cell grid of a plan: owner room per cell, -1 outside.
struct Grid {
    std::vector<double> xs, ys;
    std::vector<int> owner; ///< (nx-1) x (ny-1), row-major in j
    [[nodiscard]] int nx() const { return int(xs.size()) - 1; }
    [[nodiscard]] int ny() const { return int(ys.size()) - 1; }
    [[nodiscard]] int at(int i, int j) const {
        if (i < 0 || j < 0 || i >= nx() || j >= ny())
            return -1;
        return owner[std::size_t(j * nx() + i)];
    }
};

/// A straight wall of a room (home frame), with maximal runs of constant neighbour.
struct Run {
    double s0, s1; ///< along the wall from its start, metres
    int neighbour;
};
struct WallPlan {
    Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();
    std::vector<Run> runs;
    std::vector<std::pair<double, double>> used; ///< cut intervals along the wall
    std::vector<WallHole> holes;
    [[nodiscard]] double length() const { return (b - a).norm(); }
    [[nodiscard]] double param(const Eigen::Vector2d& p) const {
        return (p - a).dot((b - a).normalized());
    }
};

/// Traces the boundary of room r; returns false when it is not one simple loop.
inline bool trace_room(const Grid& g, int r, std::vector<WallPlan>& walls) {
    std::vector<GridEdge> edges;
    for (int j = 0; j < g.ny(); ++j)
        for (int i = 0; i < g.nx(); ++i) {
            if (g.at(i, j) != r)
                continue;
            if (g.at(i, j - 1) != r)
                edges.push_back({i, j, i + 1, j, g.at(i, j - 1)});
            if (g.at(i + 1, j) != r)
                edges.push_back({i + 1, j, i + 1, j + 1, g.at(i + 1, j)});
            if (g.at(i, j + 1) != r)
                edges.push_back({i + 1, j + 1, i, j + 1, g.at(i, j + 1)});
            if (g.at(i - 1, j) != r)
                edges.push_back({i, j + 1, i, j, g.at(i - 1, j)});
        }
    if (edges.empty())
        return false;
    std::map<std::pair<int, int>, std::size_t> from;
    for (std::size_t k = 0; k < edges.size(); ++k)
        if (!from.emplace(std::make_pair(edges[k].i0, edges[k].j0), k).second)
            return false; // pinch vertex
    std::vector<std::size_t> chain;
    std::size_t k = 0;
    do {
        chain.push_back(k);
        auto it = from.find({edges[k].i1, edges[k].j1});
        if (it == from.end())
            return false;
        k = it->second;
    } while (k != 0 && chain.size() <= edges.size());
    if (chain.size() != edges.size())
        return false; // several loops (a room around another)
    // Start at a corner so that walls are maximal.
    auto dir = [&](std::size_t e) {
        return std::make_pair(edges[e].i1 - edges[e].i0, edges[e].j1 - edges[e].j0);
    };
    std::size_t start = 0;
    for (std::size_t c = 0; c < chain.size(); ++c)
        if (dir(chain[c]) != dir(chain[(c + chain.size() - 1) % chain.size()])) {
            start = c;
            break;
        }
    std::rotate(chain.begin(), chain.begin() + std::ptrdiff_t(start), chain.end());
    auto point = [&](int i, int j) {
        return Eigen::Vector2d(g.xs[std::size_t(i)], g.ys[std::size_t(j)]);
    };
    walls.clear();
    for (std::size_t c = 0; c < chain.size(); ++c) {
        const GridEdge& e = edges[chain[c]];
        if (c == 0 || dir(chain[c]) != dir(chain[c - 1])) {
            WallPlan w;
            w.a = point(e.i0, e.j0);
            walls.push_back(w);
        }
        WallPlan& w = walls.back();
        w.b = point(e.i1, e.j1);
        const double s0 = w.param(point(e.i0, e.j0)), s1 = w.param(point(e.i1, e.j1));
        if (!w.runs.empty() && w.runs.back().neighbour == e.neighbour)
            w.runs.back().s1 = s1;
        else
            w.runs.push_back({s0, s1, e.neighbour});
    }
    return true;
}

/// Whether [s0, s1] on the wall is free of other cuts (with a gap) and inside the wall.
inline bool interval_free(const WallPlan& w, double s0, double s1, double gap) {
    if (s0 < 0.08 || s1 > w.length() - 0.08)
        return false;
    return std::none_of(w.used.begin(), w.used.end(),
                        [&](const auto& u) { return s0 < u.second + gap && s1 > u.first - gap; });
}

struct Palette {
    std::vector<Eigen::Vector3f> paints{
        {0.93f, 0.92f, 0.88f}, {0.90f, 0.86f, 0.78f}, {0.80f, 0.82f, 0.80f}, {0.72f, 0.78f, 0.70f},
        {0.72f, 0.80f, 0.88f}, {0.86f, 0.72f, 0.62f}, {0.95f, 0.90f, 0.70f}, {0.70f, 0.70f, 0.72f},
        {0.85f, 0.78f, 0.84f}, {0.60f, 0.66f, 0.72f}, {0.98f, 0.98f, 0.97f}, {0.78f, 0.62f, 0.50f}};
    std::vector<Eigen::Vector3f> woods{{0.62f, 0.45f, 0.30f},
                                       {0.50f, 0.34f, 0.22f},
                                       {0.75f, 0.60f, 0.42f},
                                       {0.38f, 0.26f, 0.18f},
                                       {0.82f, 0.70f, 0.52f}};
    std::vector<Eigen::Vector3f> tiles{{0.85f, 0.85f, 0.83f},
                                       {0.55f, 0.56f, 0.58f},
                                       {0.72f, 0.48f, 0.36f},
                                       {0.30f, 0.32f, 0.34f},
                                       {0.90f, 0.88f, 0.80f}};
    std::vector<Eigen::Vector3f> carpets{
        {0.55f, 0.55f, 0.58f}, {0.45f, 0.50f, 0.62f}, {0.70f, 0.64f, 0.55f}, {0.50f, 0.40f, 0.38f}};
};

inline Eigen::Vector3f jitter(Rng& rng, const Eigen::Vector3f& c, float amount) {
    Eigen::Vector3f out;
    for (int k = 0; k < 3; ++k)
        out[k] = std::clamp(c[k] + float(rng.uniform(-amount, amount)), 0.0f, 1.0f);
    return out;
}

inline Material wall_material(Rng& rng, const Palette& pal) {
    Material m;
    m.albedo = jitter(rng, rng.pick(pal.paints), 0.03f);
    if (rng.chance(0.25)) {
        m.kind = "wallpaper";
        m.albedo_secondary = jitter(rng, rng.pick(pal.paints), 0.05f);
        m.pattern_scale_m = float(rng.uniform(0.04, 0.3));
        m.roughness = 0.85f;
    } else {
        m.kind = "paint";
        m.albedo_secondary = m.albedo;
        m.pattern_scale_m = 1.0f;
        m.roughness = float(rng.uniform(0.6, 0.95));
    }
    return m;
}

inline Material floor_material(Rng& rng, const Palette& pal, const std::string& type) {
    Material m;
    const bool wet = type == "bathroom" || type == "kitchen";
    const double u = rng.unit();
    if (wet || u < 0.25) {
        m.kind = "tile";
        m.albedo = jitter(rng, rng.pick(pal.tiles), 0.03f);
        m.albedo_secondary = jitter(rng, m.albedo * 0.85f, 0.02f);
        m.pattern_scale_m = float(rng.uniform(0.2, 0.6));
        m.roughness = float(rng.uniform(0.2, 0.5));
    } else if (type == "bedroom" && u < 0.6) {
        m.kind = "carpet";
        m.albedo = jitter(rng, rng.pick(pal.carpets), 0.04f);
        m.albedo_secondary = jitter(rng, m.albedo * 0.92f, 0.02f);
        m.pattern_scale_m = 0.02f;
        m.roughness = 1.0f;
    } else {
        m.kind = "wood";
        m.albedo = jitter(rng, rng.pick(pal.woods), 0.04f);
        m.albedo_secondary = jitter(rng, m.albedo * 0.85f, 0.03f);
        m.pattern_scale_m = float(rng.uniform(0.1, 0.25));
        m.roughness = float(rng.uniform(0.4, 0.7));
    }
    return m;
}

/// A furniture kind: S3D category, along-wall length, depth and height ranges (metres),
/// and whether it stands against a wall.
struct FurnitureKind {
    const char* category;
    double len_lo, len_hi, depth_lo, depth_hi, h_lo, h_hi;
    bool against_wall;
};

inline std::vector<FurnitureKind> furniture_for(const std::string& type) {
    const FurnitureKind bed{"bed", 0.9, 1.8, 1.9, 2.1, 0.45, 0.65, true};
    const FurnitureKind sofa{"sofa", 1.5, 2.4, 0.8, 1.0, 0.75, 0.95, true};
    const FurnitureKind table{"table", 0.8, 1.6, 0.7, 1.0, 0.72, 0.78, false};
    const FurnitureKind desk{"desk", 1.0, 1.6, 0.6, 0.8, 0.72, 0.78, true};
    const FurnitureKind shelf{"shelves", 0.6, 1.2, 0.3, 0.45, 1.2, 2.0, true};
    const FurnitureKind cabinet{"cabinet", 0.5, 1.2, 0.4, 0.6, 0.8, 2.0, true};
    const FurnitureKind counter{"cabinet", 1.2, 2.4, 0.6, 0.65, 0.88, 0.92, true};
    const FurnitureKind chair{"chair", 0.45, 0.55, 0.45, 0.55, 0.8, 1.0, false};
    if (type == "bedroom")
        return {bed, cabinet, cabinet, shelf};
    if (type == "living room")
        return {sofa, table, shelf, cabinet, chair};
    if (type == "kitchen")
        return {counter, counter, table, chair};
    if (type == "dining room")
        return {table, chair, chair, cabinet};
    if (type == "study")
        return {desk, shelf, chair, cabinet};
    if (type == "bathroom")
        return {cabinet};
    return {cabinet};
}

} // namespace detail

/// Generates a plausible home for `seed`: 1-10 rooms of orthogonal (rectangular, L-shaped and
/// other) outlines from a guillotine plan with merged and removed cells, an optional corridor,
/// one ceiling height in [2.3, 3.2] m, doors and open passages (holes in both walls, open ones
/// unfilled) forming a connected home, windows and French windows on exterior walls, an
/// entrance door, panorama positions at 1.2-1.8 m inside rooms, furniture boxes
/// (`furnished`), per-room materials and lights; some homes are rotated about z.
/// Deterministic: the same seed gives the same Scene on every platform.
[[nodiscard]] inline Scene generate_home(std::uint64_t seed, const SynthOptions& options = {}) {
    using namespace detail;
    Rng rng(seed * 0x9E3779B97F4A7C15ull + 0x5EED);
    const int lo = std::max(1, options.min_rooms), hi = std::max(lo, options.max_rooms);
    const int target = (rng.integer(lo, hi) + rng.integer(lo, hi) + 1) / 2;

    // --- Floor plan: leaves of a guillotine split, optional corridor strip.
    const bool corridor = target >= 4 && rng.chance(0.6);
    const bool cut_corner = target >= 2 && rng.chance(0.5);
    const int merges = target >= 2 ? rng.integer(0, std::max(1, std::min(3, target / 3))) : 0;
    const int leaves_needed = target - (corridor ? 1 : 0) + merges + (cut_corner ? 1 : 0);
    const double area = std::max(1, leaves_needed) * rng.uniform(9.0, 17.0);
    const double aspect = rng.uniform(1.0, 1.8);
    double width = std::sqrt(area * aspect), depth = area / width;
    std::vector<Rect> leaves;
    Rect corridor_rect{0, 0, 0, 0};
    if (corridor) {
        const double cw = std::round(rng.uniform(1.1, 1.5) * 20.0) / 20.0;
        depth = std::max(depth, cw + 2 * min_room_side_m + 0.2);
        const double yc = std::round(rng.uniform(0.35, 0.6) * (depth - cw) * 20.0) / 20.0;
        const double y_c = std::clamp(yc, min_room_side_m, depth - cw - min_room_side_m);
        corridor_rect = {0, y_c, width, y_c + cw};
        const Rect a{0, 0, width, y_c}, b{0, y_c + cw, width, depth};
        const int na =
            std::max(1, int(std::lround(leaves_needed * a.area() / (a.area() + b.area()))));
        subdivide(rng, a, std::min(na, leaves_needed - 1), leaves);
        subdivide(rng, b, std::max(1, leaves_needed - na), leaves);
        leaves.push_back(corridor_rect);
    } else {
        subdivide(rng, {0, 0, width, depth}, std::max(1, leaves_needed), leaves);
    }
    const int corridor_leaf = corridor ? int(leaves.size()) - 1 : -1;

    Grid grid;
    for (const auto& r : leaves) {
        grid.xs.insert(grid.xs.end(), {r.x0, r.x1});
        grid.ys.insert(grid.ys.end(), {r.y0, r.y1});
    }
    for (auto* v : {&grid.xs, &grid.ys}) {
        std::sort(v->begin(), v->end());
        v->erase(std::unique(v->begin(), v->end()), v->end());
    }
    grid.owner.assign(std::size_t(grid.nx() * grid.ny()), -1);
    for (int j = 0; j < grid.ny(); ++j)
        for (int i = 0; i < grid.nx(); ++i) {
            const double cx = 0.5 * (grid.xs[std::size_t(i)] + grid.xs[std::size_t(i + 1)]);
            const double cy = 0.5 * (grid.ys[std::size_t(j)] + grid.ys[std::size_t(j + 1)]);
            for (std::size_t l = 0; l < leaves.size(); ++l)
                if (cx > leaves[l].x0 && cx < leaves[l].x1 && cy > leaves[l].y0 &&
                    cy < leaves[l].y1)
                    grid.owner[std::size_t(j * grid.nx() + i)] = int(l);
        }
    const int leaf_count = int(leaves.size());
    // Connectivity of owners through shared cell edges.
    auto connected = [&](const Grid& g) {
        std::vector<int> seen(std::size_t(leaf_count), 0), stack;
        int first = -1, present = 0;
        for (int o : g.owner)
            if (o >= 0 && !seen[std::size_t(o)]) {
                seen[std::size_t(o)] = 1;
                ++present;
                first = o;
            }
        if (first < 0)
            return false;
        std::fill(seen.begin(), seen.end(), 0);
        stack.push_back(first);
        seen[std::size_t(first)] = 1;
        int reached = 1;
        while (!stack.empty()) {
            const int o = stack.back();
            stack.pop_back();
            for (int j = 0; j < g.ny(); ++j)
                for (int i = 0; i < g.nx(); ++i) {
                    if (g.at(i, j) != o)
                        continue;
                    for (const auto& [di, dj] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
                        const int n = g.at(i + di, j + dj);
                        if (n >= 0 && !seen[std::size_t(n)]) {
                            seen[std::size_t(n)] = 1;
                            ++reached;
                            stack.push_back(n);
                        }
                    }
                }
        }
        return reached == present;
    };
    // Remove one corner leaf: L-, U- or T-shaped footprints.
    if (cut_corner && leaf_count > 1) {
        std::vector<int> corners;
        for (const auto& [i, j] : {std::pair{0, 0},
                                   {grid.nx() - 1, 0},
                                   {0, grid.ny() - 1},
                                   {grid.nx() - 1, grid.ny() - 1}}) {
            const int o = grid.at(i, j);
            if (o >= 0 && o != corridor_leaf &&
                std::find(corners.begin(), corners.end(), o) == corners.end())
                corners.push_back(o);
        }
        rng.shuffle(corners);
        for (int o : corners) {
            Grid trial = grid;
            for (auto& v : trial.owner)
                if (v == o)
                    v = -1;
            if (connected(trial)) {
                grid = trial;
                break;
            }
        }
    }
    // Merge adjacent leaves into one room (L-shaped and other orthogonal outlines).
    std::vector<WallPlan> scratch;
    auto present = [&] {
        std::vector<int> owners(grid.owner);
        std::sort(owners.begin(), owners.end());
        owners.erase(std::unique(owners.begin(), owners.end()), owners.end());
        return int(owners.size()) - (owners.front() < 0 ? 1 : 0);
    };
    for (int m = 0; m < merges || present() > target; ++m) {
        std::vector<std::pair<int, int>> pairs;
        for (int j = 0; j < grid.ny(); ++j)
            for (int i = 0; i < grid.nx(); ++i) {
                const int a = grid.at(i, j);
                for (const int b : {grid.at(i + 1, j), grid.at(i, j + 1)})
                    if (a >= 0 && b >= 0 && a != b && a != corridor_leaf && b != corridor_leaf)
                        pairs.emplace_back(std::min(a, b), std::max(a, b));
            }
        std::sort(pairs.begin(), pairs.end());
        pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
        rng.shuffle(pairs);
        // Prefer merges that give a non-rectangular outline (L, T, U, steps); any valid merge
        // otherwise, so that the room count stays on target.
        bool merged = false;
        for (int pass = 0; pass < 2 && !merged; ++pass)
            for (const auto& [a, b] : pairs) {
                Grid trial = grid;
                for (auto& v : trial.owner)
                    if (v == b)
                        v = a;
                if (trace_room(trial, a, scratch) && (pass == 1 || scratch.size() > 4)) {
                    grid = trial;
                    merged = true;
                    break;
                }
            }
        if (!merged)
            break;
    }
    // Compact room indices.
    std::vector<int> leaf_room(std::size_t(leaf_count), -1);
    int room_count = 0;
    for (int l = 0; l < leaf_count; ++l)
        if (std::find(grid.owner.begin(), grid.owner.end(), l) != grid.owner.end())
            leaf_room[std::size_t(l)] = room_count++;
    for (auto& v : grid.owner)
        if (v >= 0)
            v = leaf_room[std::size_t(v)];
    const int corridor_room = corridor_leaf >= 0 ? leaf_room[std::size_t(corridor_leaf)] : -1;

    std::vector<std::vector<WallPlan>> walls(static_cast<std::size_t>(room_count));
    std::vector<double> room_area(std::size_t(room_count), 0.0);
    for (int r = 0; r < room_count; ++r) {
        const bool ok = trace_room(grid, r, walls[std::size_t(r)]);
        SPVLOC_ASSERT(ok);
        (void)ok;
    }
    for (int j = 0; j < grid.ny(); ++j)
        for (int i = 0; i < grid.nx(); ++i)
            if (const int o = grid.at(i, j); o >= 0)
                room_area[std::size_t(o)] +=
                    (grid.xs[std::size_t(i + 1)] - grid.xs[std::size_t(i)]) *
                    (grid.ys[std::size_t(j + 1)] - grid.ys[std::size_t(j)]);

    // --- Room types: the largest is the living room, small ones bathrooms.
    std::vector<std::string> types(static_cast<std::size_t>(room_count));
    {
        std::vector<int> order(static_cast<std::size_t>(room_count));
        std::iota(order.begin(), order.end(), 0);
        std::sort(order.begin(), order.end(), [&](int a, int b) {
            return room_area[std::size_t(a)] > room_area[std::size_t(b)];
        });
        std::vector<std::string> pool{"kitchen", "bedroom", "bedroom", "study",   "dining room",
                                      "bedroom", "office",  "bedroom", "storage", "bedroom"};
        std::size_t next = 0;
        bool living = false, bathroom = false;
        for (int r : order) {
            std::string& t = types[std::size_t(r)];
            if (r == corridor_room)
                t = "corridor";
            else if (!living) {
                t = "living room";
                living = true;
            } else if (!bathroom && room_area[std::size_t(r)] < 9.0 && room_count > 2) {
                t = "bathroom";
                bathroom = true;
            } else
                t = pool[next++ % pool.size()];
        }
    }

    // --- Placement frame: optional rotation about z and a translation.
    const double angle =
        rng.chance(0.35) ? deg_to_rad(rng.uniform(5.0, 60.0)) * (rng.chance(0.5) ? 1 : -1) : 0.0;
    const Eigen::Rotation2Dd rot(angle);
    const Eigen::Vector2d shift(std::round(rng.uniform(-4, 4) * 100) / 100,
                                std::round(rng.uniform(-4, 4) * 100) / 100);
    auto world = [&](const Eigen::Vector2d& p) -> Eigen::Vector2d {
        return angle == 0.0 ? Eigen::Vector2d(p + shift) : Eigen::Vector2d(rot * p + shift);
    };
    const double height = std::round(rng.uniform(2.3, 3.2) * 100) / 100;

    SceneBuilder builder;
    struct Cut {
        int room;
        std::size_t wall;
        double s0, s1;
        int kind; ///< 0 door, 1 open passage, 2 window
    };
    std::vector<Cut> cuts;
    // A hole through wall w of room r over [s0, s1] x [z0, z1]; returns the world loop.
    auto make_hole = [&](int r, std::size_t w, double s0, double s1, double z0, double z1) {
        const WallPlan& wp = walls[std::size_t(r)][w];
        const Eigen::Vector2d d = (wp.b - wp.a).normalized();
        return vertical_rectangle(world(wp.a + d * s0), world(wp.a + d * s1), z0, z1);
    };
    auto find_partner = [&](int r, std::size_t w, const Run& run) -> std::pair<std::size_t, Run> {
        const WallPlan& wp = walls[std::size_t(r)][w];
        const Eigen::Vector2d d = (wp.b - wp.a).normalized();
        const Eigen::Vector2d mid = wp.a + d * (0.5 * (run.s0 + run.s1));
        auto& other = walls[std::size_t(run.neighbour)];
        for (std::size_t k = 0; k < other.size(); ++k) {
            const WallPlan& o = other[k];
            const Eigen::Vector2d od = (o.b - o.a).normalized();
            const Eigen::Vector2d rel = mid - o.a;
            if (std::abs(od.x() * rel.y() - od.y() * rel.x()) > 1e-6 || od.dot(d) > -0.5)
                continue;
            const double s = o.param(mid);
            for (const Run& orun : o.runs)
                if (orun.neighbour == r && s > orun.s0 && s < orun.s1)
                    return {k, orun};
        }
        return {std::size_t(-1), Run{0, 0, -1}};
    };

    // --- Connections: random spanning tree over shared runs, plus extra links.
    struct Link {
        int a, b;
        std::size_t wall;
        Run run;
    };
    std::vector<Link> links;
    for (int r = 0; r < room_count; ++r)
        for (std::size_t w = 0; w < walls[std::size_t(r)].size(); ++w)
            for (const Run& run : walls[std::size_t(r)][w].runs)
                if (run.neighbour > r && run.s1 - run.s0 >= 1.2)
                    links.push_back({r, run.neighbour, w, run});
    rng.shuffle(links);
    std::stable_sort(links.begin(), links.end(), [&](const Link& x, const Link& y) {
        // Prefer links to the corridor so that it serves as the hallway.
        return (x.a == corridor_room || x.b == corridor_room) >
               (y.a == corridor_room || y.b == corridor_room);
    });
    std::vector<int> parent(static_cast<std::size_t>(room_count));
    std::iota(parent.begin(), parent.end(), 0);
    auto find_root = [&](int v) {
        while (parent[std::size_t(v)] != v)
            v = parent[std::size_t(v)] = parent[std::size_t(parent[std::size_t(v)])];
        return v;
    };
    std::vector<std::pair<int, int>> linked;
    for (const Link& link : links) {
        const int ra = find_root(link.a), rb = find_root(link.b);
        const bool tree = ra != rb;
        const bool again =
            std::find(linked.begin(), linked.end(), std::pair{link.a, link.b}) != linked.end();
        if (!tree && (again || !rng.chance(0.15)))
            continue;
        const auto [pw, prun] = find_partner(link.a, link.wall, link.run);
        if (pw == std::size_t(-1))
            continue;
        const bool social = [&] {
            auto social_type = [](const std::string& t) {
                return t == "living room" || t == "kitchen" || t == "dining room" ||
                       t == "corridor";
            };
            return social_type(types[std::size_t(link.a)]) &&
                   social_type(types[std::size_t(link.b)]);
        }();
        const bool open = social && rng.chance(0.5);
        const double len = link.run.s1 - link.run.s0;
        const double w = open ? rng.uniform(0.9, std::min(2.4, len - 0.3))
                              : std::min(rng.uniform(0.75, 0.95), len - 0.3);
        const double z1 = open ? std::min(height - 0.1, rng.uniform(2.05, 2.4))
                               : std::min(height - 0.12, rng.uniform(2.0, 2.15));
        WallPlan& wa = walls[std::size_t(link.a)][link.wall];
        WallPlan& wb = walls[std::size_t(link.b)][pw];
        bool placed = false;
        for (int attempt = 0; attempt < 8 && !placed; ++attempt) {
            const double s0 = rng.uniform(link.run.s0 + 0.15, link.run.s1 - 0.15 - w);
            const double s1 = s0 + w;
            const Eigen::Vector2d d = (wa.b - wa.a).normalized();
            const double t0 = wb.param(wa.a + d * s1), t1 = wb.param(wa.a + d * s0);
            if (!interval_free(wa, s0, s1, 0.3) || !interval_free(wb, t0, t1, 0.3))
                continue;
            std::vector<Eigen::Vector3d> loop = make_hole(link.a, link.wall, s0, s1, 0.0, z1);
            const int fill = open ? -1
                                  : builder.add_opening(SemanticClass::door, loop,
                                                        left_normal(world(wa.a), world(wa.b)));
            wa.holes.push_back({loop, fill});
            wb.holes.push_back({loop, fill});
            wa.used.emplace_back(s0, s1);
            wb.used.emplace_back(t0, t1);
            cuts.push_back({link.a, link.wall, s0, s1, open ? 1 : 0});
            cuts.push_back({link.b, pw, t0, t1, open ? 1 : 0});
            placed = true;
        }
        if (placed) {
            parent[std::size_t(ra)] = rb;
            linked.emplace_back(link.a, link.b);
        }
    }

    // --- Entrance door and windows on exterior runs.
    std::vector<std::pair<int, std::size_t>> exterior;
    for (int r = 0; r < room_count; ++r)
        for (std::size_t w = 0; w < walls[std::size_t(r)].size(); ++w)
            for (const Run& run : walls[std::size_t(r)][w].runs)
                if (run.neighbour < 0)
                    exterior.emplace_back(r, w);
    bool entrance = false;
    for (int r : {corridor_room, 0}) {
        if (entrance || r < 0)
            continue;
        for (std::size_t w = 0; w < walls[std::size_t(r)].size() && !entrance; ++w) {
            WallPlan& wp = walls[std::size_t(r)][w];
            for (const Run& run : wp.runs) {
                const double dw = rng.uniform(0.85, 1.0);
                if (run.neighbour >= 0 || run.s1 - run.s0 < dw + 0.4)
                    continue;
                const double s0 = rng.uniform(run.s0 + 0.2, run.s1 - 0.2 - dw);
                if (!interval_free(wp, s0, s0 + dw, 0.3))
                    continue;
                auto loop = make_hole(r, w, s0, s0 + dw, 0.0, std::min(height - 0.12, 2.1));
                const int fill = builder.add_opening(SemanticClass::door, loop,
                                                     left_normal(world(wp.a), world(wp.b)));
                wp.holes.push_back({loop, fill});
                wp.used.emplace_back(s0, s0 + dw);
                cuts.push_back({r, w, s0, s0 + dw, 0});
                entrance = true;
                break;
            }
        }
    }
    for (int r = 0; r < room_count; ++r) {
        const std::string& type = types[std::size_t(r)];
        for (std::size_t w = 0; w < walls[std::size_t(r)].size(); ++w) {
            WallPlan& wp = walls[std::size_t(r)][w];
            for (const Run& run : wp.runs) {
                const double len = run.s1 - run.s0;
                if (run.neighbour >= 0 || len < 1.0)
                    continue;
                const int count = len > 3.5 && rng.chance(0.5) ? 2 : 1;
                for (int k = 0; k < count; ++k) {
                    if (!rng.chance(type == "corridor" ? 0.3 : 0.75))
                        continue;
                    const bool french = type != "bathroom" && type != "corridor" && rng.chance(0.2);
                    double ww = french ? rng.uniform(1.0, 2.4)
                                       : (type == "bathroom" ? rng.uniform(0.5, 0.8)
                                                             : rng.uniform(0.6, 2.0));
                    ww = std::min(ww, len / count - 0.4);
                    if (ww < 0.45)
                        continue;
                    const double z0 = french ? 0.0 : rng.uniform(0.5, 1.1);
                    const double z1 = french ? std::min(height - 0.15, rng.uniform(2.0, 2.4))
                                             : std::min(height - 0.15, z0 + rng.uniform(0.6, 1.6));
                    if (z1 - z0 < 0.3)
                        continue;
                    const double seg0 = run.s0 + (len / count) * k, seg1 = seg0 + len / count;
                    const double s0 = rng.uniform(seg0 + 0.2, seg1 - 0.2 - ww);
                    if (!interval_free(wp, s0, s0 + ww, 0.25))
                        continue;
                    auto loop = make_hole(r, w, s0, s0 + ww, z0, z1);
                    const int fill = builder.add_opening(SemanticClass::window, loop,
                                                         left_normal(world(wp.a), world(wp.b)));
                    wp.holes.push_back({loop, fill});
                    wp.used.emplace_back(s0, s0 + ww);
                    cuts.push_back({r, w, s0, s0 + ww, 2});
                }
            }
        }
    }

    // --- Polygons and rooms.
    for (int r = 0; r < room_count; ++r) {
        std::vector<Eigen::Vector2d> outline;
        for (const auto& wp : walls[std::size_t(r)])
            outline.push_back(world(wp.a));
        std::vector<int> polys;
        polys.push_back(builder.add_horizontal(SemanticClass::floor, outline, 0.0));
        polys.push_back(builder.add_horizontal(SemanticClass::ceiling, outline, height));
        for (const auto& wp : walls[std::size_t(r)])
            polys.push_back(builder.add_wall(world(wp.a), world(wp.b), height, wp.holes));
        builder.add_room(r, types[std::size_t(r)], std::move(polys));
    }
    Scene& scene = builder.scene();

    // --- Furniture, avoiding door/passage/window fronts, inside one cell of the room.
    struct Footprint {
        double x0, y0, x1, y1; ///< home frame
    };
    std::vector<std::vector<Footprint>> blocked(static_cast<std::size_t>(room_count));
    for (const Cut& c : cuts) {
        const WallPlan& wp = walls[std::size_t(c.room)][c.wall];
        const Eigen::Vector2d d = (wp.b - wp.a).normalized(), n(-d.y(), d.x());
        const double reach = c.kind == 2 ? 0.5 : 1.0;
        const Eigen::Vector2d p0 = wp.a + d * (c.s0 - 0.1), p1 = wp.a + d * (c.s1 + 0.1);
        const Eigen::Vector2d q0 = p0 + n * reach, q1 = p1 + n * reach;
        blocked[std::size_t(c.room)].push_back({std::min({p0.x(), p1.x(), q0.x(), q1.x()}),
                                                std::min({p0.y(), p1.y(), q0.y(), q1.y()}),
                                                std::max({p0.x(), p1.x(), q0.x(), q1.x()}),
                                                std::max({p0.y(), p1.y(), q0.y(), q1.y()})});
    }
    auto overlaps = [](const Footprint& a, const Footprint& b) {
        return a.x0 < b.x1 && a.x1 > b.x0 && a.y0 < b.y1 && a.y1 > b.y0;
    };
    std::vector<std::vector<std::pair<int, int>>> cells(static_cast<std::size_t>(room_count));
    for (int j = 0; j < grid.ny(); ++j)
        for (int i = 0; i < grid.nx(); ++i)
            if (const int o = grid.at(i, j); o >= 0)
                cells[std::size_t(o)].emplace_back(i, j);
    std::vector<std::vector<Footprint>> furniture(static_cast<std::size_t>(room_count));
    if (options.furnished) {
        int next_id = 0;
        for (int r = 0; r < room_count; ++r) {
            for (const FurnitureKind& kind : furniture_for(types[std::size_t(r)])) {
                for (int attempt = 0; attempt < 25; ++attempt) {
                    const auto [ci, cj] = rng.pick(cells[std::size_t(r)]);
                    const Footprint cell{grid.xs[std::size_t(ci)], grid.ys[std::size_t(cj)],
                                         grid.xs[std::size_t(ci + 1)],
                                         grid.ys[std::size_t(cj + 1)]};
                    const double len = rng.uniform(kind.len_lo, kind.len_hi);
                    const double dep = rng.uniform(kind.depth_lo, kind.depth_hi);
                    const double h = std::min(rng.uniform(kind.h_lo, kind.h_hi), height - 0.3);
                    // side: 0 bottom (y0), 1 right (x1), 2 top (y1), 3 left (x0)
                    const int side = rng.integer(0, 3);
                    const bool along_x = side % 2 == 0;
                    const double ex = along_x ? len : dep, ey = along_x ? dep : len;
                    if (ex > cell.x1 - cell.x0 - 0.1 || ey > cell.y1 - cell.y0 - 0.1)
                        continue;
                    double cx = 0, cy = 0;
                    if (kind.against_wall) {
                        const double gap = 0.03;
                        cx = side == 1 ? cell.x1 - gap - ex / 2
                             : side == 3
                                 ? cell.x0 + gap + ex / 2
                                 : rng.uniform(cell.x0 + 0.05 + ex / 2, cell.x1 - 0.05 - ex / 2);
                        cy = side == 0 ? cell.y0 + gap + ey / 2
                             : side == 2
                                 ? cell.y1 - gap - ey / 2
                                 : rng.uniform(cell.y0 + 0.05 + ey / 2, cell.y1 - 0.05 - ey / 2);
                    } else {
                        cx = rng.uniform(cell.x0 + 0.4 + ex / 2, cell.x1 - 0.4 - ex / 2);
                        cy = rng.uniform(cell.y0 + 0.4 + ey / 2, cell.y1 - 0.4 - ey / 2);
                        if (!(cell.x1 - cell.x0 > ex + 0.8 && cell.y1 - cell.y0 > ey + 0.8))
                            continue;
                    }
                    const Footprint fp{cx - ex / 2, cy - ey / 2, cx + ex / 2, cy + ey / 2};
                    auto hit = [&](const std::vector<Footprint>& list) {
                        return std::any_of(list.begin(), list.end(),
                                           [&](const Footprint& o) { return overlaps(fp, o); });
                    };
                    if (hit(blocked[std::size_t(r)]) || hit(furniture[std::size_t(r)]))
                        continue;
                    furniture[std::size_t(r)].push_back(
                        {fp.x0 - 0.05, fp.y0 - 0.05, fp.x1 + 0.05, fp.y1 + 0.05});
                    ObjectBox box;
                    box.id = next_id++;
                    box.category = kind.category;
                    const Eigen::Vector2d c = world({cx, cy});
                    box.centroid_m = {c.x(), c.y(), h / 2};
                    // Rows: along the wall, into the room, up.
                    const double facing = along_x ? 0.0 : pi / 2;
                    const Eigen::Rotation2Dd axes(angle + facing);
                    box.basis.row(0) = Eigen::Vector3d(axes.matrix()(0, 0), axes.matrix()(1, 0), 0);
                    box.basis.row(1) = Eigen::Vector3d(axes.matrix()(0, 1), axes.matrix()(1, 1), 0);
                    box.basis.row(2) = Eigen::Vector3d::UnitZ();
                    box.half_size_m = {len / 2, dep / 2, h / 2};
                    scene.objects.push_back(box);
                    break;
                }
            }
        }
    }

    // --- Panoramas: 1-3 per room at 1.2-1.8 m, away from walls and furniture.
    int pano_id = 0;
    for (int r = 0; r < room_count; ++r) {
        const int count = 1 + (room_area[std::size_t(r)] > 14 ? 1 : 0) + (rng.chance(0.3) ? 1 : 0);
        for (int k = 0; k < count; ++k) {
            for (int attempt = 0; attempt < 30; ++attempt) {
                const auto [ci, cj] = rng.pick(cells[std::size_t(r)]);
                const double x0 = grid.xs[std::size_t(ci)], x1 = grid.xs[std::size_t(ci + 1)];
                const double y0 = grid.ys[std::size_t(cj)], y1 = grid.ys[std::size_t(cj + 1)];
                const double mx = std::min(0.5, (x1 - x0) / 3), my = std::min(0.5, (y1 - y0) / 3);
                const double px = rng.uniform(x0 + mx, x1 - mx), py = rng.uniform(y0 + my, y1 - my);
                const Footprint probe{px - 0.25, py - 0.25, px + 0.25, py + 0.25};
                const auto& list = furniture[std::size_t(r)];
                if (attempt < 29 && std::any_of(list.begin(), list.end(), [&](const Footprint& o) {
                        return overlaps(probe, o);
                    }))
                    continue;
                const Eigen::Vector2d p = world({px, py});
                Panorama pano;
                pano.id = std::to_string(pano_id++);
                pano.position_m = {p.x(), p.y(), std::round(rng.uniform(1.2, 1.8) * 1000) / 1000};
                scene.panoramas.push_back(pano);
                break;
            }
        }
    }

    // --- Appearance: per-room materials and ceiling lights.
    const Palette pal;
    Appearance& look = scene.appearance;
    look.present = true;
    look.wall_default = wall_material(rng, pal);
    look.floor_default = floor_material(rng, pal, "living room");
    look.door.albedo = jitter(rng, rng.pick(pal.woods), 0.05f);
    for (int r = 0; r < room_count; ++r) {
        RoomAppearance ra;
        ra.room_id = r;
        ra.wall = rng.chance(0.5) ? look.wall_default : wall_material(rng, pal);
        ra.floor = floor_material(rng, pal, types[std::size_t(r)]);
        ra.ceiling = look.ceiling_default;
        ra.ceiling.albedo = jitter(rng, look.ceiling_default.albedo, 0.02f);
        look.rooms.push_back(ra);
        std::vector<std::pair<int, int>> by_size = cells[std::size_t(r)];
        std::sort(by_size.begin(), by_size.end(), [&](auto a, auto b) {
            auto area_of = [&](std::pair<int, int> c) {
                return (grid.xs[std::size_t(c.first + 1)] - grid.xs[std::size_t(c.first)]) *
                       (grid.ys[std::size_t(c.second + 1)] - grid.ys[std::size_t(c.second)]);
            };
            return area_of(a) > area_of(b);
        });
        const int lights = room_area[std::size_t(r)] > 20 && by_size.size() > 1 ? 2 : 1;
        for (int k = 0; k < lights; ++k) {
            const auto [ci, cj] = by_size[std::size_t(k)];
            const Eigen::Vector2d c =
                world({0.5 * (grid.xs[std::size_t(ci)] + grid.xs[std::size_t(ci + 1)]),
                       0.5 * (grid.ys[std::size_t(cj)] + grid.ys[std::size_t(cj + 1)])});
            Light light;
            light.position_m = {c.x(), c.y(), height - 0.05};
            light.color = {1.0f, float(rng.uniform(0.9, 0.97)), float(rng.uniform(0.78, 0.9))};
            light.intensity = float(rng.uniform(0.8, 1.5));
            light.room = r;
            look.lights.push_back(light);
        }
    }
    return builder.take();
}

/// Redraws a home's materials in the plain finish of most real apartments (and of
/// Structured3D's photoreal renders), which generate_home's palette rarely gives: white or
/// light-grey matte paint, white ceilings, painted doors (white, grey or the wall's colour),
/// light wood, pale tile or grey stone-like floors (tile in wet rooms). Lamps are kept.
/// Deterministic in `seed`; the layout, doors, windows and lights are untouched.
inline void apply_plain_finish(Scene& scene, std::uint64_t seed) {
    using detail::jitter;
    Rng rng(seed * 0xD1B54A32D192ED03ull + 0xF1A7);
    const std::vector<Eigen::Vector3f> whites{
        {0.95f, 0.95f, 0.94f}, {0.92f, 0.91f, 0.88f}, {0.86f, 0.87f, 0.88f}, {0.80f, 0.80f, 0.80f}};
    const std::vector<Eigen::Vector3f> light_woods{
        {0.78f, 0.64f, 0.48f}, {0.70f, 0.58f, 0.45f}, {0.84f, 0.76f, 0.62f}, {0.62f, 0.52f, 0.42f}};
    const std::vector<Eigen::Vector3f> pale_tiles{
        {0.86f, 0.86f, 0.85f}, {0.74f, 0.74f, 0.74f}, {0.82f, 0.79f, 0.72f}, {0.60f, 0.61f, 0.62f}};
    const auto paint = [&](const Eigen::Vector3f& colour) {
        Material m;
        m.kind = "paint";
        m.albedo = m.albedo_secondary = jitter(rng, colour, 0.02f);
        m.pattern_scale_m = 1.0f;
        m.roughness = float(rng.uniform(0.8, 1.0));
        return m;
    };
    const auto patterned = [&](const char* kind, const Eigen::Vector3f& colour, double lo,
                               double hi) {
        Material m;
        m.kind = kind;
        m.albedo = jitter(rng, colour, 0.03f);
        m.albedo_secondary = jitter(rng, m.albedo * 0.93f, 0.02f);
        m.pattern_scale_m = float(rng.uniform(lo, hi));
        m.roughness = float(rng.uniform(0.3, 0.7));
        return m;
    };
    Appearance& look = scene.appearance;
    look.present = true;
    look.wall_default = paint(rng.pick(whites));
    look.ceiling_default = paint({0.95f, 0.95f, 0.94f});
    look.ceiling_default.kind = "plaster";
    const double door = rng.unit();
    look.door = door < 0.6   ? paint({0.94f, 0.94f, 0.92f})
                : door < 0.8 ? paint(look.wall_default.albedo)
                             : paint({0.55f, 0.55f, 0.56f});
    const bool one_floor = rng.chance(0.5); // one floor through the dry rooms
    const Material home_floor = patterned("wood", rng.pick(light_woods), 0.12, 0.25);
    look.floor_default = home_floor;
    look.rooms.clear();
    for (int r = 0; r < int(scene.rooms.size()); ++r) {
        const std::string& type = scene.rooms[std::size_t(r)].type;
        RoomAppearance ra;
        ra.room_id = scene.rooms[std::size_t(r)].id;
        ra.wall = rng.chance(0.8) ? look.wall_default : paint(rng.pick(whites));
        ra.ceiling = look.ceiling_default;
        if (type == "bathroom" || type == "kitchen")
            ra.floor = patterned("tile", rng.pick(pale_tiles), 0.3, 0.8);
        else if (one_floor)
            ra.floor = home_floor;
        else
            ra.floor = rng.chance(0.7) ? patterned("wood", rng.pick(light_woods), 0.12, 0.25)
                                       : patterned("tile", rng.pick(pale_tiles), 0.4, 0.9);
        look.rooms.push_back(ra);
    }
}

} // namespace spvloc::scene
