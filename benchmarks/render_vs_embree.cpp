// SPDX-License-Identifier: Apache-2.0
/// @file Semantic 128×256 panoramas with spvloc's BVH and with Embree 3: same triangles, same
/// rays, same threads (parallel_for over rows/tiles for both). Prints ms/panorama, the agreement
/// of the hit triangle ids and, as the last line, `ratio: X.XX`: the median over scenes of our
/// best time / Embree's best time (minimum over repetitions and, for Embree, its three modes).
///
/// Usage: spvloc_bench_render_embree [--reps N]
/// Scenes: the 894-triangle room set of reference/machine-baselines.md section 5 (5×4 rooms with
/// doors, windows and two furniture boxes each, rotated to spvloc's z-up frame) and generated
/// homes (seeds 1-5) from their panorama positions.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

#include <spvloc/core/parallel.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/render/bvh.hpp>
#include <spvloc/render/raycaster.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/scene/triangulate.hpp>

namespace {

using spvloc::scene::SemanticClass;
using spvloc::scene::TriangleMesh;

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

/// The machine-baselines room set (y up there), written with z up: (x, y_up, z) -> (x, z, y_up).
struct RoomSet {
    TriangleMesh mesh;
    std::vector<Eigen::Vector3f> origins;

    void quad(Eigen::Vector3f a, Eigen::Vector3f b, Eigen::Vector3f c, Eigen::Vector3f d,
              SemanticClass s) {
        const auto i = std::uint32_t(mesh.positions.size());
        for (const auto& p : {a, b, c, d})
            mesh.positions.push_back({p.x(), p.z(), p.y()});
        mesh.triangles.push_back({i, i + 1, i + 2});
        mesh.triangles.push_back({i, i + 2, i + 3});
        for (int k = 0; k < 2; ++k) {
            mesh.semantic.push_back(s);
            mesh.room.push_back(-1);
            mesh.polygon.push_back(-1);
        }
    }
    void rect(int axis, float c, float u0, float u1, float v0, float v1, SemanticClass s) {
        if (u1 <= u0 || v1 <= v0)
            return;
        auto p = [&](float u, float v) -> Eigen::Vector3f {
            return axis == 0 ? Eigen::Vector3f{c, v, u}
                             : (axis == 1 ? Eigen::Vector3f{u, c, v} : Eigen::Vector3f{u, v, c});
        };
        quad(p(u0, v0), p(u1, v0), p(u1, v1), p(u0, v1), s);
    }
    void wall(int axis, float c, float s0, float s1, float h, float o0, float o1, float sill,
              float top) {
        const SemanticClass w = SemanticClass::wall;
        rect(axis, c, s0, o0, 0, h, w);
        rect(axis, c, o1, s1, 0, h, w);
        rect(axis, c, o0, o1, top, h, w);
        rect(axis, c, o0, o1, 0, sill, w);
    }
    void box(Eigen::Vector3f lo, Eigen::Vector3f hi) {
        const SemanticClass w = SemanticClass::wall;
        rect(0, lo.x(), lo.z(), hi.z(), lo.y(), hi.y(), w);
        rect(0, hi.x(), lo.z(), hi.z(), lo.y(), hi.y(), w);
        rect(1, lo.y(), lo.x(), hi.x(), lo.z(), hi.z(), w);
        rect(1, hi.y(), lo.x(), hi.x(), lo.z(), hi.z(), w);
        rect(2, lo.z(), lo.x(), hi.x(), lo.y(), hi.y(), w);
        rect(2, hi.z(), lo.x(), hi.x(), lo.y(), hi.y(), w);
    }

    RoomSet() {
        const int nx = 5, nz = 4;
        const float rx = 4.0f, rz = 3.5f, h = 2.6f;
        std::mt19937 rng(1);
        std::uniform_real_distribution<float> u01(0, 1);
        rect(1, 0, 0, nx * rx, 0, nz * rz, SemanticClass::floor);
        rect(1, h, 0, nx * rx, 0, nz * rz, SemanticClass::ceiling);
        for (int i = 0; i < nx; ++i)
            for (int j = 0; j < nz; ++j) {
                const float x0 = i * rx, z0 = j * rz;
                rect(1, 0.001f, x0, x0 + rx, z0, z0 + rz, SemanticClass::floor);
                rect(1, h - 0.001f, x0, x0 + rx, z0, z0 + rz, SemanticClass::ceiling);
            }
        for (int i = 0; i <= nx; ++i)
            for (int j = 0; j < nz; ++j) {
                const float z0 = j * rz;
                const bool ext = i == 0 || i == nx;
                const float m = z0 + rz * (0.3f + 0.4f * u01(rng));
                if (ext)
                    wall(0, i * rx, z0, z0 + rz, h, m - 0.6f, m + 0.6f, 0.9f, 2.1f);
                else
                    wall(0, i * rx, z0, z0 + rz, h, m - 0.45f, m + 0.45f, 0.0f, 2.05f);
            }
        for (int j = 0; j <= nz; ++j)
            for (int i = 0; i < nx; ++i) {
                const float x0 = i * rx;
                const bool ext = j == 0 || j == nz;
                const float m = x0 + rx * (0.3f + 0.4f * u01(rng));
                if (ext)
                    wall(2, j * rz, x0, x0 + rx, h, m - 0.6f, m + 0.6f, 0.9f, 2.1f);
                else
                    wall(2, j * rz, x0, x0 + rx, h, m - 0.45f, m + 0.45f, 0.0f, 2.05f);
            }
        for (int i = 0; i < nx; ++i)
            for (int j = 0; j < nz; ++j)
                for (int k = 0; k < 2; ++k) {
                    const float cx = i * rx + 0.6f + u01(rng) * (rx - 1.2f);
                    const float cz = j * rz + 0.6f + u01(rng) * (rz - 1.2f);
                    const float sx = 0.2f + 0.4f * u01(rng), sz = 0.2f + 0.4f * u01(rng);
                    const float hb = 0.4f + 1.4f * u01(rng);
                    box({cx - sx, 0, cz - sz}, {cx + sx, hb, cz + sz});
                }
        for (int i = 0; i < nx; ++i)
            for (int j = 0; j < nz; ++j)
                origins.push_back({i * rx + 2.0f, j * rz + 1.75f, 1.5f});
    }
};

constexpr int pano_w = 256, pano_h = 128;

/// Median and minimum ms per panorama of `render(origin)` over reps × origins.
template <class F>
std::pair<double, double> time_ms(const std::vector<Eigen::Vector3f>& origins, int reps,
                                  F&& render) {
    std::vector<double> ts;
    for (const auto& o : origins) // warm-up
        render(o);
    for (int rep = 0; rep < reps; ++rep)
        for (const auto& o : origins) {
            const double t0 = now_s();
            render(o);
            ts.push_back(1e3 * (now_s() - t0));
        }
    std::sort(ts.begin(), ts.end());
    return {ts[ts.size() / 2], ts.front()};
}

enum class EmbreeMode { single, row16, tile16 };

/// Times both renderers on one scene; returns {our best ms, Embree's best ms}.
std::pair<double, double> run_scene(const char* name, const TriangleMesh& mesh,
                                    const std::vector<Eigen::Vector3f>& origins, int reps) {
    const spvloc::geometry::EquirectRayTable table(pano_w, pano_h);
    const std::vector<Eigen::Vector3f>& dirs = table.rays();
    std::printf("scene: %s, %zu triangles, %zu origins, %dx%d panoramas, %d threads, %d reps\n",
                name, mesh.triangles.size(), origins.size(), pano_h, pano_w, spvloc::thread_count(),
                reps);

    // --- ours ---
    double t0 = now_s();
    const spvloc::render::Bvh bvh(mesh.positions, mesh.triangles);
    std::printf("spvloc BVH build: %.3f ms, %zu nodes\n", 1e3 * (now_s() - t0), bvh.node_count());
    std::vector<spvloc::render::Hit> hits(dirs.size());
    std::vector<std::uint8_t> sem_ours(dirs.size()), sem_embree(dirs.size());
    std::vector<std::uint32_t> id_ours(dirs.size()), id_embree(dirs.size());
    const auto ours = [&](const Eigen::Vector3f& o) {
        spvloc::render::cast_image(bvh, o, dirs, pano_w, pano_h, hits);
        for (std::size_t i = 0; i < hits.size(); ++i)
            sem_ours[i] = hits[i].valid() ? std::uint8_t(mesh.semantic[hits[i].triangle]) : 0;
    };

    // --- Embree ---
    RTCDevice dev = rtcNewDevice(nullptr);
    t0 = now_s();
    RTCScene sc = rtcNewScene(dev);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
    for (std::size_t i = 0; i < mesh.positions.size(); ++i)
        std::memcpy(vb + 3 * i, mesh.positions[i].data(), 3 * sizeof(float));
    auto* ib = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                mesh.triangles.size()));
    std::memcpy(ib, mesh.triangles.data(), mesh.triangles.size() * 3 * sizeof(unsigned));
    rtcCommitGeometry(g);
    rtcAttachGeometry(sc, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(sc);
    std::printf("Embree %d.%d.%d build: %.3f ms\n", RTC_VERSION_MAJOR, RTC_VERSION_MINOR,
                RTC_VERSION_PATCH, 1e3 * (now_s() - t0));
    const auto store = [&](std::size_t i, unsigned prim, unsigned geom) {
        const bool hit = geom != RTC_INVALID_GEOMETRY_ID;
        id_embree[i] = hit ? prim : spvloc::render::no_triangle;
        sem_embree[i] = hit ? std::uint8_t(mesh.semantic[prim]) : 0;
    };
    const auto embree = [&](EmbreeMode mode) {
        return [&, mode](const Eigen::Vector3f& o) {
            const int tile_rows = mode == EmbreeMode::tile16 ? pano_h / 4 : pano_h;
            spvloc::parallel_for(0, tile_rows, [&](std::int64_t tr) {
                RTCIntersectContext ctx;
                rtcInitIntersectContext(&ctx);
                if (mode == EmbreeMode::single) {
                    for (int c = 0; c < pano_w; ++c) {
                        const std::size_t i = std::size_t(tr) * pano_w + std::size_t(c);
                        RTCRayHit rh{};
                        rh.ray.org_x = o.x(), rh.ray.org_y = o.y(), rh.ray.org_z = o.z();
                        rh.ray.dir_x = dirs[i].x(), rh.ray.dir_y = dirs[i].y(),
                        rh.ray.dir_z = dirs[i].z();
                        rh.ray.tfar = INFINITY;
                        rh.ray.mask = ~0u;
                        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                        rtcIntersect1(sc, &ctx, &rh);
                        store(i, rh.hit.primID, rh.hit.geomID);
                    }
                    return;
                }
                ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
                for (int c0 = 0; c0 < pano_w; c0 += (mode == EmbreeMode::tile16 ? 4 : 16)) {
                    alignas(64) RTCRayHit16 r{};
                    alignas(64) int valid[16];
                    std::size_t idx[16];
                    for (int k = 0; k < 16; ++k) {
                        idx[k] =
                            mode == EmbreeMode::tile16
                                ? std::size_t(tr * 4 + k / 4) * pano_w + std::size_t(c0 + k % 4)
                                : std::size_t(tr) * pano_w + std::size_t(c0 + k);
                        const Eigen::Vector3f& d = dirs[idx[k]];
                        valid[k] = -1;
                        r.ray.org_x[k] = o.x(), r.ray.org_y[k] = o.y(), r.ray.org_z[k] = o.z();
                        r.ray.dir_x[k] = d.x(), r.ray.dir_y[k] = d.y(), r.ray.dir_z[k] = d.z();
                        r.ray.tfar[k] = INFINITY;
                        r.ray.mask[k] = ~0u;
                        r.ray.id[k] = unsigned(k);
                        r.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
                        r.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
                    }
                    rtcIntersect16(valid, sc, &ctx, &r);
                    for (int k = 0; k < 16; ++k)
                        store(idx[k], r.hit.primID[k], r.hit.geomID[k]);
                }
            });
        };
    };

    const auto [ours_med, ours_min] = time_ms(origins, reps, ours);
    double embree_min = 1e30;
    std::printf("spvloc packets %dx%d          : median %.3f ms/panorama (min %.3f)\n",
                spvloc::render::tile_size, spvloc::render::tile_size, ours_med, ours_min);
    double embree_best = 1e30;
    const char* names[] = {"Embree rtcIntersect1       ", "Embree rtcIntersect16 16x1 C",
                           "Embree rtcIntersect16 4x4 C "};
    for (EmbreeMode m : {EmbreeMode::single, EmbreeMode::row16, EmbreeMode::tile16}) {
        const auto [med, mn] = time_ms(origins, reps, embree(m));
        std::printf("%s: median %.3f ms/panorama (min %.3f)\n", names[int(m)], med, mn);
        embree_best = std::min(embree_best, med);
        embree_min = std::min(embree_min, mn);
    }

    // Same rays, same answers? Compare hit triangles and semantics over all origins.
    std::size_t same_id = 0, same_sem = 0, total = 0, hit_count = 0;
    for (const auto& o : origins) {
        ours(o);
        embree(EmbreeMode::single)(o);
        for (std::size_t i = 0; i < hits.size(); ++i) {
            id_ours[i] = hits[i].triangle;
            same_id += id_ours[i] == id_embree[i];
            same_sem += sem_ours[i] == sem_embree[i];
            hit_count += hits[i].valid();
            ++total;
        }
    }
    std::printf("agreement with Embree: triangle id %.4f %%, semantic %.4f %%, hit rate %.1f %%\n",
                100.0 * double(same_id) / double(total), 100.0 * double(same_sem) / double(total),
                100.0 * double(hit_count) / double(total));
    rtcReleaseScene(sc);
    rtcReleaseDevice(dev);
    std::printf("  median ratio %.2f, best ratio %.2f\n", ours_med / embree_best,
                ours_min / embree_min);
    return {ours_min, embree_min};
}

} // namespace

int main(int argc, char** argv) {
    int reps = 10;
    for (int i = 1; i + 1 < argc; ++i)
        if (!std::strcmp(argv[i], "--reps"))
            reps = std::max(1, std::atoi(argv[i + 1]));
    const RoomSet set;
    const auto [rooms_ours, rooms_embree] =
        run_scene("machine-baselines room set", set.mesh, set.origins, reps);
    // Generated homes (spvloc synth seeds 1-5, furnished generator, whole-home clipped mesh),
    // from every panorama position.
    double ours_sum = rooms_ours, embree_sum = rooms_embree;
    std::vector<double> ratios{rooms_ours / rooms_embree};
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
        const spvloc::scene::Scene home = spvloc::scene::generate_home(seed);
        const TriangleMesh mesh = spvloc::scene::home_mesh(home, spvloc::scene::MeshKind::clipped);
        std::vector<Eigen::Vector3f> origins;
        for (const auto& p : home.panoramas)
            origins.push_back(p.position_m.cast<float>());
        const std::string name = "generated home seed " + std::to_string(seed);
        const auto [o, e] = run_scene(name.c_str(), mesh, origins, reps);
        ours_sum += o;
        embree_sum += e;
        ratios.push_back(o / e);
    }
    // Per scene: best times (minimum over repetitions; for Embree also over its modes). The
    // median of the per-scene ratios is robust to a scene whose repetitions were all disturbed
    // on a shared machine.
    std::printf("all scenes: spvloc %.3f ms, Embree %.3f ms (sums of per-scene best times)\n",
                ours_sum, embree_sum);
    std::sort(ratios.begin(), ratios.end());
    const std::size_t m = ratios.size();
    const double median = m % 2 ? ratios[m / 2] : 0.5 * (ratios[m / 2 - 1] + ratios[m / 2]);
    std::printf("ratio: %.2f\n", median);
    return 0;
}
