// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the io module.
#pragma once

#include <spvloc/io/csv.hpp>
#include <spvloc/io/safetensors.hpp>
