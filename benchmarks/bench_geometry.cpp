// SPDX-License-Identifier: Apache-2.0
/// @file Perspective crops from equirectangular RGB images (the query synthesis of the
/// reference) and the 128×256 panorama ray table, with the threads parallel_for uses.
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include <spvloc/core/parallel.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/query_rotation.hpp>

namespace g = spvloc::geometry;

namespace {

/// Crop of size state.range(0)² at 90° FoV from a 512×1024 RGB panorama of a fixed pattern.
void bm_perspective_crop(benchmark::State& state) {
    const int pano_w = 1024, pano_h = 512;
    g::ImageU8 pano{pano_w, pano_h, 3, std::vector<std::uint8_t>(std::size_t(pano_w * pano_h * 3))};
    for (std::size_t i = 0; i < pano.pixels.size(); ++i)
        pano.pixels[i] = std::uint8_t((i * 2654435761u) >> 24);
    const int size = int(state.range(0));
    const auto cam = g::PinholeCamera::from_fov(spvloc::deg_to_rad(90.0), size, size);
    const g::Pose pose = g::query_pose(
        {0, 0, 1.5}, {spvloc::deg_to_rad(37.0), spvloc::deg_to_rad(-6.0), spvloc::deg_to_rad(4.0)});
    for (auto _ : state) {
        g::ImageU8 crop = g::perspective_crop(pano.view(), pose, cam);
        benchmark::DoNotOptimize(crop.pixels.data());
    }
    state.SetItemsProcessed(state.iterations() * size * size);
    state.counters["threads"] = spvloc::thread_count();
}

void bm_ray_table(benchmark::State& state) {
    for (auto _ : state) {
        g::EquirectRayTable table(256, 128);
        benchmark::DoNotOptimize(table.rays().data());
    }
    state.SetItemsProcessed(state.iterations() * 256 * 128);
}

} // namespace

BENCHMARK(bm_perspective_crop)->Arg(256)->Arg(320)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(bm_ray_table)->Unit(benchmark::kMicrosecond);
