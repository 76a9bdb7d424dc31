// SPDX-License-Identifier: Apache-2.0
/// @file ThreadCountGuard: restores the thread team's size when a test ends, however it ends.
#pragma once

#include <spvloc/core/parallel.hpp>

namespace spvloc::testing {

/// Restores the team's thread count when it goes out of scope.
struct ThreadCountGuard {
    int before = spvloc::thread_count();
    ~ThreadCountGuard() { spvloc::set_thread_count(before); }
};

} // namespace spvloc::testing
