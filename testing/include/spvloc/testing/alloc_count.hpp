// SPDX-License-Identifier: Apache-2.0
/// @file Counts operator new calls and bytes while `alloc_count::counting` is set: what a query
/// allocates once its Localizer's workspace exists (Eigen's aligned buffers use malloc and are
/// not counted). It replaces the global operator new: include it in exactly one translation
/// unit of an executable (test_query_allocations.cpp, bench_localize.cpp).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace alloc_count {
inline std::atomic<bool> counting{false};
inline std::atomic<std::int64_t> calls{0}, bytes{0};
} // namespace alloc_count

void* operator new(std::size_t n) {
    if (alloc_count::counting.load(std::memory_order_relaxed)) {
        alloc_count::calls.fetch_add(1, std::memory_order_relaxed);
        alloc_count::bytes.fetch_add(std::int64_t(n), std::memory_order_relaxed);
    }
    if (void* p = std::malloc(n ? n : 1))
        return p;
    throw std::bad_alloc();
}
// GCC sees free() of what its built-in idea of operator new returned; here new is malloc.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept {
    std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
    std::free(p);
}
#pragma GCC diagnostic pop
