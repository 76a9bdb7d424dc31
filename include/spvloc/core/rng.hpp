// SPDX-License-Identifier: Apache-2.0
/// @file Rng: the project's deterministic random numbers (procedural homes, training samples,
/// test sets), and hash01 / mix64, stateless ones (the photo renderer, training-sample knobs).
/// std::mt19937_64's output sequence is fixed by the standard; the distributions are our own, so
/// results agree across standard libraries.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

namespace spvloc {

/// splitmix64 finaliser: a well-mixed 64-bit hash.
inline std::uint64_t mix64(std::uint64_t x) noexcept {
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

/// Uniform float in [0, 1) from a hash of (a, b, c): a random number without a generator's
/// state, the same for the same inputs (per-pixel noise, per-seed choices).
inline float hash01(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0) noexcept {
    return float(mix64(a ^ mix64(b ^ mix64(c))) >> 40) * (1.0f / 16777216.0f);
}

/// Deterministic random numbers from a 64-bit seed.
class Rng {
  public:
    explicit Rng(std::uint64_t seed) : engine_(seed) {}
    /// Uniform in [0, 1) with 53 random bits.
    double unit() { return double(engine_() >> 11) * 0x1.0p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * unit(); }
    /// Uniform integer in [lo, hi].
    int integer(int lo, int hi) {
        return lo + int(std::min<double>(std::floor(unit() * double(hi - lo + 1)), hi - lo));
    }
    bool chance(double p) { return unit() < p; }
    template <class T> const T& pick(const std::vector<T>& items) {
        return items[std::size_t(integer(0, int(items.size()) - 1))];
    }
    template <class T> void shuffle(std::vector<T>& items) {
        for (std::size_t i = items.size(); i > 1; --i)
            std::swap(items[i - 1], items[std::size_t(integer(0, int(i) - 1))]);
    }

  private:
    std::mt19937_64 engine_;
};

} // namespace spvloc
