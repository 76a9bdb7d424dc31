// SPDX-License-Identifier: Apache-2.0
/// @file Shared by `spvloc prepare`, `localize` and `eval`: grid, ranking and panorama options,
/// and the progress of reference preparation on stderr.
#pragma once

#include <algorithm>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/localize/grid.hpp>
#include <spvloc/localize/localizer.hpp>
#include <spvloc/localize/panorama.hpp>
#include <spvloc/localize/reference_set.hpp>

#include "cli.hpp"

namespace spvloc::cli {

/// Grid options shared by prepare and localize (names of the grid flags).
inline const std::set<std::string> grid_options{"grid", "grid-step", "height"};

/// The grid of --grid global|rooms, --grid-step M and --height M over the reference's default.
[[nodiscard]] inline localize::GridSpec grid_from_args(const Args& args) {
    localize::GridOverrides o;
    try {
        if (args.has("grid"))
            o.scheme = localize::parse_grid_scheme(args.str("grid"));
        if (args.has("grid-step"))
            o.step_m = args.number("grid-step");
        if (args.has("height"))
            o.height_m = args.number("height");
        return localize::apply_overrides(localize::reference_grid, o);
    } catch (const config_error& e) {
        throw usage_error(e.what());
    }
}

/// --help of the grid options.
inline const std::vector<OptionHelp> grid_help{
    {"--grid global|rooms",
     "reference grid: one lattice over the home (default, the paper's) or one per room"},
    {"--grid-step M", "grid spacing in metres (default 1.2)"},
    {"--height M", "absolute z of the reference panoramas in metres (default 1.4)"}};

/// --help of the ranking options.
inline const std::vector<OptionHelp> ranking_help{
    {"--protocol P",
     "recommended (default: top 3 at least 1 m apart, each verified) or paper (the reference's "
     "top 3 by score); the flags below override it"},
    {"--top N", "candidates that get a pose (default 3)"},
    {"--refine K",
     "refinement iterations: render a panorama at the estimate and re-run (default 0)"},
    {"--refine-candidates M", "refine the best M of the top N, keep the best-scoring (default 1)"},
    {"--candidate-spacing D",
     "the top N at least D metres apart in the floor plan (default 1; paper 0)"},
    {"--verify M",
     "verify the best M by rendering the model at each pose and comparing with the photo's "
     "decoded semantics (default 3; paper 0; needs the scene)"},
    {"--verify-weight W", "weight of the verification in the ranking score (default 1)"}};

/// Bounds of --top (the localizer keeps at most every reference anyway) and --refine (each
/// iteration renders a panorama and reruns the network per candidate).
inline constexpr long max_top = 1000, max_refine = 20;

/// Ranking options shared by localize and eval (names of the flags).
inline const std::set<std::string> ranking_options{
    "protocol",          "top",    "refine",       "refine-candidates",
    "candidate-spacing", "verify", "verify-weight"};

/// The ranking flags by the names of the options they set (for check_options' messages).
inline const localize::OptionNames ranking_flag_names{
    "--top",    "--refine",       "--refine-candidates", "--candidate-spacing",
    "--verify", "--verify-weight"};

/// The LocalizeOptions of the ranking flags over `--protocol recommended` (the default,
/// localize::recommended_options: top 3 spaced 1 m apart, all 3 verified) or `--protocol
/// paper` (the reference's: top 3 by score, no spacing, verification or refinement):
/// --top N, --refine K (refinement iterations), --refine-candidates M (refine the best M of
/// the top N, keep the best-scoring refinement), --candidate-spacing D (metres between the
/// top N in the floor plane), --verify M (verify the best M of the top N by render-and-compare)
/// and --verify-weight W (the verification's weight in the ranking score). The values are
/// checked by localize::check_options, which names the flags.
[[nodiscard]] inline localize::LocalizeOptions ranking_from_args(const Args& args) {
    localize::OptionOverrides o;
    if (args.has("top"))
        o.top_n = int(args.integer("top", 0, 1, max_top));
    if (args.has("refine"))
        o.refine_iterations = int(args.integer("refine", 0, 0, max_refine));
    if (args.has("refine-candidates"))
        o.refine_candidates = int(args.integer("refine-candidates", 0, 0, max_top));
    if (args.has("candidate-spacing"))
        o.candidate_spacing_m = args.number("candidate-spacing");
    if (args.has("verify"))
        o.verify_candidates = int(args.integer("verify", 0, 0, max_top));
    if (args.has("verify-weight"))
        o.verify_weight = args.number("verify-weight");
    try {
        return localize::apply_overrides(
            localize::protocol_options(args.str("protocol", "recommended"), "--protocol"), o,
            ranking_flag_names);
    } catch (const config_error& e) {
        throw usage_error(e.what());
    }
}

/// Panorama options shared by localize and eval (names of the flags) and their --help.
inline const std::set<std::string> panorama_options{"views"};
inline const std::vector<OptionHelp> panorama_help{
    {"--views N", "panorama queries: perspective crops per panorama, localized jointly "
                  "(default 8, FoV 90 each)"}};

/// The PanoramaOptions of --views N, each view localized with `view_options`.
[[nodiscard]] inline localize::PanoramaOptions
panorama_from_args(const Args& args, const localize::LocalizeOptions& view_options) {
    localize::PanoramaOptions o;
    o.views = int(args.integer("views", o.views, 1, 36));
    o.view_options = view_options;
    return o;
}

/// Progress of reference preparation on stderr: a line per 10 % (and the last one).
[[nodiscard]] inline localize::Progress prepare_progress() {
    return [last_decile = -1](int done, int total) mutable {
        const int decile = done * 10 / total;
        if (decile != last_decile || done == total)
            std::fprintf(stderr, "prepare: %d/%d reference panoramas rendered and encoded\n", done,
                         total);
        last_decile = decile;
    };
}

} // namespace spvloc::cli
