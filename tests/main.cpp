// SPDX-License-Identifier: Apache-2.0
/// @file doctest main shared by every test executable (Debian ships no doctest_with_main).
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>
