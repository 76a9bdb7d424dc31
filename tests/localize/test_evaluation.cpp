// SPDX-License-Identifier: Apache-2.0
/// @file Evaluation on hand-made estimates: a fake localizer answers a hand-written test set and
/// the report must hold the exact recalls, medians, top-3 recalls, room split and chance level;
/// plus the
/// test-set CSV reader's errors and the JSON report's keys.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <string>

#include <Eigen/Geometry>
#include <doctest/doctest.h>

#include <spvloc/data/test_set_generation.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/localize/evaluation.hpp>

namespace {

namespace fs = std::filesystem;
using spvloc::data::TestSet;
using spvloc::geometry::Pose;

void write_file(const fs::path& path, const std::string& text) {
    fs::create_directories(path.parent_path());
    std::ofstream(path, std::ios::binary) << text;
}

const std::string header = "path,furniture,fov,yaw,pitch,roll,pitch_range,roll_range,x,y,z,scene\n";

/// A test-set folder with the given CSV body; every row's image is an 8×8 grey PNG whose value
/// is the row index, so the fake localizer knows which query it sees.
fs::path make_test_set(const std::string& name, const std::string& rows,
                       const std::string& roll_axis = "corrected") {
    const fs::path dir = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "evaluation" / name;
    fs::remove_all(dir);
    write_file(dir / "testset.csv", header + rows);
    write_file(dir / "testset.json",
               R"({"format": "spvloc-testset", "version": 1, "roll_axis": ")" + roll_axis +
                   R"(", "image_size": 8})");
    const auto queries =
        spvloc::data::parse_test_set_csv(spvloc::io::parse_csv(header + rows, "rows"), "rows");
    for (std::size_t i = 0; i < queries.size(); ++i) {
        spvloc::io::Image img = spvloc::io::make_image(8, 8, 3);
        std::fill(img.pixels.begin(), img.pixels.end(), std::uint8_t(i));
        fs::create_directories(dir / queries[i].path);
        spvloc::io::write_image((dir / queries[i].path / "rgb_rawlight.png").string(), img);
    }
    return dir;
}

/// Rotation by `deg` about world z applied to a pose (changes its yaw by `deg`).
Pose turned(const Pose& p, double deg, const Eigen::Vector3d& axis_world) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(spvloc::deg_to_rad(deg), axis_world).matrix();
    return {r * p.rotation(), p.position_m()};
}

/// Answers each query with hand-made estimates relative to its ground truth. Its rooms are
/// 2.5 m wide strips along x (room k holds x in [2.5 k, 2.5 k + 2.5)).
struct FakeLocalizer {
    const TestSet* set = nullptr;
    std::map<fs::path, std::vector<Eigen::Vector3d>> references;
    std::vector<fs::path> prepared;
    std::vector<double> fovs_rad;

    std::vector<Eigen::Vector3d> prepare(const fs::path& scene) {
        prepared.push_back(scene);
        return references.at(scene);
    }

    std::vector<Pose> localize(const spvloc::io::Image& image, double fov_rad) {
        fovs_rad.push_back(fov_rad);
        const std::size_t i = image.pixels.at(0);
        const Pose gt = spvloc::data::ground_truth_pose(set->queries.at(i), set->roll_axis);
        const Eigen::Vector3d p = gt.position_m();
        switch (i) {
        case 0: // 5 cm off in x, exact rotation
            return {gt.with_position(p + Eigen::Vector3d(0.05, 0, 0))};
        case 1: // 30 cm too high (0 in 2-D), turned 20° about world z (20° yaw error)
            return {turned(gt, 20.0, Eigen::Vector3d::UnitZ())
                        .with_position(p + Eigen::Vector3d(0, 0, 0.3))};
        case 2: // 60 cm off, pitched 40° about the camera's (horizontal) right axis: no yaw error
            return {turned(gt, 40.0, gt.right()).with_position(p + Eigen::Vector3d(0.6, 0, 0))};
        case 3: // top-1 3 m off; the second estimate 40 cm off; the third 0 in 2-D
            return {gt.with_position(p + Eigen::Vector3d(3, 0, 0)),
                    gt.with_position(p + Eigen::Vector3d(0.4, 0, 0)),
                    gt.with_position(p + Eigen::Vector3d(0, 0, 0.9)),
                    gt.with_position(p)}; // a fourth estimate is ignored by top-3
        default:                          // no estimate at all
            return {};
        }
    }

    int room_at(double x_m, double /*y_m*/) const { return int(std::floor(x_m / 2.5)); }
};
static_assert(spvloc::localize::EvaluationBackend<FakeLocalizer>);

/// Five queries, FakeLocalizer's cases 0–4, alternating between scenes A and B; A's queries
/// stand at (1000, 2000, 1500) mm.
const std::string hand_made_rows = "A/q0,full,90,30,0,0,0,0,1000,2000,1500,../sceneA\n"
                                   "B/q1,full,60,-45,5,-3,10,10,5000,2000,1600,../sceneB\n"
                                   "A/q2,empty,90,100,8,0,10,10,1000,2000,1500,../sceneA\n"
                                   "B/q3,full,120,0,0,0,0,0,5000,2000,1600,../sceneB\n"
                                   "A/q4,full,90,-170,0,0,0,0,1000,2000,1500,../sceneA\n";

} // namespace

TEST_SUITE("localize") {
    TEST_CASE("evaluation: hand-made estimates give the exact table") {
        const fs::path dir = make_test_set("hand_made", hand_made_rows);
        const TestSet set = spvloc::data::read_test_set(dir);
        REQUIRE(set.queries.size() == 5);
        CHECK(set.roll_axis == spvloc::geometry::RollAxis::corrected);
        CHECK(set.image_size == 8);

        const fs::path scene_a = (dir / "../sceneA").lexically_normal();
        const fs::path scene_b = (dir / "../sceneB").lexically_normal();
        FakeLocalizer fake;
        fake.set = &set;
        // Chance level: A's only reference is 0.5 m from its queries, B's is 2 m away.
        fake.references[scene_a] = {Eigen::Vector3d(1.5, 2.0, 1.5)};
        fake.references[scene_b] = {Eigen::Vector3d(7.0, 2.0, 1.6)};
        std::vector<std::size_t> progress;
        spvloc::localize::EvaluationOptions options;
        options.progress = [&](std::size_t done, std::size_t total) {
            CHECK(total == 5);
            progress.push_back(done);
        };
        const auto report = spvloc::localize::evaluate_test_set(set, fake, options);

        CHECK(fake.prepared == std::vector<fs::path>{scene_a, scene_b}); // each scene once
        CHECK(progress == std::vector<std::size_t>{1, 2, 3, 4, 5});
        REQUIRE(fake.fovs_rad.size() == 5);
        CHECK(fake.fovs_rad[0] == doctest::Approx(spvloc::deg_to_rad(90))); // q0
        CHECK(fake.fovs_rad[3] == doctest::Approx(spvloc::deg_to_rad(60))); // q1 (scene B first)
        CHECK(report.query_count == 5);
        CHECK(report.scene_count == 2);

        // 6-D: terr = 0.05, 0.3, 0.6, 3, ∞ m; rerr = 0, 20, 40, 0, ∞ deg.
        const auto& t6 = report.pose_6d.top1;
        CHECK(t6.recall_10cm == doctest::Approx(0.2));
        CHECK(t6.recall_25cm == doctest::Approx(0.2));
        CHECK(t6.recall_50cm == doctest::Approx(0.4));
        CHECK(t6.recall_1m == doctest::Approx(0.6));
        CHECK(t6.recall_1m_30deg == doctest::Approx(0.4));
        CHECK(report.pose_6d.top3_recall_1m == doctest::Approx(0.8));
        CHECK(t6.median_terr_cm == doctest::Approx(30.0));
        CHECK(t6.median_rerr_deg == doctest::Approx(20.0));
        // 2-D: terr = 0.05, 0, 0.6, 3, ∞ m; yaw = 0, 20, 0, 0, ∞ deg.
        const auto& t2 = report.pose_2d.top1;
        CHECK(t2.recall_10cm == doctest::Approx(0.4));
        CHECK(t2.recall_25cm == doctest::Approx(0.4));
        CHECK(t2.recall_50cm == doctest::Approx(0.4));
        CHECK(t2.recall_1m == doctest::Approx(0.6));
        CHECK(t2.recall_1m_30deg == doctest::Approx(0.6));
        CHECK(report.pose_2d.top3_recall_1m == doctest::Approx(0.8));
        CHECK(t2.median_terr_cm == doctest::Approx(5.0));
        CHECK(t2.median_rerr_deg == doctest::Approx(0.0).epsilon(1e-9));
        // Chance: the three queries of A are within 1 m of A's reference, B's two are not.
        CHECK(report.chance_recall_1m == doctest::Approx(0.6));
        // Rooms: q0–q2 stay in their room; q3's top-1 (x + 3 m) is in another room, its third
        // estimate 0 m off in 2-D; q4 has no estimate.
        CHECK(report.rooms.room_recall == doctest::Approx(0.6));
        CHECK(report.rooms.other_room == doctest::Approx(0.4));
        CHECK(report.rooms.other_room_top3 == doctest::Approx(0.2));
        CHECK(report.rooms.same_room == 0.0);
        CHECK(report.rooms.same_room_top3 == 0.0);
        CHECK(report.references_per_scene == doctest::Approx(1.0));
        // Per scene: A holds q0 (5 cm), q2 (60 cm) and q4 (none); B holds q1 (30 cm) and q3 (3 m,
        // its second estimate 40 cm). Each has one reference, in room 0 (A) and room 2 (B).
        REQUIRE(report.scenes.size() == 2);
        CHECK(report.scenes[0].scene == "sceneA");
        CHECK(report.scenes[0].queries == 3);
        CHECK(report.scenes[0].references == 1);
        CHECK(report.scenes[0].rooms == 1);
        CHECK(report.scenes[0].recall_1m == doctest::Approx(2.0 / 3.0));
        CHECK(report.scenes[0].top3_recall_1m == doctest::Approx(2.0 / 3.0));
        CHECK(report.scenes[1].scene == "sceneB");
        CHECK(report.scenes[1].queries == 2);
        CHECK(report.scenes[1].recall_1m == doctest::Approx(0.5));
        CHECK(report.scenes[1].top3_recall_1m == doctest::Approx(1.0));
        CHECK(report.queries_per_s > 0.0);
        CHECK(report.prepare_s_per_scene >= 0.0);

        SUBCASE("the JSON report has exactly the documented keys") {
            const auto j = spvloc::localize::report_json(report);
            std::set<std::string> keys;
            for (const auto& [k, v] : j.items())
                keys.insert(k);
            CHECK(keys == std::set<std::string>{"n", "6d", "2d", "rooms", "chance_recall_1m",
                                                "references_per_scene", "queries_per_s",
                                                "prepare_s_per_scene", "scenes", "queries"});
            // Per query, in test-set order: its estimates' errors; a fake knows no signals.
            REQUIRE(j["queries"].size() == 5);
            CHECK(j["queries"][0]["query"] == "A/q0");
            CHECK(j["queries"][0]["confidence"].is_null());
            REQUIRE(j["queries"][3]["estimates"].size() == 4);
            CHECK(j["queries"][3]["estimates"][1]["terr_m"].get<double>() == doctest::Approx(0.4));
            CHECK(j["queries"][3]["estimates"][0]["score"].is_null());
            CHECK(j["queries"][4]["estimates"].empty());
            REQUIRE(j["scenes"].size() == 2);
            std::set<std::string> scene_keys;
            for (const auto& [k, v] : j["scenes"][1].items())
                scene_keys.insert(k);
            CHECK(scene_keys == std::set<std::string>{"scene", "queries", "references", "rooms",
                                                      "recall_1m", "top3_recall_1m"});
            CHECK(j["scenes"][1]["scene"] == "sceneB");
            CHECK(j["scenes"][1]["top3_recall_1m"].get<double>() == doctest::Approx(1.0));
            std::set<std::string> room_keys;
            for (const auto& [k, v] : j["rooms"].items())
                room_keys.insert(k);
            CHECK(room_keys == std::set<std::string>{"room_recall", "other_room", "other_room_top3",
                                                     "same_room", "same_room_top3"});
            CHECK(j["rooms"]["other_room_top3"].get<double>() == doctest::Approx(0.2));
            for (const char* kind : {"6d", "2d"}) {
                std::set<std::string> inner;
                for (const auto& [k, v] : j[kind].items())
                    inner.insert(k);
                CHECK(inner == std::set<std::string>{"recall_10cm", "recall_25cm", "recall_50cm",
                                                     "recall_1m", "recall_1m_30deg",
                                                     "top3_recall_1m", "median_terr_cm",
                                                     "median_rerr_deg"});
            }
            CHECK(j["n"] == 5);
            CHECK(j["6d"]["recall_1m_30deg"].get<double>() == doctest::Approx(0.4));
            CHECK(j["2d"]["median_terr_cm"].get<double>() == doctest::Approx(5.0));
            CHECK(j["chance_recall_1m"].get<double>() == doctest::Approx(0.6));
        }
        SUBCASE("the text table shows both rows in percent") {
            const std::string text = spvloc::localize::format_report(report);
            CHECK(text.find("5 queries in 2 scene(s)") != std::string::npos);
            CHECK(text.find("6D        30.00         20.00      20.00") != std::string::npos);
            CHECK(text.find("2D         5.00          0.00      40.00") != std::string::npos);
            CHECK(text.find("1m recall 60.00 %") != std::string::npos);
            CHECK(text.find(
                      "rooms: top-1 in the right room 60.00 %; 2D failures in another room "
                      "40.00 % (20.00 % fixed in the top 3), in the right room 0.00 % (0.00 %)") !=
                  std::string::npos);
            CHECK(text.find("1.0 references per scene") != std::string::npos);
        }
    }

    /// FakeLocalizer's estimates with a confidence (0.9 for the first three queries, 0.2 for the
    /// others) and a score per estimate.
    struct ConfidentLocalizer : FakeLocalizer {
        spvloc::localize::RankedEstimates localize(const spvloc::io::Image& image, double fov_rad) {
            spvloc::localize::RankedEstimates r{FakeLocalizer::localize(image, fov_rad)};
            for (std::size_t k = 0; k < r.poses.size(); ++k)
                r.signals.push_back(
                    {0.5 - 0.1 * double(k), std::numeric_limits<double>::quiet_NaN(), 0.8});
            r.confidence = image.pixels.at(0) < 3 ? 0.9 : 0.2;
            r.features = {1.0, 0.25, 0.5};
            return r;
        }
    };
    static_assert(spvloc::localize::EvaluationBackend<ConfidentLocalizer>);

    TEST_CASE("evaluation: records keep the signals; confidences are scored for calibration") {
        const fs::path dir = make_test_set("confident", hand_made_rows);
        const TestSet set = spvloc::data::read_test_set(dir);
        ConfidentLocalizer fake;
        fake.set = &set;
        fake.references[(dir / "../sceneA").lexically_normal()] = {Eigen::Vector3d(1.5, 2.0, 1.5)};
        fake.references[(dir / "../sceneB").lexically_normal()] = {Eigen::Vector3d(7.0, 2.0, 1.6)};
        const auto report = spvloc::localize::evaluate_test_set(set, fake);
        // Hits (3-D < 1 m): q0, q1, q2; q3 is 3 m off, q4 has no estimate.
        REQUIRE(report.records.size() == 5);
        CHECK(report.records[0].hit());
        CHECK_FALSE(report.records[3].hit());
        CHECK_FALSE(report.records[4].hit());
        CHECK(report.records[3].estimates[1].signals.score == doctest::Approx(0.4));
        CHECK(report.records[3].features.margin3 == 0.5);
        // Confidence 0.9 for three hits, 0.2 for two misses: ECE = 3/5·0.1 + 2/5·0.2, AUROC 1.
        REQUIRE(report.calibration);
        CHECK(report.calibration->ece == doctest::Approx(0.14));
        CHECK(report.calibration->auroc == doctest::Approx(1.0));
        const auto j = spvloc::localize::report_json(report);
        CHECK(j["calibration"]["ece"].get<double>() == doctest::Approx(0.14));
        CHECK(j["calibration"]["bins"].size() == 10);
        CHECK(j["calibration"]["bins"][9]["count"] == 3);
        CHECK(j["queries"][1]["confidence"].get<double>() == doctest::Approx(0.9));
        CHECK(j["queries"][1]["estimates"][0]["refined_score"].is_null());
        CHECK(j["queries"][1]["estimates"][0]["verification"].get<double>() ==
              doctest::Approx(0.8));
        CHECK(spvloc::localize::format_report(report).find("ECE 0.140, AUROC 1.000") !=
              std::string::npos);
    }

    TEST_CASE("evaluation: the room split of the failures") {
        using spvloc::localize::QueryRooms;
        const Pose gt;
        const auto at = [](double x) { return Pose(Eigen::Matrix3d::Identity(), {x, 0, 0}); };
        const std::vector<std::vector<Pose>> estimates{
            {at(0.5)},                   // within 1 m, in another room (across a wall)
            {at(2.0), at(0.2)},          // right room, 2 m off; the second estimate fixes it
            {at(3.0), at(5.0), at(4.0)}, // right room, nothing in the top 3 fixes it
            {at(6.0), at(7.0), at(8.0), at(0.0)}, // another room; the fourth does not count
            {at(9.0), at(0.9)},                   // another room; the second fixes it
            {at(0.0)},                            // within 1 m; the truth is in no room
        };
        const std::vector<Pose> truth(estimates.size(), gt);
        const std::vector<QueryRooms> rooms{{0, 1}, {0, 0}, {2, 2}, {0, 3}, {1, -1}, {-1, -1}};
        const auto s = spvloc::localize::score_rooms(estimates, truth, rooms);
        CHECK(s.room_recall == doctest::Approx(2.0 / 6));
        CHECK(s.same_room == doctest::Approx(2.0 / 6));
        CHECK(s.same_room_top3 == doctest::Approx(1.0 / 6));
        CHECK(s.other_room == doctest::Approx(2.0 / 6));
        CHECK(s.other_room_top3 == doctest::Approx(1.0 / 6));
        CHECK_THROWS_AS((void)spvloc::localize::score_rooms(estimates, truth, {}),
                        spvloc::config_error);
        CHECK(spvloc::localize::score_rooms({}, {}, {}).room_recall == 0.0);
    }

    TEST_CASE("evaluation: no query within 1 m gives null medians and zero recalls") {
        std::vector<std::vector<Pose>> estimates{{},
                                                 {Pose(Eigen::Matrix3d::Identity(), {5, 0, 0})}};
        const std::vector<Pose> truth{Pose(), Pose()};
        const std::vector<double> chance{1.0, 0.0};
        const auto r = spvloc::localize::score_estimates(estimates, truth, chance);
        CHECK(r.pose_6d.top1.recall_1m == 0.0);
        CHECK(r.pose_2d.top3_recall_1m == 0.0);
        CHECK(r.chance_recall_1m == doctest::Approx(0.5));
        const auto j = spvloc::localize::report_json(r);
        CHECK(j["6d"]["median_terr_cm"].is_null());
        CHECK(j["2d"]["median_rerr_deg"].is_null());
        CHECK_THROWS_AS((void)spvloc::localize::score_estimates(estimates, truth, {}),
                        spvloc::config_error);
    }

    TEST_CASE("evaluation: the chance level is the exact expectation of a random reference") {
        const std::string rows = "A/q0,full,90,0,0,0,0,0,0,0,1400,../sceneC\n"
                                 "A/q1,full,90,0,0,0,0,0,0,0,1400,../sceneC\n"
                                 "A/q2,full,90,0,0,0,0,0,4000,0,1400,../sceneC\n";
        const fs::path dir = make_test_set("chance", rows);
        const TestSet set = spvloc::data::read_test_set(dir);
        FakeLocalizer fake;
        fake.set = &set;
        // q0, q1 at the origin: 2 of the 4 references within 1 m; q2 at x = 4 m: 1 of 4.
        fake.references[(dir / "../sceneC").lexically_normal()] = {
            Eigen::Vector3d(0, 0, 1.4), Eigen::Vector3d(0.5, 0.5, 1.4),
            Eigen::Vector3d(4.2, 0, 1.4), Eigen::Vector3d(0, 9, 1.4)};
        const auto report = spvloc::localize::evaluate_test_set(set, fake);
        CHECK(report.chance_recall_1m == doctest::Approx((0.5 + 0.5 + 0.25) / 3));
        using spvloc::localize::chance_within_1m;
        CHECK(chance_within_1m({}, Eigen::Vector3d::Zero()) == 0.0);
        const std::vector<Eigen::Vector3d> refs{{0, 0, 0.99}, {0, 0, 1.0}};
        CHECK(chance_within_1m(refs, Eigen::Vector3d::Zero()) == 0.5); // 1 m itself is not within
    }

    TEST_CASE("evaluation: query images must have the test set's size") {
        const fs::path dir = make_test_set("size", "A/q0,full,90,0,0,0,0,0,0,0,1400,../s\n");
        write_file(dir / "testset.json",
                   R"({"format": "spvloc-testset", "roll_axis": "paper", "image_size": 16})");
        const TestSet set = spvloc::data::read_test_set(dir);
        CHECK(set.roll_axis == spvloc::geometry::RollAxis::paper);
        FakeLocalizer fake;
        fake.set = &set;
        fake.references[(dir / "../s").lexically_normal()] = {Eigen::Vector3d::Zero()};
        CHECK_THROWS_WITH_AS((void)spvloc::localize::evaluate_test_set(set, fake),
                             doctest::Contains("query image is 8x8, the test set says 16x16"),
                             spvloc::config_error);
    }

    TEST_CASE("test-set CSV: bad input names the file, line and column") {
        using spvloc::data::parse_test_set_csv;
        const auto parse = [](const std::string& text) {
            return parse_test_set_csv(spvloc::io::parse_csv(text, "t.csv"), "t.csv");
        };
        const std::string good = "s/p/0,full,90,-12,3,-4,10,10,1523.5,-20,1400,../scene\n";
        const auto ok = parse(header + good);
        REQUIRE(ok.size() == 1);
        CHECK(ok[0].path == "s/p/0");
        CHECK(ok[0].yaw_deg == -12);
        CHECK(ok[0].roll_deg == -4);
        CHECK(ok[0].position_mm.isApprox(Eigen::Vector3d(1523.5, -20, 1400)));
        CHECK(ok[0].scene == "../scene");

        CHECK_THROWS_WITH_AS(parse(header + good + "s/p/1,full,90,0,0,0,10,10,1,2,3\n"),
                             doctest::Contains("t.csv line 3: expected 12 fields, got 11"),
                             spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "s/p/1,full,90,0,up,0,10,10,1,2,3,s\n"),
                             doctest::Contains("t.csv line 2, column 'pitch': expected an integer"),
                             spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "s/p/1,full,90,0.5,0,0,10,10,1,2,3,s\n"),
                             doctest::Contains("column 'yaw': expected an integer"),
                             spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "s/p/1,full,90,0,0,0,10,10,1,nan,3,s\n"),
                             doctest::Contains("column 'y': expected a finite number"),
                             spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "s/p/1,full,180,0,0,0,10,10,1,2,3,s\n"),
                             doctest::Contains("line 2, column 'fov': FoV 180"),
                             spvloc::config_error);
        CHECK_THROWS_WITH_AS(parse(header + "s/p/1,full,0,0,0,0,10,10,1,2,3,s\n"),
                             doctest::Contains("out of range"), spvloc::config_error);
        CHECK_THROWS_WITH_AS(parse(header + "s/p/1,half,90,0,0,0,10,10,1,2,3,s\n"),
                             doctest::Contains("column 'furniture': expected full or empty"),
                             spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "../p/1,full,90,0,0,0,10,10,1,2,3,s\n"),
                             doctest::Contains("column 'path'"), spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "\\s\\p\\1,full,90,0,0,0,10,10,1,2,3,s\n"),
                             doctest::Contains("forward slashes"), spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "s/p/1,full,90,0,0,0,10,10,1,2,3,\n"),
                             doctest::Contains("column 'scene': empty"), spvloc::format_error);
        CHECK_THROWS_WITH_AS(
            parse("path,furniture,fov,yaw,pitch,roll,pitch_range,roll_range,x,y,z\n"),
            doctest::Contains("without the 'scene' column"), spvloc::format_error);
        CHECK_THROWS_WITH_AS(parse(header + "\"s/p,1,full\n"),
                             doctest::Contains("t.csv line 2: unterminated quoted field"),
                             spvloc::format_error);
        CHECK_THROWS_AS(parse(""), spvloc::format_error);
    }

    TEST_CASE("test-set CSV: round trip, quoting and CRLF") {
        spvloc::data::TestQuery q;
        q.path = "scene, with comma/2D_rendering/7/perspective/full_67.5_5_0/0";
        q.furniture = "empty";
        q.fov_deg = 67.5;
        q.yaw_deg = -180;
        q.pitch_deg = 4;
        q.roll_deg = -5;
        q.pitch_range_deg = 5;
        q.roll_range_deg = 5;
        q.position_mm = {1234.5678, -0.0001, 1400};
        q.scene = "../scene, with comma";
        const std::vector<spvloc::data::TestQuery> in{q};
        std::string text = spvloc::data::test_set_csv(in);
        CHECK(text.find("\"scene, with comma/") != std::string::npos);
        CHECK(text.find(",67.5,-180,4,-5,5,5,1234.568,0,1400,") != std::string::npos);
        for (std::size_t pos = 0; (pos = text.find('\n', pos)) != std::string::npos; pos += 2)
            text.replace(pos, 1, "\r\n");
        const auto out = spvloc::data::parse_test_set_csv(spvloc::io::parse_csv(text, "t"), "t");
        REQUIRE(out.size() == 1);
        CHECK(out[0].path == q.path);
        CHECK(out[0].scene == q.scene);
        CHECK(out[0].fov_deg == 67.5);
        CHECK(out[0].position_mm.x() == doctest::Approx(1234.568));
    }

    TEST_CASE("test-set folder: missing or malformed files are named") {
        const fs::path dir = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "evaluation" / "missing";
        fs::remove_all(dir);
        fs::create_directories(dir);
        CHECK_THROWS_WITH_AS((void)spvloc::data::read_test_set(dir / "nope"),
                             doctest::Contains("no such test-set folder"), spvloc::io_error);
        CHECK_THROWS_WITH_AS((void)spvloc::data::read_test_set(dir),
                             doctest::Contains("testset.csv: no such file"), spvloc::io_error);
        write_file(dir / "testset.csv", header);
        CHECK_THROWS_WITH_AS((void)spvloc::data::read_test_set(dir),
                             doctest::Contains("testset.json: no such file"), spvloc::io_error);
        write_file(dir / "testset.json",
                   R"({"format": "spvloc-testset", "roll_axis": "sideways"})");
        CHECK_THROWS_WITH_AS((void)spvloc::data::read_test_set(dir),
                             doctest::Contains("'roll_axis'"), spvloc::format_error);
        write_file(dir / "testset.json", "{not json");
        CHECK_THROWS_WITH_AS((void)spvloc::data::read_test_set(dir),
                             doctest::Contains("testset.json: not valid JSON"),
                             spvloc::format_error);
        write_file(dir / "testset.json", R"({"format": "spvloc-testset", "roll_axis": "paper"})");
        const TestSet empty = spvloc::data::read_test_set(dir);
        CHECK(empty.queries.empty());
        FakeLocalizer fake;
        fake.set = &empty;
        CHECK_THROWS_WITH_AS((void)spvloc::localize::evaluate_test_set(empty, fake),
                             doctest::Contains("no queries"), spvloc::config_error);
    }
}
