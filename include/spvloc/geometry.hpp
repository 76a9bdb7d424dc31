// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the geometry module: poses, cameras, panorama mapping, metrics.
/// Conventions are in docs/conventions.md.
#pragma once

#include <spvloc/geometry/equirect.hpp>
#include <spvloc/geometry/metrics.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/geometry/quaternion.hpp>
#include <spvloc/geometry/query_rotation.hpp>
