// SPDX-License-Identifier: Apache-2.0
/// @file Evaluation of a localizer on a test set (reference section 8, the paper's Tables 1
/// and 3): every scene is prepared once, every query localized, and the ranked estimates are
/// scored with geometry::evaluate_poses into the 6-D and 2-D recall tables, the top-3 recall,
/// a chance level, the split of the failures by room and timings.
///
/// The localizer is any EvaluationBackend, so that the same code path scores the real network
/// (`spvloc eval`) and hand-made estimates (the tests).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <spvloc/core/error.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/data/test_set.hpp>
#include <spvloc/geometry/metrics.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/localize/confidence.hpp>

namespace spvloc::localize {

/// What a localizer knows of one ranked estimate besides its pose, for the per-query records
/// (EvaluationReport::records); NaN where it does not know.
struct EstimateSignals {
    double score = std::numeric_limits<double>::quiet_NaN();         ///< matching score
    double refined_score = std::numeric_limits<double>::quiet_NaN(); ///< after refinement
    double verification = std::numeric_limits<double>::quiet_NaN();  ///< render-and-compare
};

/// A localizer's answer to one query: its estimates, best first, (empty, or one per estimate)
/// their signals, and what it knows of the first one's confidence. A plain list of poses
/// converts to it.
struct RankedEstimates {
    std::vector<geometry::Pose> poses;
    std::vector<EstimateSignals> signals;
    ConfidenceFeatures features;
    double confidence = std::numeric_limits<double>::quiet_NaN(); ///< NaN: none
    RankedEstimates(std::vector<geometry::Pose> p = {}, std::vector<EstimateSignals> s = {})
        : poses(std::move(p)), signals(std::move(s)) {}
};

/// A localizer as the evaluation drives it. `prepare(scene_folder)` makes the scene current
/// (grid, reference panoramas, features) and returns its reference positions (world metres,
/// the chance level draws from them); `localize(image, fov_rad)` returns the ranked
/// world_from_camera estimates (best first, OpenCV axes, metres) of one query in the current
/// scene, given its full horizontal FoV in radians (2π: an equirectangular panorama, whose
/// estimate is the pose of its centre view), as poses or RankedEstimates; `room_at(x_m,
/// y_m)` is the index of the current scene's room whose floor holds that point, or -1
/// (scene::room_at).
template <class B>
concept EvaluationBackend = requires(B& backend, const std::filesystem::path& scene,
                                     const io::Image& image, double fov_rad, double x_m,
                                     double y_m) {
    { backend.prepare(scene) } -> std::convertible_to<std::vector<Eigen::Vector3d>>;
    { backend.localize(image, fov_rad) } -> std::convertible_to<RankedEstimates>;
    { backend.room_at(x_m, y_m) } -> std::convertible_to<int>;
};

/// The paper's Table 1 columns of one error kind (6-D: 3-D translation and rotation errors;
/// 2-D: (x, y) translation and yaw errors). Recalls are fractions of all queries.
struct EvaluationTable {
    geometry::RecallTable top1;  ///< recalls and medians of the best estimate
    double top3_recall_1m = 0.0; ///< one of the first 3 estimates within 1 m
};

/// The rooms of one query: the room holding its true position and the one holding its top-1
/// estimate (floor plan, (x, y)); -1 for none (or no estimate).
struct QueryRooms {
    int truth = -1;
    int top1 = -1;
};

/// Where the top-1 estimates fall by room, as fractions of all queries. A failure (2-D error
/// of at least 1 m) in another room, outside every room or without an estimate is a retrieval
/// error between places; one in the query's room is a pose error within it. The `_top3`
/// fractions are the failures of each kind that a later one of the first 3 estimates would
/// have fixed (2-D error below 1 m).
struct RoomSplit {
    double room_recall = 0.0; ///< the top-1 estimate lies in the query's room
    double other_room = 0.0;
    double other_room_top3 = 0.0;
    double same_room = 0.0;
    double same_room_top3 = 0.0;
};

/// One scene of a test set: its size and its top-1 and top-3 recall within 1 m (6-D), so that
/// recall can be read by home size.
struct SceneResult {
    std::string scene;           ///< the scene folder's name
    std::size_t queries = 0;     ///< queries of the scene
    std::size_t references = 0;  ///< reference positions of the scene
    std::size_t rooms = 0;       ///< rooms holding at least one reference position
    double recall_1m = 0.0;      ///< top-1 within 1 m, fraction of the scene's queries
    double top3_recall_1m = 0.0; ///< one of the first 3 within 1 m
};

/// One estimate of one query as the records keep it: its errors and signals.
struct EstimateRecord {
    geometry::PoseError error;
    EstimateSignals signals;
};

/// One query of a test set as evaluated: its folder (data::TestQuery::path) and its estimates, best
/// first, so that re-rankings and confidences can be studied and fitted offline.
struct QueryRecord {
    std::string query;
    std::vector<EstimateRecord> estimates;
    ConfidenceFeatures features;                                  ///< of the first estimate
    double confidence = std::numeric_limits<double>::quiet_NaN(); ///< NaN: none
    /// The first estimate lies within 1 m (3-D) of the truth: what the confidence predicts.
    [[nodiscard]] bool hit() const noexcept {
        return !estimates.empty() && estimates.front().error.translation_m < 1.0;
    }
};

/// Result of evaluating a test set.
struct EvaluationReport {
    std::size_t query_count = 0;
    std::size_t scene_count = 0;
    EvaluationTable pose_6d;
    EvaluationTable pose_2d;
    RoomSplit rooms;
    /// What guessing a reference panorama achieves: the expected 1 m recall (3-D) of a
    /// reference position drawn uniformly from the query's scene, i.e. the mean over queries
    /// of the fraction of the scene's references within 1 m of the ground truth (exact, no draw).
    double chance_recall_1m = 0.0;
    double references_per_scene = 0.0; ///< mean number of reference positions of a scene
    double queries_per_s = 0.0;        ///< queries / total time inside localize()
    double prepare_s_per_scene = 0.0;  ///< total time inside prepare() / scenes
    std::vector<SceneResult> scenes;   ///< per scene, in order of first appearance
    std::vector<QueryRecord> records;  ///< per query, in test-set order
    /// Of the top-1 confidences against QueryRecord::hit, when every query has a confidence.
    std::optional<Calibration> calibration;
};

/// Runtime options of evaluate_test_set.
struct EvaluationOptions {
    /// Called after every query with (queries done, total).
    std::function<void(std::size_t, std::size_t)> progress;
};

/// Fraction of `references` (metres) within 1 m (3-D) of `position_m`: the 1 m recall a
/// reference drawn at random is expected to have.
[[nodiscard]] inline double chance_within_1m(std::span<const Eigen::Vector3d> references,
                                             const Eigen::Vector3d& position_m) {
    if (references.empty())
        return 0.0;
    std::size_t near = 0;
    for (const Eigen::Vector3d& r : references)
        near += (r - position_m).norm() < 1.0;
    return double(near) / double(references.size());
}

/// Scores ranked estimates against the ground truth: the 6-D and 2-D tables and the chance
/// level, the mean of `chance_1m` (per query, chance_within_1m of its scene's references).
/// Throws config_error when the three lists differ in length.
[[nodiscard]] inline EvaluationReport
score_estimates(std::span<const std::vector<geometry::Pose>> estimates,
                std::span<const geometry::Pose> ground_truth, std::span<const double> chance_1m) {
    if (chance_1m.size() != ground_truth.size())
        throw config_error("evaluation: " + std::to_string(chance_1m.size()) +
                           " chance levels but " + std::to_string(ground_truth.size()) +
                           " ground-truth poses");
    const geometry::MetricsTable m = geometry::evaluate_poses(estimates, ground_truth);
    EvaluationReport r;
    r.query_count = m.query_count;
    r.pose_6d = {m.pose_6d, m.top3_6d.recall_1m};
    r.pose_2d = {m.pose_2d, m.top3_2d.recall_1m};
    double chance = 0.0;
    for (double c : chance_1m)
        chance += c;
    r.chance_recall_1m = ground_truth.empty() ? 0.0 : chance / double(ground_truth.size());
    return r;
}

/// The room split of ranked estimates (best first) against the ground truth, given each
/// query's rooms. Throws config_error when the three lists differ in length.
[[nodiscard]] inline RoomSplit score_rooms(std::span<const std::vector<geometry::Pose>> estimates,
                                           std::span<const geometry::Pose> ground_truth,
                                           std::span<const QueryRooms> rooms) {
    if (estimates.size() != ground_truth.size() || rooms.size() != ground_truth.size())
        throw config_error("evaluation: " + std::to_string(estimates.size()) + " estimate lists, " +
                           std::to_string(rooms.size()) + " room pairs and " +
                           std::to_string(ground_truth.size()) + " ground-truth poses");
    RoomSplit split;
    const std::size_t n = ground_truth.size();
    if (n == 0)
        return split;
    const auto error_2d = [&](std::size_t i, std::size_t k) {
        return geometry::pose_error(estimates[i][k], ground_truth[i]).translation_2d_m;
    };
    for (std::size_t i = 0; i < n; ++i) {
        const bool same = rooms[i].truth >= 0 && rooms[i].top1 == rooms[i].truth;
        split.room_recall += same;
        const std::size_t count = estimates[i].size();
        if (count > 0 && error_2d(i, 0) < 1.0)
            continue;
        bool later = false;
        for (std::size_t k = 1; k < std::min<std::size_t>(3, count); ++k)
            later = later || error_2d(i, k) < 1.0;
        (same ? split.same_room : split.other_room) += 1;
        (same ? split.same_room_top3 : split.other_room_top3) += later;
    }
    for (double* v : {&split.room_recall, &split.other_room, &split.other_room_top3,
                      &split.same_room, &split.same_room_top3})
        *v /= double(n);
    return split;
}

/// Evaluates `backend` on every query of `set`: scenes are prepared once each, in order of
/// first appearance; query images are decoded outside the timed calls. Throws config_error
/// for an empty test set, a query image whose size differs from the test set's, or a scene
/// without reference positions; io_error/format_error from reading images.
template <EvaluationBackend Backend>
[[nodiscard]] EvaluationReport evaluate_test_set(const data::TestSet& set, Backend& backend,
                                                 const EvaluationOptions& options = {}) {
    using clock = std::chrono::steady_clock;
    if (set.queries.empty())
        throw config_error(set.folder.string() + ": the test set has no queries");
    std::map<std::filesystem::path, std::vector<std::size_t>> by_scene;
    std::vector<std::filesystem::path> scene_order;
    for (std::size_t i = 0; i < set.queries.size(); ++i) {
        const std::filesystem::path scene = set.scene_path(i);
        auto [it, inserted] = by_scene.try_emplace(scene);
        if (inserted)
            scene_order.push_back(scene);
        it->second.push_back(i);
    }
    const std::size_t n = set.queries.size();
    std::vector<std::vector<geometry::Pose>> estimates(n);
    std::vector<QueryRecord> records(n);
    std::vector<geometry::Pose> truth(n);
    std::vector<double> chance(n);
    std::vector<QueryRooms> rooms(n);
    double prepare_s = 0.0, localize_s = 0.0;
    std::size_t done = 0, reference_count = 0;
    std::vector<SceneResult> scenes;
    for (const std::filesystem::path& scene : scene_order) {
        const auto t0 = clock::now();
        const std::vector<Eigen::Vector3d> references = backend.prepare(scene);
        prepare_s += std::chrono::duration<double>(clock::now() - t0).count();
        if (references.empty())
            throw config_error(scene.string() + ": the scene has no reference positions");
        reference_count += references.size();
        std::set<int> reference_rooms;
        for (const Eigen::Vector3d& p : references)
            if (const int room = int(backend.room_at(p.x(), p.y())); room >= 0)
                reference_rooms.insert(room);
        scenes.push_back({scene.filename().string(), by_scene[scene].size(), references.size(),
                          reference_rooms.size()});
        for (std::size_t i : by_scene[scene]) {
            const data::TestQuery& q = set.queries[i];
            const std::filesystem::path image_path = set.image_path(i);
            const io::Image image = io::read_image_rgb(image_path.string());
            const bool panorama = q.fov_deg == data::panorama_fov_deg; // any size, twice as wide
            if (panorama ? image.width != 2 * image.height
                         : image.width != set.image_size || image.height != set.image_size)
                throw config_error(
                    image_path.string() + ": query image is " + std::to_string(image.height) + "x" +
                    std::to_string(image.width) + ", the test set says " +
                    (panorama
                         ? std::string("a 2:1 panorama")
                         : std::to_string(set.image_size) + "x" + std::to_string(set.image_size)));
            const auto t1 = clock::now();
            RankedEstimates answer = backend.localize(image, deg_to_rad(q.fov_deg));
            localize_s += std::chrono::duration<double>(clock::now() - t1).count();
            if (!answer.signals.empty() && answer.signals.size() != answer.poses.size())
                throw config_error("evaluation: " + std::to_string(answer.signals.size()) +
                                   " signals for " + std::to_string(answer.poses.size()) +
                                   " estimates");
            estimates[i] = std::move(answer.poses);
            truth[i] = data::ground_truth_pose(q, set.roll_axis);
            records[i] = {q.path, {}, answer.features, answer.confidence};
            for (std::size_t k = 0; k < estimates[i].size(); ++k)
                records[i].estimates.push_back(
                    {geometry::pose_error(estimates[i][k], truth[i]),
                     answer.signals.empty() ? EstimateSignals{} : answer.signals[k]});
            chance[i] = chance_within_1m(references, truth[i].position_m());
            const auto room_of = [&](const geometry::Pose& p) {
                return int(backend.room_at(p.position_m().x(), p.position_m().y()));
            };
            rooms[i] = {room_of(truth[i]), estimates[i].empty() ? -1 : room_of(estimates[i][0])};
            if (options.progress)
                options.progress(++done, n);
        }
    }
    EvaluationReport report = score_estimates(estimates, truth, chance);
    report.rooms = score_rooms(estimates, truth, rooms);
    for (std::size_t s = 0; s < scene_order.size(); ++s) {
        std::vector<std::vector<geometry::Pose>> scene_estimates;
        std::vector<geometry::Pose> scene_truth;
        for (std::size_t i : by_scene[scene_order[s]]) {
            scene_estimates.push_back(estimates[i]);
            scene_truth.push_back(truth[i]);
        }
        const geometry::MetricsTable m = geometry::evaluate_poses(scene_estimates, scene_truth);
        scenes[s].recall_1m = m.pose_6d.recall_1m;
        scenes[s].top3_recall_1m = m.top3_6d.recall_1m;
    }
    report.scenes = std::move(scenes);
    report.records = std::move(records);
    if (std::all_of(report.records.begin(), report.records.end(),
                    [](const QueryRecord& q) { return std::isfinite(q.confidence); })) {
        std::vector<double> confidence;
        std::vector<std::uint8_t> hits;
        for (const QueryRecord& q : report.records) {
            confidence.push_back(q.confidence);
            hits.push_back(q.hit());
        }
        report.calibration = localize::calibration(confidence, hits);
    }
    report.scene_count = scene_order.size();
    report.references_per_scene = double(reference_count) / double(scene_order.size());
    report.queries_per_s = localize_s > 0.0 ? double(n) / localize_s : 0.0;
    report.prepare_s_per_scene = prepare_s / double(scene_order.size());
    return report;
}

/// A JSON number, or null for NaN and infinities (unknown values, medians of no query).
[[nodiscard]] inline nlohmann::ordered_json finite_or_null(double v) {
    return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

/// The `--json` object of `spvloc eval`: {"n", "6d", "2d", "rooms", "chance_recall_1m",
/// "references_per_scene", "queries_per_s", "prepare_s_per_scene", "scenes"}; "6d" and "2d" hold
/// recall_10cm, recall_25cm, recall_50cm, recall_1m, recall_1m_30deg, top3_recall_1m
/// (fractions), median_terr_cm and median_rerr_deg (null when no query is within 1 m);
/// "rooms" holds the RoomSplit's fractions under their member names; "scenes" is a list of
/// {"scene", "queries", "references", "rooms", "recall_1m", "top3_recall_1m"} (SceneResult);
/// "queries" is a list of {"query", "confidence", "features": [best, margin2, margin3],
/// "estimates": [{"terr_m", "terr_2d_m", "rerr_deg", "score", "refined_score", "verification"}]}
/// (QueryRecord, best first; unknown values null); "calibration" ({"ece", "auroc", "bins": [{"lo",
/// "hi", "count", "mean_confidence", "accuracy"}]}) is there when every query has a confidence.
[[nodiscard]] inline nlohmann::ordered_json report_json(const EvaluationReport& r) {
    const auto table = [&](const EvaluationTable& t) {
        nlohmann::ordered_json j;
        j["recall_10cm"] = t.top1.recall_10cm;
        j["recall_25cm"] = t.top1.recall_25cm;
        j["recall_50cm"] = t.top1.recall_50cm;
        j["recall_1m"] = t.top1.recall_1m;
        j["recall_1m_30deg"] = t.top1.recall_1m_30deg;
        j["top3_recall_1m"] = t.top3_recall_1m;
        j["median_terr_cm"] = finite_or_null(t.top1.median_terr_cm);
        j["median_rerr_deg"] = finite_or_null(t.top1.median_rerr_deg);
        return j;
    };
    nlohmann::ordered_json j;
    j["n"] = r.query_count;
    j["6d"] = table(r.pose_6d);
    j["2d"] = table(r.pose_2d);
    j["rooms"] = {{"room_recall", r.rooms.room_recall},
                  {"other_room", r.rooms.other_room},
                  {"other_room_top3", r.rooms.other_room_top3},
                  {"same_room", r.rooms.same_room},
                  {"same_room_top3", r.rooms.same_room_top3}};
    j["chance_recall_1m"] = r.chance_recall_1m;
    j["references_per_scene"] = r.references_per_scene;
    j["queries_per_s"] = r.queries_per_s;
    j["prepare_s_per_scene"] = r.prepare_s_per_scene;
    j["scenes"] = nlohmann::ordered_json::array();
    for (const SceneResult& sc : r.scenes)
        j["scenes"].push_back({{"scene", sc.scene},
                               {"queries", sc.queries},
                               {"references", sc.references},
                               {"rooms", sc.rooms},
                               {"recall_1m", sc.recall_1m},
                               {"top3_recall_1m", sc.top3_recall_1m}});
    j["queries"] = nlohmann::ordered_json::array();
    for (const QueryRecord& q : r.records) {
        nlohmann::ordered_json list = nlohmann::ordered_json::array();
        for (const EstimateRecord& e : q.estimates)
            list.push_back({{"terr_m", finite_or_null(e.error.translation_m)},
                            {"terr_2d_m", finite_or_null(e.error.translation_2d_m)},
                            {"rerr_deg", finite_or_null(e.error.rotation_deg)},
                            {"score", finite_or_null(e.signals.score)},
                            {"refined_score", finite_or_null(e.signals.refined_score)},
                            {"verification", finite_or_null(e.signals.verification)}});
        j["queries"].push_back(
            {{"query", q.query},
             {"confidence", finite_or_null(q.confidence)},
             {"features", {q.features.best, q.features.margin2, q.features.margin3}},
             {"estimates", std::move(list)}});
    }
    if (r.calibration) {
        nlohmann::ordered_json bins = nlohmann::ordered_json::array();
        for (const ReliabilityBin& b : r.calibration->bins)
            bins.push_back({{"lo", b.lo},
                            {"hi", b.hi},
                            {"count", b.count},
                            {"mean_confidence", b.mean_confidence},
                            {"accuracy", b.accuracy}});
        j["calibration"] = {{"ece", finite_or_null(r.calibration->ece)},
                            {"auroc", finite_or_null(r.calibration->auroc)},
                            {"bins", std::move(bins)}};
    }
    return j;
}

/// The report as a text table in the paper's Table 1 layout (medians over queries within
/// 1 m, recalls in percent), one row for 6-D and one for 2-D, then the room split, chance
/// level and timing.
[[nodiscard]] inline std::string format_report(const EvaluationReport& r) {
    std::string out;
    char line[256];
    std::snprintf(line, sizeof line, "%zu queries in %zu scene(s)\n", r.query_count, r.scene_count);
    out += line;
    out += "      <1m med terr  <1m med rerr   10cm    25cm    50cm     1m   1m&30deg  top-3 1m\n";
    out += "          (cm)          (deg)       (%)     (%)     (%)     (%)     (%)       (%)\n";
    const auto row = [&](const char* name, const EvaluationTable& t) {
        std::snprintf(
            line, sizeof line, "%-4s %10.2f %13.2f %10.2f %7.2f %7.2f %7.2f %8.2f %9.2f\n", name,
            t.top1.median_terr_cm, t.top1.median_rerr_deg, 100.0 * t.top1.recall_10cm,
            100.0 * t.top1.recall_25cm, 100.0 * t.top1.recall_50cm, 100.0 * t.top1.recall_1m,
            100.0 * t.top1.recall_1m_30deg, 100.0 * t.top3_recall_1m);
        out += line;
    };
    row("6D", r.pose_6d);
    row("2D", r.pose_2d);
    const RoomSplit& s = r.rooms;
    std::snprintf(line, sizeof line,
                  "rooms: top-1 in the right room %.2f %%; 2D failures in another room %.2f %% "
                  "(%.2f %% fixed in the top 3), in the right room %.2f %% (%.2f %%)\n",
                  100.0 * s.room_recall, 100.0 * s.other_room, 100.0 * s.other_room_top3,
                  100.0 * s.same_room, 100.0 * s.same_room_top3);
    out += line;
    std::snprintf(line, sizeof line,
                  "chance (a reference position at random, expected): 1m recall %.2f %%\n"
                  "timing: %.3f queries/s, %.3f s prepare per scene, %.1f references per scene\n",
                  100.0 * r.chance_recall_1m, r.queries_per_s, r.prepare_s_per_scene,
                  r.references_per_scene);
    out += line;
    if (r.calibration) {
        std::snprintf(line, sizeof line,
                      "confidence of the top-1 against 'within 1 m': ECE %.3f, AUROC %.3f\n",
                      r.calibration->ece, r.calibration->auroc);
        out += line;
    }
    return out;
}

} // namespace spvloc::localize
