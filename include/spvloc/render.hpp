// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the render module: BVH, ray casting, semantic/depth/normal and
/// photo-like renderers, viewport ground truth.
#pragma once

#include <spvloc/render/bvh.hpp>
#include <spvloc/render/colorize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/render/raycaster.hpp>
#include <spvloc/render/reference_panorama.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/render/viewport.hpp>
