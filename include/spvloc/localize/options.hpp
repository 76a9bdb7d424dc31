// SPDX-License-Identifier: Apache-2.0
/// @file LocalizeOptions: the runtime options of one localization, the two named protocols
/// ("recommended", "paper"), overrides of a protocol's options as the CLI's flags and the
/// Python module's keywords give them, and the one check of their values (check_options), which
/// names each option as its caller calls it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include <spvloc/core/error.hpp>

namespace spvloc::localize {

/// Runtime options of one localization.
struct LocalizeOptions {
    int top_n = 3;             ///< candidates that get a pose (reference EVAL_TOP3)
    int refine_iterations = 0; ///< POSE_REFINE.MAX_ITERS (0 in every shipped reference config)
    /// Candidates refined (best score first, at most top_n); the final estimate is the one whose
    /// last refinement step scores highest. 1 refines the top-1 only, as the reference does;
    /// more than 1 needs refine_iterations > 0.
    int refine_candidates = 1;
    /// Candidates whose estimates lie closer than this (metres, floor plane) to a better
    /// candidate's are passed over, so that the top n are distinct places; they are drawn from
    /// the best candidate_pool_factor · top_n references. 0 takes the top n by score, as the
    /// reference does.
    double candidate_spacing_m = 0.0;
    /// Candidates verified by render-and-compare (best first, at most top_n): the room's
    /// semantic view at each one's final pose, rendered with the query's camera, is compared
    /// with the query semantics the layout decoder reads from the photo (Candidate::
    /// verification); the final estimate is the verified candidate with the highest
    /// score + verify_weight · verification. 0 verifies nothing, as the reference does.
    int verify_candidates = 0;
    double verify_weight = 1.0;
    bool viewport_box = true;   ///< decode the best anchor's box in the top-1 panorama
    bool viewport_mask = false; ///< run the mask decoder on the top-1 panorama
};

/// With LocalizeOptions::candidate_spacing_m, the spaced candidates are drawn from this many
/// times top_n of the best references.
inline constexpr int candidate_pool_factor = 4;

/// The pipeline `spvloc localize` and `eval` run by default, the best measured on the selection
/// set (docs/localization.md, "Verification and confidence"): the top 3 at distinct places
/// (1 m apart), each verified by render-and-compare, the best score + verification chosen.
/// A default-constructed LocalizeOptions is the reference's (the paper's) protocol instead.
[[nodiscard]] inline LocalizeOptions recommended_options() {
    LocalizeOptions o;
    o.top_n = 3;
    o.candidate_spacing_m = 1.0;
    o.verify_candidates = 3;
    o.verify_weight = 1.0;
    return o;
}

/// The options of a named protocol: "recommended" (recommended_options) or "paper" (the
/// reference's). Throws config_error naming `what` for another name.
[[nodiscard]] inline LocalizeOptions protocol_options(std::string_view name,
                                                      const std::string& what = "protocol") {
    if (name == "recommended")
        return recommended_options();
    if (name == "paper")
        return {};
    throw config_error(what + " must be 'recommended' or 'paper', got '" + std::string(name) + "'");
}

/// `o` keeping the top `top` candidates, verifying no more of them than it keeps.
[[nodiscard]] inline LocalizeOptions with_top_n(LocalizeOptions o, int top) {
    o.top_n = top;
    o.verify_candidates = std::min(o.verify_candidates, top);
    return o;
}

/// What each ranking option is called in an error message: the field's name by default, the
/// flag's in the CLI, the keyword's in the Python module.
struct OptionNames {
    std::string_view top_n = "top_n";
    std::string_view refine_iterations = "refine_iterations";
    std::string_view refine_candidates = "refine_candidates";
    std::string_view candidate_spacing = "candidate_spacing_m";
    std::string_view verify_candidates = "verify_candidates";
    std::string_view verify_weight = "verify_weight";
};

/// Throws config_error, naming the option by `names`, for a value out of its range: top_n < 1,
/// refine_iterations < 0, refine_candidates outside [1, top_n] or above 1 without refinement,
/// a negative or non-finite candidate spacing or verification weight, verify_candidates outside
/// [0, top_n]. The one check of the options: the Localizer runs it on every query (it
/// allocates nothing unless it throws).
inline void check_options(const LocalizeOptions& o, const OptionNames& names = {}) {
    const auto fail = [](std::string_view name, const std::string& rule, const auto& value) {
        throw config_error(std::string(name) + " must " + rule + ", got " + std::to_string(value));
    };
    const auto up_to_top = [&](int lo) {
        return "be in [" + std::to_string(lo) + ", " + std::string(names.top_n) + " = " +
               std::to_string(o.top_n) + "]";
    };
    if (o.top_n < 1)
        fail(names.top_n, "be at least 1", o.top_n);
    if (o.refine_iterations < 0)
        fail(names.refine_iterations, "be >= 0", o.refine_iterations);
    if (o.refine_candidates < 1 || o.refine_candidates > o.top_n)
        fail(names.refine_candidates, up_to_top(1), o.refine_candidates);
    if (o.refine_candidates > 1 && o.refine_iterations == 0)
        fail(names.refine_candidates,
             "be 1 without refinement (it re-ranks by refinement, and " +
                 std::string(names.refine_iterations) + " is 0)",
             o.refine_candidates);
    if (!std::isfinite(o.candidate_spacing_m) || o.candidate_spacing_m < 0.0)
        fail(names.candidate_spacing, "be a finite distance in metres >= 0", o.candidate_spacing_m);
    if (o.verify_candidates < 0 || o.verify_candidates > o.top_n)
        fail(names.verify_candidates, up_to_top(0), o.verify_candidates);
    if (!std::isfinite(o.verify_weight) || o.verify_weight < 0.0)
        fail(names.verify_weight, "be a finite weight >= 0", o.verify_weight);
}

/// Overrides of a protocol's ranking options (unset: the protocol's), as the CLI's flags and
/// the Python module's keywords give them.
struct OptionOverrides {
    std::optional<int> top_n = std::nullopt;
    std::optional<int> refine_iterations = std::nullopt;
    std::optional<int> refine_candidates = std::nullopt;
    std::optional<double> candidate_spacing_m = std::nullopt;
    std::optional<int> verify_candidates = std::nullopt;
    std::optional<double> verify_weight = std::nullopt;
};

/// `base` with the overrides applied (a new top_n through with_top_n), checked by
/// check_options with `names`.
[[nodiscard]] inline LocalizeOptions apply_overrides(LocalizeOptions base, const OptionOverrides& o,
                                                     const OptionNames& names = {}) {
    if (o.top_n)
        base = with_top_n(base, *o.top_n);
    base.refine_iterations = o.refine_iterations.value_or(base.refine_iterations);
    base.refine_candidates = o.refine_candidates.value_or(base.refine_candidates);
    base.candidate_spacing_m = o.candidate_spacing_m.value_or(base.candidate_spacing_m);
    base.verify_candidates = o.verify_candidates.value_or(base.verify_candidates);
    base.verify_weight = o.verify_weight.value_or(base.verify_weight);
    check_options(base, names);
    return base;
}

/// The options that change candidates and their scores, as one line: a ConfidenceModel is
/// valid for the options it was fitted with only.
[[nodiscard]] inline std::string pipeline_key(const LocalizeOptions& o) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "top %d, refine %d of %d, spacing %.3g m, verify %d weight %.3g",
                  o.top_n, o.refine_iterations, o.refine_candidates, o.candidate_spacing_m,
                  o.verify_candidates, o.verify_weight);
    return buf;
}

} // namespace spvloc::localize
