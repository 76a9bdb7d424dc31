// SPDX-License-Identifier: Apache-2.0
/// @file Shared helpers of the libFuzzer targets: a per-process scratch file for readers that
/// only take a path, and the rule for which exceptions count as a clean rejection.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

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

} // namespace spvloc::fuzz
