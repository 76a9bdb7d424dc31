// SPDX-License-Identifier: Apache-2.0
/// @file Perspective test sets cropped from the RGB panoramas of scene folders, as the reference's
/// `generate_test_dataset.py` / `dataset_from_csv.py` build them (reference section 8): the
/// valid-yaw rule facing into the room, random integer pitch/roll, a semantic filter with up to
/// 10 attempts, 320×320 crops, and `testset.csv` in the reference's columns plus `scene`.
///
/// Layout of a test-set folder:
///   testset.csv   path,furniture,fov,yaw,pitch,roll,pitch_range,roll_range,x,y,z,scene
///   testset.json  {"format": "spvloc-testset", "version": 1, "roll_axis": "corrected"|"paper",
///                  "image_size": S, "seed": N, ...}
///   <path>/rgb_rawlight.png, <path>/camera_pose.txt   one folder per row
/// `path` is
/// `<scene>/2D_rendering/<pano>/perspective/<furniture>_<fov>_<pitch_range>_<roll_range>/<k>`
/// (`.../panorama_query/<furniture>/<k>` for panorama queries, fov 360: the whole panorama
/// turned to the row's yaw, without camera_pose.txt)
/// (forward slashes, relative to the test-set folder), angles are integer degrees (fov may be
/// fractional), x, y, z the panorama position in millimetres, and `scene` the scene folder
/// relative to the test-set folder (or absolute).
#pragma once

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <spvloc/core/error.hpp>
#include <spvloc/core/file.hpp>
#include <spvloc/core/rng.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/io/csv.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::localize {

/// Columns of testset.csv: the reference's eleven (`dataset_info.csv`) and `scene`.
inline constexpr std::array<std::string_view, 12> test_set_columns{
    "path",        "furniture",  "fov", "yaw", "pitch", "roll",
    "pitch_range", "roll_range", "x",   "y",   "z",     "scene"};

/// One query of a test set (one row of testset.csv).
struct TestQuery {
    std::string path;      ///< query folder relative to the test-set folder, forward slashes
    std::string furniture; ///< "full" or "empty": which RGB panorama it was cropped from
    double fov_deg = 90.0; ///< full horizontal (= vertical, square image) FoV
    int yaw_deg = 0;       ///< 0 looks along +y, positive turns towards +x
    int pitch_deg = 0;     ///< positive looks up
    int roll_deg = 0;
    int pitch_range_deg = 0;       ///< pitch was drawn from [−range, range]
    int roll_range_deg = 0;        ///< roll was drawn from [−range, range]
    Eigen::Vector3d position_mm{}; ///< camera centre = panorama position, millimetres
    std::string scene;             ///< scene folder, relative to the test-set folder or absolute
};

/// A test set as read from its folder.
struct TestSet {
    std::filesystem::path folder; ///< the folder holding testset.csv
    geometry::RollAxis roll_axis = geometry::RollAxis::corrected; ///< roll convention of the rows
    int image_size = 320; ///< side of the square query images
    std::vector<TestQuery> queries;

    /// The query image of row i: <folder>/<path>/rgb_rawlight.png.
    [[nodiscard]] std::filesystem::path image_path(std::size_t i) const {
        return folder / std::filesystem::path(queries.at(i).path) / "rgb_rawlight.png";
    }
    /// The scene folder of row i.
    [[nodiscard]] std::filesystem::path scene_path(std::size_t i) const {
        const std::filesystem::path s(queries.at(i).scene);
        return (s.is_absolute() ? s : folder / s).lexically_normal();
    }
};

/// Ground-truth world_from_camera pose of a query (OpenCV axes, metres).
[[nodiscard]] inline geometry::Pose ground_truth_pose(const TestQuery& q,
                                                      geometry::RollAxis roll_axis) {
    return geometry::query_pose(
        q.position_mm * 1e-3,
        {deg_to_rad(q.yaw_deg), deg_to_rad(q.pitch_deg), deg_to_rad(q.roll_deg)}, roll_axis);
}

namespace detail {

/// Shortest decimal text of a value rounded to `decimals` places ("1523.4", "90").
inline std::string number_text(double value, int decimals) {
    const double scale = std::pow(10.0, decimals);
    double rounded = std::round(value * scale) / scale;
    if (rounded == 0.0)
        rounded = 0.0; // no "-0"
    std::array<char, 64> buf{};
    const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), rounded);
    return std::string(buf.data(), res.ptr);
}

inline std::string roll_axis_name(geometry::RollAxis a) {
    return a == geometry::RollAxis::paper ? "paper" : "corrected";
}

/// Parses field `column` of a CSV row as a number (integer when `integer`).
inline double parse_field(const io::CsvRow& row, std::size_t column, bool integer,
                          const std::string& source) {
    const std::string& text = row.fields[column];
    const auto fail = [&](const std::string& expected) {
        throw format_error(source + " line " + std::to_string(row.line) + ", column '" +
                           std::string(test_set_columns[column]) + "': expected " + expected +
                           ", got '" + text + "'");
    };
    const char* begin = text.data();
    const char* end = text.data() + text.size();
    if (integer) {
        long v = 0;
        const auto [p, ec] = std::from_chars(begin, end, v);
        if (ec != std::errc() || p != end || text.empty())
            fail("an integer (degrees)");
        return double(v);
    }
    double v = 0.0;
    const auto [p, ec] = std::from_chars(begin, end, v);
    if (ec != std::errc() || p != end || text.empty() || !std::isfinite(v))
        fail("a finite number");
    return v;
}

} // namespace detail

/// The FoV of a panorama query: the whole equirectangular image (2:1), turned to the row's
/// yaw (its centre column looks that way), with pitch and roll 0.
inline constexpr double panorama_fov_deg = 360.0;

/// Throws config_error unless the FoV lies in (0°, 180°), the range a pinhole camera covers,
/// or is panorama_fov_deg.
inline void check_fov_deg(double fov_deg, const std::string& what) {
    if (!(fov_deg > 0.0 && fov_deg < 180.0) && fov_deg != panorama_fov_deg)
        throw config_error(what + ": FoV " + detail::number_text(fov_deg, 6) +
                           " deg is out of range, it must lie in (0, 180) degrees (or be 360 "
                           "for panorama queries)");
}

/// The queries of a parsed testset.csv; `source` names the file in errors. Throws format_error
/// naming the line and column for a wrong header, a row with the wrong field count, a
/// non-numeric or non-integer angle, an unknown furniture level, an unsafe path or a FoV
/// outside (0°, 180°).
[[nodiscard]] inline std::vector<TestQuery> parse_test_set_csv(const io::CsvTable& table,
                                                               const std::string& source) {
    std::string expected;
    for (std::string_view c : test_set_columns) {
        if (!expected.empty())
            expected += ',';
        expected += c;
    }
    bool header_ok = table.header.size() == test_set_columns.size();
    for (std::size_t i = 0; header_ok && i < test_set_columns.size(); ++i)
        header_ok = table.header[i] == test_set_columns[i];
    if (!header_ok) {
        std::string got;
        for (const auto& h : table.header) {
            if (!got.empty())
                got += ',';
            got += h;
        }
        throw format_error(source + " line 1: expected the header '" + expected + "', got '" + got +
                           "'" +
                           (table.header.size() == 11
                                ? " (a reference CSV without the 'scene' column: add the scene "
                                  "folder of every row as a 12th column)"
                                : ""));
    }
    using detail::parse_field;
    std::vector<TestQuery> queries;
    queries.reserve(table.rows.size());
    for (const io::CsvRow& row : table.rows) {
        const std::string at = source + " line " + std::to_string(row.line);
        if (row.fields.size() != test_set_columns.size())
            throw format_error(at + ": expected " + std::to_string(test_set_columns.size()) +
                               " fields, got " + std::to_string(row.fields.size()));
        TestQuery q;
        q.path = row.fields[0];
        const std::filesystem::path p(q.path);
        if (q.path.empty() || p.is_absolute() || q.path.find('\\') != std::string::npos ||
            std::any_of(p.begin(), p.end(), [](const auto& part) { return part == ".."; }))
            throw format_error(at +
                               ", column 'path': expected a relative path with forward "
                               "slashes inside the test-set folder, got '" +
                               q.path + "'");
        q.furniture = row.fields[1];
        if (q.furniture != "full" && q.furniture != "empty")
            throw format_error(at + ", column 'furniture': expected full or empty, got '" +
                               q.furniture + "'");
        q.fov_deg = parse_field(row, 2, false, source);
        check_fov_deg(q.fov_deg, at + ", column 'fov'");
        q.yaw_deg = int(parse_field(row, 3, true, source));
        q.pitch_deg = int(parse_field(row, 4, true, source));
        q.roll_deg = int(parse_field(row, 5, true, source));
        q.pitch_range_deg = int(parse_field(row, 6, true, source));
        q.roll_range_deg = int(parse_field(row, 7, true, source));
        q.position_mm = {parse_field(row, 8, false, source), parse_field(row, 9, false, source),
                         parse_field(row, 10, false, source)};
        q.scene = row.fields[11];
        if (q.scene.empty())
            throw format_error(at + ", column 'scene': empty scene folder");
        queries.push_back(std::move(q));
    }
    return queries;
}

/// The testset.csv text of the queries (header included).
[[nodiscard]] inline std::string test_set_csv(std::span<const TestQuery> queries) {
    using detail::number_text;
    std::vector<std::string> fields(test_set_columns.begin(), test_set_columns.end());
    std::string out = io::csv_line(fields);
    for (const TestQuery& q : queries) {
        fields = {q.path,
                  q.furniture,
                  number_text(q.fov_deg, 6),
                  std::to_string(q.yaw_deg),
                  std::to_string(q.pitch_deg),
                  std::to_string(q.roll_deg),
                  std::to_string(q.pitch_range_deg),
                  std::to_string(q.roll_range_deg),
                  number_text(q.position_mm.x(), 3),
                  number_text(q.position_mm.y(), 3),
                  number_text(q.position_mm.z(), 3),
                  q.scene};
        out += io::csv_line(fields);
    }
    return out;
}

/// Reads a test-set folder (testset.csv and testset.json). Throws io_error naming the missing
/// file and format_error as parse_test_set_csv or for a malformed testset.json.
[[nodiscard]] inline TestSet read_test_set(const std::filesystem::path& folder) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::is_directory(folder, ec))
        throw io_error(folder.string() + ": no such test-set folder");
    const fs::path csv = folder / "testset.csv";
    if (!fs::exists(csv, ec))
        throw io_error(
            csv.string() +
            ": no such file (a test-set folder holds testset.csv, see `spvloc testset`)");
    const fs::path meta_path = folder / "testset.json";
    if (!fs::exists(meta_path, ec))
        throw io_error(meta_path.string() +
                       ": no such file (it records the roll convention of testset.csv)");
    TestSet set;
    set.folder = folder;
    {
        std::ifstream in(meta_path);
        nlohmann::json meta;
        try {
            meta = nlohmann::json::parse(in);
        } catch (const nlohmann::json::exception& e) {
            throw format_error(meta_path.string() + ": not valid JSON (" + e.what() + ")");
        }
        if (!meta.is_object() || meta.value("format", "") != "spvloc-testset")
            throw format_error(meta_path.string() + ": field 'format' must be \"spvloc-testset\"");
        const auto roll = meta.find("roll_axis");
        if (roll == meta.end() || !roll->is_string() || (*roll != "corrected" && *roll != "paper"))
            throw format_error(meta_path.string() +
                               ": field 'roll_axis' must be \"corrected\" or \"paper\"");
        set.roll_axis =
            *roll == "paper" ? geometry::RollAxis::paper : geometry::RollAxis::corrected;
        const auto size = meta.find("image_size");
        if (size != meta.end()) {
            if (!size->is_number_integer() || size->get<int>() <= 0)
                throw format_error(meta_path.string() +
                                   ": field 'image_size' must be a positive integer");
            set.image_size = size->get<int>();
        }
    }
    set.queries = parse_test_set_csv(io::read_csv(csv), csv.string());
    return set;
}

/// Which RGB panoramas queries are cropped from.
enum class FurnitureLevel {
    full,  ///< rgb_rawlight of panorama/full
    empty, ///< rgb_rawlight of panorama/empty
    both,  ///< one query of each, with the same pose
};

/// Options of generate_test_set (`spvloc testset`). Defaults follow the reference's
/// `generate_test_dataset.py` and its `full_90_10_10` test set.
struct TestSetOptions {
    std::vector<double> fov_deg{90.0}; ///< one image per FoV, same pose; filter at the smallest
    int pitch_range_deg = 10;          ///< pitch = random integer in [−range, range]
    int roll_range_deg = 10;           ///< roll = random integer in [−range, range]
    std::uint64_t seed = 0;            ///< with the scene order, fixes every query
    int per_pano = 1;                  ///< poses sampled per panorama
    FurnitureLevel furniture = FurnitureLevel::full;
    geometry::RollAxis roll_axis = geometry::RollAxis::corrected; ///< paper: the ECCV variant
    int image_size = 320;              ///< square query images (the reference's test crops)
    int max_attempts = 10;             ///< poses tried per sample before it is dropped
    double max_void_fraction = 0.05;   ///< accept: rendered void below this fraction
    int min_classes = 3;               ///< accept: at least this many of classes 1–5 ...
    double min_class_fraction = 0.002; ///< ... each covering more than this fraction
};

/// What generate_test_set did.
struct TestSetSummary {
    std::size_t queries = 0;           ///< rows written (samples × FoVs × furniture levels)
    std::size_t samples = 0;           ///< accepted poses
    std::size_t rejected_samples = 0;  ///< poses that failed the filter max_attempts times
    std::size_t panoramas = 0;         ///< panoramas that gave at least one query
    std::size_t skipped_panoramas = 0; ///< without the RGB image asked for, or outside the model
};

/// Yaw candidates facing into the room (reference `FILTER_VALID_YAW`): a 16×32 depth panorama
/// of the room at `position_m`, row 7, nearest-resampled to 360 columns (column j reads source
/// column ⌊32j/360⌋, as cv2.resize INTER_NEAREST), clipped to [0.1, 10] m; the columns whose
/// distance exceeds the mean give yaw j − 180 (integer degrees). All 360 when none does.
/// Throws config_error for a position outside the model.
[[nodiscard]] inline std::vector<int> valid_yaws_deg(const render::SceneRenderer& renderer,
                                                     const Eigen::Vector3d& position_m) {
    constexpr int width = 32, height = 16, row = 7, columns = 360;
    const render::GBuffer g = renderer.panorama(position_m, width, height, render::Extent::room,
                                                {.semantic = false, .depth = true});
    std::array<double, columns> distance{};
    double sum = 0.0;
    for (int j = 0; j < columns; ++j) {
        const int c = j * width / columns;
        distance[std::size_t(j)] =
            std::clamp(double(g.depth_m[std::size_t(row * width + c)]), 0.1, 10.0);
        sum += distance[std::size_t(j)];
    }
    const double mean = sum / columns;
    std::vector<int> yaws;
    for (int j = 0; j < columns; ++j)
        if (distance[std::size_t(j)] > mean)
            yaws.push_back(j - 180);
    if (yaws.empty())
        for (int j = 0; j < columns; ++j)
            yaws.push_back(j - 180);
    return yaws;
}

/// Fraction of the pixels of each semantic class in a rendered view.
[[nodiscard]] inline std::array<double, scene::semantic_class_count>
semantic_fractions(std::span<const std::uint8_t> semantic) {
    std::array<double, scene::semantic_class_count> f{};
    for (std::uint8_t id : semantic)
        if (id < f.size())
            f[id] += 1.0;
    for (double& v : f)
        v /= double(std::max<std::size_t>(1, semantic.size()));
    return f;
}

/// The test-set filter of the reference: void below max_void_fraction and at least
/// min_classes of the classes 1–5 each above min_class_fraction.
[[nodiscard]] inline bool is_informative_view(std::span<const std::uint8_t> semantic,
                                              const TestSetOptions& options) {
    const auto f = semantic_fractions(semantic);
    int classes = 0;
    for (std::size_t c = 1; c < f.size(); ++c)
        classes += f[c] > options.min_class_fraction;
    return f[0] < options.max_void_fraction && classes >= options.min_classes;
}

namespace detail {

/// The folder-name text of a FoV ("90", "67.5").
inline std::string fov_text(double fov_deg) {
    return number_text(fov_deg, 6);
}

/// A reproducible 64-bit seed from the run seed and a sample's indices (std::seed_seq's
/// algorithm is fixed by the standard).
inline std::uint64_t sample_seed(std::uint64_t seed, std::size_t scene, std::size_t pano, int k) {
    std::seed_seq seq{std::uint32_t(seed), std::uint32_t(seed >> 32), std::uint32_t(scene),
                      std::uint32_t(pano), std::uint32_t(k)};
    std::array<std::uint32_t, 2> out{};
    seq.generate(out.begin(), out.end());
    return (std::uint64_t(out[0]) << 32) | out[1];
}

/// The most queries cut from one panorama (each is an image file).
inline constexpr int max_per_pano = 1000;

inline void validate(const TestSetOptions& o) {
    if (o.fov_deg.empty())
        throw config_error("test set: at least one FoV is needed");
    for (double f : o.fov_deg)
        check_fov_deg(f, "test set");
    const bool panoramas =
        std::find(o.fov_deg.begin(), o.fov_deg.end(), panorama_fov_deg) != o.fov_deg.end();
    if (panoramas && (o.fov_deg.size() != 1 || o.pitch_range_deg != 0 || o.roll_range_deg != 0))
        throw config_error("test set: panorama queries (FoV 360) are upright and alone: no other "
                           "FoV, pitch and roll ranges 0");
    if (o.pitch_range_deg < 0 || o.pitch_range_deg > 89 || o.roll_range_deg < 0 ||
        o.roll_range_deg > 180)
        throw config_error("test set: pitch range must lie in [0, 89] and roll range in "
                           "[0, 180] degrees, got " +
                           std::to_string(o.pitch_range_deg) + " and " +
                           std::to_string(o.roll_range_deg));
    if (o.per_pano < 1 || o.per_pano > max_per_pano)
        throw config_error("test set: per-pano count must lie in [1, " +
                           std::to_string(max_per_pano) + "], got " + std::to_string(o.per_pano));
    if (o.image_size < 8 || o.image_size > 4096)
        throw config_error("test set: image size must lie in [8, 4096], got " +
                           std::to_string(o.image_size));
    if (o.max_attempts < 1)
        throw config_error("test set: at least one attempt per sample is needed");
}

} // namespace detail

/// Builds a test set in `out` from Structured3D scene folders with RGB panoramas: for every
/// panorama and k < per_pano, a pose at the panorama position with a valid yaw and random
/// integer pitch/roll, tried up to max_attempts times until the room-only semantic view (at the
/// smallest FoV) passes is_informative_view; then one crop per FoV and furniture level, written
/// with its camera_pose.txt, and the rows to testset.csv and testset.json. Deterministic for a
/// given seed and scene list. `log` receives one line per scene. Throws config_error for bad
/// options or when no query could be made, io_error/format_error naming unreadable inputs.
inline TestSetSummary generate_test_set(std::span<const std::filesystem::path> scene_folders,
                                        const std::filesystem::path& out,
                                        const TestSetOptions& options,
                                        const std::function<void(const std::string&)>& log = {}) {
    namespace fs = std::filesystem;
    detail::validate(options);
    if (scene_folders.empty())
        throw config_error("test set: no scene folders given");
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec)
        throw io_error(out.string() + ": cannot create folder: " + ec.message());
    const double min_fov_deg = *std::min_element(options.fov_deg.begin(), options.fov_deg.end());
    const bool panoramas = min_fov_deg == panorama_fov_deg;
    const geometry::PinholeCamera check_camera = geometry::PinholeCamera::from_fov(
        deg_to_rad(panoramas ? 90.0 : min_fov_deg), options.image_size, options.image_size);
    std::vector<std::string> furniture_levels;
    if (options.furniture != FurnitureLevel::empty)
        furniture_levels.push_back("full");
    if (options.furniture != FurnitureLevel::full)
        furniture_levels.push_back("empty");

    TestSetSummary summary;
    std::vector<TestQuery> rows;
    std::vector<std::string> labels;
    for (std::size_t s = 0; s < scene_folders.size(); ++s) {
        const fs::path& folder = scene_folders[s];
        if (!fs::is_directory(folder, ec))
            throw io_error(folder.string() +
                           ": not a scene folder (a test set needs the RGB panoramas of a "
                           "Structured3D scene folder)");
        const scene::Scene scene = scene::read_scene(folder);
        const render::SceneRenderer renderer(scene);
        std::string label = fs::absolute(folder).lexically_normal().filename().string();
        if (label.empty())
            label = "scene";
        while (std::find(labels.begin(), labels.end(), label) != labels.end())
            label += "_" + std::to_string(s);
        labels.push_back(label);
        fs::path scene_ref = fs::relative(fs::absolute(folder), fs::absolute(out), ec);
        if (ec || scene_ref.empty())
            scene_ref = fs::absolute(folder).lexically_normal();
        const std::size_t rows_before = rows.size();
        std::size_t skipped = 0;
        for (std::size_t p = 0; p < scene.panoramas.size(); ++p) {
            const scene::Panorama& pano = scene.panoramas[p];
            std::vector<std::pair<std::string, io::Image>> sources;
            for (const std::string& level : furniture_levels) {
                const std::string& rgb = level == "full" ? pano.rgb_path_full : pano.rgb_path_empty;
                if (!rgb.empty())
                    sources.emplace_back(level, io::read_image_rgb(rgb));
            }
            std::vector<int> yaws;
            if (sources.size() == furniture_levels.size()) {
                try {
                    yaws = valid_yaws_deg(renderer, pano.position_m);
                } catch (const config_error&) {
                    yaws.clear(); // the panorama lies outside every room
                }
            }
            if (yaws.empty()) {
                ++skipped;
                continue;
            }
            bool used = false;
            for (int k = 0; k < options.per_pano; ++k) {
                Rng rng(detail::sample_seed(options.seed, s, p, k));
                std::optional<geometry::YawPitchRoll> accepted;
                std::array<int, 3> angles{};
                for (int attempt = 0; attempt < options.max_attempts && !accepted; ++attempt) {
                    angles = {rng.pick(yaws),
                              rng.integer(-options.pitch_range_deg, options.pitch_range_deg),
                              rng.integer(-options.roll_range_deg, options.roll_range_deg)};
                    const geometry::YawPitchRoll ypr{deg_to_rad(angles[0]), deg_to_rad(angles[1]),
                                                     deg_to_rad(angles[2])};
                    if (panoramas) { // any heading: the panorama sees every way
                        angles[0] = rng.integer(-180, 179);
                        accepted = geometry::YawPitchRoll{deg_to_rad(angles[0]), 0.0, 0.0};
                        break;
                    }
                    const render::GBuffer view = renderer.perspective(
                        geometry::query_pose(pano.position_m, ypr, options.roll_axis),
                        check_camera);
                    if (is_informative_view(view.semantic, options))
                        accepted = ypr;
                }
                if (!accepted) {
                    ++summary.rejected_samples;
                    continue;
                }
                ++summary.samples;
                used = true;
                const geometry::Pose pose =
                    geometry::query_pose(pano.position_m, *accepted, options.roll_axis);
                for (double fov : options.fov_deg) {
                    for (const auto& [level, rgb] : sources) {
                        TestQuery q;
                        q.furniture = level;
                        q.fov_deg = fov;
                        q.yaw_deg = angles[0];
                        q.pitch_deg = angles[1];
                        q.roll_deg = angles[2];
                        q.pitch_range_deg = options.pitch_range_deg;
                        q.roll_range_deg = options.roll_range_deg;
                        q.position_mm = pano.position_m * 1e3;
                        q.scene = scene_ref.generic_string();
                        q.path =
                            label + "/2D_rendering/" + pano.id +
                            (panoramas ? "/panorama_query/" + level
                                       : "/perspective/" + level + "_" + detail::fov_text(fov) +
                                             "_" + std::to_string(options.pitch_range_deg) + "_" +
                                             std::to_string(options.roll_range_deg)) +
                            "/" + std::to_string(k);
                        const fs::path dir = out / fs::path(q.path);
                        fs::create_directories(dir, ec);
                        if (ec)
                            throw io_error(dir.string() +
                                           ": cannot create folder: " + ec.message());
                        if (panoramas) { // the whole panorama, turned to the heading
                            io::write_image(
                                (dir / "rgb_rawlight.png").string(),
                                geometry::turn_equirect(rgb.view(), deg_to_rad(angles[0])));
                        } else {
                            const double half = deg_to_rad(fov) / 2.0;
                            io::write_image(
                                (dir / "rgb_rawlight.png").string(),
                                geometry::perspective_crop(rgb.view(), pose, deg_to_rad(fov),
                                                           options.image_size, options.image_size));
                            write_file_atomic(
                                dir / "camera_pose.txt",
                                geometry::format_s3d_camera_pose(
                                    geometry::s3d_camera_from_pose(pose, half, half)) +
                                    "\n");
                        }
                        rows.push_back(std::move(q));
                    }
                }
            }
            summary.panoramas += used;
        }
        summary.skipped_panoramas += skipped;
        if (log)
            log(folder.string() + ": " + std::to_string(scene.panoramas.size()) + " panoramas (" +
                std::to_string(skipped) + " skipped), " +
                std::to_string(rows.size() - rows_before) + " queries");
    }
    summary.queries = rows.size();
    if (rows.empty())
        throw config_error("test set: no query passed the filter in " +
                           std::to_string(scene_folders.size()) +
                           " scene(s); do the scene folders hold RGB panoramas of the furniture "
                           "level asked for?");
    write_file_atomic(out / "testset.csv", test_set_csv(rows));
    nlohmann::ordered_json meta;
    meta["format"] = "spvloc-testset";
    meta["version"] = 1;
    meta["roll_axis"] = detail::roll_axis_name(options.roll_axis);
    meta["image_size"] = options.image_size;
    meta["seed"] = options.seed;
    meta["fov_deg"] = options.fov_deg;
    meta["pitch_range_deg"] = options.pitch_range_deg;
    meta["roll_range_deg"] = options.roll_range_deg;
    meta["per_pano"] = options.per_pano;
    meta["max_attempts"] = options.max_attempts;
    meta["scenes"] = labels;
    meta["queries"] = summary.queries;
    meta["rejected_samples"] = summary.rejected_samples;
    write_file_atomic(out / "testset.json", meta.dump(2) + "\n");
    return summary;
}

} // namespace spvloc::localize
