// SPDX-License-Identifier: Apache-2.0
/// @file parallel_for: the only place with OpenMP pragmas.
#pragma once

#include <cstdint>

#if defined(_OPENMP) && !defined(SPVLOC_NO_OPENMP)
#include <omp.h>
#define SPVLOC_HAS_OPENMP 1
#else
#define SPVLOC_HAS_OPENMP 0
#endif

namespace spvloc {

/// Calls fn(i) for i in [begin, end), split over OpenMP threads when available.
/// Dynamic scheduling in chunks of `grain`; fn must be safe to call concurrently.
template <class Fn>
void parallel_for(std::int64_t begin, std::int64_t end, Fn&& fn, std::int64_t grain = 1) {
#if SPVLOC_HAS_OPENMP
    if (omp_in_parallel() || end - begin <= 1) {
        for (std::int64_t i = begin; i < end; ++i)
            fn(i);
        return;
    }
#pragma omp parallel for schedule(dynamic, grain)
    for (std::int64_t i = begin; i < end; ++i)
        fn(i);
#else
    (void)grain;
    for (std::int64_t i = begin; i < end; ++i)
        fn(i);
#endif
}

/// Number of threads parallel_for uses (1 without OpenMP).
[[nodiscard]] inline int thread_count() noexcept {
#if SPVLOC_HAS_OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

/// Sets the number of threads parallel_for uses; n <= 0 keeps the current setting.
inline void set_thread_count(int n) noexcept {
#if SPVLOC_HAS_OPENMP
    if (n > 0)
        omp_set_num_threads(n);
#else
    (void)n;
#endif
}

} // namespace spvloc
