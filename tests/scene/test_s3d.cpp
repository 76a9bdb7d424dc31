// SPDX-License-Identifier: Apache-2.0
#include <filesystem>
#include <fstream>
#include <string>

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

    TEST_CASE("scene/synth: deterministic per seed and within the requested ranges") {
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
}
