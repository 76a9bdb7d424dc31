// SPDX-License-Identifier: Apache-2.0
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/tensor.hpp>

TEST_SUITE("tensor") {
    TEST_CASE("tensor/view: channel and batch slices address the right planes") {
        spvloc::tensor::Tensor<float> t(spvloc::tensor::Shape4{2, 3, 2, 2});
        for (std::size_t i = 0; i < t.size(); ++i)
            t.data()[i] = float(i);
        const auto v = t.view();
        const auto c = v.channels(1, 2);
        CHECK(c.shape == spvloc::tensor::Shape4{2, 2, 2, 2});
        CHECK(c.batch_stride == 12);
        CHECK(*c.plane(1, 0) == 16.f); // sample 1, channel 1
        const auto b = v.batch(1, 1);
        CHECK(*b.plane(0, 2) == 20.f);
        CHECK_FALSE(c.contiguous());
        CHECK(b.reshaped({1, 12, 1, 1}).shape.c == 12);
        CHECK(t.xt()(1, 2, 0, 0) == 20.f);
    }

    TEST_CASE("tensor/gemm: row-major products with strides, wide and accumulated") {
        for (int n : {5, 700}) {
            const int m = 3, k = 4;
            std::vector<float> a(std::size_t(m * k)), b(std::size_t(k * n)),
                c(std::size_t(m * n), 1.f);
            for (std::size_t i = 0; i < a.size(); ++i)
                a[i] = float(i % 5) - 2.f;
            for (std::size_t i = 0; i < b.size(); ++i)
                b[i] = float(i % 7) * 0.5f;
            spvloc::tensor::gemm(m, n, k, a.data(), k, b.data(), n, c.data(), n, true);
            for (int i = 0; i < m; ++i)
                for (int j = 0; j < n; ++j) {
                    float ref = 1.f;
                    for (int p = 0; p < k; ++p)
                        ref += a[std::size_t(i * k + p)] * b[std::size_t(p * n + j)];
                    CHECK(c[std::size_t(i * n + j)] == doctest::Approx(ref));
                }
        }
    }
}
