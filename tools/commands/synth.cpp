// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc synth`: writes a procedural home as a Structured3D scene folder.
#include <cstdio>
#include <string>

#include <spvloc/data/generated_home.hpp>
#include <spvloc/scene/home_generator.hpp>

#include "cli.hpp"

namespace {

const spvloc::cli::Registrar registrar{
    "synth",
    {"synth --seed N --out DIR [--furnished]",
     "procedural home as a Structured3D scene folder with RGB panoramas",
     {"furnished", "help"},
     [](const spvloc::cli::Args& args) {
         args.allow_only({"seed", "out", "furnished", "help"});
         const long seed = args.integer("seed", -1);
         if (seed < 0)
             throw spvloc::cli::usage_error("--seed expects a non-negative integer");
         const std::string out = args.str("out");
         // Panoramas of an earlier home in the folder would mix into this one.
         std::error_code ec;
         if (std::filesystem::exists(out, ec) &&
             !(std::filesystem::is_directory(out, ec) && std::filesystem::is_empty(out, ec)))
             throw spvloc::cli::usage_error("--out " + out +
                                            " exists and is not an empty folder (synth writes a "
                                            "whole home; remove it or name a new folder)");
         const spvloc::scene::Scene scene = spvloc::scene::generate_home(
             std::uint64_t(seed), {.furnished = args.flag("furnished")});
         spvloc::data::write_generated_home(scene, out, [](const std::string& step) {
             std::fprintf(stderr, "synth: %s\n", step.c_str());
         });
         std::printf("%s: %zu rooms, %zu panoramas, %zu objects\n", out.c_str(), scene.rooms.size(),
                     scene.panoramas.size(), scene.objects.size());
         return 0;
     },
     {{"--seed N", "the home's seed: the same seed gives the same home"},
      {"--out DIR", "the scene folder to write (must be empty or absent)"},
      {"--furnished", "add furniture (the full panoramas show it, the empty ones do not)"}}}};

} // namespace
