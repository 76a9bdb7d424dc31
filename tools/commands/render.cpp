// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc render`: semantic, depth, normal or photo-like RGB images of a scene, as an
/// equirectangular panorama or (with --yaw/--pitch/--roll/--fov) a perspective view.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/render.hpp>
#include <spvloc/scene/s3d.hpp>

#include "cli.hpp"

namespace {

using spvloc::cli::Args;
using spvloc::cli::usage_error;

/// "HxW" with positive integers.
std::pair<int, int> parse_size(const std::string& text) {
    const auto x = text.find('x');
    int h = 0, w = 0;
    try {
        if (x == std::string::npos)
            throw std::invalid_argument("");
        std::size_t used_h = 0, used_w = 0;
        h = std::stoi(text.substr(0, x), &used_h);
        w = std::stoi(text.substr(x + 1), &used_w);
        if (used_h != x || used_w != text.size() - x - 1)
            throw std::invalid_argument("");
    } catch (const std::exception&) {
        throw usage_error("--size expects HxW (e.g. 128x256), got '" + text + "'");
    }
    if (h <= 0 || w <= 0)
        throw usage_error("--size " + text + ": height and width must be positive");
    if (std::uint64_t(h) * std::uint64_t(w) > spvloc::io::max_image_pixels)
        throw usage_error("--size " + text + ": more than the " +
                          std::to_string(spvloc::io::max_image_pixels / 1000000) +
                          " megapixels spvloc writes or reads");
    return {h, w};
}

/// An rgb knob (a light strength or the glass-door share) in [0, max] (default 0), or throws
/// usage_error naming it.
float rgb_amount(const Args& args, const std::string& name, float max) {
    const float value = float(args.number(name, 0.0));
    if (!(value >= 0.0f && value <= max))
        throw usage_error("--" + name + " must lie in [0, " + std::to_string(int(max)) + "], got " +
                          args.str(name));
    return value;
}

int run(const Args& args) {
    args.allow_only({"at", "kind", "size", "yaw", "pitch", "roll", "fov", "out", "extent", "empty",
                     "seed", "fill-light", "light-samples", "sun", "window-light", "glass-doors",
                     "help"});
    if (args.positional().size() != 1)
        throw usage_error("expected one SCENE (folder or annotation_3d.json)");
    const std::string kind = args.str("kind", "semantic");
    if (kind != "semantic" && kind != "depth" && kind != "normal" && kind != "rgb")
        throw usage_error("--kind must be semantic, depth, normal or rgb, got '" + kind + "'");
    const std::vector<double> at = args.numbers("at", 3);
    const Eigen::Vector3d position(at[0], at[1], at[2]);
    const bool perspective =
        args.has("yaw") || args.has("pitch") || args.has("roll") || args.has("fov");
    const auto [height, width] = parse_size(args.str("size", perspective ? "256x256" : "128x256"));
    const std::string out = args.str("out");
    spvloc::cli::refuse_overwriting(out, "out", spvloc::cli::scene_inputs(args.positional()[0]));
    const std::string extent_name = args.str("extent", kind == "rgb" ? "home" : "room");
    if (extent_name != "room" && extent_name != "home")
        throw usage_error("--extent must be room or home, got '" + extent_name + "'");
    const auto extent =
        extent_name == "room" ? spvloc::render::Extent::room : spvloc::render::Extent::home;

    const spvloc::scene::Scene scene = spvloc::scene::read_scene(args.positional()[0]);
    std::optional<spvloc::geometry::Pose> pose;
    std::optional<spvloc::geometry::PinholeCamera> camera;
    if (perspective) {
        pose =
            spvloc::geometry::query_pose(position, {spvloc::deg_to_rad(args.number("yaw", 0.0)),
                                                    spvloc::deg_to_rad(args.number("pitch", 0.0)),
                                                    spvloc::deg_to_rad(args.number("roll", 0.0))});
        const double fov_deg = args.number("fov", 90.0);
        if (!(fov_deg > 0.0 && fov_deg < 180.0))
            throw usage_error("--fov " + std::to_string(fov_deg) + " must lie in (0, 180) degrees");
        camera =
            spvloc::geometry::PinholeCamera::from_fov(spvloc::deg_to_rad(fov_deg), width, height);
    }
    spvloc::geometry::ImageU8 img;
    if (kind == "rgb") {
        if (extent == spvloc::render::Extent::room)
            throw usage_error("--kind rgb renders the whole home (--extent home)");
        const spvloc::render::PhotoRenderer renderer(scene);
        spvloc::render::PhotoOptions options;
        options.seed = std::uint64_t(args.integer("seed", 0));
        options.furnished = !args.flag("empty");
        options.fill_light = rgb_amount(args, "fill-light", spvloc::render::max_fill_light);
        options.sun = rgb_amount(args, "sun", spvloc::render::max_sun);
        options.window_light = rgb_amount(args, "window-light", spvloc::render::max_window_light);
        options.glass_doors = rgb_amount(args, "glass-doors", 1.0f);
        options.light_samples =
            int(args.integer("light-samples", 1, 1, spvloc::render::max_light_samples));
        img = perspective ? renderer.perspective(*pose, *camera, options)
                          : renderer.panorama(position, width, height, options);
    } else {
        for (const char* rgb_only :
             {"fill-light", "light-samples", "sun", "window-light", "glass-doors"})
            if (args.has(rgb_only))
                throw usage_error("--" + std::string(rgb_only) + " applies to --kind rgb only");
        const spvloc::render::SceneRenderer renderer(scene);
        const spvloc::render::Channels channels{kind == "semantic", kind == "depth",
                                                kind == "normal"};
        const spvloc::render::GBuffer g =
            perspective ? renderer.perspective(*pose, *camera, extent, channels)
                        : renderer.panorama(position, width, height, extent, channels);
        img = kind == "semantic" ? spvloc::render::colorize_semantic(g)
              : kind == "depth"  ? spvloc::render::colorize_depth(g)
                                 : spvloc::render::colorize_normal(g);
    }
    spvloc::io::write_image(out, img);
    std::printf("wrote %s (%dx%d %s %s)\n", out.c_str(), height, width, kind.c_str(),
                perspective ? "perspective" : "panorama");
    return 0;
}

const spvloc::cli::Registrar registrar{
    "render",
    {"render SCENE --at X,Y,Z [--kind semantic|depth|normal|rgb] [--yaw D --pitch D --roll D "
     "--fov D] [--size HxW] [--extent room|home] [--empty] [--seed N] [--fill-light L] "
     "[--light-samples N] [--sun S] [--window-light W] [--glass-doors G] --out F.png",
     "render a panorama or perspective view of a scene (metres, degrees)",
     {"help", "empty"},
     run,
     {{"--at X,Y,Z", "camera position in metres"},
      {"--kind K", "semantic (default), depth, normal or rgb (photo-like)"},
      {"--yaw D", "a perspective view (with any of the next three) turned D degrees from +y "
                  "towards +x; without them a panorama"},
      {"--pitch D", "perspective pitch in degrees, positive looking up"},
      {"--roll D", "perspective roll in degrees about the viewing axis"},
      {"--fov D", "perspective full horizontal FoV in degrees (default 90)"},
      {"--size HxW", "image size (default 128x256 panorama, 256x256 view)"},
      {"--extent room|home", "what the rays see: the camera's room (default) or the whole home "
                             "(default for rgb)"},
      {"--empty", "rgb without furniture"},
      {"--seed N", "rgb sensor-noise seed"},
      {"--fill-light L", "rgb extra bounce light from every direction (default 0, the base "
                         "ambient is 0.2): evenly lit interiors"},
      {"--light-samples N", "rgb light samples per pixel, averaged (default 1, at most 64): "
                            "smoother light, N times the shading time"},
      {"--sun S", "rgb direct sunlight through the windows (default 0, at most 20; its "
                  "direction comes from --seed): sharp bright patches"},
      {"--window-light W", "rgb daylight from the windows into their rooms (default 0, at "
                           "most 10; 1 is the designed strength)"},
      {"--glass-doors G", "rgb share of the doors that are glass, each decided from --seed "
                          "(default 0, at most 1)"},
      {"--out F.png", "the image to write"}}}};

} // namespace
