// SPDX-License-Identifier: Apache-2.0
/// @file BVH traversals against brute force on seeded random scenes and rays.
#include <random>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/render/bvh.hpp>

namespace {

using spvloc::render::Bvh;
using spvloc::render::Hit;
using spvloc::render::Ray;

struct Soup {
    std::vector<Eigen::Vector3f> positions;
    std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// n random triangles of size ~`size` in a 10×10×3 box, some sharing vertices.
Soup random_soup(int n, float size, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    Soup s;
    for (int t = 0; t < n; ++t) {
        const Eigen::Vector3f c(10 * u01(rng), 10 * u01(rng), 3 * u01(rng));
        const auto base = std::uint32_t(s.positions.size());
        for (int k = 0; k < 3; ++k)
            s.positions.push_back(
                c + size * Eigen::Vector3f(u01(rng) - 0.5f, u01(rng) - 0.5f, u01(rng) - 0.5f));
        if (t > 0 && t % 5 == 0) // share an edge with the previous triangle
            s.triangles.push_back({base - 3, base - 2, base});
        else
            s.triangles.push_back({base, base + 1, base + 2});
    }
    return s;
}

Hit brute_force(const Soup& s, const Ray& ray) {
    Hit best;
    best.distance = ray.t_max;
    for (std::uint32_t i = 0; i < s.triangles.size(); ++i) {
        const auto& t = s.triangles[i];
        const auto tri = spvloc::render::make_bvh_triangle(s.positions[t[0]], s.positions[t[1]],
                                                           s.positions[t[2]]);
        float d, u, v;
        if (spvloc::render::intersect_triangle(tri, ray, d, u, v) &&
            spvloc::render::detail::closer(d, i, best.distance, best.triangle))
            best = {i, d, u, v};
    }
    return best.valid() ? best : Hit{};
}

void check_same(const Hit& a, const Hit& b) {
    REQUIRE(a.triangle == b.triangle);
    if (a.valid()) {
        CHECK(a.distance == b.distance);
        CHECK(a.u == b.u);
        CHECK(a.v == b.v);
    }
}

Eigen::Vector3f random_direction(std::mt19937& rng) {
    std::normal_distribution<float> g;
    Eigen::Vector3f d(g(rng), g(rng), g(rng));
    return d.normalized();
}

} // namespace

TEST_SUITE("render") {
    TEST_CASE("bvh closest hit and any hit equal brute force on random scenes") {
        for (unsigned seed : {1u, 2u, 3u}) {
            for (int n : {1, 7, 100, 600}) {
                const Soup s = random_soup(n, seed == 3 ? 3.0f : 0.8f, seed * 100 + unsigned(n));
                const Bvh bvh(s.positions, s.triangles);
                CHECK(bvh.triangle_count() == std::size_t(n));
                std::mt19937 rng(seed);
                std::uniform_real_distribution<float> u01(0.0f, 1.0f);
                int hits = 0;
                for (int r = 0; r < 2000; ++r) {
                    Ray ray;
                    ray.origin = {12 * u01(rng) - 1, 12 * u01(rng) - 1, 4 * u01(rng) - 0.5f};
                    ray.direction = random_direction(rng);
                    if (r % 3 == 0) // axis-aligned directions exercise zero components
                        ray.direction = Eigen::Vector3f::Unit(r % 9 / 3) * (r % 2 ? 1.0f : -1.0f);
                    if (r % 4 == 1) {
                        ray.t_min = 0.5f * u01(rng);
                        ray.t_max = 1.0f + 5 * u01(rng);
                    }
                    const Hit expected = brute_force(s, ray);
                    check_same(bvh.intersect(ray), expected);
                    CHECK(bvh.occluded(ray) == expected.valid());
                    hits += expected.valid();
                }
                if (n >= 100)
                    CHECK(hits > 100); // the test is not vacuous
            }
        }
    }

    TEST_CASE("bvh packet traversal equals brute force for shared-origin rays") {
        const Soup s = random_soup(500, 1.0f, 42);
        const Bvh bvh(s.positions, s.triangles);
        std::mt19937 rng(7);
        std::uniform_real_distribution<float> u01(0.0f, 1.0f);
        int hits = 0;
        for (int p = 0; p < 200; ++p) {
            const Eigen::Vector3f origin(10 * u01(rng), 10 * u01(rng), 3 * u01(rng));
            constexpr int n = 16;
            float dx[n], dy[n], dz[n], t_max[n];
            const Eigen::Vector3f centre = random_direction(rng);
            const float spread = p % 2 ? 0.1f : 2.0f; // coherent and incoherent packets
            for (int k = 0; k < n; ++k) {
                const Eigen::Vector3f d = (centre + spread * random_direction(rng)).normalized();
                dx[k] = d.x();
                dy[k] = d.y();
                dz[k] = d.z();
                t_max[k] =
                    k == 3 ? 0.0f : (k % 5 == 0 ? 2.0f : std::numeric_limits<float>::infinity());
            }
            Hit out[n];
            bvh.intersect_packet<n>(origin, dx, dy, dz, t_max, 0.0f, out);
            for (int k = 0; k < n; ++k) {
                Ray ray{origin, {dx[k], dy[k], dz[k]}, 0.0f, t_max[k]};
                const Hit expected = k == 3 ? Hit{} : brute_force(s, ray);
                check_same(out[k], expected);
                hits += expected.valid();
            }
        }
        CHECK(hits > 500);
    }

    TEST_CASE("bvh handles coincident triangles, empty input and bad indices") {
        Soup s;
        s.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
        for (int i = 0; i < 50; ++i)
            s.triangles.push_back({0, 1, 2});
        const Bvh bvh(s.positions, s.triangles);
        const Hit h = bvh.intersect({{0.2f, 0.2f, 1.0f}, {0, 0, -1}});
        REQUIRE(h.valid());
        CHECK(h.triangle == 0); // ties go to the lowest id
        CHECK(h.distance == doctest::Approx(1.0f));
        CHECK(h.u == doctest::Approx(0.2f));
        CHECK(h.v == doctest::Approx(0.2f));

        const Bvh none;
        CHECK_FALSE(none.intersect({}).valid());
        CHECK_FALSE(none.occluded({}));
        CHECK(Bvh(s.positions, {}).empty());

        s.triangles.push_back({0, 1, 3});
        CHECK_THROWS_AS(Bvh(s.positions, s.triangles), spvloc::format_error);
    }
}
