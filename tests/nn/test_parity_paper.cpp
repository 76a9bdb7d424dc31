// SPDX-License-Identifier: Apache-2.0
#include <doctest/doctest.h>

#include "nn/parity.hpp"

TEST_SUITE("nn") {
    TEST_CASE("nn/parity: paper network matches PyTorch at every stage") {
        spvloc::testing::run_parity<spvloc::nn::PaperConfig>();
    }
}

TEST_SUITE("nn") {
    TEST_CASE("nn/parity: paper network in bf16 stays near PyTorch's fp32 at every stage") {
        // bf16 operands (8-bit mantissa), fp32 accumulation: stage errors up to 1.4e-2 (paper x1).
        const double worst = spvloc::testing::run_parity<spvloc::nn::PaperConfig>(
            spvloc::tensor::GemmPrecision::bf16, 3e-2);
        if (spvloc::tensor::bf16_gemm_available)
            CHECK(worst > 1e-4); // the bf16 kernel ran: fp32 would stay below 1e-4
    }
}
