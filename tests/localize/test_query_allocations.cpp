// SPDX-License-Identifier: Apache-2.0
/// A query allocates only its result once its Localizer has run one query: the workspace,
/// the preprocessing buffers and the ranking buffers are kept between queries
/// (docs/runtime.md; spvloc_bench_localize measures the same for 10 … 1,000 references).
/// It runs on one thread: each worker makes its thread-local GEMM buffers the first time it
/// runs a product of a size, and which worker runs which chunk changes between queries.
#include <doctest/doctest.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/testing/alloc_count.hpp>
#include <spvloc/testing/synthetic_weights.hpp>
#include <spvloc/testing/thread_count_guard.hpp>

TEST_SUITE("localize") {
    TEST_CASE("a query allocates only its result (scores and candidates) after the first") {
        using namespace spvloc;
        using Mini = nn::MiniConfig;
        const testing::ThreadCountGuard guard;
        set_thread_count(1);
        const scene::Scene home = scene::generate_home(5);
        const render::SceneRenderer renderer(home);
        const auto w = testing::random_weights<Mini>(3);
        nn::SpvlocNetwork<Mini> net(w, 4);
        const auto refs = localize::prepare(home, renderer, net, localize::reference_grid, "");
        localize::Localizer<Mini> loc(w, refs, &renderer);
        const auto camera = geometry::PinholeCamera::from_fov(pi / 2, 160, 120);
        const geometry::ImageU8 photo = render::PhotoRenderer(home).perspective(
            geometry::query_pose(home.panoramas.front().position_m, {0.7, 0.0, 0.0}), camera);
        const auto count = [&](const localize::LocalizeOptions& options) {
            const auto first = loc.localize(photo, camera, options);
            alloc_count::calls = 0;
            alloc_count::counting = true;
            const auto second = loc.localize(photo, camera, options);
            alloc_count::counting = false;
            CHECK(second.pose.position_m().isApprox(first.pose.position_m()));
            CHECK(second.scores == first.scores);
            return alloc_count::calls.load();
        };
        localize::LocalizeOptions paper; // the paper's protocol: top 3, nothing else
        CHECK(count(paper) <= 2);        // res.scores and res.candidates
        paper.viewport_box = paper.viewport_mask = true;
        CHECK(count(paper) <= 3); // and res.mask
    }
}
