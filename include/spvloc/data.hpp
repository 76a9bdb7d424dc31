// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the data module: what makes training and test data (training
/// samples, test sets and their format, the view rules both use, generated homes as scene
/// folders).
#pragma once

#include <spvloc/data/generated_home.hpp>
#include <spvloc/data/test_set.hpp>
#include <spvloc/data/test_set_generation.hpp>
#include <spvloc/data/training_sample.hpp>
#include <spvloc/data/view_rules.hpp>
