// SPDX-License-Identifier: Apache-2.0
#include <atomic>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/core.hpp>

TEST_SUITE("core") {
    TEST_CASE("core/parallel_for: visits every index exactly once") {
        std::vector<std::atomic<int>> hits(1000);
        spvloc::parallel_for(0, 1000, [&](std::int64_t i) { hits[std::size_t(i)]++; });
        for (auto& h : hits)
            CHECK(h.load() == 1);
    }

    TEST_CASE("core/units: conversions") {
        CHECK(spvloc::mm_to_m(1500.0) == doctest::Approx(1.5));
        CHECK(spvloc::rad_to_deg(spvloc::deg_to_rad(37.0)) == doctest::Approx(37.0));
    }

    TEST_CASE("core/error: typed errors derive from spvloc::error") {
        CHECK_THROWS_AS(throw spvloc::format_error("x"), spvloc::error);
    }
}
