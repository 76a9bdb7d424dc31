// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the scene module: types, triangulation, readers, writers, generator.
#pragma once

#include <spvloc/scene/builder.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/scene/triangulate.hpp>
#include <spvloc/scene/zind.hpp>
