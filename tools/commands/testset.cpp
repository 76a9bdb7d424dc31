// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc testset`: perspective test queries cropped from the RGB panoramas of scene
/// folders, with testset.csv in the reference's columns (see localize/testset.hpp).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

#include <spvloc/data/test_set_generation.hpp>

#include "cli.hpp"

namespace {

using spvloc::cli::Args;
using spvloc::cli::usage_error;

/// "60" or "60,90,120".
std::vector<double> parse_fovs(const std::string& text) {
    std::vector<double> out;
    for (std::size_t start = 0;;) {
        const std::size_t comma = text.find(',', start);
        const std::string item = text.substr(start, comma - start);
        double v = 0.0;
        const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
        if (item.empty() || ec != std::errc() || end != item.data() + item.size() ||
            !std::isfinite(v))
            throw usage_error("--fov expects degrees or a comma-separated list (60,90,120), got '" +
                              text + "'");
        out.push_back(v);
        if (comma == std::string::npos)
            break;
        start = comma + 1;
    }
    return out;
}

int run(const Args& args) {
    args.allow_only({"out", "fov", "pitch-range", "roll-range", "seed", "per-pano", "furniture",
                     "paper-roll", "size", "help"});
    if (args.positional().empty())
        throw usage_error("expected at least one SCENE folder");
    spvloc::data::TestSetOptions options;
    options.fov_deg = parse_fovs(args.str("fov"));
    // Integers beyond int would wrap into valid-looking values; the library checks the ranges.
    const auto int_option = [&](const char* name, int fallback) {
        return int(args.integer(name, fallback, std::numeric_limits<int>::min(),
                                std::numeric_limits<int>::max()));
    };
    options.pitch_range_deg = int_option("pitch-range", options.pitch_range_deg);
    options.roll_range_deg = int_option("roll-range", options.roll_range_deg);
    const long seed = args.integer("seed", 0);
    if (seed < 0)
        throw usage_error("--seed must be non-negative, got " + std::to_string(seed));
    options.seed = std::uint64_t(seed);
    options.per_pano = int_option("per-pano", options.per_pano);
    options.image_size = int_option("size", options.image_size);
    const std::string furniture = args.str("furniture", "full");
    if (furniture == "full")
        options.furniture = spvloc::data::FurnitureLevel::full;
    else if (furniture == "empty")
        options.furniture = spvloc::data::FurnitureLevel::empty;
    else if (furniture == "both")
        options.furniture = spvloc::data::FurnitureLevel::both;
    else
        throw usage_error("--furniture must be full, empty or both, got '" + furniture + "'");
    if (args.flag("paper-roll"))
        options.roll_axis = spvloc::geometry::RollAxis::paper;
    const std::string out = args.str("out");

    std::vector<std::filesystem::path> scenes(args.positional().begin(), args.positional().end());
    const auto summary = spvloc::data::generate_test_set(
        scenes, out, options, [](const std::string& line) { std::printf("%s\n", line.c_str()); });
    std::printf("wrote %s/testset.csv: %zu queries from %zu poses at %zu panoramas "
                "(%zu poses failed the filter %d times, %zu panoramas skipped)\n",
                out.c_str(), summary.queries, summary.samples, summary.panoramas,
                summary.rejected_samples, options.max_attempts, summary.skipped_panoramas);
    return 0;
}

const spvloc::cli::Registrar registrar{
    "testset",
    {"testset SCENE... --out DIR --fov DEG[,DEG...] [--pitch-range D] [--roll-range D] "
     "[--seed N] [--per-pano K] [--furniture full|empty|both] [--paper-roll] [--size S]",
     "perspective test queries cropped from RGB panoramas (or the panoramas turned), with "
     "testset.csv",
     {"help", "paper-roll"},
     run,
     {{"--out DIR", "the test set folder to write"},
      {"--fov DEG[,DEG...]", "full horizontal FoV of the crops; one set per FoV; 360 gives "
                             "panorama queries: each whole panorama turned to a random heading "
                             "(with --pitch-range 0 --roll-range 0)"},
      {"--pitch-range D", "pitch drawn from [-D, D] degrees, integers (default 10)"},
      {"--roll-range D", "roll drawn from [-D, D] degrees, integers (default 10)"},
      {"--seed N", "draws of yaw, pitch and roll (default 0)"},
      {"--per-pano K", "poses per panorama (default 1)"},
      {"--furniture F", "crop the full (default), empty or both RGB panoramas"},
      {"--paper-roll", "roll about R2·z as the paper's test sets do (default: corrected)"},
      {"--size S", "crop edge in pixels (default 320, the reference's)"}}}};

} // namespace
