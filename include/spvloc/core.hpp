// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the core module.
#pragma once

#include <spvloc/core/assert.hpp>
#include <spvloc/core/error.hpp>
#include <spvloc/core/file.hpp>
#include <spvloc/core/fingerprint.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/core/rng.hpp>
#include <spvloc/core/simd.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/version.hpp>
