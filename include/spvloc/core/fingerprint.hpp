// SPDX-License-Identifier: Apache-2.0
/// @file Fingerprint: 64-bit FNV-1a fed incrementally, for content digests (model, scene and
/// reference-cache fingerprints) that are stable across platforms and runs.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace spvloc {

/// 64-bit FNV-1a, fed incrementally; hex() is the digest.
class Fingerprint {
  public:
    void bytes(const void* data, std::size_t n) noexcept {
        const auto* p = static_cast<const unsigned char*>(data);
        for (std::size_t i = 0; i < n; ++i) {
            h_ ^= p[i];
            h_ *= 0x100000001b3ull;
        }
    }
    template <class T> void value(const T& v) noexcept { bytes(&v, sizeof(T)); }
    void text(std::string_view s) noexcept {
        value(s.size());
        bytes(s.data(), s.size());
    }
    /// 16 lowercase hex digits.
    [[nodiscard]] std::string hex() const {
        char buf[17];
        std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
        return buf;
    }

  private:
    std::uint64_t h_ = 0xcbf29ce484222325ull;
};

} // namespace spvloc
