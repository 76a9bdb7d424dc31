// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the geometry module: poses, cameras, panorama mapping, metrics.
/// Conventions are in docs/conventions.md.
#pragma once

#include <spvloc/geometry/equirect.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/geometry/quaternion.hpp>
