// SPDX-License-Identifier: Apache-2.0
/// @file Determinism under concurrency: several threads, each with its own Localizer, localizing
/// against one shared ReferenceSet and SceneRenderer give bit-identical results to one thread
/// (the sharing pattern localizer.hpp documents). Run it under TSan for a data-race check.
#include <thread>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/testing/synthetic_weights.hpp>

using namespace spvloc;

TEST_SUITE("localize") {
    TEST_CASE("localize: 4 threads sharing one ReferenceSet reproduce the one-thread results") {
        using Mini = nn::MiniConfig;
        const scene::Scene home = scene::generate_home(7);
        const render::SceneRenderer renderer(home);
        const testing::SyntheticWeights weights = testing::random_weights<Mini>(11);
        nn::SpvlocNetwork<Mini> net(weights, 4);
        const localize::ReferenceSet refs =
            localize::prepare(home, renderer, net, localize::room_grid, "fp-concurrency");
        REQUIRE(refs.size() > 1);

        const render::PhotoRenderer photos(home);
        const auto camera = geometry::PinholeCamera::from_fov(pi / 2, 64, 64);
        std::vector<geometry::ImageU8> queries;
        for (int i = 0; i < 6; ++i) {
            const Eigen::Vector3d at =
                refs.positions_m[std::size_t(i % refs.size())] + Eigen::Vector3d(0.2, -0.1, 0.0);
            queries.push_back(
                photos.perspective(geometry::query_pose(at, {0.7 * i, 0.05, 0}), camera));
        }
        localize::LocalizeOptions options;
        options.refine_iterations = 1;

        std::vector<localize::LocalizeResult> serial;
        {
            localize::Localizer<Mini> one(weights, refs, &renderer);
            for (const auto& q : queries)
                serial.push_back(one.localize(q, pi / 2, options));
        }

        constexpr int threads = 4;
        std::vector<std::vector<localize::LocalizeResult>> results(threads);
        std::vector<std::thread> pool;
        for (int t = 0; t < threads; ++t)
            pool.emplace_back([&, t] {
                localize::Localizer<Mini> mine(weights, refs, &renderer);
                results[std::size_t(t)].resize(queries.size());
                // Each thread walks the queries in its own order, so that different photos overlap.
                for (std::size_t k = 0; k < queries.size(); ++k) {
                    const std::size_t i = (k + std::size_t(t)) % queries.size();
                    results[std::size_t(t)][i] = mine.localize(queries[i], pi / 2, options);
                }
            });
        for (auto& th : pool)
            th.join();

        for (int t = 0; t < threads; ++t)
            for (std::size_t i = 0; i < queries.size(); ++i) {
                INFO("thread " << t << ", query " << i);
                const auto &a = serial[i], &b = results[std::size_t(t)][i];
                CHECK(a.scores == b.scores);
                REQUIRE(a.candidates.size() == b.candidates.size());
                for (std::size_t c = 0; c < a.candidates.size(); ++c) {
                    CHECK(a.candidates[c].reference_index == b.candidates[c].reference_index);
                    CHECK(a.candidates[c].pose.position_m() == b.candidates[c].pose.position_m());
                    CHECK(a.candidates[c].pose.quaternion().coeffs() ==
                          b.candidates[c].pose.quaternion().coeffs());
                }
                CHECK(a.pose.position_m() == b.pose.position_m());
                CHECK(a.box_px == b.box_px);
            }
    }
}
