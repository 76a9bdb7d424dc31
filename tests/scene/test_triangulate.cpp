// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/scene.hpp>

using namespace spvloc::scene;

namespace {

double clipped_area(const Polygon& poly) {
    return polygon_area_m2(poly, true);
}

/// Sum of the triangle areas of a triangulation.
double triangulated_area(const PlanarTriangles& t) {
    double area = 0;
    for (const auto& tri : t.triangles) {
        const auto& a = t.vertices[tri[0]];
        area += 0.5 * (t.vertices[tri[1]] - a).cross(t.vertices[tri[2]] - a).norm();
    }
    return area;
}

} // namespace

TEST_SUITE("scene") {
    TEST_CASE("scene/triangulate: square with a hole touching the bottom edge") {
        const Eigen::Vector3d n(0, -1, 0);
        std::vector<Eigen::Vector3d> outer{{0, 0, 0}, {4, 0, 0}, {4, 0, 2.5}, {0, 0, 2.5}};
        std::vector<Eigen::Vector3d> door{{1, 0, 0}, {1.9, 0, 0}, {1.9, 0, 2.0}, {1, 0, 2.0}};
        std::vector<Eigen::Vector3d> window{{2.5, 0, 1}, {3.5, 0, 1}, {3.5, 0, 2}, {2.5, 0, 2}};
        const auto t = triangulate_planar(outer, {door, window}, n, 0.0, "plane 0");
        double area = 0;
        for (const auto& tri : t.triangles) {
            const auto& a = t.vertices[tri[0]];
            const Eigen::Vector3d c = (t.vertices[tri[1]] - a).cross(t.vertices[tri[2]] - a);
            CHECK(c.dot(n) > 0);
            area += 0.5 * c.norm();
        }
        CHECK(area == doctest::Approx(10.0 - 1.8 - 1.0));
    }

    TEST_CASE("scene/triangulate: holes are cut as the union of what they cover") {
        // A 4 x 2.5 wall on y = 0 (normal -y), coordinates (x, z).
        const Eigen::Vector3d n(0, -1, 0);
        auto loop = [](double x0, double z0, double x1, double z1) {
            return std::vector<Eigen::Vector3d>{{x0, 0, z0}, {x1, 0, z0}, {x1, 0, z1}, {x0, 0, z1}};
        };
        const auto wall = loop(0, 0, 4, 2.5);
        auto area_of = [&](const std::vector<std::vector<Eigen::Vector3d>>& holes) {
            const auto t = triangulate_planar(wall, holes, n, 0.0, "plane 0");
            for (const auto& tri : t.triangles) {
                const auto& a = t.vertices[tri[0]];
                CHECK((t.vertices[tri[1]] - a).cross(t.vertices[tri[2]] - a).dot(n) > 0);
            }
            return triangulated_area(t);
        };
        // Crossing the boundary: only the part inside is cut.
        CHECK(area_of({loop(3.5, 1, 4.5, 2)}) == doctest::Approx(10.0 - 0.5));
        // Overlapping holes (either orientation): their union is cut, once.
        auto reversed = loop(1.5, 0.5, 2.5, 1.5);
        std::reverse(reversed.begin(), reversed.end());
        CHECK(area_of({loop(1, 0.5, 2, 1.5), reversed}) == doctest::Approx(10.0 - 1.5));
        // Sharing the whole bottom edge, corners jittered by 1e-7 m: the strip above is left.
        CHECK(area_of({{{1e-7, 1e-7, 0}, {4 - 1e-7, 0, -1e-7}, {4, 0, 2}, {0, 0, 2}}}) ==
              doctest::Approx(4 * 0.5).epsilon(1e-6));
        // Covering everything: nothing is left, and that is not an error.
        CHECK(area_of({loop(-1, -1, 5, 3)}) == 0.0);
        // Far outside any building: refused.
        CHECK_THROWS_WITH_AS((void)triangulate_planar(loop(0, 0, 4e6, 1), {}, n, 0.0, "plane 2"),
                             doctest::Contains("plane 2: vertex coordinate out of range"),
                             spvloc::format_error);
    }

    TEST_CASE("scene/triangulate: collinear edges a rounding error off one line do not cross") {
        // The ceiling of generated home 244866 (plane 56, rotated about z): edges 3 and 7 lie
        // on one wall line, disjoint, and the exact orientation signs made them "cross".
        const std::vector<Eigen::Vector3d> ceiling{{-5.7977867820579494, 7.2574022542676353, 3.18},
                                                   {-3.6741990628971917, 8.5766350612541835, 3.18},
                                                   {-1.801572607056467, 5.5622417539177587, 3.18},
                                                   {0.32201511210429112, 6.8814745609043086, 3.18},
                                                   {-1.5506113437364335, 9.8958678682407335, 3.18},
                                                   {1.4648832174718431, 11.769178454161633, 3.18},
                                                   {3.627740890849608, 8.2875958486098416, 3.18},
                                                   {0.61224632964133141, 6.4142852626889422, 3.18},
                                                   {1.7731711997894948, 4.5455280698274745, 3.18},
                                                   {-2.4740042385320216, 1.9070624558543772, 3.18}};
        const auto t = triangulate_planar(ceiling, {}, {0, 0, -1}, 3.18, "plane 56");
        CHECK(triangulated_area(t) == doctest::Approx(loop_area_m2(ceiling)).epsilon(1e-9));
        // Homes whose generation failed on this (0.03 % of seeds 0-60,000 and two training
        // draws) now triangulate whole.
        for (std::uint64_t seed : {2164ull, 3029ull, 244866ull, 260605ull}) {
            CAPTURE(seed);
            CHECK_NOTHROW((void)triangulate(generate_home(seed)));
        }
        // A real crossing is still refused.
        const std::vector<Eigen::Vector3d> bow_tie{{0, 0, 0}, {4, 2, 0}, {4, 0, 0}, {0, 1, 0}};
        CHECK_THROWS_WITH_AS((void)triangulate_planar(bow_tie, {}, {0, 0, 1}, 0.0, "plane 1"),
                             doctest::Contains("plane 1: self-intersecting loop"),
                             spvloc::format_error);
    }

    TEST_CASE("scene/triangulate: mesh area equals polygon area over generated homes") {
        for (std::uint64_t seed = 0; seed < 120; ++seed) {
            CAPTURE(seed);
            const Scene scene = generate_home(seed, {.furnished = seed % 2 == 0});
            REQUIRE(!scene.rooms.empty());
            for (std::size_t i = 0; i < scene.polygons.size(); ++i) {
                const Polygon& poly = scene.polygons[i];
                CAPTURE(i);
                const auto t =
                    triangulate_planar(poly.outer, poly.holes, poly.normal, poly.offset_m, "plane");
                CHECK(triangulated_area(t) == doctest::Approx(clipped_area(poly)).epsilon(1e-9));
            }
            const SceneMeshes meshes = triangulate(scene);
            double expected_clipped = 0, expected_unclipped = 0;
            for (const auto& poly : scene.polygons) {
                expected_clipped += clipped_area(poly);
                if (poly.semantic != SemanticClass::door && poly.semantic != SemanticClass::window)
                    expected_unclipped += polygon_area_m2(poly, false);
            }
            CHECK(mesh_area_m2(meshes.clipped) == doctest::Approx(expected_clipped).epsilon(1e-5));
            CHECK(mesh_area_m2(meshes.unclipped) ==
                  doctest::Approx(expected_unclipped).epsilon(1e-5));
            // Per room: holes cut out, door/window holes filled back, open passages left open.
            for (std::size_t r = 0; r < scene.rooms.size(); ++r) {
                double cut = 0, whole = 0;
                int open = 0, filled_tris = 0;
                for (int pi : scene.rooms[r].polygon_indices) {
                    const Polygon& poly = scene.polygons[std::size_t(pi)];
                    whole += polygon_area_m2(poly, false);
                    cut += polygon_area_m2(poly, true);
                    for (std::size_t h = 0; h < poly.holes.size(); ++h)
                        if (poly.hole_fill[h] >= 0)
                            cut += loop_area_m2(poly.holes[h]);
                        else
                            ++open;
                }
                const TriangleMesh room = room_mesh(scene, int(r), MeshKind::clipped);
                for (std::size_t t = 0; t < room.triangles.size(); ++t) {
                    CHECK(room.room[t] == int(r));
                    filled_tris += room.semantic[t] == SemanticClass::door ||
                                   room.semantic[t] == SemanticClass::window;
                }
                CHECK(mesh_area_m2(room) == doctest::Approx(cut).epsilon(1e-5));
                CHECK(mesh_area_m2(room_mesh(scene, int(r), MeshKind::unclipped)) ==
                      doctest::Approx(whole).epsilon(1e-5));
                if (open == 0)
                    CHECK(cut == doctest::Approx(whole).epsilon(1e-9));
            }
        }
    }
}
