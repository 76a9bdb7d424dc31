// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <cstdint>
#include <cstring>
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

    TEST_CASE("tensor/gemm: blocked and Eigen kernels equal a naive product on edge shapes") {
        // Shapes straddle the 6×64 register tile, the 256-deep k blocks and the 240-row and
        // 3072-column cache blocks; strides are wider than the matrices; C starts non-zero.
        struct Case {
            int m, n, k;
        };
        const Case cases[] = {{3, 5, 4},    {6, 64, 16},    {7, 65, 17},     {13, 700, 257},
                              {1, 300, 40}, {250, 63, 300}, {245, 3100, 33}, {64, 130, 520}};
        const auto kernels = {
            +[](int m, int n, int k, const float* a, std::int64_t lda, const float* b,
                std::int64_t ldb, float* c, std::int64_t ldc,
                bool acc) { spvloc::tensor::gemm(m, n, k, a, lda, b, ldb, c, ldc, acc); },
            +[](int m, int n, int k, const float* a, std::int64_t lda, const float* b,
                std::int64_t ldb, float* c, std::int64_t ldc, bool acc) {
                spvloc::tensor::detail::gemm_eigen(m, n, k, a, lda, b, ldb, c, ldc, acc);
            }};
        const int threads_before = spvloc::thread_count();
        for (const int threads : {1, 2})
            for (const auto& [m, n, k] : cases)
                for (const bool accumulate : {false, true})
                    for (const auto& kernel : kernels) {
                        spvloc::set_thread_count(threads);
                        const std::int64_t lda = k + 3, ldb = n + 5, ldc = n + 2;
                        std::vector<float> a(std::size_t(m * lda)), b(std::size_t(k * ldb)),
                            c(std::size_t(m * ldc), 1.f);
                        for (std::size_t i = 0; i < a.size(); ++i)
                            a[i] = float(int(i % 5) - 2);
                        for (std::size_t i = 0; i < b.size(); ++i)
                            b[i] = float(i % 7) * 0.5f;
                        kernel(m, n, k, a.data(), lda, b.data(), ldb, c.data(), ldc, accumulate);
                        int wrong = 0;
                        for (int i = 0; i < m; ++i)
                            for (int j = 0; j < ldc; ++j) {
                                double ref = accumulate || j >= n ? 1.0 : 0.0; // padding untouched
                                for (int p = 0; j < n && p < k; ++p)
                                    ref += double(a[std::size_t(i * lda + p)]) *
                                           double(b[std::size_t(p * ldb + j)]);
                                wrong += c[std::size_t(i * ldc + j)] != doctest::Approx(ref);
                            }
                        CAPTURE(m);
                        CAPTURE(n);
                        CAPTURE(k);
                        CAPTURE(accumulate);
                        CAPTURE(threads);
                        CHECK(wrong == 0);
                    }
        spvloc::set_thread_count(threads_before);
    }

    TEST_CASE("tensor/gemm: a virtual im2col B equals its dense materialisation") {
        // 2 samples of 3 channels, 5×7 padded planes, 3×3 taps; 3 output rows of 7 columns.
        const int channels = 3, taps = 3, hp = 5, wp = 7, samples = 2, m = 8;
        const int k = channels * taps * taps, cols = 3 * wp, n = samples * cols;
        const std::int64_t plane = hp * wp, sample = channels * plane;
        std::vector<float> x(std::size_t(samples * sample + taps));
        for (std::size_t i = 0; i < x.size(); ++i)
            x[i] = float(int(i % 11) - 5);
        const spvloc::tensor::GemmB virt{.data = x.data(),
                                         .ld = plane,
                                         .taps = taps,
                                         .tap_pitch = wp,
                                         .group_cols = cols,
                                         .group_stride = sample};
        std::vector<float> dense(std::size_t(k * n)), a(std::size_t(m * k));
        for (int p = 0; p < k; ++p)
            for (int j = 0; j < n; ++j) {
                const int c = p / 9, i = p / 3 % 3, t = p % 3, s = j / cols, q = j % cols;
                dense[std::size_t(p * n + j)] =
                    x[std::size_t(s * sample + c * plane + i * wp + t + q)];
            }
        for (std::size_t i = 0; i < a.size(); ++i)
            a[i] = float(int(i % 3) - 1);
        std::vector<float> want(std::size_t(m * n)), got(want.size()), eigen(want.size());
        spvloc::tensor::detail::gemm_eigen(m, n, k, a.data(), k, dense.data(), n, want.data(), n,
                                           false);
        spvloc::tensor::gemm(m, n, k, a.data(), k, virt, got.data(), n);
        spvloc::tensor::detail::gemm_eigen(m, 0, n, k, a.data(), k, virt, eigen.data(), n, false);
        CHECK(got == want);
        CHECK(eigen == want);
    }

    TEST_CASE("tensor/gemm: A packed once (PackedA) gives the bits of A packed at every call") {
        using spvloc::tensor::GemmPrecision;
        using spvloc::tensor::PackedA;
        // Tall products split by rows over threads (row offsets into the packed panels), wide
        // ones by columns; k straddles the 256-deep slices (an odd last slice for bf16), m the
        // 240-row blocks.
        struct Case {
            int m, n, k;
        };
        const Case cases[] = {{7, 65, 17}, {250, 63, 301}, {64, 700, 520}, {500, 40, 27}};
        const int threads_before = spvloc::thread_count();
        for (const GemmPrecision precision : {GemmPrecision::fp32, GemmPrecision::bf16})
            for (const int threads : {1, 2})
                for (const auto& [m, n, k] : cases) {
                    spvloc::set_thread_count(threads);
                    std::vector<float> a(std::size_t(m * k)), b(std::size_t(k * n));
                    for (std::size_t i = 0; i < a.size(); ++i)
                        a[i] = std::sin(float(i) * 0.37f);
                    for (std::size_t i = 0; i < b.size(); ++i)
                        b[i] = std::cos(float(i) * 0.11f);
                    const PackedA packed(m, k, a.data(), k, precision);
                    CHECK(packed.precision() == spvloc::tensor::effective_precision(precision));
                    std::vector<float> want(std::size_t(m * n)), got(want.size()),
                        other(want.size());
                    spvloc::tensor::gemm(m, n, k, a.data(), k, b.data(), n, want.data(), n, false,
                                         precision);
                    spvloc::tensor::gemm(m, n, k, a.data(), k, b.data(), n, got.data(), n, false,
                                         precision, &packed);
                    CAPTURE(m);
                    CAPTURE(n);
                    CAPTURE(k);
                    CAPTURE(threads);
                    CAPTURE(spvloc::tensor::gemm_precision_name(precision));
                    CHECK(std::memcmp(got.data(), want.data(), got.size() * sizeof(float)) == 0);
                    // A pack of another shape or precision is not used.
                    const GemmPrecision another = precision == GemmPrecision::fp32
                                                      ? GemmPrecision::bf16
                                                      : GemmPrecision::fp32;
                    const PackedA wrong_precision(m, k, a.data(), k, another);
                    CHECK(packed.fits(m, k, precision) == PackedA::available);
                    CHECK_FALSE(packed.fits(m - 1, k, precision));
                    CHECK_FALSE(packed.fits(m, k + 1, precision));
                    spvloc::tensor::gemm(m, n, k, a.data(), k, b.data(), n, other.data(), n, false,
                                         precision, &wrong_precision);
                    CHECK(std::memcmp(other.data(), want.data(), got.size() * sizeof(float)) == 0);
                }
        spvloc::set_thread_count(threads_before);
    }

    TEST_CASE("tensor/gemm: bf16 rounds both operands to bfloat16 and accumulates in fp32") {
        using spvloc::tensor::GemmPrecision;
        const auto bf16 = [](float x) { // round to nearest even, as the kernel
            std::uint32_t u = 0;
            std::memcpy(&u, &x, sizeof u);
            u = (u + 0x7fffu + ((u >> 16) & 1u)) & 0xffff0000u;
            float r = 0;
            std::memcpy(&r, &u, sizeof r);
            return r;
        };
        CHECK(bf16(1.0f + 1.0f / 256) == 1.0f);              // a tie goes to the even 1.0
        CHECK(bf16(1.0f + 3.0f / 256) == 1.0f + 4.0f / 256); // and here to the even above
        struct Case {
            int m, n, k;
        };
        // Odd k (a zero half pair), tiles and cache blocks straddled, as the fp32 test.
        const Case cases[] = {{6, 64, 16},    {7, 65, 17},     {13, 700, 257},
                              {250, 63, 300}, {245, 3100, 33}, {64, 130, 520}};
        const int threads_before = spvloc::thread_count();
        for (const int threads : {1, 2})
            for (const auto& [m, n, k] : cases)
                for (const bool accumulate : {false, true}) {
                    spvloc::set_thread_count(threads);
                    const std::int64_t lda = k + 3, ldb = n + 5, ldc = n + 2;
                    std::vector<float> a(std::size_t(m * lda)), b(std::size_t(k * ldb)),
                        c(std::size_t(m * ldc), 1.f), fp32 = c;
                    for (std::size_t i = 0; i < a.size(); ++i)
                        a[i] = std::sin(0.37f * float(i)); // not representable in bf16
                    for (std::size_t i = 0; i < b.size(); ++i)
                        b[i] = std::cos(0.11f * float(i)) * 3.0f;
                    spvloc::tensor::gemm(m, n, k, a.data(), lda, b.data(), ldb, c.data(), ldc,
                                         accumulate, GemmPrecision::bf16);
                    spvloc::tensor::gemm(m, n, k, a.data(), lda, b.data(), ldb, fp32.data(), ldc,
                                         accumulate);
                    int wrong = 0, rounded = 0;
                    for (int i = 0; i < m; ++i)
                        for (int j = 0; j < ldc; ++j) {
                            double ref = accumulate || j >= n ? 1.0 : 0.0, size = 1.0;
                            for (int p = 0; j < n && p < k; ++p) {
                                const double x = bf16(a[std::size_t(i * lda + p)]),
                                             y = bf16(b[std::size_t(p * ldb + j)]);
                                ref += x * y;
                                size += std::abs(x * y);
                            }
                            const std::size_t at = std::size_t(i * ldc + j);
                            if (!spvloc::tensor::bf16_gemm_available) {
                                wrong += c[at] != fp32[at]; // fp32 where bf16 has no kernel
                                continue;
                            }
                            // fp32 accumulation of exact bf16 products: a few ulps of the sum
                            // of magnitudes.
                            wrong += std::abs(c[at] - ref) > 1e-6 * size;
                            rounded += c[at] != fp32[at];
                        }
                    CAPTURE(m);
                    CAPTURE(n);
                    CAPTURE(k);
                    CAPTURE(accumulate);
                    CAPTURE(threads);
                    CHECK(wrong == 0);
                    if (spvloc::tensor::bf16_gemm_available)
                        CHECK(rounded > m * n / 2); // the bf16 kernel ran, not fp32
                }
        spvloc::set_thread_count(threads_before);
    }

    TEST_CASE("tensor/gemm: bf16 with a virtual im2col B equals it with the dense B") {
        const int channels = 3, taps = 3, hp = 9, wp = 70, samples = 2, m = 20;
        const int k = channels * taps * taps, cols = 7 * wp, n = samples * cols;
        const std::int64_t plane = hp * wp, sample = channels * plane;
        std::vector<float> x(std::size_t(samples * sample + taps));
        for (std::size_t i = 0; i < x.size(); ++i)
            x[i] = std::sin(0.3f * float(i));
        const spvloc::tensor::GemmB virt{.data = x.data(),
                                         .ld = plane,
                                         .taps = taps,
                                         .tap_pitch = wp,
                                         .group_cols = cols,
                                         .group_stride = sample};
        std::vector<float> dense(std::size_t(k * n)), a(std::size_t(m * k));
        for (int p = 0; p < k; ++p)
            for (int j = 0; j < n; ++j)
                dense[std::size_t(p * n + j)] = virt.row(p)[(j / cols) * sample + j % cols];
        for (std::size_t i = 0; i < a.size(); ++i)
            a[i] = std::cos(0.7f * float(i));
        std::vector<float> want(std::size_t(m * n)), got(want.size());
        spvloc::tensor::gemm(m, n, k, a.data(), k, dense.data(), n, want.data(), n, false,
                             spvloc::tensor::GemmPrecision::bf16);
        spvloc::tensor::gemm(m, n, k, a.data(), k, virt, got.data(), n, false,
                             spvloc::tensor::GemmPrecision::bf16);
        CHECK(got == want);
    }
}
