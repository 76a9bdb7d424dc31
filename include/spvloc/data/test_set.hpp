// SPDX-License-Identifier: Apache-2.0
/// @file The test-set format: a folder of perspective (or panorama) queries with `testset.csv`
/// in the reference's columns plus `scene` (reference section 8, `dataset_from_csv.py`), read
/// and written here; data/test_set_generation.hpp makes them.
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

namespace spvloc::data {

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

} // namespace spvloc::data
