// SPDX-License-Identifier: Apache-2.0
/// @file Bounding-volume hierarchy over triangles: binned-SAH build, closest-hit and any-hit
/// traversal for single rays, and a shared-origin ray-packet traversal for camera rays.
///
/// The BVH knows nothing about semantics: a hit is a triangle id (index into the input
/// triangle list), the distance along the ray and the barycentrics. Lengths are whatever the
/// positions are in (metres in spvloc).
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <spvloc/core/assert.hpp>
#include <spvloc/core/error.hpp>

namespace spvloc::render {

/// Id of "no triangle" in a Hit.
inline constexpr std::uint32_t no_triangle = std::numeric_limits<std::uint32_t>::max();

/// A ray o + t·d with t in (t_min, t_max). The direction need not be unit length; distances are
/// then in units of |d|.
struct Ray {
    Eigen::Vector3f origin = Eigen::Vector3f::Zero();
    Eigen::Vector3f direction = Eigen::Vector3f::UnitX();
    float t_min = 0.0f;
    float t_max = std::numeric_limits<float>::infinity();
};

/// Result of a closest-hit query. Barycentrics (u, v) weight vertices 1 and 2 of the triangle:
/// p = (1 − u − v)·p0 + u·p1 + v·p2.
struct Hit {
    std::uint32_t triangle = no_triangle;
    float distance = std::numeric_limits<float>::infinity();
    float u = 0.0f;
    float v = 0.0f;
    [[nodiscard]] bool valid() const noexcept { return triangle != no_triangle; }
};

/// Build parameters of the binned-SAH builder.
struct BvhBuildOptions {
    int bins = 16;               ///< SAH bins per axis
    int max_leaf_triangles = 4;  ///< a node with at most this many triangles may become a leaf
    float traversal_cost = 1.0f; ///< SAH cost of a node visit relative to a triangle test
};

/// Per-triangle data in traversal order, precomputed for the intersection test.
/// With t_vec = o − p0: det = −d·n, u = d·(e2 × t_vec)/det, v = d·(t_vec × e1)/det,
/// t = t_vec·n/det (Möller–Trumbore rewritten so that a shared ray origin makes everything but
/// the three dot products with d per-triangle constants).
struct BvhTriangle {
    Eigen::Vector3f p0, e1, e2, n; ///< vertex 0, edges p1 − p0 and p2 − p0, n = e1 × e2
};

namespace detail {

/// Terms of the intersection test that depend on the ray origin but not on its direction.
struct OriginTerms {
    Eigen::Vector3f a; ///< e2 × t_vec
    Eigen::Vector3f b; ///< t_vec × e1
    float tn;          ///< t_vec · n
};

inline OriginTerms origin_terms(const BvhTriangle& tri, const Eigen::Vector3f& origin) noexcept {
    const Eigen::Vector3f t = origin - tri.p0;
    return {tri.e2.cross(t), t.cross(tri.e1), t.dot(tri.n)};
}

/// Intersection of direction (dx, dy, dz) with a triangle whose origin terms are given.
/// Writes t, u, v and returns whether the hit lies inside the triangle and in (t_min, t_max).
inline bool intersect_terms(const OriginTerms& o, const Eigen::Vector3f& n, float dx, float dy,
                            float dz, float t_min, float t_max, float& t, float& u,
                            float& v) noexcept {
    const float det = -(dx * n.x() + dy * n.y() + dz * n.z());
    const float ud = dx * o.a.x() + dy * o.a.y() + dz * o.a.z();
    const float vd = dx * o.b.x() + dy * o.b.y() + dz * o.b.z();
    const float inv = 1.0f / det;
    u = ud * inv;
    v = vd * inv;
    t = o.tn * inv;
    // Bitwise ands keep the test branch-free so that packet loops vectorise.
    return (det != 0.0f) & (u >= 0.0f) & (v >= 0.0f) & (u + v <= 1.0f) & (t > t_min) & (t < t_max);
}

/// Tie-break shared by all traversals, so that results do not depend on visiting order:
/// the closer hit wins, and among equal distances the lower triangle id.
inline bool closer(float t, std::uint32_t id, float best_t, std::uint32_t best_id) noexcept {
    return (t < best_t) | ((t == best_t) & (id < best_id));
}

} // namespace detail

/// Tests one ray against one triangle (no BVH); the primitive every traversal uses, exposed for
/// brute-force checks.
[[nodiscard]] inline bool intersect_triangle(const BvhTriangle& tri, const Ray& ray, float& t,
                                             float& u, float& v) noexcept {
    const detail::OriginTerms o = detail::origin_terms(tri, ray.origin);
    return detail::intersect_terms(o, tri.n, ray.direction.x(), ray.direction.y(),
                                   ray.direction.z(), ray.t_min, ray.t_max, t, u, v);
}

/// Precomputes the intersection data of a triangle given by its three vertices.
[[nodiscard]] inline BvhTriangle make_bvh_triangle(const Eigen::Vector3f& p0,
                                                   const Eigen::Vector3f& p1,
                                                   const Eigen::Vector3f& p2) noexcept {
    BvhTriangle t;
    t.p0 = p0;
    t.e1 = p1 - p0;
    t.e2 = p2 - p0;
    t.n = t.e1.cross(t.e2);
    return t;
}

/// A BVH with 32-byte nodes. Immutable after construction; queries are thread-safe.
class Bvh {
  public:
    /// Node: box and either (leaf) the first triangle and a count, or (interior) the index of
    /// the left child (the right child follows it) and the split axis.
    struct Node {
        float lo[3];
        std::uint32_t first; ///< leaf: first triangle in traversal order; interior: left child
        float hi[3];
        std::uint32_t count; ///< leaf: triangle count (> 0); interior: 0
    };
    static_assert(sizeof(Node) == 32);

    Bvh() = default;

    /// Builds over triangles indexing into positions. Throws format_error naming the offending
    /// triangle when an index is out of range or a coordinate is not finite.
    Bvh(std::span<const Eigen::Vector3f> positions,
        std::span<const std::array<std::uint32_t, 3>> triangles, BvhBuildOptions options = {}) {
        build(positions, triangles, options);
    }

    [[nodiscard]] std::size_t triangle_count() const noexcept { return ids_.size(); }
    [[nodiscard]] std::size_t node_count() const noexcept { return nodes_.size(); }
    [[nodiscard]] std::span<const Node> nodes() const noexcept { return nodes_; }
    [[nodiscard]] bool empty() const noexcept { return ids_.empty(); }

    /// Closest hit along the ray (Hit::valid() false when nothing is hit).
    [[nodiscard]] Hit intersect(const Ray& ray) const noexcept {
        Hit best;
        best.distance = ray.t_max;
        if (nodes_.empty())
            return Hit{};
        const Eigen::Vector3f inv = safe_inverse(ray.direction);
        std::uint32_t stack[max_depth + 4];
        int sp = 0;
        std::uint32_t node = 0;
        float entry = 0;
        if (!box_hit(nodes_[0], ray.origin, inv, ray.t_min, best.distance, entry))
            return Hit{};
        for (;;) {
            const Node& n = nodes_[node];
            if (n.count > 0) {
                for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
                    float t, u, v;
                    if (intersect_triangle(tris_[i], ray, t, u, v) &&
                        detail::closer(t, ids_[i], best.distance, best.triangle)) {
                        best = {ids_[i], t, u, v};
                    }
                }
            } else {
                float t_left = 0, t_right = 0;
                const bool hl =
                    box_hit(nodes_[n.first], ray.origin, inv, ray.t_min, best.distance, t_left);
                const bool hr = box_hit(nodes_[n.first + 1], ray.origin, inv, ray.t_min,
                                        best.distance, t_right);
                if (hl && hr) {
                    const bool left_first = t_left <= t_right;
                    SPVLOC_ASSERT(sp < max_depth + 4);
                    stack[sp++] = left_first ? n.first + 1 : n.first;
                    node = left_first ? n.first : n.first + 1;
                    continue;
                }
                if (hl || hr) {
                    node = hl ? n.first : n.first + 1;
                    continue;
                }
            }
            // Pop, skipping nodes that became farther than the current best.
            for (;;) {
                if (sp == 0)
                    return best.valid() ? best : Hit{};
                node = stack[--sp];
                if (box_hit(nodes_[node], ray.origin, inv, ray.t_min, best.distance, entry))
                    break;
            }
        }
    }

    /// Whether anything is hit in (t_min, t_max): the shadow/ambient-occlusion query, which stops
    /// at the first hit found.
    [[nodiscard]] bool occluded(const Ray& ray) const noexcept {
        if (nodes_.empty())
            return false;
        const Eigen::Vector3f inv = safe_inverse(ray.direction);
        std::uint32_t stack[max_depth + 4];
        int sp = 0;
        stack[sp++] = 0;
        float entry = 0;
        while (sp > 0) {
            const Node& n = nodes_[stack[--sp]];
            if (!box_hit(n, ray.origin, inv, ray.t_min, ray.t_max, entry))
                continue;
            if (n.count > 0) {
                for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
                    float t, u, v;
                    if (intersect_triangle(tris_[i], ray, t, u, v))
                        return true;
                }
            } else {
                SPVLOC_ASSERT(sp + 2 <= max_depth + 4);
                stack[sp++] = n.first + 1;
                stack[sp++] = n.first;
            }
        }
        return false;
    }

    /// Closest hits of a packet of N rays that share one origin (camera rays), directions in
    /// structure-of-arrays form; t in (t_min, t_max[k]). Each result equals intersect() of the
    /// same ray up to floating-point contraction (identical with the same compiler flags).
    /// Rays with t_max[k] <= t_min are inactive and get no hit.
    template <int N>
    void intersect_packet(const Eigen::Vector3f& origin, const float* dx, const float* dy,
                          const float* dz, const float* t_max, float t_min,
                          Hit* out) const noexcept {
        static_assert(N > 0 && N <= 64);
        alignas(64) float ix[N], iy[N], iz[N], best_t[N], best_u[N], best_v[N];
        alignas(64) std::uint32_t best_id[N];
        for (int k = 0; k < N; ++k) {
            ix[k] = inverse_component(dx[k]);
            iy[k] = inverse_component(dy[k]);
            iz[k] = inverse_component(dz[k]);
            best_t[k] = t_max[k];
            best_u[k] = 0.0f;
            best_v[k] = 0.0f;
            best_id[k] = no_triangle;
        }
        if (!nodes_.empty()) {
            const float sx = dx[0], sy = dy[0], sz = dz[0];
            std::uint32_t stack[max_depth + 4];
            int sp = 0;
            stack[sp++] = 0;
            while (sp > 0) {
                const Node& n = nodes_[stack[--sp]];
                // Box test for the whole packet: does any ray enter the box before its best hit?
                const float lx = n.lo[0] - origin.x(), ly = n.lo[1] - origin.y(),
                            lz = n.lo[2] - origin.z();
                const float hx = n.hi[0] - origin.x(), hy = n.hi[1] - origin.y(),
                            hz = n.hi[2] - origin.z();
                int any = 0;
                for (int k = 0; k < N; ++k) {
                    const float ax = lx * ix[k], bx = hx * ix[k];
                    const float ay = ly * iy[k], by = hy * iy[k];
                    const float az = lz * iz[k], bz = hz * iz[k];
                    const float t0 = std::max(std::max(std::min(ax, bx), std::min(ay, by)),
                                              std::max(std::min(az, bz), t_min));
                    const float t1 = std::min(std::min(std::max(ax, bx), std::max(ay, by)),
                                              std::min(std::max(az, bz), best_t[k]));
                    any |= int(t0 <= t1);
                }
                if (!any)
                    continue;
                if (n.count > 0) {
                    for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
                        const BvhTriangle& tri = tris_[i];
                        const detail::OriginTerms o = detail::origin_terms(tri, origin);
                        const std::uint32_t id = ids_[i];
                        for (int k = 0; k < N; ++k) {
                            float t, u, v;
                            const bool h = detail::intersect_terms(o, tri.n, dx[k], dy[k], dz[k],
                                                                   t_min, t_max[k], t, u, v) &
                                           detail::closer(t, id, best_t[k], best_id[k]);
                            best_t[k] = h ? t : best_t[k];
                            best_u[k] = h ? u : best_u[k];
                            best_v[k] = h ? v : best_v[k];
                            best_id[k] = h ? id : best_id[k];
                        }
                    }
                } else {
                    // Near child first along the split axis, judged by the first ray.
                    const Node& l = nodes_[n.first];
                    const Node& r = nodes_[n.first + 1];
                    const float dl = (l.lo[0] + l.hi[0] - r.lo[0] - r.hi[0]) * sx +
                                     (l.lo[1] + l.hi[1] - r.lo[1] - r.hi[1]) * sy +
                                     (l.lo[2] + l.hi[2] - r.lo[2] - r.hi[2]) * sz;
                    SPVLOC_ASSERT(sp + 2 <= max_depth + 4);
                    const bool left_first = dl <= 0.0f;
                    stack[sp++] = left_first ? n.first + 1 : n.first;
                    stack[sp++] = left_first ? n.first : n.first + 1;
                }
            }
        }
        for (int k = 0; k < N; ++k)
            out[k] = best_id[k] == no_triangle ? Hit{}
                                               : Hit{best_id[k], best_t[k], best_u[k], best_v[k]};
    }

    /// The precomputed triangle in traversal order i and its input id.
    [[nodiscard]] std::span<const BvhTriangle> ordered_triangles() const noexcept { return tris_; }
    [[nodiscard]] std::span<const std::uint32_t> ordered_ids() const noexcept { return ids_; }

  private:
    /// Deepest leaf level; the traversal stacks hold max_depth + 1 entries.
    static constexpr int max_depth = 60;

    static float inverse_component(float d) noexcept {
        // A zero component gets a huge inverse of its sign so slab tests stay finite-ordered.
        constexpr float big = 1e30f;
        return d == 0.0f ? (std::signbit(d) ? -big : big) : 1.0f / d;
    }
    static Eigen::Vector3f safe_inverse(const Eigen::Vector3f& d) noexcept {
        return {inverse_component(d.x()), inverse_component(d.y()), inverse_component(d.z())};
    }

    static bool box_hit(const Node& n, const Eigen::Vector3f& o, const Eigen::Vector3f& inv,
                        float t_min, float t_max, float& entry) noexcept {
        const float ax = (n.lo[0] - o.x()) * inv.x(), bx = (n.hi[0] - o.x()) * inv.x();
        const float ay = (n.lo[1] - o.y()) * inv.y(), by = (n.hi[1] - o.y()) * inv.y();
        const float az = (n.lo[2] - o.z()) * inv.z(), bz = (n.hi[2] - o.z()) * inv.z();
        const float t0 = std::max(std::max(std::min(ax, bx), std::min(ay, by)),
                                  std::max(std::min(az, bz), t_min));
        const float t1 = std::min(std::min(std::max(ax, bx), std::max(ay, by)),
                                  std::min(std::max(az, bz), t_max));
        entry = t0;
        return t0 <= t1;
    }

    struct Box {
        Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
        Eigen::Vector3f hi = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
        void grow(const Eigen::Vector3f& p) {
            lo = lo.cwiseMin(p);
            hi = hi.cwiseMax(p);
        }
        void grow(const Box& b) {
            lo = lo.cwiseMin(b.lo);
            hi = hi.cwiseMax(b.hi);
        }
        [[nodiscard]] float area() const {
            const Eigen::Vector3f e = (hi - lo).cwiseMax(0.0f);
            return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
        }
    };

    void build(std::span<const Eigen::Vector3f> positions,
               std::span<const std::array<std::uint32_t, 3>> triangles,
               const BvhBuildOptions& options) {
        if (options.bins < 2 || options.max_leaf_triangles < 1)
            throw config_error("BVH build: bins must be >= 2 and max_leaf_triangles >= 1");
        const std::size_t count = triangles.size();
        if (count >= no_triangle)
            throw format_error("BVH build: too many triangles (" + std::to_string(count) + ")");
        std::vector<Box> boxes(count);
        std::vector<Eigen::Vector3f> centres(count);
        for (std::size_t t = 0; t < count; ++t) {
            for (std::uint32_t v : triangles[t]) {
                if (v >= positions.size())
                    throw format_error("BVH build: triangle " + std::to_string(t) +
                                       " indexes vertex " + std::to_string(v) + " of " +
                                       std::to_string(positions.size()));
                if (!positions[v].allFinite())
                    throw format_error("BVH build: vertex " + std::to_string(v) + " of triangle " +
                                       std::to_string(t) + " is not finite");
                boxes[t].grow(positions[v]);
            }
            centres[t] = 0.5f * (boxes[t].lo + boxes[t].hi);
        }
        std::vector<std::uint32_t> order(count);
        for (std::size_t t = 0; t < count; ++t)
            order[t] = std::uint32_t(t);
        nodes_.clear();
        if (count == 0) {
            tris_.clear();
            ids_.clear();
            return;
        }
        nodes_.reserve(2 * count);
        nodes_.push_back({});
        struct Task {
            std::uint32_t node, begin, end;
            int depth;
        };
        std::vector<Task> tasks{{0, 0, std::uint32_t(count), 0}};
        const int bins = options.bins;
        std::vector<Box> bin_box(static_cast<std::size_t>(bins));
        std::vector<int> bin_count(static_cast<std::size_t>(bins));
        std::vector<float> right_area(static_cast<std::size_t>(bins));
        std::vector<int> right_count(static_cast<std::size_t>(bins));
        while (!tasks.empty()) {
            const Task task = tasks.back();
            tasks.pop_back();
            Box bounds, cbounds;
            for (std::uint32_t i = task.begin; i < task.end; ++i) {
                bounds.grow(boxes[order[i]]);
                cbounds.grow(centres[order[i]]);
            }
            Node& node = nodes_[task.node];
            for (int a = 0; a < 3; ++a) {
                node.lo[a] = bounds.lo[a];
                node.hi[a] = bounds.hi[a];
            }
            const std::uint32_t n = task.end - task.begin;
            const auto make_leaf = [&] {
                nodes_[task.node].first = task.begin;
                nodes_[task.node].count = n;
            };
            // Binned SAH over the three axes.
            float best_cost = std::numeric_limits<float>::infinity();
            int best_axis = -1, best_split = 0;
            for (int axis = 0; axis < 3; ++axis) {
                const float lo = cbounds.lo[axis], extent = cbounds.hi[axis] - lo;
                if (!(extent > 0.0f))
                    continue;
                const float scale = float(bins) / extent;
                std::fill(bin_box.begin(), bin_box.end(), Box{});
                std::fill(bin_count.begin(), bin_count.end(), 0);
                for (std::uint32_t i = task.begin; i < task.end; ++i) {
                    const int b = std::min(bins - 1, int((centres[order[i]][axis] - lo) * scale));
                    bin_box[std::size_t(b)].grow(boxes[order[i]]);
                    ++bin_count[std::size_t(b)];
                }
                Box acc;
                int acc_n = 0;
                for (int b = bins - 1; b > 0; --b) {
                    acc.grow(bin_box[std::size_t(b)]);
                    acc_n += bin_count[std::size_t(b)];
                    right_area[std::size_t(b)] = acc.area();
                    right_count[std::size_t(b)] = acc_n;
                }
                acc = Box{};
                acc_n = 0;
                for (int b = 1; b < bins; ++b) {
                    acc.grow(bin_box[std::size_t(b - 1)]);
                    acc_n += bin_count[std::size_t(b - 1)];
                    if (acc_n == 0 || right_count[std::size_t(b)] == 0)
                        continue;
                    const float cost =
                        acc.area() * float(acc_n) +
                        right_area[std::size_t(b)] * float(right_count[std::size_t(b)]);
                    if (cost < best_cost) {
                        best_cost = cost;
                        best_axis = axis;
                        best_split = b;
                    }
                }
            }
            const float parent_area = bounds.area();
            const float leaf_cost = float(n);
            const float split_cost =
                parent_area > 0.0f ? options.traversal_cost + best_cost / parent_area : 0.0f;
            std::uint32_t mid = 0;
            if (task.depth + int(std::bit_width(n)) >= max_depth) {
                // Lopsided SAH splits must not overflow the traversal stacks: near the depth
                // limit, halve by count, which needs at most bit_width(n) more levels.
                if (n <= std::uint32_t(options.max_leaf_triangles)) {
                    make_leaf();
                    continue;
                }
                mid = task.begin + n / 2;
            } else if (best_axis < 0) {
                // All centroids coincide: split by count if the node is too big for a leaf.
                if (n <= std::uint32_t(options.max_leaf_triangles) || n <= 2) {
                    make_leaf();
                    continue;
                }
                mid = task.begin + n / 2;
            } else {
                if (n <= std::uint32_t(options.max_leaf_triangles) && leaf_cost <= split_cost) {
                    make_leaf();
                    continue;
                }
                const float lo = cbounds.lo[best_axis];
                const float scale = float(bins) / (cbounds.hi[best_axis] - lo);
                const auto it = std::partition(
                    order.begin() + task.begin, order.begin() + task.end, [&](std::uint32_t t) {
                        return std::min(bins - 1, int((centres[t][best_axis] - lo) * scale)) <
                               best_split;
                    });
                mid = std::uint32_t(it - order.begin());
                SPVLOC_ASSERT(mid > task.begin && mid < task.end);
            }
            const std::uint32_t left = std::uint32_t(nodes_.size());
            nodes_[task.node].first = left;
            nodes_[task.node].count = 0;
            nodes_.push_back({});
            nodes_.push_back({});
            tasks.push_back({left + 1, mid, task.end, task.depth + 1});
            tasks.push_back({left, task.begin, mid, task.depth + 1});
        }
        tris_.resize(count);
        ids_.resize(count);
        for (std::size_t i = 0; i < count; ++i) {
            const auto& t = triangles[order[i]];
            tris_[i] = make_bvh_triangle(positions[t[0]], positions[t[1]], positions[t[2]]);
            ids_[i] = order[i];
        }
    }

    std::vector<Node> nodes_;
    std::vector<BvhTriangle> tris_;
    std::vector<std::uint32_t> ids_;
};

} // namespace spvloc::render
