// SPDX-License-Identifier: Apache-2.0
/// @file Localization benchmarks (Google Benchmark): reference preparation of a ~150 m² home
/// (render + encode, per reference and total) on grids of 1.2, 0.6 and 0.3 m (112 to ~1,800
/// references), and one query against 10 … 1,000 references, for the mini and paper
/// configurations, with the heap allocations each query makes. Weights are seeded random
/// (timing does not depend on them).
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <string>

#include <benchmark/benchmark.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/testing/alloc_count.hpp>
#include <spvloc/testing/synthetic_weights.hpp>

namespace {

using namespace spvloc;

/// Total floor area of a scene's rooms (m²).
double floor_area_m2(const scene::Scene& s) {
    double a = 0;
    for (int r = 0; r < int(s.rooms.size()); ++r)
        a += scene::room_floor_area_m2(s, r);
    return a;
}

/// The first generated home (seeds from 1) with 140–160 m² of floor: the size the issue and
/// the paper's preparation figure (1.66 s per home) refer to.
scene::Scene home_of_about_150m2() {
    for (std::uint64_t seed = 1;; ++seed) {
        scene::Scene s = scene::generate_home(seed);
        const double a = floor_area_m2(s);
        if (a >= 140 && a <= 160)
            return s;
    }
}

struct Fixture {
    scene::Scene home = home_of_about_150m2();
    render::SceneRenderer renderer{home};
    geometry::ImageU8 photo = render::PhotoRenderer(home).perspective(
        geometry::query_pose(home.panoramas.front().position_m, {0.7, 0.0, 0.0}),
        geometry::PinholeCamera::from_fov(pi / 2, 320, 320));
};

const Fixture& fixture() {
    static const Fixture f;
    return f;
}

template <class Config> const testing::SyntheticWeights& weights() {
    static const testing::SyntheticWeights w = testing::random_weights<Config>(1);
    return w;
}

/// Render + encode of every reference of the home's global grid, its step in centimetres the
/// argument (the reference's 1.2 m, and 0.6 / 0.3 m for 4× / 16× the references).
template <class Config> void BM_prepare(benchmark::State& state) {
    const Fixture& f = fixture();
    localize::Localizer<Config> loc(weights<Config>());
    localize::PrepareTiming t{};
    localize::GridOverrides step;
    step.step_m = double(state.range(0)) / 100.0;
    const localize::GridSpec grid = localize::apply_overrides(localize::reference_grid, step);
    int refs = 0;
    for (auto _ : state) {
        const auto r = loc.prepare_references(f.renderer, grid, "", {}, &t);
        refs = r.size();
        benchmark::DoNotOptimize(r.features.data());
    }
    state.counters["references"] = refs;
    state.counters["floor_m2"] = floor_area_m2(f.home);
    state.counters["render_ms_per_ref"] = t.render_ms / refs;
    state.counters["encode_ms_per_ref"] = t.encode_ms / refs;
    state.counters["ms_per_ref"] = (t.render_ms + t.encode_ms) / refs;
}

/// One query (320×320 photo) against P references (the home's references, repeated to P),
/// with the paper's protocol (second argument 0) or the recommended pipeline (1: spaced
/// candidates, each verified by render-and-compare), the network in fp32 (third argument 0)
/// or bf16 (1, tensor::GemmPrecision).
template <class Config> void BM_localize(benchmark::State& state) {
    const Fixture& f = fixture();
    const int p = int(state.range(0));
    localize::Localizer<Config> loc(weights<Config>());
    loc.network().set_precision(state.range(2) ? tensor::GemmPrecision::bf16
                                               : tensor::GemmPrecision::fp32);
    const auto base = loc.prepare_references(f.renderer, localize::reference_grid, "");
    localize::ReferenceSet refs = base;
    refs.positions_m.clear();
    refs.rooms.clear();
    refs.features.resize(nn::SpvlocNetwork<Config>::pano_feature_shape(p));
    const std::size_t chw = base.features.size() / std::size_t(base.size());
    for (int i = 0; i < p; ++i) {
        const int k = i % base.size();
        refs.positions_m.push_back(base.positions_m[std::size_t(k)]);
        refs.rooms.push_back(base.rooms[std::size_t(k)]);
        std::copy_n(base.features.data() + std::size_t(k) * chw, chw,
                    refs.features.data() + std::size_t(i) * chw);
    }
    loc.use_references(refs, &f.renderer);
    const localize::LocalizeOptions options =
        state.range(1) ? localize::recommended_options() : localize::LocalizeOptions{};
    localize::LocalizeResult r = loc.localize(f.photo, pi / 2, options); // warm the workspace
    alloc_count::calls = 0;
    alloc_count::bytes = 0;
    alloc_count::counting = true;
    for (auto _ : state)
        r = loc.localize(f.photo, pi / 2, options);
    alloc_count::counting = false;
    const double queries = double(state.iterations());
    state.counters["allocs_per_query"] = double(alloc_count::calls.load()) / queries;
    state.counters["alloc_kb_per_query"] = double(alloc_count::bytes.load()) / queries / 1024.0;
    state.counters["score_us_per_ref"] = 1000.0 * r.timing.score_ms / p;
    state.counters["encode_ms"] = r.timing.encode_ms;
    state.counters["score_ms"] = r.timing.score_ms;
    state.counters["pose_ms"] = r.timing.pose_ms;
    state.counters["verify_ms"] = r.timing.verify_ms;
}

/// Query preprocessing of a camera photo (W × H from the arguments) into the mini input, with
/// the ImageNet (0) or per-image (1) normalisation.
void BM_preprocess_query(benchmark::State& state) {
    const int w = int(state.range(0)), h = int(state.range(1));
    geometry::ImageU8 photo{w, h, 3, std::vector<std::uint8_t>(std::size_t(w) * h * 3)};
    for (std::size_t i = 0; i < photo.pixels.size(); ++i)
        photo.pixels[i] = std::uint8_t((i * 2654435761u) >> 24);
    const auto normalization =
        state.range(2) ? nn::QueryNormalization::per_image : nn::QueryNormalization::imagenet;
    for (auto _ : state)
        benchmark::DoNotOptimize(localize::preprocess_query(photo, 128, normalization));
}

BENCHMARK(BM_preprocess_query)
    ->Args({1920, 1080, 0})
    ->Args({1920, 1080, 1})
    ->Args({4032, 3024, 0})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_prepare<nn::MiniConfig>)
    ->Arg(120)
    ->Arg(60)
    ->Arg(30)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);
BENCHMARK(BM_localize<nn::MiniConfig>)
    ->Args({10, 0, 0})
    ->Args({20, 0, 0})
    ->Args({40, 0, 0})
    ->Args({80, 0, 0})
    ->Args({160, 0, 0})
    ->Args({320, 0, 0})
    ->Args({640, 0, 0})
    ->Args({1000, 0, 0})
    ->Args({40, 1, 0})
    ->Args({1000, 1, 0})
    ->Args({40, 0, 1})
    ->Args({1000, 0, 1})
    ->Args({40, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
// The shipped file's configuration (mini with the paper's 256² queries, models/README.md).
BENCHMARK(BM_localize<nn::MiniQ256Config>)
    ->Args({40, 0, 0})
    ->Args({40, 1, 0})
    ->Args({40, 0, 1})
    ->Args({40, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK(BM_prepare<nn::PaperConfig>)
    ->Arg(120)
    ->Arg(60)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_localize<nn::PaperConfig>)
    ->Args({10, 0, 0})
    ->Args({20, 0, 0})
    ->Args({40, 0, 0})
    ->Args({80, 0, 0})
    ->Args({160, 0, 0})
    ->Args({40, 1, 0})
    ->Args({40, 0, 1})
    ->Args({40, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

} // namespace
