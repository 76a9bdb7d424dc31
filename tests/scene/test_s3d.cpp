// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <spvloc/scene.hpp>

#include "scene/scene_compare.hpp"

using namespace spvloc::scene;
namespace fs = std::filesystem;

namespace {

const fs::path data_dir = fs::path(SPVLOC_TEST_DATA_DIR) / "scene";
const fs::path out_dir = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "scene";

/// The message of the spvloc::error `fn` throws, or "" when it throws nothing.
template <class F> std::string error_of(F&& fn) {
    try {
        fn();
    } catch (const spvloc::error& e) {
        return e.what();
    }
    return {};
}

nlohmann::json small_annotation() {
    std::ifstream in(data_dir / "two_rooms" / "annotation_3d.json");
    return nlohmann::json::parse(in);
}

/// A plane of a hand-made annotation: type, normal, offset (mm) and loops of junction indices.
struct PlaneSpec {
    std::string type;
    Eigen::Vector3d normal;
    double offset_mm;
    std::vector<std::vector<int>> loops;
};

/// A Structured3D annotation_3d.json document from junctions (mm), planes and semantics
/// (type, ID, plane indices); lines are the loops' edges, shared between planes.
nlohmann::json
annotation_of(const std::vector<Eigen::Vector3d>& junctions_mm,
              const std::vector<PlaneSpec>& planes,
              const std::vector<std::tuple<std::string, int, std::vector<int>>>& semantics) {
    using nlohmann::json;
    json doc;
    for (std::size_t j = 0; j < junctions_mm.size(); ++j)
        doc["junctions"].push_back(
            {{"ID", j},
             {"coordinate", {junctions_mm[j].x(), junctions_mm[j].y(), junctions_mm[j].z()}}});
    std::map<std::pair<int, int>, int> line_of;
    std::vector<std::vector<int>> plane_lines(planes.size());
    for (std::size_t p = 0; p < planes.size(); ++p)
        for (const auto& loop : planes[p].loops)
            for (std::size_t k = 0; k < loop.size(); ++k) {
                const auto key = std::minmax(loop[k], loop[(k + 1) % loop.size()]);
                plane_lines[p].push_back(line_of.emplace(key, int(line_of.size())).first->second);
            }
    for (std::size_t p = 0; p < planes.size(); ++p) {
        const PlaneSpec& plane = planes[p];
        doc["planes"].push_back({{"ID", p},
                                 {"type", plane.type},
                                 {"normal", {plane.normal.x(), plane.normal.y(), plane.normal.z()}},
                                 {"offset", plane.offset_mm}});
        json row = json::array();
        for (std::size_t l = 0; l < line_of.size(); ++l)
            row.push_back(std::count(plane_lines[p].begin(), plane_lines[p].end(), int(l)) ? 1 : 0);
        doc["planeLineMatrix"].push_back(row);
    }
    doc["lineJunctionMatrix"] = json::array();
    std::vector<std::pair<int, int>> lines(line_of.size());
    for (const auto& [ends, l] : line_of)
        lines[std::size_t(l)] = ends;
    for (const auto& [a, b] : lines) {
        json row = json(std::vector<int>(junctions_mm.size(), 0));
        row[std::size_t(a)] = row[std::size_t(b)] = 1;
        doc["lineJunctionMatrix"].push_back(row);
    }
    for (const auto& [type, id, plane_ids] : semantics)
        doc["semantics"].push_back({{"type", type}, {"ID", id}, {"planeID", plane_ids}});
    return doc;
}

} // namespace

TEST_SUITE("scene") {
    TEST_CASE("scene/s3d: hand-made two-room annotation parses as the reference does") {
        const Scene s = read_scene(data_dir / "two_rooms");
        REQUIRE(s.rooms.size() == 2);
        CHECK(s.rooms[0].type == "living room");
        CHECK(s.openings.size() == 1);
        CHECK(s.openings[0].semantic == SemanticClass::door);
        // The shared wall of room 0 carries the door as a filled hole.
        int walls_with_holes = 0;
        for (const auto& p : s.polygons)
            if (!p.holes.empty()) {
                ++walls_with_holes;
                CHECK(p.hole_fill[0] == s.openings[0].polygon_indices[0]);
            }
        CHECK(walls_with_holes == 2);
        CHECK(room_floor_area_m2(s, 0) == doctest::Approx(12.0));
        CHECK(room_at(s, 1.0, 1.0) == 0);
        CHECK(room_at(s, 5.0, 1.0) == 1);
        CHECK(room_at(s, 9.0, 1.0) == -1);
        REQUIRE(s.panoramas.size() == 1);
        CHECK(s.panoramas[0].position_m.z() == doctest::Approx(1.5));
        CHECK(!s.panoramas[0].rgb_path_full.empty());
        CHECK(s.panoramas[0].rgb_path_empty.empty());
        const TriangleMesh room0 = room_mesh(s, 0, MeshKind::clipped);
        int door_tris = 0;
        for (auto c : room0.semantic)
            door_tris += c == SemanticClass::door;
        CHECK(door_tris == 2);
        CHECK(room_mesh(s, 0, MeshKind::unclipped).triangles.size() == 2 + 2 + 4 * 2);
    }

    TEST_CASE("scene/s3d: real-data polygon patterns load as the dataset means them") {
        // One 4 x 3 x 2.8 m room with Structured3D's patterns (scene_03262, planes 26/31/37):
        // the y = 0 wall has an opening across its whole width from the floor up to 2.0 m, its
        // corners jittered by 1e-4 mm, so that the hole shares the boundary's bottom edge; the
        // x = 4 m wall has a collinear vertex 1e-4 mm off its bottom edge and a duplicate
        // vertex (two junctions at one position).
        const std::vector<Eigen::Vector3d> j{
            {0, 0, 0},
            {4000, 0, 0},
            {4000, 3000, 0},
            {0, 3000, 0}, // 0-3 floor
            {0, 0, 2800},
            {4000, 0, 2800},
            {4000, 3000, 2800},
            {0, 3000, 2800}, // 4-7 ceiling
            {0.0000557, 0.0001, 0},
            {3999.9999443, -0.0001, 0}, // 8-11 opening
            {3999.9999443, -0.0001, 2000},
            {0.0000557, 0.0001, 2000},
            {4000.0001, 1500, 0},
            {4000, 3000, 0}}; // 12 collinear jitter, 13 duplicate of 2
        const std::vector<PlaneSpec> planes{{"floor", {0, 0, 1}, 0, {{0, 1, 2, 3}}},
                                            {"ceiling", {0, 0, -1}, 2800, {{4, 5, 6, 7}}},
                                            {"wall", {0, 1, 0}, 0, {{0, 1, 5, 4}, {8, 9, 10, 11}}},
                                            {"door", {0, 1, 0}, 0, {{8, 9, 10, 11}}},
                                            {"wall", {-1, 0, 0}, 4000, {{1, 12, 2, 13, 6, 5}}},
                                            {"wall", {0, -1, 0}, 3000, {{2, 3, 7, 6}}},
                                            {"wall", {1, 0, 0}, 0, {{3, 0, 4, 7}}}};
        const fs::path dir = out_dir / "real_patterns";
        fs::create_directories(dir);
        std::ofstream(dir / "annotation_3d.json")
            << annotation_of(j, planes, {{"living room", 0, {0, 1, 2, 4, 5, 6}}, {"door", 1, {3}}})
                   .dump();
        const Scene s = read_scene(dir);
        REQUIRE(s.polygons.size() == 7);
        CHECK(s.polygons[2].hole_fill == std::vector<int>{3});
        auto area = [&](int p) { // of the polygon's triangulation
            const Polygon& poly = s.polygons[std::size_t(p)];
            const auto t =
                triangulate_planar(poly.outer, poly.holes, poly.normal, poly.offset_m, "");
            double sum = 0;
            for (const auto& [a, b, c] : t.triangles)
                sum += 0.5 *
                       (t.vertices[b] - t.vertices[a]).cross(t.vertices[c] - t.vertices[a]).norm();
            return sum;
        };
        CHECK(area(2) == doctest::Approx(4.0 * 0.8).epsilon(1e-6)); // the strip above the opening
        CHECK(area(4) == doctest::Approx(3.0 * 2.8).epsilon(1e-6));
        // The room as a reference panorama sees it: the opening filled with its door.
        CHECK(mesh_area_m2(room_mesh(s, 0, MeshKind::clipped)) ==
              doctest::Approx(12 + 12 + 3.2 + 8.0 + 8.4 + 11.2 + 8.4).epsilon(1e-6));
        CHECK(room_at(s, 2.0, 1.5) == 0);
    }

    TEST_CASE("scene/s3d: S3D -> Scene -> S3D -> Scene is the identity") {
        SUBCASE("hand-made annotation") {
            const Scene a = read_scene(data_dir / "two_rooms");
            write_scene(a, out_dir / "roundtrip_two_rooms");
            const Scene b = read_scene(out_dir / "roundtrip_two_rooms");
            CHECK(testing::scene_difference(a, b) == "");
        }
        SUBCASE("generated homes") {
            for (std::uint64_t seed : {1u, 7u, 12u, 33u}) {
                CAPTURE(seed);
                const Scene generated = generate_home(seed, {.furnished = true});
                const fs::path dir = out_dir / ("roundtrip_" + std::to_string(seed));
                write_scene(generated, dir);
                const Scene a = read_scene(dir);
                CHECK(testing::scene_difference(generated, a) == "");
                write_scene(a, dir);
                const Scene b = read_scene(dir);
                CHECK(testing::scene_difference(a, b) == "");
            }
        }
    }

    TEST_CASE("scene/s3d: bad input gives a one-line error naming the path and field") {
        fs::create_directories(out_dir);
        auto write = [&](const std::string& name, const std::string& text) {
            const fs::path p = out_dir / name;
            std::ofstream(p) << text;
            return p;
        };
        auto check_error = [&](const fs::path& p, const std::string& field) {
            const std::string msg = error_of([&] { (void)read_scene(p); });
            CAPTURE(msg);
            CHECK(msg.find(p.string()) != std::string::npos);
            CHECK(msg.find(field) != std::string::npos);
            CHECK(msg.find('\n') == std::string::npos);
        };
        SUBCASE("malformed JSON") {
            check_error(write("bad_syntax.json", "{\"junctions\": [1, 2"), "malformed JSON");
        }
        SUBCASE("not a scene") {
            check_error(write("not_scene.json", "{\"hello\": 1}"), "not a Structured3D");
        }
        SUBCASE("missing field") {
            auto doc = small_annotation();
            doc["planes"][2].erase("offset");
            check_error(write("missing.json", doc.dump()), "planes[2].offset");
        }
        SUBCASE("wrong type") {
            auto doc = small_annotation();
            doc["junctions"][3]["coordinate"] = "x";
            check_error(write("wrong_type.json", doc.dump()), "junctions[3].coordinate");
        }
        SUBCASE("plane index out of range") {
            auto doc = small_annotation();
            doc["semantics"][0]["planeID"].push_back(999);
            check_error(write("range.json", doc.dump()), "semantics[0].planeID");
        }
        SUBCASE("line with one junction") {
            auto doc = small_annotation();
            auto& row = doc["lineJunctionMatrix"][0];
            for (auto& v : row)
                v = 0;
            row[0] = 1;
            check_error(write("line.json", doc.dump()), "lineJunctionMatrix[0]");
        }
        SUBCASE("matrix shape") {
            auto doc = small_annotation();
            doc["planeLineMatrix"].erase(0);
            check_error(write("shape.json", doc.dump()), "planeLineMatrix");
        }
        SUBCASE("non-planar polygon") {
            auto doc = small_annotation();
            doc["planes"][0]["offset"] = 500.0; // the floor at z = 0 no longer lies on it
            check_error(write("nonplanar.json", doc.dump()), "planes[0]");
        }
        SUBCASE("self-intersecting polygon") {
            auto doc = small_annotation();
            // Move one door corner across the opposite side: the loop becomes a bow tie.
            doc["junctions"][0]["coordinate"] = {4000.0, 2500.0, 500.0};
            check_error(write("bowtie.json", doc.dump()), "self-intersecting");
        }
        SUBCASE("degenerate polygon") {
            auto doc = small_annotation();
            // Collapse the door to a segment: zero area.
            for (int j : {2, 3})
                doc["junctions"][j]["coordinate"][2] = 0.0;
            check_error(write("degenerate.json", doc.dump()), "degenerate");
        }
        SUBCASE("missing folder and folder without annotation") {
            check_error(out_dir / "does_not_exist", "no such file");
            fs::create_directories(out_dir / "empty_folder");
            check_error(out_dir / "empty_folder", "annotation_3d.json");
        }
    }

    TEST_CASE("scene/home_generator: deterministic per seed and within the requested ranges") {
        const Scene a = generate_home(42, {.furnished = true});
        const Scene b = generate_home(42, {.furnished = true});
        CHECK(testing::scene_difference(a, b, 0.0) == "");
        int rotated = 0, non_rect = 0, open_passages = 0, french = 0;
        for (std::uint64_t seed = 0; seed < 60; ++seed) {
            const Scene s = generate_home(seed, {.furnished = true});
            CHECK(s.rooms.size() >= 1);
            CHECK(s.rooms.size() <= 10);
            const Bounds bounds = scene_bounds(s);
            const double h = bounds.max_m.z() - bounds.min_m.z();
            CHECK(h >= 2.3 - 1e-9);
            CHECK(h <= 3.2 + 1e-9);
            for (const auto& room : s.rooms) {
                non_rect += room.floor_xy.size() > 4;
                bool axis = true;
                for (std::size_t k = 0; k < room.floor_xy.size(); ++k) {
                    const Eigen::Vector2d d =
                        room.floor_xy[(k + 1) % room.floor_xy.size()] - room.floor_xy[k];
                    axis = axis && (std::abs(d.x()) < 1e-9 || std::abs(d.y()) < 1e-9);
                }
                rotated += !axis;
            }
            for (const auto& pano : s.panoramas) {
                CHECK(room_at(s, pano.position_m.x(), pano.position_m.y()) >= 0);
                CHECK(pano.position_m.z() >= 1.2);
                CHECK(pano.position_m.z() <= 1.8);
            }
            for (const auto& box : s.objects)
                CHECK(room_at(s, box.centroid_m.x(), box.centroid_m.y()) >= 0);
            for (const auto& p : s.polygons)
                for (std::size_t h2 = 0; h2 < p.holes.size(); ++h2) {
                    open_passages += p.hole_fill[h2] < 0;
                    if (p.hole_fill[h2] >= 0 &&
                        s.polygons[std::size_t(p.hole_fill[h2])].semantic ==
                            SemanticClass::window &&
                        std::abs(p.holes[h2][0].z()) < 1e-9)
                        ++french;
                }
        }
        CHECK(rotated > 0);
        CHECK(non_rect > 0);
        CHECK(open_passages > 0);
        CHECK(french > 0);
    }

    TEST_CASE("scene/home_generator: the plain finish redraws materials only, deterministically") {
        const Scene original = generate_home(7, {.furnished = true});
        Scene a = original, b = original;
        apply_plain_finish(a, 7);
        apply_plain_finish(b, 7);
        // Geometry, openings, panoramas and lights are untouched.
        CHECK(testing::scene_difference(a, original, 0.0) == "appearance defaults");
        Scene materials_back = a;
        materials_back.appearance.wall_default = original.appearance.wall_default;
        materials_back.appearance.floor_default = original.appearance.floor_default;
        materials_back.appearance.ceiling_default = original.appearance.ceiling_default;
        materials_back.appearance.door = original.appearance.door;
        materials_back.appearance.rooms = original.appearance.rooms;
        CHECK(testing::scene_difference(materials_back, original, 0.0) == "");
        REQUIRE(a.appearance.lights.size() == original.appearance.lights.size());
        REQUIRE(a.appearance.rooms.size() == a.rooms.size());
        int light_walls = 0, rooms = 0, painted_doors = 0, homes = 0;
        for (std::uint64_t seed = 0; seed < 40; ++seed, ++homes) {
            Scene s = generate_home(seed);
            apply_plain_finish(s, seed);
            painted_doors += s.appearance.door.kind == "paint";
            for (std::size_t r = 0; r < s.rooms.size(); ++r) {
                const RoomAppearance& ra = s.appearance.for_room(s.rooms[r].id);
                CHECK(ra.room_id == s.rooms[r].id);
                CHECK(ra.wall.kind == "paint");
                light_walls += ra.wall.albedo.minCoeff() > 0.75f;
                ++rooms;
                CHECK(ra.ceiling.albedo.minCoeff() > 0.9f);
                if (s.rooms[r].type == "bathroom" || s.rooms[r].type == "kitchen")
                    CHECK(ra.floor.kind == "tile");
            }
        }
        CHECK(painted_doors == homes);
        CHECK(light_walls == rooms);
        // Same seed, same materials; another seed, others.
        for (std::size_t r = 0; r < a.appearance.rooms.size(); ++r) {
            CHECK(a.appearance.rooms[r].wall.albedo == b.appearance.rooms[r].wall.albedo);
            CHECK(a.appearance.rooms[r].floor.albedo == b.appearance.rooms[r].floor.albedo);
        }
        Scene c = original;
        apply_plain_finish(c, 8);
        CHECK(c.appearance.rooms[0].floor.albedo != a.appearance.rooms[0].floor.albedo);
    }
}
