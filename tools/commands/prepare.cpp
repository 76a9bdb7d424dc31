// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc prepare`: renders and encodes the reference panoramas of a scene once and
/// writes them as a reference cache for `spvloc localize --cache`.
#include <cstdio>
#include <string>

#include <spvloc/localize/building_localizer.hpp>
#include <spvloc/localize/reference_cache.hpp>
#include <spvloc/localize/reference_set.hpp>

#include "cli.hpp"
#include "localize_common.hpp"

namespace {

using spvloc::cli::Args;
using spvloc::cli::usage_error;

int run(const Args& args) {
    std::set<std::string> allowed{"model", "out", "threads", "precision", "help"};
    allowed.insert(spvloc::cli::grid_options.begin(), spvloc::cli::grid_options.end());
    args.allow_only(allowed);
    if (args.positional().size() != 1)
        throw usage_error("expected one SCENE (folder or annotation_3d.json)");
    const std::string scene_path = args.positional()[0];
    const std::string out = args.str("out");
    const auto grid = spvloc::cli::grid_from_args(args);
    spvloc::cli::apply_threads(args);
    const auto precision = spvloc::cli::precision_from_args(args);
    std::vector<std::filesystem::path> inputs = spvloc::cli::scene_inputs(scene_path);
    inputs.emplace_back(args.str("model"));
    spvloc::cli::refuse_overwriting(out, "out", inputs);

    const auto localizer = spvloc::localize::BuildingLocalizer::from_scene(
        args.str("model"), scene_path, grid, spvloc::cli::prepare_progress(), precision);
    const auto& refs = localizer.references();
    const auto& timing = localizer.prepare_timing();
    spvloc::localize::write_reference_cache(out, refs);
    std::printf("%d reference panoramas (%s grid, step %.3f m, z %.3f m), model '%s' %s\n"
                "render %.1f ms, encode %.1f ms (%.2f ms per reference)\nwrote %s\n",
                refs.size(), std::string(spvloc::localize::grid_scheme_name(grid.scheme)).c_str(),
                grid.step_mm * 1e-3, grid.height_mm * 1e-3, refs.architecture.c_str(),
                refs.model_fingerprint.c_str(), timing.render_ms, timing.encode_ms,
                (timing.render_ms + timing.encode_ms) / refs.size(), out.c_str());
    return 0;
}

const spvloc::cli::Registrar registrar{
    "prepare",
    {"prepare SCENE --model M [--grid global|rooms --grid-step M --height M --threads N "
     "--precision P] --out CACHE",
     "render and encode a scene's reference panoramas into a cache file",
     {"help"},
     run,
     spvloc::cli::joined(
         {{{"--model M", "the network's weights"}, {"--out CACHE", "the reference cache to write"}},
          spvloc::cli::grid_help,
          spvloc::cli::compute_help})}};

} // namespace
