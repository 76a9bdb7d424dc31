// SPDX-License-Identifier: Apache-2.0
/// @file Confidence of a localization: the probability that the final estimate lies within 1 m
/// of the truth, as a logistic model of the candidates' ranking scores (score + weight ·
/// verification; see LocalizeOptions), fitted on a selection set (`spvloc eval
/// --fit-confidence`) and stored in the weight file's `confidence` metadata; and how well a
/// set of confidences is calibrated (expected calibration error, AUROC, reliability bins).
/// The confidence is the project's extension; the reference reports raw scores only.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <spvloc/core/error.hpp>

namespace spvloc::localize {

/// The weight-file metadata key that holds a ConfidenceModel (ConfidenceModel::to_json).
inline constexpr const char* confidence_metadata_key = "confidence";

/// Candidates whose estimates lie closer than this (metres, floor plane) are one place: the
/// confidence's margins are taken to the best candidates elsewhere.
inline constexpr double distinct_place_m = 1.0;

/// A localization is ambiguous when the best candidate elsewhere ranks within this of the
/// final estimate (ranking-score units).
inline constexpr double ambiguity_margin = 0.05;

/// What the confidence is computed from: the final estimate's ranking score and its margins to
/// the best and second-best candidates at distinct places (a missing one counts as 0).
struct ConfidenceFeatures {
    double best = 0.0;
    double margin2 = 0.0;
    double margin3 = 0.0;
};

/// A logistic model of "within 1 m" given ConfidenceFeatures, valid for the one pipeline
/// (`pipeline`, localize::pipeline_key of the options) it was fitted on.
struct ConfidenceModel {
    std::array<double, 4> weights{}; ///< of best, margin2, margin3, then the bias
    std::string pipeline;            ///< the options it was fitted for
    std::size_t fitted_queries = 0;  ///< queries of the fit

    /// The probability, in (0, 1).
    [[nodiscard]] double operator()(const ConfidenceFeatures& f) const noexcept {
        const double z =
            weights[0] * f.best + weights[1] * f.margin2 + weights[2] * f.margin3 + weights[3];
        return 1.0 / (1.0 + std::exp(-z));
    }

    [[nodiscard]] std::string to_json() const {
        return nlohmann::ordered_json{{"weights", weights},
                                      {"features", "best,margin2,margin3,bias"},
                                      {"pipeline", pipeline},
                                      {"fitted_queries", fitted_queries}}
            .dump();
    }

    /// Parses to_json()'s text; throws format_error naming `what` for anything else.
    [[nodiscard]] static ConfidenceModel from_json(const std::string& text,
                                                   const std::string& what) {
        ConfidenceModel m;
        try {
            const auto j = nlohmann::json::parse(text);
            const auto w = j.at("weights").get<std::vector<double>>();
            if (w.size() != m.weights.size() ||
                !std::all_of(w.begin(), w.end(), [](double v) { return std::isfinite(v); }))
                throw format_error("weights must be 4 finite numbers");
            std::copy(w.begin(), w.end(), m.weights.begin());
            m.pipeline = j.at("pipeline").get<std::string>();
            m.fitted_queries = j.value("fitted_queries", std::size_t(0));
        } catch (const std::exception& e) {
            throw format_error(what + ": confidence model: " + e.what());
        }
        return m;
    }
};

/// Fits a ConfidenceModel by Newton's method on the logistic log-likelihood (L2 1e-3 on every
/// weight, so that separable data stay finite). Throws config_error when the lists differ in
/// length or hold no hit or no miss.
[[nodiscard]] inline ConfidenceModel fit_confidence(std::span<const ConfidenceFeatures> x,
                                                    std::span<const std::uint8_t> hit,
                                                    std::string pipeline) {
    if (x.size() != hit.size())
        throw config_error("fit_confidence: " + std::to_string(x.size()) + " feature rows but " +
                           std::to_string(hit.size()) + " outcomes");
    const auto hits = std::size_t(std::count_if(hit.begin(), hit.end(), [](auto h) { return h; }));
    if (hits == 0 || hits == hit.size())
        throw config_error("fit_confidence: needs hits and misses, got " + std::to_string(hits) +
                           " hits of " + std::to_string(hit.size()));
    const auto row = [&](std::size_t i) {
        return Eigen::Vector4d(x[i].best, x[i].margin2, x[i].margin3, 1.0);
    };
    Eigen::Vector4d w = Eigen::Vector4d::Zero();
    for (int iteration = 0; iteration < 100; ++iteration) {
        Eigen::Vector4d g = 1e-3 * w;
        Eigen::Matrix4d h = 1e-3 * Eigen::Matrix4d::Identity();
        for (std::size_t i = 0; i < x.size(); ++i) {
            const Eigen::Vector4d r = row(i);
            const double p = 1.0 / (1.0 + std::exp(-r.dot(w)));
            g += (p - double(hit[i] != 0)) * r;
            h += p * (1.0 - p) * r * r.transpose();
        }
        const Eigen::Vector4d step = h.ldlt().solve(g);
        w -= step;
        if (step.norm() < 1e-10)
            break;
    }
    ConfidenceModel m;
    std::copy(w.data(), w.data() + 4, m.weights.begin());
    m.pipeline = std::move(pipeline);
    m.fitted_queries = x.size();
    return m;
}

/// One bin of a reliability diagram: the queries whose confidence lies in [lo, hi).
struct ReliabilityBin {
    double lo = 0.0, hi = 0.0;
    std::size_t count = 0;
    double mean_confidence = 0.0; ///< 0 for an empty bin
    double accuracy = 0.0;        ///< fraction of hits, 0 for an empty bin
};

/// How well confidences match outcomes.
struct Calibration {
    /// Expected calibration error: Σ_bins (count / n) · |accuracy − mean confidence|.
    double ece = std::numeric_limits<double>::quiet_NaN();
    /// Probability that a random hit has a higher confidence than a random miss (ties count ½);
    /// NaN without hits or without misses.
    double auroc = std::numeric_limits<double>::quiet_NaN();
    std::vector<ReliabilityBin> bins; ///< equal-width bins over [0, 1], the last one closed
};

/// The calibration of `confidence` (each in [0, 1]) against `hit`, with `bin_count` bins.
/// Throws config_error when the lists differ in length or are empty.
[[nodiscard]] inline Calibration calibration(std::span<const double> confidence,
                                             std::span<const std::uint8_t> hit,
                                             int bin_count = 10) {
    if (confidence.size() != hit.size() || confidence.empty() || bin_count < 1)
        throw config_error("calibration: " + std::to_string(confidence.size()) + " confidences, " +
                           std::to_string(hit.size()) + " outcomes, " + std::to_string(bin_count) +
                           " bins");
    const std::size_t n = confidence.size();
    Calibration c;
    c.bins.resize(std::size_t(bin_count));
    for (int b = 0; b < bin_count; ++b)
        c.bins[std::size_t(b)].lo = double(b) / bin_count,
        c.bins[std::size_t(b)].hi = double(b + 1) / bin_count;
    for (std::size_t i = 0; i < n; ++i) {
        const int b = std::clamp(int(confidence[i] * bin_count), 0, bin_count - 1);
        ReliabilityBin& bin = c.bins[std::size_t(b)];
        ++bin.count;
        bin.mean_confidence += confidence[i];
        bin.accuracy += hit[i] != 0;
    }
    c.ece = 0.0;
    for (ReliabilityBin& bin : c.bins)
        if (bin.count > 0) {
            bin.mean_confidence /= double(bin.count);
            bin.accuracy /= double(bin.count);
            c.ece += double(bin.count) / double(n) * std::abs(bin.accuracy - bin.mean_confidence);
        }
    // Mann–Whitney U from average ranks (ties share their mean rank).
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return confidence[a] < confidence[b]; });
    double hit_rank_sum = 0.0, hits = 0.0;
    for (std::size_t i = 0; i < n;) {
        std::size_t j = i;
        while (j < n && confidence[order[j]] == confidence[order[i]])
            ++j;
        const double rank = 0.5 * double(i + 1 + j); // mean of ranks i+1 … j
        for (std::size_t k = i; k < j; ++k)
            if (hit[order[k]]) {
                hit_rank_sum += rank;
                hits += 1.0;
            }
        i = j;
    }
    const double misses = double(n) - hits;
    if (hits > 0 && misses > 0)
        c.auroc = (hit_rank_sum - hits * (hits + 1.0) / 2.0) / (hits * misses);
    return c;
}

} // namespace spvloc::localize
