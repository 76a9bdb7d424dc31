// SPDX-License-Identifier: Apache-2.0
#include <cstdint>
#include <string>

#include <doctest/doctest.h>

#include <spvloc/core/fingerprint.hpp>

TEST_SUITE("core") {
    TEST_CASE("Fingerprint is 64-bit FNV-1a") {
        // The published FNV-1a 64 test vectors.
        CHECK(spvloc::Fingerprint().hex() == "cbf29ce484222325");
        spvloc::Fingerprint a;
        a.bytes("a", 1);
        CHECK(a.hex() == "af63dc4c8601ec8c");
        spvloc::Fingerprint foobar;
        foobar.bytes("foobar", 6);
        CHECK(foobar.hex() == "85944171f73967e8");
    }

    TEST_CASE("Fingerprint text is length-prefixed, so concatenations differ") {
        spvloc::Fingerprint ab_c, a_bc;
        ab_c.text("ab");
        ab_c.text("c");
        a_bc.text("a");
        a_bc.text("bc");
        CHECK(ab_c.hex() != a_bc.hex());
        spvloc::Fingerprint same;
        same.text("ab");
        same.text("c");
        CHECK(same.hex() == ab_c.hex());
        spvloc::Fingerprint v;
        v.value(std::int64_t(7));
        CHECK(v.hex().size() == 16);
    }
}
