// SPDX-License-Identifier: Apache-2.0
/// @file Panorama queries: an upright equirectangular photo of any size and heading, localized
/// as `views` perspective crops at evenly spaced yaw offsets (pitch and roll 0), each by the
/// Localizer, whose candidates are then pooled. Every candidate votes for a panorama position
/// and heading (its yaw minus its crop's offset) with its ranking score; a hypothesis is
/// supported, per view, by that view's best vote within cluster_m and cluster_deg of it. The
/// best-supported hypothesis wins and its position and heading are the support-weighted means
/// of the agreeing votes; the next hypotheses are the best at distinct places (cluster_m away).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize/localizer.hpp>

namespace spvloc::localize {

/// How a panorama query is cut and pooled.
struct PanoramaOptions {
    int views = 8;              ///< crops at yaw offsets 0, 360°/views, ... from the centre column
    double view_fov_deg = 90.0; ///< each crop's full horizontal (= vertical) FoV
    int view_size_px = 320;     ///< each crop's side (the test sets' crops)
    double cluster_m = 1.0;     ///< votes agree within this distance in the floor plane ...
    double cluster_deg = 20.0;  ///< ... and this heading difference
    int hypotheses = 3;         ///< ranked answers at distinct places
    LocalizeOptions view_options = recommended_options(); ///< how each crop is localized
};

/// One candidate's vote: where the panorama is and where its centre column looks.
struct PanoramaVote {
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    double heading_rad = 0.0; ///< world yaw of the panorama's centre column
    double weight = 0.0;      ///< the candidate's ranking score
    int view = -1;            ///< which crop it comes from
};

/// One pooled answer.
struct PanoramaHypothesis {
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    double heading_rad = 0.0;
    double support = 0.0; ///< summed weight of the agreeing votes (one per view at most)
    int agreeing_views = 0;
    /// world_from_camera of the panorama's centre view: yaw = heading, pitch and roll 0.
    [[nodiscard]] geometry::Pose pose() const {
        return geometry::query_pose(position_m, {heading_rad, 0.0, 0.0});
    }
};

/// The outcome of a panorama query.
struct PanoramaResult {
    std::vector<PanoramaHypothesis> hypotheses; ///< best first, at distinct places
    std::vector<double> view_yaw_rad;           ///< each crop's offset from the centre column
    std::vector<LocalizeResult> views;          ///< each crop's localization
    std::vector<PanoramaVote> votes;
    double total_ms = 0.0;

    [[nodiscard]] const PanoramaHypothesis& best() const { return hypotheses.at(0); }
};

namespace detail {

/// a − b wrapped into (−π, π].
inline double angle_difference(double a, double b) {
    return std::remainder(a - b, 2.0 * std::numbers::pi);
}

inline void validate(const PanoramaOptions& o) {
    if (o.views < 1 || o.views > 36)
        throw config_error("panorama: views must lie in [1, 36], got " + std::to_string(o.views));
    if (!(o.view_fov_deg > 0.0 && o.view_fov_deg < 180.0))
        throw config_error("panorama: the view FoV must lie in (0, 180) degrees");
    if (o.view_size_px < min_query_side_px || o.view_size_px > 4096)
        throw config_error("panorama: the view size must lie in [" +
                           std::to_string(min_query_side_px) + ", 4096] px");
    if (!(o.cluster_m > 0.0) || !(o.cluster_deg > 0.0) || o.hypotheses < 1)
        throw config_error("panorama: cluster distance, cluster angle and hypotheses must be "
                           "positive");
}

} // namespace detail

/// Pools the votes of the views into at most `o.hypotheses` answers at distinct places (see the
/// file comment). Votes of no weight still count; an empty list gives no answer.
[[nodiscard]] inline std::vector<PanoramaHypothesis>
pool_panorama_votes(const std::vector<PanoramaVote>& votes, int views, const PanoramaOptions& o) {
    using detail::angle_difference;
    const double max_angle = deg_to_rad(o.cluster_deg);
    std::vector<PanoramaHypothesis> out;
    std::vector<bool> free(votes.size(), true);
    while (int(out.size()) < o.hypotheses) {
        // For a seed, the best agreeing free vote of each view.
        const auto agreeing = [&](const PanoramaVote& seed) {
            std::vector<int> best(std::size_t(std::max(views, 0)), -1);
            for (std::size_t i = 0; i < votes.size(); ++i) {
                const PanoramaVote& v = votes[i];
                if (!free[i] || v.view < 0 || v.view >= views ||
                    (v.position_m - seed.position_m).head<2>().norm() >= o.cluster_m ||
                    std::abs(angle_difference(v.heading_rad, seed.heading_rad)) >= max_angle)
                    continue;
                int& b = best[std::size_t(v.view)];
                if (b < 0 || v.weight > votes[std::size_t(b)].weight)
                    b = int(i);
            }
            return best;
        };
        double best_support = -1.0;
        std::vector<int> members;
        for (std::size_t s = 0; s < votes.size(); ++s) {
            if (!free[s])
                continue;
            const std::vector<int> m = agreeing(votes[s]);
            double support = 0.0;
            for (int i : m)
                support += i >= 0 ? votes[std::size_t(i)].weight : 0.0;
            if (support > best_support) {
                best_support = support;
                members = m;
            }
        }
        if (best_support < 0.0)
            break;
        PanoramaHypothesis h;
        double weight = 0.0, sin_sum = 0.0, cos_sum = 0.0;
        for (int i : members) {
            if (i < 0)
                continue;
            const PanoramaVote& v = votes[std::size_t(i)];
            const double w = std::max(v.weight, 1e-9);
            h.position_m += w * v.position_m;
            sin_sum += w * std::sin(v.heading_rad);
            cos_sum += w * std::cos(v.heading_rad);
            weight += w;
            h.support += v.weight;
            ++h.agreeing_views;
        }
        h.position_m /= weight;
        h.heading_rad = std::atan2(sin_sum, cos_sum);
        out.push_back(h);
        // The next answer lies at another place: votes near this one are used up.
        for (std::size_t i = 0; i < votes.size(); ++i)
            if ((votes[i].position_m - h.position_m).head<2>().norm() < o.cluster_m)
                free[i] = false;
    }
    return out;
}

/// Whether a width × height image can be an equirectangular panorama: twice as wide as high,
/// ±1 %.
[[nodiscard]] inline bool has_panorama_size(int width, int height) {
    return height > 0 && std::abs(width - 2.0 * height) <= 0.01 * width;
}

/// Throws config_error naming `what` unless has_panorama_size(width, height).
inline void check_panorama_size(int width, int height, const std::string& what) {
    if (!has_panorama_size(width, height))
        throw config_error(what + ": an equirectangular panorama is twice as wide as high, got " +
                           std::to_string(height) + "x" + std::to_string(width));
}

/// The camera of every crop of a panorama query: square, `view_fov_deg`, `view_size_px`.
[[nodiscard]] inline geometry::PinholeCamera panorama_view_camera(const PanoramaOptions& o) {
    return geometry::PinholeCamera::from_fov(deg_to_rad(o.view_fov_deg), o.view_size_px,
                                             o.view_size_px);
}

/// The crop of `pano` at yaw offset `yaw_rad` from its centre column (pitch and roll 0).
[[nodiscard]] inline geometry::ImageU8 panorama_view(const geometry::ImageU8& pano, double yaw_rad,
                                                     const PanoramaOptions& o) {
    return geometry::perspective_crop(
        pano.view(), geometry::query_pose(Eigen::Vector3d::Zero(), {yaw_rad, 0.0, 0.0}),
        panorama_view_camera(o));
}

/// The level pose of the crop at yaw offset `yaw_rad` of a panorama whose centre view has
/// pose `centre`.
[[nodiscard]] inline geometry::Pose panorama_view_pose(const geometry::Pose& centre,
                                                       double yaw_rad) {
    return geometry::query_pose(centre.position_m(),
                                {geometry::yaw_rad(centre) + yaw_rad, 0.0, 0.0});
}

/// Localizes an upright equirectangular photo `pano` (width = 2 × height, ±1 %) with
/// `localizer`. Throws config_error for bad options or a panorama of another aspect, and what
/// Localizer::localize throws.
template <nn::NetworkConfig Config>
[[nodiscard]] PanoramaResult localize_panorama(Localizer<Config>& localizer,
                                               const geometry::ImageU8& pano,
                                               const PanoramaOptions& o = {}) {
    const auto t0 = std::chrono::steady_clock::now();
    detail::validate(o);
    check_panorama_size(pano.width, pano.height, "panorama");
    PanoramaResult res;
    const geometry::PinholeCamera camera = panorama_view_camera(o);
    for (int k = 0; k < o.views; ++k) {
        const double offset = 2.0 * std::numbers::pi * k / o.views;
        LocalizeResult r =
            localizer.localize(panorama_view(pano, offset, o), camera, o.view_options);
        for (const Candidate& c : r.candidates)
            res.votes.push_back(
                {c.final_pose().position_m(),
                 detail::angle_difference(geometry::yaw_rad(c.final_pose()), offset),
                 Localizer<Config>::ranking_score(c, o.view_options), k});
        res.view_yaw_rad.push_back(offset);
        res.views.push_back(std::move(r));
    }
    res.hypotheses = pool_panorama_votes(res.votes, o.views, o);
    if (res.hypotheses.empty())
        throw config_error("panorama: no view gave a candidate");
    res.total_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return res;
}

} // namespace spvloc::localize
