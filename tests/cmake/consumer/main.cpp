// SPDX-License-Identifier: Apache-2.0
/// @file A downstream project that includes the whole library through find_package(spvloc) or
/// add_subdirectory.
#include <spvloc/spvloc.hpp>

int main() {
    return spvloc::mm_to_m(1000.0) == 1.0 ? 0 : 1;
}
