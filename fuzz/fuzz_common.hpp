// SPDX-License-Identifier: Apache-2.0
/// @file Shared helpers of the libFuzzer targets: a per-process scratch file for readers that
/// only take a path, and the rule for which exceptions count as a clean rejection.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <unistd.h>

#include <nlohmann/json.hpp>

namespace spvloc::fuzz {

/// Writes the fuzzer's bytes to one scratch file per process (in $TMPDIR, default /tmp) and
/// returns its path; the name keeps `extension` so that readers dispatching on it see it.
inline std::filesystem::path scratch_file(const std::uint8_t* data, std::size_t size,
                                          const std::string& extension) {
    static const std::filesystem::path path =
        std::filesystem::temp_directory_path() /
        ("spvloc_fuzz_" + std::to_string(::getpid()) + extension);
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f || (size && std::fwrite(data, 1, size, f) != size)) {
        std::perror(path.c_str());
        std::abort();
    }
    std::fclose(f);
    return path;
}

/// Parses the fuzzer's bytes as JSON without exceptions (nullopt when they are not JSON, which
/// the readers turn into a format_error). With clang's fuzzer runtime an out_of_range thrown by
/// nlohmann's parser for an overflowing number ("11e308") escaped its handler and terminated.
inline std::optional<nlohmann::json> parse_json(const std::uint8_t* data, std::size_t size) {
    nlohmann::json doc = nlohmann::json::parse(data, data + size, nullptr, false);
    if (doc.is_discarded())
        return std::nullopt;
    return doc;
}

} // namespace spvloc::fuzz
