// SPDX-License-Identifier: Apache-2.0
/// @file Rng: the standard engine's sequence with our own distributions, in range, per seed.
#include <algorithm>
#include <random>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/core/rng.hpp>

TEST_SUITE("core") {
    TEST_CASE("Rng draws the standard mt19937_64 sequence through its own distributions") {
        std::mt19937_64 engine(7);
        spvloc::Rng rng(7);
        for (int i = 0; i < 100; ++i)
            CHECK(rng.unit() == double(engine() >> 11) * 0x1.0p-53);
        // The 10000th output of a default-seeded mt19937_64 is fixed by the C++ standard, so the
        // 10000th unit() is too.
        spvloc::Rng standard(std::mt19937_64::default_seed);
        for (int i = 0; i < 9999; ++i)
            (void)standard.unit();
        CHECK(standard.unit() == double(9981545732273789042ull >> 11) * 0x1.0p-53);
    }

    TEST_CASE("Rng integers, picks and shuffles stay in range and are fixed per seed") {
        spvloc::Rng a(3), b(3);
        std::vector<int> seen(7, 0);
        for (int i = 0; i < 2000; ++i) {
            const int k = a.integer(-3, 3);
            CHECK(k == b.integer(-3, 3));
            REQUIRE(k >= -3);
            REQUIRE(k <= 3);
            ++seen[std::size_t(k + 3)];
            const double u = a.uniform(2.0, 5.0);
            CHECK(u == b.uniform(2.0, 5.0));
            CHECK(u >= 2.0);
            CHECK(u < 5.0);
        }
        for (int count : seen)
            CHECK(count > 200); // 286 expected each
        std::vector<int> items{1, 2, 3, 4, 5, 6, 7, 8};
        a.shuffle(items);
        std::vector<int> sorted = items;
        std::sort(sorted.begin(), sorted.end());
        CHECK(sorted == std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8});
        const int picked = a.pick(items);
        CHECK(std::find(items.begin(), items.end(), picked) != items.end());
        CHECK_FALSE(spvloc::Rng(5).chance(0.0));
        CHECK(spvloc::Rng(5).chance(1.0));
    }
}
