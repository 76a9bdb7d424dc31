// SPDX-License-Identifier: Apache-2.0
/// @file The JSON of localization results: what `spvloc localize --json` prints and the Python
/// module's `Localizer.localize` returns (keys documented in the README), written once here so
/// that the two agree by construction.
#pragma once

#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <spvloc/core/units.hpp>
#include <spvloc/geometry/metrics.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize/evaluation.hpp>
#include <spvloc/localize/localizer.hpp>
#include <spvloc/localize/panorama.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::localize {

/// The room holding (x, y) of `p`: index, id and type; null outside every room or without
/// the scene.
[[nodiscard]] inline nlohmann::ordered_json room_json(const scene::Scene* scene,
                                                      const Eigen::Vector3d& p) {
    const int room = scene ? scene::room_at(*scene, p.x(), p.y()) : -1;
    if (room < 0)
        return nullptr;
    const auto& r = scene->rooms[std::size_t(room)];
    return {{"index", room}, {"id", r.id}, {"type", r.type}};
}

/// An estimate's error against a known pose.
[[nodiscard]] inline nlohmann::ordered_json error_json(const geometry::Pose& estimate,
                                                       const geometry::Pose& truth) {
    const auto e = geometry::pose_error(estimate, truth);
    return {{"translation_m", e.translation_m},
            {"translation_2d_m", e.translation_2d_m},
            {"rotation_deg", e.rotation_deg},
            {"yaw_deg", e.yaw_deg}};
}

/// One photo's result: the FoV used and where it came from, confidence, ambiguity, the
/// candidates (final estimate first) with their poses, angles, scores and rooms (null without
/// the scene), the error against `gt` when given, and the timing (with `prepare_ms` when > 0).
[[nodiscard]] inline nlohmann::ordered_json
result_json(const LocalizeResult& r, double fov_deg, const std::string& fov_source,
            double prepare_ms, const scene::Scene* scene, const std::optional<geometry::Pose>& gt) {
    nlohmann::ordered_json j{{"fov_deg", fov_deg}, {"fov_source", fov_source}};
    j["confidence"] = finite_or_null(r.confidence);
    j["ambiguous"] = r.ambiguous;
    j["candidates"] = nlohmann::ordered_json::array();
    // The final estimate first, then the other candidates in score order, each with its
    // refined pose (and that refinement's score) when it was refined.
    for (std::size_t i : r.ranking()) {
        const auto& c = r.candidates[i];
        const auto& pose = c.final_pose();
        const Eigen::Vector3d p = pose.position_m();
        const Eigen::Quaterniond q = pose.quaternion();
        const auto ypr = geometry::query_angles(pose);
        nlohmann::ordered_json cj{{"position_m", {p.x(), p.y(), p.z()}},
                                  {"quaternion_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                                  {"yaw_deg", rad_to_deg(ypr.yaw_rad)},
                                  {"pitch_deg", rad_to_deg(ypr.pitch_rad)},
                                  {"roll_deg", rad_to_deg(ypr.roll_rad)},
                                  {"score", c.score},
                                  {"reference_index", c.reference_index}};
        if (!c.refinement.empty())
            cj["refined_score"] = c.refinement.back().score;
        if (c.verification >= 0.0f)
            cj["verification"] = c.verification;
        cj["confidence"] = finite_or_null(c.confidence);
        cj["room"] = room_json(scene, p);
        j["candidates"].push_back(cj);
    }
    if (gt)
        j["error"] = error_json(r.pose, *gt);
    const auto& t = r.timing;
    nlohmann::ordered_json tj;
    if (prepare_ms > 0)
        tj["prepare"] = prepare_ms;
    tj["preprocess"] = t.preprocess_ms;
    tj["encode_query"] = t.encode_ms;
    tj["score"] = t.score_ms;
    tj["pose"] = t.pose_ms;
    tj["viewport"] = t.viewport_ms;
    tj["refine"] = t.refine_ms;
    tj["verify"] = t.verify_ms;
    tj["total"] = t.total_ms;
    j["timing_ms"] = tj;
    return j;
}

/// A panorama query's result: its heading, the ranked hypotheses (poses of the panorama's
/// centre view, their support and agreeing views, rooms), the error against `gt` and the
/// timing (with `prepare_ms` when > 0).
[[nodiscard]] inline nlohmann::ordered_json panorama_json(const PanoramaResult& r,
                                                          double prepare_ms,
                                                          const scene::Scene* scene,
                                                          const std::optional<geometry::Pose>& gt) {
    nlohmann::ordered_json j{{"panorama", true},
                             {"views", r.views.size()},
                             {"heading_deg", rad_to_deg(r.best().heading_rad)},
                             {"confidence", nullptr},
                             {"candidates", nlohmann::ordered_json::array()}};
    for (const PanoramaHypothesis& h : r.hypotheses) {
        const Eigen::Vector3d p = h.position_m;
        const Eigen::Quaterniond q = h.pose().quaternion();
        nlohmann::ordered_json cj{{"position_m", {p.x(), p.y(), p.z()}},
                                  {"quaternion_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                                  {"yaw_deg", rad_to_deg(h.heading_rad)},
                                  {"support", h.support},
                                  {"agreeing_views", h.agreeing_views}};
        cj["room"] = room_json(scene, p);
        j["candidates"].push_back(cj);
    }
    if (gt)
        j["error"] = error_json(r.best().pose(), *gt);
    nlohmann::ordered_json tj;
    if (prepare_ms > 0)
        tj["prepare"] = prepare_ms;
    tj["total"] = r.total_ms;
    j["timing_ms"] = tj;
    return j;
}

} // namespace spvloc::localize
