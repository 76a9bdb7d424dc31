// SPDX-License-Identifier: Apache-2.0
/// @file Umbrella header of the localize module: reference grids, reference sets and their
/// cache files, the options, the Localizer (and BuildingLocalizer, the way in for one building,
/// and LocalizerBackend, the same for a test set), result JSON and the result picture.
#pragma once

#include <spvloc/localize/building_localizer.hpp>
#include <spvloc/localize/evaluation.hpp>
#include <spvloc/localize/grid.hpp>
#include <spvloc/localize/localizer.hpp>
#include <spvloc/localize/localizer_backend.hpp>
#include <spvloc/localize/options.hpp>
#include <spvloc/localize/panorama.hpp>
#include <spvloc/localize/preprocess.hpp>
#include <spvloc/localize/reference_cache.hpp>
#include <spvloc/localize/reference_set.hpp>
#include <spvloc/localize/result_json.hpp>
#include <spvloc/localize/result_picture.hpp>
