// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/geometry.hpp>

namespace g = spvloc::geometry;
using spvloc::deg_to_rad;

namespace {

/// A camera at gt_position + offset (metres) with the given yaw and pitch (degrees).
g::Pose camera(const Eigen::Vector3d& offset, double yaw_deg, double pitch_deg = 0.0) {
    return g::query_pose(Eigen::Vector3d(0.0, 0.0, 1.5) + offset,
                         {deg_to_rad(yaw_deg), deg_to_rad(pitch_deg), 0.0});
}

/// Checks every field of a recall table against hand-computed values.
void check_table(const g::RecallTable& actual, const g::RecallTable& expected) {
    CHECK(actual.recall_10cm == doctest::Approx(expected.recall_10cm));
    CHECK(actual.recall_25cm == doctest::Approx(expected.recall_25cm));
    CHECK(actual.recall_50cm == doctest::Approx(expected.recall_50cm));
    CHECK(actual.recall_1m == doctest::Approx(expected.recall_1m));
    CHECK(actual.recall_1m_5deg == doctest::Approx(expected.recall_1m_5deg));
    CHECK(actual.recall_1m_10deg == doctest::Approx(expected.recall_1m_10deg));
    CHECK(actual.recall_1m_30deg == doctest::Approx(expected.recall_1m_30deg));
    CHECK(actual.median_terr_cm == doctest::Approx(expected.median_terr_cm));
    CHECK(actual.median_rerr_deg == doctest::Approx(expected.median_rerr_deg));
}

} // namespace

TEST_SUITE("geometry") {
    TEST_CASE("geometry/metrics: pose errors") {
        const g::Pose gt = camera({0, 0, 0}, 179.0, 5.0);
        const g::Pose est = camera({3.0, 4.0, 12.0}, -179.0, 5.0);
        const g::PoseError e = g::pose_error(est, gt);
        CHECK(e.translation_m == doctest::Approx(13.0));
        CHECK(e.translation_2d_m == doctest::Approx(5.0));
        CHECK(e.yaw_deg == doctest::Approx(2.0)); // wrapped across +-180
        CHECK(e.rotation_deg == doctest::Approx(2.0));
        // The rotation error is the same on the reference's mirrored matrices.
        const Eigen::Matrix3d a = g::reference_matrix_from_pose(est).topLeftCorner<3, 3>();
        const Eigen::Matrix3d b = g::reference_matrix_from_pose(gt).topLeftCorner<3, 3>();
        CHECK(spvloc::rad_to_deg(std::acos(((a * b.transpose()).trace() - 1.0) / 2.0)) ==
              doctest::Approx(e.rotation_deg));
        const g::PoseError same = g::pose_error(gt, gt);
        CHECK(same.translation_m == 0.0);
        CHECK(same.rotation_deg < 1e-5); // acos near 1 is only good to ~1e-8 rad
        const g::PoseError flipped =
            g::pose_error(camera({0, 0, 0}, 0.0), camera({0, 0, 0}, 180.0));
        CHECK(flipped.rotation_deg == doctest::Approx(180.0));
        CHECK(flipped.yaw_deg == doctest::Approx(180.0));
    }

    TEST_CASE("geometry/metrics: hand-checked table") {
        // Errors per query (top-1): 3-D m / rotation deg, 2-D m / yaw deg:
        //   q0 0.05/3  0.05/3     q1 0.2/12  0.2/12     q2 0.5/20 (pitch) 0/0
        //   q3 0.75/40 0.75/40    q4 1.0/2   1.0/2      q5 5/0    5/0      q6 no estimate
        // 0.5 and 1.0 are exact in binary, so they test the strict "<".
        const std::vector<g::Pose> gt(7, camera({0, 0, 0}, 0.0));
        const std::vector<std::vector<g::Pose>> est = {
            {camera({0.05, 0, 0}, 3.0)},
            {camera({0, 0.2, 0}, 12.0), camera({0, 0.1, 0}, 1.0), camera({0, 0.3, 0}, 1.0),
             camera({0, 0, 0}, 0.0)}, // the 4th estimate is beyond top-3
            {camera({0, 0, 0.5}, 0.0, 20.0)},
            {camera({0.75, 0, 0}, -40.0), camera({2.0, 0, 0}, 0.0)},
            {camera({1.0, 0, 0}, 2.0), camera({0, 0, 0.25}, 7.0)},
            {camera({3.0, 4.0, 0}, 0.0), camera({0, 0, 0.25}, 7.0), camera({0.125, 0, 0}, 50.0)},
            {}};
        const g::MetricsTable m = g::evaluate_poses(est, gt);
        CHECK(m.query_count == 7);

        constexpr double n = 7.0;
        check_table(m.pose_6d, {.recall_10cm = 1 / n,
                                .recall_25cm = 2 / n,
                                .recall_50cm = 2 / n, // q2 is exactly 0.5 m
                                .recall_1m = 4 / n,   // q4 is exactly 1 m
                                .recall_1m_5deg = 1 / n,
                                .recall_1m_10deg = 1 / n,
                                .recall_1m_30deg = 3 / n,
                                .median_terr_cm = 35.0,    // {5, 20, 50, 75}
                                .median_rerr_deg = 16.0}); // {3, 12, 20, 40}

        // q1's 2nd estimate (0.1 m) must not count for top-1.
        check_table(m.pose_2d, {.recall_10cm = 2 / n,
                                .recall_25cm = 3 / n,
                                .recall_50cm = 3 / n,
                                .recall_1m = 4 / n,
                                .recall_1m_5deg = 2 / n,
                                .recall_1m_10deg = 2 / n,
                                .recall_1m_30deg = 3 / n,
                                .median_terr_cm = 12.5,   // {0, 5, 20, 75}
                                .median_rerr_deg = 7.5}); // {0, 3, 12, 40}

        // Top-3 picks the least translation error among the first 3 and keeps its rotation:
        // q0 0.05/3, q1 0.1/1, q2 0.5/20, q3 0.75/40, q4 0.25/7, q5 0.125/50, q6 none.
        // 0.1 and 0.25 are hit exactly, so q1 misses 10 cm and q4 misses 25 cm.
        CHECK(m.top3_recall_1m() == doctest::Approx(6 / n));
        check_table(m.top3_6d, {.recall_10cm = 1 / n,
                                .recall_25cm = 3 / n,
                                .recall_50cm = 4 / n,
                                .recall_1m = 6 / n,
                                .recall_1m_5deg = 2 / n,
                                .recall_1m_10deg = 3 / n,
                                .recall_1m_30deg = 4 / n,
                                .median_terr_cm = 18.75,   // {5, 10, 12.5, 25, 50, 75}
                                .median_rerr_deg = 13.5}); // {1, 3, 7, 20, 40, 50}

        // Top-3 in 2-D picks the least (x, y) error and keeps its yaw error:
        // q0 0.05/3, q1 0.1/1, q2 0/0, q3 0.75/40, q4 0/7, q5 0/7, q6 none.
        check_table(m.top3_2d, {.recall_10cm = 4 / n,
                                .recall_25cm = 5 / n,
                                .recall_50cm = 5 / n,
                                .recall_1m = 6 / n,
                                .recall_1m_5deg = 3 / n,
                                .recall_1m_10deg = 5 / n,
                                .recall_1m_30deg = 5 / n,
                                .median_terr_cm = 2.5,    // {0, 0, 0, 5, 10, 75}
                                .median_rerr_deg = 5.0}); // {0, 1, 3, 7, 7, 40}
    }

    TEST_CASE("geometry/metrics: empty input, no query within 1 m, mismatched counts") {
        const g::RecallTable empty = g::recall_table({}, {});
        CHECK(empty.recall_1m == 0.0);
        CHECK(std::isnan(empty.median_terr_cm));
        const std::vector<double> far_t = {1.5, 2.0};
        const std::vector<double> far_r = {1.0, 1.0};
        const g::RecallTable far = g::recall_table(far_t, far_r);
        CHECK(far.recall_1m == 0.0);
        CHECK(std::isnan(far.median_rerr_deg));
        CHECK(g::median({4.0, 1.0, 3.0}) == 3.0);
        CHECK_THROWS_AS((void)g::recall_table(far_t, std::vector<double>{1.0}),
                        spvloc::config_error);
        const std::vector<g::Pose> gt(2);
        const std::vector<std::vector<g::Pose>> est(3);
        CHECK_THROWS_WITH_AS((void)g::evaluate_poses(est, gt),
                             doctest::Contains("3 estimate lists but 2 ground-truth poses"),
                             spvloc::config_error);
    }
}
