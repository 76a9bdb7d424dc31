// SPDX-License-Identifier: Apache-2.0
/// @file safetensors reader and writer (8-byte little-endian header length, JSON header,
/// raw little-endian data). F32 tensors are served in place from one read of the file;
/// F16 and BF16 are widened to float32 once at load. The reader satisfies nn::WeightSource.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include <spvloc/core/error.hpp>
#include <spvloc/core/file.hpp>
#include <spvloc/tensor/weight_view.hpp>

namespace spvloc::io {

static_assert(std::endian::native == std::endian::little, "safetensors data is little-endian");

namespace detail {
inline float half_to_float(std::uint16_t h) noexcept {
    const std::uint32_t sign = std::uint32_t(h & 0x8000u) << 16;
    std::uint32_t exp = (h >> 10) & 0x1fu, mant = h & 0x3ffu, bits;
    if (exp == 0) {
        if (mant == 0) {
            bits = sign;
        } else { // subnormal: normalise
            exp = 127 - 15 + 1;
            while (!(mant & 0x400u)) {
                mant <<= 1;
                --exp;
            }
            bits = sign | (exp << 23) | ((mant & 0x3ffu) << 13);
        }
    } else if (exp == 31) {
        bits = sign | 0x7f800000u | (mant << 13);
    } else {
        bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
    }
    return std::bit_cast<float>(bits);
}
inline float bfloat16_to_float(std::uint16_t b) noexcept {
    return std::bit_cast<float>(std::uint32_t(b) << 16);
}
} // namespace detail

/// A safetensors file loaded into memory: tensors by name (float32 views) and `__metadata__`.
class SafeTensors {
  public:
    /// Reads and validates `path`. Throws io_error if it cannot be read and format_error (naming
    /// the file and the tensor) for a truncated file, a header length past the end, invalid
    /// JSON, an unsupported dtype, a shape whose size disagrees with its byte range, offsets
    /// outside the data section or overlapping tensors.
    explicit SafeTensors(const std::filesystem::path& path) : path_(path.string()) {
        std::ifstream f(path, std::ios::binary | std::ios::ate);
        if (!f || std::filesystem::is_directory(path))
            throw io_error("safetensors: cannot open '" + path_ + "'" +
                           (f ? " (a directory)" : ""));
        const std::streamoff end = f.tellg();
        if (end < 0)
            throw io_error("safetensors: cannot read '" + path_ + "'");
        const auto size = std::size_t(end);
        f.seekg(0);
        bytes_.reset(new std::byte[std::max<std::size_t>(size, 1)]);
        if (!f.read(reinterpret_cast<char*>(bytes_.get()), std::streamsize(size)))
            throw io_error("safetensors: cannot read '" + path_ + "'");
        parse(size);
    }

    /// The tensor `name` as float32, or nullopt (nn::WeightSource).
    [[nodiscard]] std::optional<tensor::WeightView> find(std::string_view name) const {
        const auto it = tensors_.find(std::string(name));
        if (it == tensors_.end())
            return std::nullopt;
        return tensor::WeightView{it->second.data, it->second.shape};
    }
    /// A `__metadata__` value, or nullopt.
    [[nodiscard]] std::optional<std::string> metadata(std::string_view key) const {
        const auto it = metadata_.find(std::string(key));
        if (it == metadata_.end())
            return std::nullopt;
        return it->second;
    }
    /// Throws config_error naming both architectures unless `__metadata__.architecture` equals
    /// `expected`.
    void require_architecture(std::string_view expected) const {
        const auto arch = metadata("architecture");
        if (!arch)
            throw config_error("safetensors: '" + path_ +
                               "' has no architecture metadata (expected '" +
                               std::string(expected) + "')");
        if (*arch != expected)
            throw config_error("safetensors: '" + path_ + "' holds architecture '" + *arch +
                               "', expected '" + std::string(expected) + "'");
    }
    /// Every tensor name, sorted.
    [[nodiscard]] std::vector<std::string> names() const {
        std::vector<std::string> out;
        for (const auto& [k, v] : tensors_)
            out.push_back(k);
        return out;
    }
    [[nodiscard]] const std::map<std::string, std::string>& metadata() const noexcept {
        return metadata_;
    }
    [[nodiscard]] const std::string& path() const noexcept { return path_; }

  private:
    struct Entry {
        std::vector<std::int64_t> shape;
        std::span<const float> data;
    };

    [[noreturn]] void fail(const std::string& what) const {
        throw format_error("safetensors: '" + path_ + "': " + what);
    }

    void parse(std::size_t size) {
        if (size < 8)
            fail("truncated file (" + std::to_string(size) + " bytes, no header length)");
        std::uint64_t header_len = 0;
        std::memcpy(&header_len, bytes_.get(), 8);
        if (header_len > size - 8)
            fail("header length " + std::to_string(header_len) + " runs past the end of the " +
                 std::to_string(size) + "-byte file");
        const char* hdr = reinterpret_cast<const char*>(bytes_.get()) + 8;
        nlohmann::json j;
        try {
            j = nlohmann::json::parse(hdr, hdr + header_len);
        } catch (const nlohmann::json::exception& e) {
            fail(std::string("invalid JSON header: ") + e.what());
        }
        if (!j.is_object())
            fail("header is not a JSON object");
        const std::size_t data_begin = 8 + std::size_t(header_len);
        const std::size_t data_size = size - data_begin;
        std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
        std::vector<std::pair<std::uint64_t, std::string>> order;
        for (const auto& [name, v] : j.items()) {
            if (name == "__metadata__") {
                if (!v.is_object())
                    fail("__metadata__ is not an object");
                for (const auto& [k, m] : v.items()) {
                    if (!m.is_string())
                        fail("metadata '" + k + "' is not a string");
                    metadata_[k] = m.get<std::string>();
                }
                continue;
            }
            if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") ||
                !v.contains("data_offsets") || !v["dtype"].is_string() || !v["shape"].is_array() ||
                !v["data_offsets"].is_array() || v["data_offsets"].size() != 2)
                fail("tensor '" + name + "' lacks dtype, shape or data_offsets");
            const std::string dtype = v["dtype"].get<std::string>();
            const std::size_t elem = dtype == "F32"                        ? 4
                                     : (dtype == "F16" || dtype == "BF16") ? 2
                                                                           : 0;
            if (elem == 0)
                fail("tensor '" + name + "' has dtype " + dtype + " (supported: F32, F16, BF16)");
            Entry e;
            std::uint64_t count = 1;
            for (const auto& d : v["shape"]) {
                if (!d.is_number_unsigned() ||
                    d.get<std::uint64_t>() >
                        std::uint64_t(std::numeric_limits<std::int64_t>::max()))
                    fail("tensor '" + name +
                         "' has a non-integer, negative or oversized dimension");
                e.shape.push_back(d.get<std::int64_t>());
                if (__builtin_mul_overflow(count, d.get<std::uint64_t>(), &count) ||
                    count > std::numeric_limits<std::uint64_t>::max() / elem)
                    fail("tensor '" + name + "' has a shape whose size overflows 64 bits");
            }
            const auto& off = v["data_offsets"];
            if (!off[0].is_number_unsigned() || !off[1].is_number_unsigned())
                fail("tensor '" + name + "' has invalid data_offsets");
            const auto b = off[0].get<std::uint64_t>(), end = off[1].get<std::uint64_t>();
            if (b > end || end > data_size)
                fail("tensor '" + name + "' data_offsets [" + std::to_string(b) + ", " +
                     std::to_string(end) + "] lie outside the " + std::to_string(data_size) +
                     "-byte data section");
            if (end - b != count * elem)
                fail("tensor '" + name + "' shape " + tensor::shape_string(e.shape) + " × " +
                     dtype + " needs " + std::to_string(count * elem) + " bytes, offsets give " +
                     std::to_string(end - b));
            const std::byte* src = bytes_.get() + data_begin + b;
            if (elem == 4 && reinterpret_cast<std::uintptr_t>(src) % alignof(float) == 0) {
                e.data = {reinterpret_cast<const float*>(src), std::size_t(count)};
            } else {
                auto& owned = converted_.emplace_back(std::size_t(count));
                for (std::size_t i = 0; i < count; ++i) {
                    if (elem == 4) {
                        std::memcpy(&owned[i], src + 4 * i, 4);
                        continue;
                    }
                    std::uint16_t h;
                    std::memcpy(&h, src + 2 * i, 2);
                    owned[i] =
                        dtype == "F16" ? detail::half_to_float(h) : detail::bfloat16_to_float(h);
                }
                e.data = owned;
            }
            order.emplace_back(b, name);
            ranges.emplace_back(b, end);
            tensors_[name] = std::move(e);
        }
        std::sort(ranges.begin(), ranges.end());
        std::sort(order.begin(), order.end());
        for (std::size_t i = 1; i < ranges.size(); ++i)
            if (ranges[i].first < ranges[i - 1].second)
                fail("tensors '" + order[i - 1].second + "' and '" + order[i].second + "' overlap");
    }

    std::string path_;
    std::unique_ptr<std::byte[]> bytes_;
    std::map<std::string, Entry, std::less<>> tensors_;
    std::map<std::string, std::string> metadata_;
    std::vector<std::vector<float>> converted_;
};

/// One float32 tensor to write.
struct TensorRecord {
    std::string name;
    std::vector<std::int64_t> shape;
    std::span<const float> data;
};

/// Writes float32 tensors and string metadata as a safetensors file (header padded with spaces
/// to a multiple of 8 bytes, tensors in the given order). Throws shape_error when a record's
/// data size disagrees with its shape and io_error when the file cannot be written.
inline void write_safetensors(const std::filesystem::path& path,
                              const std::vector<TensorRecord>& tensors,
                              const std::map<std::string, std::string>& metadata = {}) {
    nlohmann::ordered_json j;
    if (!metadata.empty())
        j["__metadata__"] = metadata;
    std::uint64_t offset = 0;
    for (const auto& t : tensors) {
        std::uint64_t count = 1;
        for (auto d : t.shape)
            count *= std::uint64_t(d);
        if (count != t.data.size())
            throw shape_error("safetensors: tensor '" + t.name + "' has " +
                              std::to_string(t.data.size()) + " values for shape " +
                              tensor::shape_string(t.shape));
        j[t.name] = {
            {"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + 4 * count}}};
        offset += 4 * count;
    }
    std::string header = j.dump();
    header.append((8 - header.size() % 8) % 8, ' ');
    AtomicFile file(path);
    std::ostream& f = file.stream();
    const std::uint64_t len = header.size();
    f.write(reinterpret_cast<const char*>(&len), 8);
    f.write(header.data(), std::streamsize(header.size()));
    for (const auto& t : tensors)
        f.write(reinterpret_cast<const char*>(t.data.data()), std::streamsize(4 * t.data.size()));
    file.commit();
}

} // namespace spvloc::io
