// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc convert-zind`: a ZInD tour to Structured3D scene folders, one per floor.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <string>

#include <spvloc/io/image.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/zind.hpp>

#include "cli.hpp"

namespace {

namespace fs = std::filesystem;

/// scene_{tour:04d}{floor} as the reference names its output (tour folder name when it is
/// not a number).
std::string scene_name(const fs::path& tour, std::size_t floor_index) {
    std::string name = tour.filename().string();
    if (name.empty())
        name = tour.parent_path().filename().string();
    const bool numeric =
        !name.empty() && name.size() < 10 &&
        std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::isdigit(c); });
    char buf[64];
    if (numeric) {
        std::snprintf(buf, sizeof buf, "scene_%04d%zu", std::stoi(name), floor_index);
        return buf;
    }
    return "scene_" + name + "_" + std::to_string(floor_index);
}

const spvloc::cli::Registrar registrar{
    "convert-zind",
    {"convert-zind TOUR_DIR OUT_DIR [--floor K]",
     "ZInD tour (zind_data.json + panos/) -> Structured3D scene folders, one per floor",
     {"help"},
     [](const spvloc::cli::Args& args) {
         using namespace spvloc::scene;
         args.allow_only({"floor", "help"});
         if (args.positional().size() != 2)
             throw spvloc::cli::usage_error("expected TOUR_DIR and OUT_DIR");
         const fs::path tour = args.positional()[0], out = args.positional()[1];
         const fs::path data = tour / "zind_data.json";
         const nlohmann::json doc = read_json(data);
         const std::vector<std::string> floors = zind_floor_names(doc, data.string());
         const long only = args.integer("floor", -1);
         if (only >= long(floors.size()))
             throw spvloc::cli::usage_error("--floor " + std::to_string(only) + ": the tour has " +
                                            std::to_string(floors.size()) + " floors");
         for (std::size_t k = 0; k < floors.size(); ++k) {
             if (only >= 0 && std::size_t(only) != k)
                 continue;
             const ZindFloor floor = convert_zind_floor(doc, data.string(), floors[k]);
             const fs::path dir = out / scene_name(tour, k);
             write_scene(floor.scene, dir);
             fs::copy_file(data, dir / "zind_data.json", fs::copy_options::overwrite_existing);
             int images = 0;
             for (std::size_t p = 0; p < floor.panoramas.size(); ++p) {
                 const fs::path src = tour / floor.panoramas[p].image_path;
                 if (!fs::exists(src))
                     continue;
                 const spvloc::io::Image in = spvloc::io::read_image_rgb(src.string());
                 spvloc::io::Image rotated = in;
                 rotated.pixels = rotate_panorama_yaw(in.pixels.data(), in.width, in.height,
                                                      in.channels, floor.panoramas[p].rotation_deg);
                 const fs::path full = panorama_dir(dir, floor.scene.panoramas[p]) / "full";
                 fs::create_directories(full);
                 const std::string ext = src.extension() == ".png" ? "png" : "jpg";
                 spvloc::io::write_image((full / ("rgb_rawlight." + ext)).string(), rotated);
                 ++images;
             }
             std::printf("%s: %s, %zu rooms, %zu panoramas (%d images)\n", dir.string().c_str(),
                         floors[k].c_str(), floor.scene.rooms.size(), floor.scene.panoramas.size(),
                         images);
         }
         return 0;
     },
     {{"--floor K", "convert floor K only (default: every floor, one scene folder each)"}}}};

} // namespace
