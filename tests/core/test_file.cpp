// SPDX-License-Identifier: Apache-2.0
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <doctest/doctest.h>

#include <spvloc/core.hpp>

namespace fs = std::filesystem;

namespace {

std::string read_all(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

/// Files in `dir` other than `keep` (temporaries left behind).
int others(const fs::path& dir, const fs::path& keep) {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir))
        n += e.path().filename() != keep.filename();
    return n;
}

} // namespace

TEST_SUITE("core") {
    TEST_CASE("core/file: atomic writes replace the file whole or leave it as it was") {
        const fs::path dir = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "atomic_file";
        fs::remove_all(dir);
        fs::create_directories(dir);
        const fs::path path = dir / "report.json";
        spvloc::write_file_atomic(path, "first\n");
        CHECK(read_all(path) == "first\n");
        spvloc::write_file_atomic(path, std::string(100000, 'x'));
        CHECK(read_all(path).size() == 100000);
        // An exception before commit(): the old file stays, the temporary goes.
        try {
            spvloc::AtomicFile f(path);
            f.stream() << "half a fi";
            throw std::runtime_error("interrupted");
        } catch (const std::runtime_error&) {
        }
        CHECK(read_all(path).size() == 100000);
        CHECK(others(dir, path) == 0);
        // A folder that does not exist: io_error naming the destination.
        CHECK_THROWS_WITH_AS(spvloc::write_file_atomic(dir / "missing" / "out.png", "x"),
                             doctest::Contains("missing/out.png: cannot create file"),
                             spvloc::io_error);
        // A destination that is a folder: the rename fails, nothing is left behind.
        fs::create_directories(dir / "a_folder" / "inside");
        CHECK_THROWS_WITH_AS(spvloc::write_file_atomic(dir / "a_folder", "x"),
                             doctest::Contains("a_folder: cannot write file"), spvloc::io_error);
        CHECK(fs::is_directory(dir / "a_folder" / "inside"));
        CHECK(others(dir, path) == 1); // a_folder itself
    }
}
