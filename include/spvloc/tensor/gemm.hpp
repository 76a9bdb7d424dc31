// SPDX-License-Identifier: Apache-2.0
/// @file Single-precision GEMM on raw row-major buffers through Eigen::Map.
#pragma once

#include <algorithm>
#include <cstdint>

#include <Eigen/Core>

#include <spvloc/core/parallel.hpp>

namespace spvloc::tensor {

namespace detail {
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMatrix, Eigen::Unaligned, Eigen::OuterStride<>>;
using Map = Eigen::Map<RowMatrix, Eigen::Unaligned, Eigen::OuterStride<>>;

inline void gemm_serial(int m, int n, int k, const float* a, std::int64_t lda, const float* b,
                        std::int64_t ldb, float* c, std::int64_t ldc, bool accumulate) {
    ConstMap am(a, m, k, Eigen::OuterStride<>(lda));
    ConstMap bm(b, k, n, Eigen::OuterStride<>(ldb));
    Map cm(c, m, n, Eigen::OuterStride<>(ldc));
    if (accumulate)
        cm.noalias() += am * bm;
    else
        cm.noalias() = am * bm;
}
} // namespace detail

/// C (m×n, row stride ldc) = A (m×k, lda) · B (k×n, ldb), or C += A·B when `accumulate`.
/// Row-major. Wide products (n much larger than m, the early-convolution shape on which
/// Eigen's own OpenMP split collapses) are split by columns over parallel_for, each part
/// running Eigen single-threaded; other shapes use Eigen's own parallelisation.
inline void gemm(int m, int n, int k, const float* a, std::int64_t lda, const float* b,
                 std::int64_t ldb, float* c, std::int64_t ldc, bool accumulate = false) {
    if (m == 0 || n == 0)
        return;
    const int threads = thread_count();
    if (threads > 1 && n >= 2 * m && n >= 256) {
        const int parts = threads;
        const int chunk = ((n + parts - 1) / parts + 15) / 16 * 16;
        parallel_for(0, parts, [&](std::int64_t p) {
            const int j0 = int(p) * chunk;
            const int j1 = std::min(n, j0 + chunk);
            if (j0 < j1)
                detail::gemm_serial(m, j1 - j0, k, a, lda, b + j0, ldb, c + j0, ldc, accumulate);
        });
        return;
    }
    detail::gemm_serial(m, n, k, a, lda, b, ldb, c, ldc, accumulate);
}

} // namespace spvloc::tensor
