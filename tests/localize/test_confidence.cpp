// SPDX-License-Identifier: Apache-2.0
/// @file The confidence model: the logistic fit recovers known weights, calibration measures
/// on hand-made data, the metadata text round trip and its refusals.
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/localize/confidence.hpp>

using namespace spvloc;
using localize::ConfidenceFeatures;

TEST_SUITE("localize") {
    TEST_CASE("fit_confidence recovers the weights that generated the outcomes") {
        const std::array<double, 4> truth{2.0, 6.0, -1.0, -2.5};
        std::mt19937_64 rng(7);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        std::vector<ConfidenceFeatures> x;
        std::vector<std::uint8_t> hit;
        const localize::ConfidenceModel generator{truth, "", 0};
        for (int i = 0; i < 40000; ++i) {
            const ConfidenceFeatures f{1.0 + u(rng), 0.5 * u(rng), u(rng)};
            x.push_back(f);
            hit.push_back(u(rng) < generator(f));
        }
        const auto m = localize::fit_confidence(x, hit, "top 3");
        for (std::size_t k = 0; k < 4; ++k)
            CHECK(m.weights[k] == doctest::Approx(truth[k]).epsilon(0.1));
        CHECK(m.pipeline == "top 3");
        CHECK(m.fitted_queries == 40000);
        // A well-specified fit is calibrated on its own data.
        std::vector<double> p;
        for (const auto& f : x)
            p.push_back(m(f));
        CHECK(localize::calibration(p, hit).ece < 0.02);

        CHECK_THROWS_WITH_AS((void)localize::fit_confidence(x, std::vector<std::uint8_t>(3, 1), ""),
                             doctest::Contains("3 outcomes"), config_error);
        CHECK_THROWS_WITH_AS(
            (void)localize::fit_confidence(x, std::vector<std::uint8_t>(x.size(), 1), ""),
            doctest::Contains("needs hits and misses"), config_error);
    }

    TEST_CASE("calibration: ECE over equal bins and AUROC with ties") {
        // Bins of width 0.25: [0, .25) holds 0.1 (miss), 0.2 (hit); [.5, .75) holds 0.6 twice (a
        // hit and a miss); the closed last bin holds 1.0 (hit).
        const std::vector<double> c{0.1, 0.2, 0.6, 0.6, 1.0};
        const std::vector<std::uint8_t> h{0, 1, 1, 0, 1};
        const auto cal = localize::calibration(c, h, 4);
        REQUIRE(cal.bins.size() == 4);
        CHECK(cal.bins[0].count == 2);
        CHECK(cal.bins[0].mean_confidence == doctest::Approx(0.15));
        CHECK(cal.bins[0].accuracy == doctest::Approx(0.5));
        CHECK(cal.bins[1].count == 0);
        CHECK(cal.bins[3].count == 1);
        CHECK(cal.bins[3].hi == 1.0);
        // ECE = 2/5·|0.5 − 0.15| + 2/5·|0.5 − 0.6| + 1/5·|1 − 1|.
        CHECK(cal.ece == doctest::Approx(0.4 * 0.35 + 0.4 * 0.1));
        // Hit/miss pairs (3 × 2): 0.2 > 0.1; 0.6 vs 0.1 wins, 0.6 vs 0.6 ties (½); 1.0 wins both.
        CHECK(cal.auroc == doctest::Approx((1 + 0 + 1 + 0.5 + 1 + 1) / 6.0));
        // Only hits: AUROC is undefined.
        CHECK(std::isnan(
            localize::calibration(std::vector<double>{0.3, 0.4}, std::vector<std::uint8_t>{1, 1})
                .auroc));
        CHECK_THROWS_AS(
            (void)localize::calibration(std::vector<double>{}, std::vector<std::uint8_t>{}),
            config_error);
    }

    TEST_CASE("confidence model: metadata text round trip, refusals name the source") {
        const localize::ConfidenceModel m{{1.25, -2.0, 0.5, -3.0}, "top 3, verify 3", 884};
        const auto back = localize::ConfidenceModel::from_json(m.to_json(), "weights 'w'");
        CHECK(back.weights == m.weights);
        CHECK(back.pipeline == m.pipeline);
        CHECK(back.fitted_queries == 884);
        for (const char* bad : {"not json", "{\"weights\": [1, 2, 3, 4]}",
                                "{\"weights\": [1, 2, 3, null], \"pipeline\": \"x\"}",
                                "{\"weights\": [1, 2, 3], \"pipeline\": \"x\"}"})
            CHECK_THROWS_WITH_AS((void)localize::ConfidenceModel::from_json(bad, "weights 'w'"),
                                 doctest::Contains("weights 'w': confidence model"), format_error);
    }
}
