// SPDX-License-Identifier: Apache-2.0
/// @file Library version.
#pragma once

#define SPVLOC_VERSION_MAJOR 0
#define SPVLOC_VERSION_MINOR 1
#define SPVLOC_VERSION_PATCH 0
