// SPDX-License-Identifier: Apache-2.0
#include <doctest/doctest.h>

#include "nn/parity.hpp"

TEST_SUITE("nn") {
    TEST_CASE("nn/parity: mini-q256 network matches PyTorch at every stage") {
        spvloc::testing::run_parity<spvloc::nn::MiniQ256Config>();
    }
}
