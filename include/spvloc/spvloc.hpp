// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header: the whole library.
#pragma once

#include <spvloc/core.hpp>
#include <spvloc/data.hpp>
#include <spvloc/geometry.hpp>
#include <spvloc/io.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/nn.hpp>
#include <spvloc/render.hpp>
#include <spvloc/scene.hpp>
#include <spvloc/tensor.hpp>
