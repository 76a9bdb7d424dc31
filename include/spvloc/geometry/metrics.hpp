// SPDX-License-Identifier: Apache-2.0
/// @file Localisation metrics of the reference's evaluation (section 8,
/// `get_pose_distances_batch`): translation, rotation and yaw errors, recalls and medians.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/geometry/pose.hpp>

namespace spvloc::geometry {

/// Errors of one pose estimate against the ground truth.
struct PoseError {
    double translation_m = 0.0;    ///< 3-D distance of the camera centres
    double translation_2d_m = 0.0; ///< distance of the (x, y) positions
    double rotation_deg = 0.0;     ///< acos(clamp((tr(R_est·R_gtᵀ) − 1)/2, −1, 1))
    double yaw_deg = 0.0;          ///< |yaw_gt − yaw_est| wrapped to [0, 180]
};

/// A PoseError of a missing estimate: infinite errors, so it counts as a failure everywhere.
inline constexpr PoseError missing_pose_error{
    std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
    std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};

/// Translation, rotation and yaw errors of `estimate` against `ground_truth`.
[[nodiscard]] inline PoseError pose_error(const Pose& estimate, const Pose& ground_truth) {
    PoseError e;
    const Eigen::Vector3d dt = ground_truth.position_m() - estimate.position_m();
    e.translation_m = dt.norm();
    e.translation_2d_m = dt.head<2>().norm();
    const double c =
        ((estimate.rotation() * ground_truth.rotation().transpose()).trace() - 1.0) / 2.0;
    e.rotation_deg = rad_to_deg(std::acos(std::clamp(c, -1.0, 1.0)));
    const double dyaw = std::remainder(yaw_rad(ground_truth) - yaw_rad(estimate), 2.0 * pi);
    e.yaw_deg = rad_to_deg(std::abs(dyaw));
    return e;
}

/// Recalls (fractions in [0, 1] of all queries; errors strictly below each threshold) and
/// medians over the queries localised within 1 m.
struct RecallTable {
    double recall_10cm = 0.0;
    double recall_25cm = 0.0;
    double recall_50cm = 0.0;
    double recall_1m = 0.0;
    double recall_1m_5deg = 0.0;  ///< translation < 1 m and rotation < 5°
    double recall_1m_10deg = 0.0; ///< translation < 1 m and rotation < 10°
    double recall_1m_30deg = 0.0; ///< translation < 1 m and rotation < 30°
    double median_terr_cm = std::numeric_limits<double>::quiet_NaN();  ///< NaN when none < 1 m
    double median_rerr_deg = std::numeric_limits<double>::quiet_NaN(); ///< same subset
};

/// Median as numpy computes it (mean of the two middle values for an even count); NaN if empty.
[[nodiscard]] inline double median(std::vector<double> values) {
    if (values.empty())
        return std::numeric_limits<double>::quiet_NaN();
    const std::size_t n = values.size();
    std::sort(values.begin(), values.end());
    return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

/// Recall table of per-query translation errors (metres) and angle errors (degrees).
/// Throws config_error when the two lists differ in length.
[[nodiscard]] inline RecallTable recall_table(std::span<const double> translation_m,
                                              std::span<const double> angle_deg) {
    if (translation_m.size() != angle_deg.size())
        throw config_error("recall table: " + std::to_string(translation_m.size()) +
                           " translation errors but " + std::to_string(angle_deg.size()) +
                           " angle errors");
    RecallTable t;
    const std::size_t n = translation_m.size();
    if (n == 0)
        return t;
    std::vector<double> within_terr_cm;
    std::vector<double> within_rerr_deg;
    double counts[7] = {};
    for (std::size_t i = 0; i < n; ++i) {
        const double et = translation_m[i];
        const double er = angle_deg[i];
        counts[0] += et < 0.1;
        counts[1] += et < 0.25;
        counts[2] += et < 0.5;
        if (et < 1.0) {
            counts[3] += 1;
            counts[4] += er < 5.0;
            counts[5] += er < 10.0;
            counts[6] += er < 30.0;
            within_terr_cm.push_back(et * 100.0);
            within_rerr_deg.push_back(er);
        }
    }
    const double inv = 1.0 / double(n);
    t.recall_10cm = counts[0] * inv;
    t.recall_25cm = counts[1] * inv;
    t.recall_50cm = counts[2] * inv;
    t.recall_1m = counts[3] * inv;
    t.recall_1m_5deg = counts[4] * inv;
    t.recall_1m_10deg = counts[5] * inv;
    t.recall_1m_30deg = counts[6] * inv;
    t.median_terr_cm = median(std::move(within_terr_cm));
    t.median_rerr_deg = median(std::move(within_rerr_deg));
    return t;
}

/// The evaluation table of a test set.
struct MetricsTable {
    std::size_t query_count = 0;
    RecallTable pose_6d; ///< top-1: 3-D translation error with rotation error
    RecallTable pose_2d; ///< top-1: (x, y) translation error with yaw error
    RecallTable top3_6d; ///< per query the first-3 estimate of least 3-D translation error
    RecallTable top3_2d; ///< per query the first-3 estimate of least (x, y) error, with its yaw

    /// Fraction of queries with one of the first 3 estimates within 1 m.
    [[nodiscard]] double top3_recall_1m() const noexcept { return top3_6d.recall_1m; }
};

/// Evaluates ranked estimates (best first, any number per query; none counts as a failure)
/// against one ground-truth pose per query. Throws config_error on a count mismatch.
[[nodiscard]] inline MetricsTable evaluate_poses(std::span<const std::vector<Pose>> estimates,
                                                 std::span<const Pose> ground_truth) {
    if (estimates.size() != ground_truth.size())
        throw config_error("evaluation: " + std::to_string(estimates.size()) +
                           " estimate lists but " + std::to_string(ground_truth.size()) +
                           " ground-truth poses");
    const std::size_t n = ground_truth.size();
    std::vector<double> t3(n), r3(n), t2(n), yaw(n), t3_top3(n), r3_top3(n), t2_top3(n),
        yaw_top3(n);
    for (std::size_t i = 0; i < n; ++i) {
        const std::vector<Pose>& list = estimates[i];
        const PoseError top1 =
            list.empty() ? missing_pose_error : pose_error(list[0], ground_truth[i]);
        PoseError best = top1;
        PoseError best_2d = top1;
        for (std::size_t k = 1; k < std::min<std::size_t>(3, list.size()); ++k) {
            const PoseError e = pose_error(list[k], ground_truth[i]);
            if (e.translation_m < best.translation_m)
                best = e;
            if (e.translation_2d_m < best_2d.translation_2d_m)
                best_2d = e;
        }
        t3[i] = top1.translation_m;
        r3[i] = top1.rotation_deg;
        t2[i] = top1.translation_2d_m;
        yaw[i] = top1.yaw_deg;
        t3_top3[i] = best.translation_m;
        r3_top3[i] = best.rotation_deg;
        t2_top3[i] = best_2d.translation_2d_m;
        yaw_top3[i] = best_2d.yaw_deg;
    }
    MetricsTable m;
    m.query_count = n;
    m.pose_6d = recall_table(t3, r3);
    m.pose_2d = recall_table(t2, yaw);
    m.top3_6d = recall_table(t3_top3, r3_top3);
    m.top3_2d = recall_table(t2_top3, yaw_top3);
    return m;
}

} // namespace spvloc::geometry
