// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the nn module (CNN runtime and the SPVLoc network).
#pragma once

#include <spvloc/nn/anchors.hpp>
#include <spvloc/nn/backbones/densenet.hpp>
#include <spvloc/nn/backbones/efficientnet_v2_s.hpp>
#include <spvloc/nn/backbones/resnet.hpp>
#include <spvloc/nn/config.hpp>
#include <spvloc/nn/layers.hpp>
#include <spvloc/nn/network.hpp>
#include <spvloc/nn/ops/conv2d.hpp>
#include <spvloc/nn/ops/pointwise.hpp>
#include <spvloc/nn/ops/pool.hpp>
#include <spvloc/nn/ops/resize.hpp>
#include <spvloc/nn/weights.hpp>
#include <spvloc/nn/workspace.hpp>
