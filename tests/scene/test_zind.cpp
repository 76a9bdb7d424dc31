// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <spvloc/scene.hpp>

using namespace spvloc::scene;
namespace fs = std::filesystem;

namespace {

const fs::path tour = fs::path(SPVLOC_TEST_DATA_DIR) / "scene" / "zind_tour" / "0001";

nlohmann::json tour_json() {
    std::ifstream in(tour / "zind_data.json");
    return nlohmann::json::parse(in);
}

} // namespace

TEST_SUITE("scene") {
    TEST_CASE("scene/zind: hand-made tour converts as the reference does") {
        const auto doc = tour_json();
        const auto floors = zind_floor_names(doc, "zind_data.json");
        REQUIRE(floors == std::vector<std::string>{"floor_01", "floor_02"});
        const ZindFloor f = convert_zind_floor(doc, "zind_data.json", "floor_01");
        const Scene& s = f.scene;
        // A and B are one complete room (ZInD's grouping, although their openings were
        // annotated 12 cm apart); C is its own room. Types follow the labels.
        REQUIRE(s.rooms.size() == 2);
        CHECK(s.rooms[0].type == "living room");
        CHECK(s.rooms[1].type == "bedroom");
        CHECK(convert_zind_floor(doc, "zind_data.json", "floor_02").scene.rooms[0].type ==
              "store room");
        double area = 0;
        for (std::size_t r = 0; r < s.rooms.size(); ++r)
            area += room_floor_area_m2(s, int(r));
        CHECK(area == doctest::Approx((4 * 2 + 4 * 1.5) * 1.5 * 1.5));
        int doors = 0, windows = 0, open_holes = 0;
        for (const auto& o : s.openings)
            (o.semantic == SemanticClass::door ? doors : windows)++;
        for (const auto& p : s.polygons)
            for (int fill : p.hole_fill)
                open_holes += fill < 0;
        CHECK(doors == 1); // annotated from A and from C: one door with a face in each
        CHECK(windows == 1);
        for (const auto& o : s.openings)
            CHECK(o.polygon_indices.size() == (o.semantic == SemanticClass::door ? 2u : 1u));
        CHECK(open_holes == 2); // the opening, cut into both partial rooms' walls
        // Ceiling height 1.8 units x 1.5 m; pano 0 at global (1, 1) -> mirrored x.
        CHECK(scene_bounds(s).max_m.z() == doctest::Approx(2.7));
        REQUIRE(s.panoramas.size() == 4);
        CHECK(s.panoramas[0].id == "floor_01_partial_room_00_pano_0");
        CHECK(s.panoramas[0].position_m.x() == doctest::Approx(-1.5));
        CHECK(s.panoramas[0].position_m.y() == doctest::Approx(1.5));
        CHECK(s.panoramas[0].position_m.z() == doctest::Approx(1.5));
        // Every camera lies in a room; rotated panos keep their global position.
        for (const auto& p : s.panoramas)
            CHECK(room_at(s, p.position_m.x(), p.position_m.y()) >= 0);
        CHECK(room_at(s, -4.5, 1.5) == 0); // room B, fused with A
        CHECK(room_at(s, -3.0, 4.0) == 1); // room C
        CHECK(f.panoramas[2].rotation_deg == doctest::Approx(90.0));
        // The door of A (global y = 2, x in [0.4, 0.9]) is a filled hole of A's wall.
        bool door_hole = false;
        for (const auto& p : s.polygons)
            for (std::size_t h = 0; h < p.holes.size(); ++h)
                if (p.hole_fill[h] >= 0 &&
                    s.polygons[std::size_t(p.hole_fill[h])].semantic == SemanticClass::door)
                    door_hole = std::abs(p.holes[h][0].y() - 3.0) < 1e-6;
        CHECK(door_hole);
        // Triangulates and survives an S3D round trip.
        CHECK(!home_mesh(s, MeshKind::clipped).triangles.empty());
        const fs::path dir = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "scene" / "zind_roundtrip";
        write_scene(s, dir);
        CHECK(read_scene(dir).rooms.size() == 2);
    }

    TEST_CASE("scene/zind: missing fields name the path and field") {
        auto doc = tour_json();
        doc["merger"]["floor_01"]["complete_room_1"]["partial_room_2"]["pano_3"].erase(
            "camera_height");
        std::string msg;
        try {
            (void)convert_zind_floor(doc, "tour.json", "floor_01");
        } catch (const spvloc::format_error& e) {
            msg = e.what();
        }
        CHECK(msg.find("tour.json") != std::string::npos);
        CHECK(msg.find("pano_3.camera_height") != std::string::npos);
        doc = tour_json();
        doc["scale_meters_per_coordinate"]["floor_02"] = nullptr;
        CHECK_THROWS_AS((void)convert_zind_floor(doc, "tour.json", "floor_02"),
                        spvloc::format_error);
    }

    TEST_CASE("scene/zind: what our reader would reject is refused, naming the field") {
        const std::string pano3 = "merger.floor_01.complete_room_1.partial_room_2.pano_3";
        auto refused = [](const nlohmann::json& doc, const std::string& floor) {
            try {
                (void)convert_zind_floor(doc, "tour.json", floor);
            } catch (const spvloc::format_error& e) {
                return std::string(e.what());
            }
            return std::string("nothing thrown");
        };
        for (double bad : {0.0, -1.5, 1e300}) {
            CAPTURE(bad);
            auto doc = tour_json();
            doc["scale_meters_per_coordinate"]["floor_01"] = bad;
            CHECK(refused(doc, "floor_01")
                      .find("tour.json: field 'scale_meters_per_coordinate."
                            "floor_01': scale") != std::string::npos);
            doc = tour_json();
            doc["merger"]["floor_01"]["complete_room_1"]["partial_room_2"]["pano_3"]
               ["floor_plan_transformation"]["scale"] = bad;
            CHECK(refused(doc, "floor_01").find(pano3 + ".floor_plan_transformation.scale") !=
                  std::string::npos);
        }
        auto vertices = [](nlohmann::json& doc) -> nlohmann::json& {
            return doc["merger"]["floor_01"]["complete_room_1"]["partial_room_2"]["pano_3"]
                      ["layout_raw"]["vertices"];
        };
        auto doc = tour_json();
        vertices(doc).insert(vertices(doc).begin() + 1, vertices(doc)[1]);
        CHECK(refused(doc, "floor_01").find(pano3 + ".layout_raw.vertices[2]': duplicate vertex") !=
              std::string::npos);
        doc = tour_json();
        std::swap(vertices(doc)[1], vertices(doc)[2]); // a bow tie
        CHECK(refused(doc, "floor_01")
                  .find(pano3 + ".layout_raw.vertices': layout: self-intersecting") !=
              std::string::npos);
        doc = tour_json();
        doc["merger"]["floor_01"]["complete_room_1"]["partial_room_2"]["pano_3"]["ceiling_height"] =
            -0.5;
        CHECK(refused(doc, "floor_01").find(pano3 + ".ceiling_height': ceiling at or below") !=
              std::string::npos);
        doc = tour_json();
        doc["merger"]["floor_02"]["complete_room_0"]["partial_room_0"]["pano_0"]["is_primary"] =
            false;
        CHECK(refused(doc, "floor_02").find("merger.floor_02': has no primary panorama") !=
              std::string::npos);
        doc = tour_json();
        doc["merger"] = nlohmann::json::object();
        CHECK_THROWS_WITH_AS((void)zind_floor_names(doc, "tour.json"),
                             doctest::Contains("field 'merger': has no floors"),
                             spvloc::format_error);
    }

    TEST_CASE("scene/zind: room labels map to Structured3D room types") {
        CHECK(s3d_room_type("Primary Bedroom") == "bedroom");
        CHECK(s3d_room_type("half bath") == "bathroom");
        CHECK(s3d_room_type("bedroom closet") == "store room");
        CHECK(s3d_room_type("hallway") == "corridor");
        CHECK(s3d_room_type("family room") == "living room");
        CHECK(s3d_room_type("dining room") == "dining room");
        CHECK(s3d_room_type("laundry") == "laundry room");
        CHECK(s3d_room_type("garden") == "garden"); // not "den"
        CHECK(s3d_room_type("den") == "study");
        CHECK(s3d_room_type("room") == "undefined");
        CHECK(s3d_room_type("") == "undefined");
    }

    TEST_CASE("scene/zind: an image path outside the tour folder is refused, naming the field") {
        CHECK(is_inside_tour("panos/a.jpg"));
        CHECK(is_inside_tour("./panos/a..b.jpg"));
        CHECK_FALSE(is_inside_tour(""));
        CHECK_FALSE(is_inside_tour("/etc/passwd"));
        CHECK_FALSE(is_inside_tour("../other/panos/a.jpg"));
        CHECK_FALSE(is_inside_tour("panos/../../a.jpg"));
        for (const char* bad : {"/tmp/a.png", "panos/../../a.png"}) {
            auto doc = tour_json();
            doc["merger"]["floor_01"]["complete_room_1"]["partial_room_2"]["pano_3"]["image_path"] =
                bad;
            CHECK_THROWS_WITH_AS((void)convert_zind_floor(doc, "tour.json", "floor_01"),
                                 doctest::Contains("pano_3.image_path"), spvloc::format_error);
        }
    }

    TEST_CASE("scene/zind: panorama yaw re-rotation shifts columns") {
        // 4 columns of one row, values 0, 10, 20, 30; +90 degrees shifts by one column.
        const std::vector<std::uint8_t> in{0, 10, 20, 30};
        CHECK(rotate_panorama_yaw(in.data(), 4, 1, 1, 90.0) ==
              std::vector<std::uint8_t>{30, 0, 10, 20});
        CHECK(rotate_panorama_yaw(in.data(), 4, 1, 1, -90.0) ==
              std::vector<std::uint8_t>{10, 20, 30, 0});
        CHECK(rotate_panorama_yaw(in.data(), 4, 1, 1, 45.0) ==
              std::vector<std::uint8_t>{15, 5, 15, 25});
    }
}
