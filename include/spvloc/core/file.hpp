// SPDX-License-Identifier: Apache-2.0
/// @file Atomic file output: every file the library writes (scenes, renders, test sets, reference
/// caches, weights, reports) goes to a temporary name beside its destination and is renamed onto
/// it only once it is complete, so that a reader never sees half a file and a failed or
/// interrupted write (disk full, exception, Ctrl-C) leaves what was there before intact.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <unistd.h>
#include <utility>

#include <spvloc/core/error.hpp>

namespace spvloc {

/// A file under construction: write to stream(), then commit() renames it onto `path`. Without
/// commit() (an exception, an early return) the destructor removes the temporary.
class AtomicFile {
  public:
    explicit AtomicFile(std::filesystem::path path)
        : path_(std::move(path)), temp_(temporary_name(path_)) {
        out_.open(temp_, std::ios::binary | std::ios::trunc);
        if (!out_)
            throw io_error(path_.string() + ": cannot create file");
    }
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;
    ~AtomicFile() {
        if (committed_)
            return;
        out_.close();
        std::error_code ignored;
        std::filesystem::remove(temp_, ignored);
    }

    [[nodiscard]] std::ostream& stream() noexcept { return out_; }

    /// Flushes, closes and renames the file onto its destination; throws io_error naming the
    /// destination when any write failed (the destination is then untouched).
    void commit() {
        out_.flush();
        const bool written = bool(out_);
        out_.close();
        if (!written || out_.fail())
            throw io_error(path_.string() + ": cannot write file");
        std::error_code ec;
        std::filesystem::rename(temp_, path_, ec);
        if (ec)
            throw io_error(path_.string() + ": cannot write file (" + ec.message() + ")");
        committed_ = true;
    }

  private:
    /// ".<name>.tmp-<pid>-<n>" in the destination's folder (the same file system, so rename is
    /// atomic); hidden, and unique per process and file.
    static std::filesystem::path temporary_name(const std::filesystem::path& path) {
        static std::atomic<std::uint64_t> counter{0};
        std::string name(".");
        name += path.filename().string();
        name += ".tmp-";
        name += std::to_string(::getpid());
        name += '-';
        name += std::to_string(counter.fetch_add(1));
        return path.parent_path() / name;
    }

    std::filesystem::path path_;
    std::filesystem::path temp_;
    std::ofstream out_;
    bool committed_ = false;
};

/// Writes `bytes` to `path` atomically (AtomicFile).
inline void write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
    AtomicFile file(path);
    file.stream().write(bytes.data(), std::streamsize(bytes.size()));
    file.commit();
}

} // namespace spvloc
