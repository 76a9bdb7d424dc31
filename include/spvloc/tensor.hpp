// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the tensor module.
#pragma once

#include <spvloc/tensor/gemm.hpp>
#include <spvloc/tensor/tensor.hpp>
#include <spvloc/tensor/view.hpp>
#include <spvloc/tensor/weight_view.hpp>
