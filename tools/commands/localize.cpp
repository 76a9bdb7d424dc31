// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc localize`: 6-DoF pose of one photo (or of every photo of a folder or list file)
/// in a scene, from the scene itself (references prepared on the fly) or from a reference cache.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <spvloc/core/parallel.hpp>
#include <spvloc/geometry/metrics.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/io/exif.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/scene/s3d.hpp>

#include "cli.hpp"
#include "localize_common.hpp"

namespace {

using spvloc::cli::Args;
using spvloc::cli::usage_error;
namespace fs = std::filesystem;
namespace loc = spvloc::localize;

/// One photo to localize, with the FoV and ground truth its --list line gives (if any).
struct QueryImage {
    std::string path;
    std::optional<double> fov_deg;
    std::optional<spvloc::geometry::Pose> gt;
};

/// A full horizontal FoV in degrees that the pinhole model can take, or usage_error naming
/// where it came from.
double checked_fov(double fov_deg, const std::string& where) {
    if (!(fov_deg > 0.0 && fov_deg < 180.0))
        throw usage_error(where + " " + std::to_string(fov_deg) +
                          " must lie in (0, 180) degrees (full horizontal FoV)");
    return fov_deg;
}

/// The pose of "X,Y,Z,YAW_DEG" (metres, degrees; level camera), or usage_error naming `where`.
spvloc::geometry::Pose ground_truth(const std::string& text, const std::string& where) {
    const auto v = spvloc::cli::parse_numbers(where, text, 4);
    return spvloc::geometry::query_pose({v[0], v[1], v[2]}, {spvloc::deg_to_rad(v[3]), 0, 0});
}

/// The photos to localize: --image, every PNG/JPG of --images DIR (sorted), or the lines of
/// --list FILE: a path (relative paths resolve against the list's folder), then optionally
/// tab-separated `fov=DEG` and `gt=X,Y,Z,YAW_DEG` for that photo; `#` starts a comment line.
std::vector<QueryImage> query_images(const Args& args) {
    const int given = int(args.has("image")) + int(args.has("images")) + int(args.has("list"));
    if (given != 1)
        throw usage_error("give exactly one of --image IMG, --images DIR or --list FILE");
    if (args.has("image"))
        return {{args.str("image"), {}, {}}};
    std::vector<QueryImage> out;
    if (args.has("images")) {
        const fs::path dir = args.str("images");
        if (!fs::is_directory(dir))
            throw spvloc::io_error("--images: '" + dir.string() + "' is not a folder");
        for (const auto& e : fs::directory_iterator(dir)) {
            std::string ext = e.path().extension().string();
            std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
            if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg"))
                out.push_back({e.path().string(), {}, {}});
        }
        std::sort(out.begin(), out.end(),
                  [](const QueryImage& a, const QueryImage& b) { return a.path < b.path; });
        if (out.empty())
            throw spvloc::io_error("--images: no .png/.jpg files in '" + dir.string() + "'");
        return out;
    }
    const fs::path list = args.str("list");
    std::ifstream f(list);
    if (!f)
        throw spvloc::io_error("--list: cannot read '" + list.string() + "'");
    int number = 0;
    for (std::string line; std::getline(f, line);) {
        ++number;
        line.erase(line.find_last_not_of(" \t\r") + 1);
        if (line.empty() || line[0] == '#')
            continue;
        std::vector<std::string> fields;
        for (std::size_t start = 0;;) {
            const auto tab = line.find('\t', start);
            fields.push_back(line.substr(start, tab - start));
            if (tab == std::string::npos)
                break;
            start = tab + 1;
        }
        const fs::path p = fields[0];
        QueryImage q{p.is_absolute() ? p.string() : (list.parent_path() / p).string(), {}, {}};
        const std::string where = "--list " + list.string() + " line " + std::to_string(number);
        for (std::size_t k = 1; k < fields.size(); ++k) {
            const std::string& field = fields[k];
            if (field.rfind("fov=", 0) == 0)
                q.fov_deg = checked_fov(spvloc::cli::parse_number(where + " fov=", field.substr(4)),
                                        where + " fov=");
            else if (field.rfind("gt=", 0) == 0)
                q.gt = ground_truth(field.substr(3), where + " gt=");
            else if (!field.empty())
                throw usage_error(where + ": unknown field '" + field +
                                  "' (expected fov=DEG or gt=X,Y,Z,YAW_DEG, tab-separated)");
        }
        out.push_back(std::move(q));
    }
    if (out.empty())
        throw spvloc::io_error("--list: '" + list.string() + "' names no image");
    return out;
}

/// The FoV of a photo and where it came from: its --list field, --fov, or the EXIF focal
/// length (io::exif_horizontal_fov, said on stderr); config_error naming the photo without any.
std::pair<double, std::string> photo_fov(const QueryImage& q, const std::optional<double>& fov_deg,
                                         const spvloc::io::Image& img) {
    const auto given = [&]() -> std::optional<std::pair<double, std::string>> {
        if (q.fov_deg)
            return std::pair{*q.fov_deg, std::string("--list fov=")};
        if (fov_deg)
            return std::pair{*fov_deg, std::string("--fov")};
        return std::nullopt;
    }();
    // A 2:1 image this wide is an equirectangular panorama, which no pinhole camera describes.
    if (given && given->first >= 150.0 && loc::has_panorama_size(img.width, img.height))
        throw usage_error(q.path + ": a 2:1 image with a FoV of " +
                          std::to_string(int(given->first)) +
                          " deg looks like an equirectangular panorama: localize it with "
                          "--panorama (no --fov)");
    if (given)
        return *given;
    const auto exif = spvloc::io::exif_horizontal_fov(q.path, img.width, img.height);
    if (!exif)
        throw spvloc::config_error(
            q.path + ": no FoV: give --fov DEG (or fov= on its --list line); the photo has no "
                     "EXIF FocalLengthIn35mmFilm, nor FocalLength with FocalPlaneXResolution");
    checked_fov(exif->hfov_deg, q.path + ": " + exif->source + " gives a FoV of");
    std::fprintf(stderr, "localize: %s: FoV %.1f deg from %s\n", q.path.c_str(), exif->hfov_deg,
                 exif->source.c_str());
    return {exif->hfov_deg, exif->source};
}

/// The picture of photo `i` of a batch in folder `dir`: its file stem, numbered when two
/// photos share one.
fs::path batch_picture(const fs::path& dir, const std::vector<QueryImage>& images, std::size_t i) {
    const std::string stem = fs::path(images[i].path).stem().string();
    const bool shared = std::count_if(images.begin(), images.end(), [&](const QueryImage& q) {
                            return fs::path(q.path).stem().string() == stem;
                        }) > 1;
    return dir / (shared ? stem + "-" + std::to_string(i + 1) + ".png" : stem + ".png");
}

/// The view of a panorama query that supports its best hypothesis most, as a photo result
/// whose estimate is that hypothesis seen from the view (for the result picture).
std::pair<std::size_t, loc::LocalizeResult> panorama_view_result(const loc::PanoramaResult& r,
                                                                 const loc::PanoramaOptions& o) {
    const loc::PanoramaHypothesis& best = r.best();
    std::size_t view = 0;
    double weight = -1.0;
    for (const loc::PanoramaVote& v : r.votes)
        if ((v.position_m - best.position_m).head<2>().norm() < o.cluster_m && v.weight > weight) {
            weight = v.weight;
            view = std::size_t(v.view);
        }
    loc::LocalizeResult res = r.views[view];
    res.pose = loc::panorama_view_pose(best.pose(), r.view_yaw_rad[view]);
    res.confidence = std::numeric_limits<double>::quiet_NaN(); // the view's, not the panorama's
    res.ambiguous = false;
    loc::Candidate& chosen = res.candidates[std::size_t(res.chosen)];
    chosen.pose = res.pose;
    chosen.refinement.clear();
    return {view, res};
}

void print_text(const std::string& image, const loc::LocalizeResult& r,
                const loc::ReferenceSet& refs, const std::optional<spvloc::geometry::Pose>& gt) {
    const auto& p = r.pose;
    std::printf("%s\n  position (%.3f, %.3f, %.3f) m  yaw %.1f deg  pitch %.1f deg\n",
                image.c_str(), p.position_m().x(), p.position_m().y(), p.position_m().z(),
                spvloc::rad_to_deg(spvloc::geometry::yaw_rad(p)),
                spvloc::rad_to_deg(spvloc::geometry::pitch_rad(p)));
    const auto& best = r.candidates[std::size_t(r.chosen)];
    std::printf("  best reference %d (room %d, candidate %d) score %.4f, %zu candidates, %zu "
                "refinement steps\n",
                best.reference_index, refs.rooms[std::size_t(best.reference_index)], r.chosen + 1,
                best.score, r.candidates.size(), r.refinement().size());
    if (std::isfinite(r.confidence))
        std::printf("  confidence %.2f%s\n", r.confidence,
                    r.ambiguous ? ", ambiguous: another place ranks almost as high" : "");
    else if (r.ambiguous)
        std::printf("  confidence unknown, ambiguous: another place ranks almost as high\n");
    if (gt) {
        const auto e = spvloc::geometry::pose_error(p, *gt);
        std::printf("  error vs ground truth: %.3f m (%.3f m in xy), yaw %.1f deg\n",
                    e.translation_m, e.translation_2d_m, e.yaw_deg);
    }
    const auto& t = r.timing;
    std::printf("  timing: preprocess %.1f ms, encode %.1f ms, score %.1f ms (%d refs), pose %.1f "
                "ms, viewport %.1f ms, refine %.1f ms, verify %.1f ms, total %.1f ms\n",
                t.preprocess_ms, t.encode_ms, t.score_ms, refs.size(), t.pose_ms, t.viewport_ms,
                t.refine_ms, t.verify_ms, t.total_ms);
}

int run(const Args& args) {
    std::set<std::string> allowed{"scene", "cache",    "model",     "image", "images",
                                  "list",  "fov",      "json",      "viz",   "threads",
                                  "gt",    "panorama", "precision", "help"};
    allowed.insert(spvloc::cli::grid_options.begin(), spvloc::cli::grid_options.end());
    allowed.insert(spvloc::cli::ranking_options.begin(), spvloc::cli::ranking_options.end());
    allowed.insert(spvloc::cli::panorama_options.begin(), spvloc::cli::panorama_options.end());
    args.allow_only(allowed);
    const bool panorama = args.flag("panorama");
    if (panorama && args.has("fov"))
        throw usage_error("--panorama: an equirectangular panorama has no --fov (it sees all "
                          "around)");
    if (!panorama && args.has("views"))
        throw usage_error("--views N cuts panoramas: it needs --panorama");
    if (!args.positional().empty())
        throw usage_error("unexpected argument '" + args.positional()[0] + "'");
    if (args.has("scene") == args.has("cache"))
        throw usage_error("give exactly one of --scene SCENE or --cache CACHE");
    if (args.has("cache"))
        for (const std::string& flag : spvloc::cli::grid_options)
            if (args.has(flag))
                throw usage_error("--" + flag +
                                  " sets how references are prepared; a --cache holds references "
                                  "prepared with its own grid (spvloc prepare)");
    const std::optional<double> fov_deg =
        args.has("fov") ? std::optional(checked_fov(args.number("fov"), "--fov")) : std::nullopt;
    loc::LocalizeOptions options = spvloc::cli::ranking_from_args(args);
    const loc::PanoramaOptions panorama_options = spvloc::cli::panorama_from_args(args, options);
    const bool json = args.flag("json");
    const std::string viz = args.str("viz", "");
    options.viewport_mask = !viz.empty();
    spvloc::cli::apply_threads(args);
    const auto precision = spvloc::cli::precision_from_args(args);
    std::optional<spvloc::geometry::Pose> gt;
    if (args.has("gt"))
        gt = ground_truth(args.str("gt"), "--gt");
    const std::vector<QueryImage> images = query_images(args);
    // One photo: --viz is the picture's file; a batch: a folder with one picture per photo.
    const bool batch = images.size() > 1;
    if (batch && !viz.empty()) {
        if (fs::exists(viz) && !fs::is_directory(viz))
            throw usage_error("--viz " + viz +
                              ": with several photos it is a folder for one "
                              "picture each, but it is a file");
        fs::create_directories(viz);
    }
    if (!viz.empty()) {
        std::vector<std::filesystem::path> inputs;
        for (const QueryImage& q : images)
            inputs.emplace_back(q.path);
        inputs.emplace_back(args.str("model"));
        if (args.has("cache"))
            inputs.emplace_back(args.str("cache"));
        else
            for (const auto& f : spvloc::cli::scene_inputs(args.str("scene")))
                inputs.push_back(f);
        if (batch)
            for (std::size_t i = 0; i < images.size(); ++i)
                spvloc::cli::refuse_overwriting(batch_picture(viz, images, i).string(), "viz",
                                                inputs);
        else
            spvloc::cli::refuse_overwriting(viz, "viz", inputs);
    }

    // A cache's scene is read only to refine, to verify and to draw the picture.
    const bool cache_scene =
        options.refine_iterations > 0 || options.verify_candidates > 0 || !viz.empty();
    auto localizer =
        args.has("cache")
            ? loc::BuildingLocalizer::from_cache(args.str("model"), args.str("cache"), cache_scene,
                                                 precision)
            : loc::BuildingLocalizer::from_scene(args.str("model"), args.str("scene"),
                                                 spvloc::cli::grid_from_args(args),
                                                 spvloc::cli::prepare_progress(), precision);
    const loc::ReferenceSet& refs = localizer.references();
    const spvloc::scene::Scene* scene = localizer.scene();
    const double prepare_ms = localizer.prepare_ms();
    // Prints one result as JSON: indented for one photo; in a batch one JSON Lines record,
    // the photo's path first.
    const auto print_json = [&](const std::string& path, const nlohmann::ordered_json& j) {
        if (!batch) {
            std::printf("%s\n", j.dump(2).c_str());
            return;
        }
        nlohmann::ordered_json line{{"image", path}};
        line.update(j);
        std::printf("%s\n", line.dump().c_str());
    };
    // Reads, localizes and reports photo i.
    const auto localize_one = [&](std::size_t i) {
        const QueryImage& q = images[i];
        const spvloc::io::Image img = spvloc::io::read_photo_rgb(q.path);
        const auto truth = q.gt ? q.gt : gt;
        if (panorama) {
            if (q.fov_deg)
                throw usage_error(q.path + ": a panorama has no fov= (it sees all around)");
            loc::check_panorama_size(img.width, img.height, q.path);
            const loc::PanoramaResult res = localizer.localize_panorama(img, panorama_options);
            if (json) {
                print_json(q.path,
                           loc::panorama_json(res, i == 0 ? prepare_ms : 0.0, scene, truth));
            } else {
                const loc::PanoramaHypothesis& h = res.best();
                std::printf("%s (panorama, %zu views)\n  position (%.3f, %.3f, %.3f) m  "
                            "heading %.1f deg  support %.3f from %d views\n",
                            q.path.c_str(), res.views.size(), h.position_m.x(), h.position_m.y(),
                            h.position_m.z(), spvloc::rad_to_deg(h.heading_rad), h.support,
                            h.agreeing_views);
                if (truth) {
                    const auto e = spvloc::geometry::pose_error(h.pose(), *truth);
                    std::printf("  error vs ground truth: %.3f m (%.3f m in xy), yaw %.1f "
                                "deg\n",
                                e.translation_m, e.translation_2d_m, e.yaw_deg);
                }
                std::printf("  timing: total %.1f ms\n", res.total_ms);
            }
            if (!viz.empty()) {
                const auto [view, shown] = panorama_view_result(res, panorama_options);
                const double offset = res.view_yaw_rad[view];
                const auto camera = loc::panorama_view_camera(panorama_options);
                const spvloc::io::Image crop = loc::panorama_view(img, offset, panorama_options);
                std::optional<spvloc::geometry::Pose> view_truth;
                if (truth)
                    view_truth = loc::panorama_view_pose(*truth, offset);
                const std::string out = batch ? batch_picture(viz, images, i).string() : viz;
                spvloc::io::write_image(out,
                                        loc::result_picture({crop, camera, shown, refs,
                                                             *localizer.renderer(), view_truth}));
                std::fprintf(stderr, "localize: wrote %s (view %zu of the panorama)\n", out.c_str(),
                             view + 1);
            }
            return;
        }

        const auto [fov, fov_source] = photo_fov(q, fov_deg, img);
        const auto camera = spvloc::geometry::PinholeCamera::from_fov(spvloc::deg_to_rad(fov),
                                                                      img.width, img.height);
        const auto res = localizer.localize(img, camera, options);
        if (json) {
            print_json(q.path, loc::result_json(res, fov, fov_source, i == 0 ? prepare_ms : 0.0,
                                                scene, truth));
        } else {
            print_text(q.path, res, refs, truth);
        }
        if (!viz.empty()) {
            const std::string out = batch ? batch_picture(viz, images, i).string() : viz;
            spvloc::io::write_image(
                out, loc::result_picture({img, camera, res, refs, *localizer.renderer(), truth}));
            std::fprintf(stderr, "localize: wrote %s\n", out.c_str());
        }
    };
    if (images.size() == 1) {
        localize_one(0);
        return 0;
    }
    // In a batch a photo that cannot be read or localized is reported (stderr, and a JSON
    // line with "error") and the batch goes on; the exit status says that one failed.
    std::size_t failed = 0;
    for (std::size_t i = 0; i < images.size(); ++i) {
        std::fprintf(stderr, "localize: %zu/%zu %s\n", i + 1, images.size(),
                     images[i].path.c_str());
        try {
            localize_one(i);
        } catch (const spvloc::error& e) {
            ++failed;
            std::fprintf(stderr, "localize: error: %s\n", e.what());
            if (json)
                std::printf("%s\n",
                            nlohmann::ordered_json{{"image", images[i].path}, {"error", e.what()}}
                                .dump()
                                .c_str());
        }
    }
    if (failed > 0) {
        std::fprintf(stderr, "localize: %zu of %zu images failed\n", failed, images.size());
        return 1;
    }
    return 0;
}

const spvloc::cli::Registrar registrar{
    "localize",
    {"localize (--scene SCENE | --cache CACHE) --model M (--image IMG | --images DIR | --list "
     "FILE) [--fov DEG | --panorama --views N] [--protocol recommended|paper --top N --refine K "
     "--refine-candidates M "
     "--candidate-spacing D --verify M --verify-weight W --json --viz F.png|DIR --gt X,Y,Z,YAW_DEG "
     "--threads N --precision P --grid global|rooms --grid-step M --height M]",
     "6-DoF pose of a photo in a scene (JSON with --json; one result per image)",
     {"json", "panorama", "help"},
     run,
     spvloc::cli::joined(
         {{{"--scene SCENE", "the building model (Structured3D folder); references are prepared"},
           {"--cache CACHE", "references prepared by spvloc prepare (the scene it names is "
                             "still read for --verify, --refine and --viz)"},
           {"--model M", "the network's weights"},
           {"--image IMG", "one photo (PNG or JPEG)"},
           {"--images DIR", "every .png/.jpg of a folder, one result each"},
           {"--list FILE", "the photos named by a file, one per line; tab-separated fov=DEG "
                           "and gt=X,Y,Z,YAW_DEG fields per photo"},
           {"--fov DEG", "full horizontal field of view in degrees (default: from the JPEG's "
                         "EXIF focal length)"},
           {"--panorama", "the images are upright equirectangular panoramas (2:1, any size "
                          "and heading), localized as --views crops jointly; the JSON gives "
                          "heading_deg and candidates with their support"}},
          spvloc::cli::panorama_help,
          spvloc::cli::ranking_help,
          {{"--json", "print JSON (JSON Lines for several photos) instead of text"},
           {"--viz F.png|DIR", "draw the result picture (a folder with one per photo for "
                               "several photos)"},
           {"--gt X,Y,Z,YAW_DEG", "a known pose (metres, degrees): print and draw the error"}},
          spvloc::cli::grid_help,
          spvloc::cli::compute_help})}};

} // namespace
