// SPDX-License-Identifier: Apache-2.0
/// @file The reference cache: a ReferenceSet as a safetensors file whose metadata records the
/// architecture, a model fingerprint, the grid, a scene fingerprint and a checksum of the
/// tensors. A cache that disagrees with the model or scene it is used with is refused with a
/// config_error naming every field that differs.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/core/fingerprint.hpp>
#include <spvloc/io/safetensors.hpp>
#include <spvloc/localize/grid.hpp>
#include <spvloc/localize/reference_set.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/tensor/tensor.hpp>

namespace spvloc::localize {

/// The cache file format identifier and version (metadata `format`, `format_version`).
inline constexpr std::string_view cache_format = "spvloc-reference-cache";
inline constexpr std::string_view cache_format_version = "1";

/// Checksum of a cache's tensors (metadata `content_checksum`): a flipped bit in the features
/// would otherwise give a wrong pose with a perfect score.
[[nodiscard]] inline std::string cache_checksum(std::span<const float> positions,
                                                std::span<const float> rooms,
                                                std::span<const float> features) {
    Fingerprint f;
    for (const auto t : {positions, rooms, features}) {
        f.value(t.size());
        f.bytes(t.data(), t.size_bytes());
    }
    return f.hex();
}

/// Writes a ReferenceSet as safetensors: tensors `positions_m` (P, 3), `rooms` (P) and
/// `features` (P, C, 7, 15), metadata describing the model, grid and scene and the tensors'
/// checksum.
inline void write_reference_cache(const std::filesystem::path& path, const ReferenceSet& refs) {
    const std::size_t p = refs.positions_m.size();
    std::vector<float> pos(3 * p), rooms(p);
    for (std::size_t i = 0; i < p; ++i) {
        for (int a = 0; a < 3; ++a)
            pos[3 * i + std::size_t(a)] = float(refs.positions_m[i][a]);
        rooms[i] = float(refs.rooms[i]);
    }
    const auto s = refs.features.shape();
    std::vector<io::TensorRecord> tensors{
        {"positions_m", {std::int64_t(p), 3}, pos},
        {"rooms", {std::int64_t(p)}, rooms},
        {"features",
         {std::int64_t(s[0]), std::int64_t(s[1]), std::int64_t(s[2]), std::int64_t(s[3])},
         refs.features.span()}};
    const std::map<std::string, std::string> meta{
        {"format", std::string(cache_format)},
        {"content_checksum", cache_checksum(pos, rooms, refs.features.span())},
        {"format_version", std::string(cache_format_version)},
        {"architecture", refs.architecture},
        {"model_fingerprint", refs.model_fingerprint},
        {"scene_fingerprint", refs.scene_fingerprint},
        {"scene_path", refs.scene_path},
        {"grid_scheme", std::string(grid_scheme_name(refs.grid.scheme))},
        {"grid_step_mm", std::to_string(refs.grid.step_mm)},
        {"grid_height_mm", std::to_string(refs.grid.height_mm)},
        {"grid_inset_mm", std::to_string(refs.grid.inset_mm)}};
    io::write_safetensors(path, tensors, meta);
}

/// Reads a cache written by write_reference_cache. Throws io_error/format_error for an
/// unreadable or malformed file (naming the file and the field or tensor), and for tensors that
/// do not match their `content_checksum` (caches written before it existed have none and are
/// read unchecked).
[[nodiscard]] inline ReferenceSet read_reference_cache(const std::filesystem::path& path) {
    const io::SafeTensors st(path);
    const std::string where = "reference cache '" + path.string() + "'";
    const auto meta = [&](const char* key) {
        auto v = st.metadata(key);
        if (!v)
            throw format_error(where + ": metadata '" + key + "' is missing");
        return *v;
    };
    if (meta("format") != cache_format)
        throw format_error(where + ": metadata 'format' is '" + meta("format") + "', expected '" +
                           std::string(cache_format) + "'");
    if (meta("format_version") != cache_format_version)
        throw format_error(where + ": format_version " + meta("format_version") +
                           " is not supported (expected " + std::string(cache_format_version) +
                           ")");
    const auto tensor = [&](const char* name, std::size_t rank) {
        auto t = st.find(name);
        if (!t || t->shape.size() != rank)
            throw format_error(where + ": tensor '" + name + "' is missing or has rank " +
                               std::to_string(t ? t->shape.size() : 0) + " instead of " +
                               std::to_string(rank));
        return *t;
    };
    const auto integer = [&](const char* key) {
        const std::string v = meta(key);
        try {
            std::size_t used = 0;
            const int x = std::stoi(v, &used);
            if (used == v.size())
                return x;
        } catch (const std::exception&) {
        }
        throw format_error(where + ": metadata '" + key + "' = '" + v + "' is not an integer");
    };
    ReferenceSet refs;
    refs.architecture = meta("architecture");
    refs.model_fingerprint = meta("model_fingerprint");
    refs.scene_fingerprint = meta("scene_fingerprint");
    refs.scene_path = st.metadata("scene_path").value_or("");
    try {
        refs.grid.scheme = parse_grid_scheme(meta("grid_scheme"), /*listed_too=*/true);
    } catch (const config_error& e) {
        throw format_error(where + ": " + e.what());
    }
    refs.grid.step_mm = integer("grid_step_mm");
    refs.grid.height_mm = integer("grid_height_mm");
    refs.grid.inset_mm = integer("grid_inset_mm");
    const auto pos = tensor("positions_m", 2), rooms = tensor("rooms", 1);
    const auto feats = tensor("features", 4);
    const std::int64_t p = pos.shape[0];
    if (pos.shape[1] != 3 || rooms.shape[0] != p || feats.shape[0] != p)
        throw format_error(where + ": tensors positions_m " + tensor::shape_string(pos.shape) +
                           ", rooms " + tensor::shape_string(rooms.shape) + " and features " +
                           tensor::shape_string(feats.shape) + " disagree on the panorama count");
    for (std::int64_t i = 0; i < p; ++i) {
        refs.positions_m.emplace_back(pos.data[std::size_t(3 * i)],
                                      pos.data[std::size_t(3 * i + 1)],
                                      pos.data[std::size_t(3 * i + 2)]);
        const float room = rooms.data[std::size_t(i)];
        if (!(room >= -1.0f && room <= 1e6f && room == std::floor(room)))
            throw format_error(where + ": tensor 'rooms' holds " + std::to_string(room) +
                               " at index " + std::to_string(i) + ", not a room index");
        refs.rooms.push_back(int(room));
    }
    if (const auto sum = st.metadata("content_checksum");
        sum && *sum != cache_checksum(pos.data, rooms.data, feats.data))
        throw format_error(where + ": the tensors do not match their content_checksum " + *sum +
                           " (the file is corrupted: run prepare again)");
    refs.features.resize(
        tensor::Shape4{int(p), int(feats.shape[1]), int(feats.shape[2]), int(feats.shape[3])});
    std::copy(feats.data.begin(), feats.data.end(), refs.features.data());
    return refs;
}

/// What a cache must match to be used.
struct CacheExpectation {
    std::string architecture;
    std::string model_fingerprint;
    std::optional<std::string> scene_fingerprint; ///< unset: any scene
    std::optional<GridSpec> grid;                 ///< unset: any grid
};

/// Throws config_error naming every field in which `refs` differs from `want` (architecture,
/// model fingerprint, scene fingerprint, grid), so that a stale cache is never used silently.
inline void check_reference_cache(const ReferenceSet& refs, const CacheExpectation& want,
                                  const std::string& what = "reference cache") {
    std::string diff;
    const auto add = [&](const std::string& field, const std::string& have,
                         const std::string& expected) {
        diff += (diff.empty() ? "" : "; ") + field + " is '" + have + "' but the " +
                (field == "scene fingerprint" ? "scene" : "model") + " has '" + expected + "'";
    };
    if (refs.architecture != want.architecture)
        add("architecture", refs.architecture, want.architecture);
    if (refs.model_fingerprint != want.model_fingerprint)
        add("model fingerprint", refs.model_fingerprint, want.model_fingerprint);
    if (want.scene_fingerprint && refs.scene_fingerprint != *want.scene_fingerprint)
        add("scene fingerprint", refs.scene_fingerprint, *want.scene_fingerprint);
    if (want.grid && !(refs.grid == *want.grid)) {
        const auto g = [](const GridSpec& s) {
            return std::string(grid_scheme_name(s.scheme)) + " step " + std::to_string(s.step_mm) +
                   " mm height " + std::to_string(s.height_mm) + " mm inset " +
                   std::to_string(s.inset_mm) + " mm";
        };
        diff += (diff.empty() ? "" : "; ") + std::string("grid is ") + g(refs.grid) + " but " +
                g(*want.grid) + " was requested";
    }
    if (!diff.empty())
        throw config_error(what + " does not match: " + diff + " (run `spvloc prepare` again)");
}

/// Throws config_error when a reference of `refs` does not lie on the floor of its room in
/// `scene`, between floor and ceiling (check_grid_point): a cache whose fingerprint matches but
/// whose positions do not would give poses elsewhere.
inline void check_reference_positions(const ReferenceSet& refs, const scene::Scene& scene,
                                      const std::string& what = "reference cache") {
    for (int i = 0; i < refs.size(); ++i)
        check_grid_point(scene, {refs.positions_m[std::size_t(i)], refs.rooms[std::size_t(i)]},
                         what + ": reference " + std::to_string(i));
}
} // namespace spvloc::localize
