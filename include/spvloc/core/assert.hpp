// SPDX-License-Identifier: Apache-2.0
/// @file SPVLOC_ASSERT: precondition checks on hot paths (programming errors, not bad input).
#pragma once

#include <cstdio>
#include <cstdlib>

#ifndef SPVLOC_ASSERT
#ifdef NDEBUG
#define SPVLOC_ASSERT(cond) ((void)0)
#else
/// Active unless NDEBUG; define SPVLOC_ASSERT before including spvloc to override.
#define SPVLOC_ASSERT(cond)                                                                        \
    ((cond) ? (void)0                                                                              \
            : (std::fprintf(stderr, "%s:%d: assertion failed: %s\n", __FILE__, __LINE__, #cond),   \
               std::abort()))
#endif
#endif
