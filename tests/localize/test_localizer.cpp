// SPDX-License-Identifier: Apache-2.0
/// @file End-to-end localization mechanics on generated homes: prepare (render + encode), the
/// reference cache round trip and its refusal of mismatches, pose composition with a pose head
/// of known output, refinement bookkeeping, and shapes/plumbing with random mini weights.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <set>

#include <doctest/doctest.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/localize.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/testing/synthetic_weights.hpp>

#include "io/exif_jpeg.hpp"

using namespace spvloc;
using Mini = nn::MiniConfig;

namespace {

const std::filesystem::path out_dir = std::filesystem::path(SPVLOC_TEST_OUTPUT_DIR) / "localize";

/// Random mini weights shared by the test cases (discovery runs once).
const testing::SyntheticWeights& mini_weights() {
    static const testing::SyntheticWeights w = testing::random_weights<Mini>(3);
    return w;
}

struct Home {
    scene::Scene scene;
    render::SceneRenderer renderer;
    explicit Home(std::uint64_t seed) : scene(scene::generate_home(seed)), renderer(scene) {}
};

/// A photo of the home from a pose inside room `room`, looking along +x (yaw 90°).
geometry::ImageU8 photo(const Home& home, const Eigen::Vector3d& at, int size = 96) {
    const render::PhotoRenderer photos(home.scene);
    const auto cam = geometry::PinholeCamera::from_fov(pi / 2, size, size);
    return photos.perspective(geometry::query_pose(at, {pi / 2, 0, 0}), cam);
}

} // namespace

TEST_SUITE("localize") {
    TEST_CASE("prepare renders and encodes one panorama per grid point; the cache round-trips") {
        std::filesystem::create_directories(out_dir);
        const Home home(5);
        nn::SpvlocNetwork<Mini> net(mini_weights(), 4);
        int calls = 0, last_done = 0;
        const auto refs = localize::prepare(home.scene, home.renderer, net, localize::room_grid,
                                            "fp-test", [&](int done, int total) {
                                                ++calls;
                                                CHECK(done > last_done);
                                                CHECK(done <= total);
                                                last_done = done;
                                            });
        const auto grid = localize::make_grid(home.scene, localize::room_grid);
        REQUIRE(refs.size() == int(grid.size()));
        CHECK(last_done == refs.size());
        CHECK(calls == (refs.size() + 3) / 4);
        CHECK(refs.features.shape4() == nn::SpvlocNetwork<Mini>::pano_feature_shape(refs.size()));
        CHECK(refs.architecture == "mini");

        // Features of one reference equal a direct encoding of its panorama.
        const int k = refs.size() - 1;
        tensor::Tensor<float> pano(tensor::Shape4{1, 1, 128, 256}), feat;
        render::render_reference_panorama(home.renderer, localize::reference_rays(),
                                          refs.positions_m[std::size_t(k)],
                                          refs.rooms[std::size_t(k)], pano.span());
        net.encode_panoramas(pano.view(), feat);
        const std::size_t chw = feat.size();
        for (std::size_t i = 0; i < chw; i += 97)
            REQUIRE(feat.data()[i] ==
                    doctest::Approx(refs.features.data()[std::size_t(k) * chw + i]).epsilon(1e-5));

        const auto path = out_dir / "cache.safetensors";
        localize::write_reference_cache(path, refs);
        const auto back = localize::read_reference_cache(path);
        CHECK(back.architecture == refs.architecture);
        CHECK(back.model_fingerprint == "fp-test");
        CHECK(back.scene_fingerprint == localize::scene_fingerprint(home.scene));
        CHECK(back.grid == localize::room_grid);
        REQUIRE(back.size() == refs.size());
        for (int i = 0; i < refs.size(); ++i) {
            CHECK((back.positions_m[std::size_t(i)] - refs.positions_m[std::size_t(i)]).norm() <
                  1e-6);
            CHECK(back.rooms[std::size_t(i)] == refs.rooms[std::size_t(i)]);
        }
        CHECK(std::equal(back.features.span().begin(), back.features.span().end(),
                         refs.features.span().begin()));
        // One flipped bit in the last feature: refused by the content checksum, not a wrong pose.
        {
            std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
            f.seekg(-2, std::ios::end);
            char byte = 0;
            f.read(&byte, 1);
            f.seekp(-2, std::ios::end);
            f.put(char(byte ^ 0x10));
        }
        CHECK_THROWS_WITH_AS((void)localize::read_reference_cache(path),
                             doctest::Contains("do not match their content_checksum"),
                             format_error);
        // Positions are checked against the scene when it is at hand.
        CHECK_NOTHROW(localize::check_reference_positions(back, home.scene));
        localize::ReferenceSet moved = back;
        moved.positions_m[0] += Eigen::Vector3d(1e3, 0, 0);
        CHECK_THROWS_WITH_AS(localize::check_reference_positions(moved, home.scene),
                             doctest::Contains("reference 0 at (1"), config_error);
        moved = back;
        moved.rooms[0] = int(home.scene.rooms.size());
        CHECK_THROWS_WITH_AS(localize::check_reference_positions(moved, home.scene),
                             doctest::Contains("is not on the floor of its room"), config_error);

        localize::CacheExpectation want{"mini", "fp-test", localize::scene_fingerprint(home.scene),
                                        localize::room_grid};
        CHECK_NOTHROW(localize::check_reference_cache(back, want));
        want.model_fingerprint = "other";
        CHECK_THROWS_WITH_AS(localize::check_reference_cache(back, want),
                             doctest::Contains("model fingerprint"), config_error);
        want = {"paper", "fp-test", std::nullopt, std::nullopt};
        CHECK_THROWS_WITH_AS(localize::check_reference_cache(back, want),
                             doctest::Contains("architecture"), config_error);
        want = {"mini", "fp-test", localize::scene_fingerprint(scene::generate_home(6)),
                std::nullopt};
        CHECK_THROWS_WITH_AS(localize::check_reference_cache(back, want),
                             doctest::Contains("scene fingerprint"), config_error);
        want = {"mini", "fp-test", std::nullopt, localize::reference_grid};
        CHECK_THROWS_WITH_AS(localize::check_reference_cache(back, want), doctest::Contains("grid"),
                             config_error);
    }

    TEST_CASE("a pose head with known output composes the predicted world pose exactly") {
        std::filesystem::create_directories(out_dir);
        const Home home(11);
        // The truth: a camera 0.4 m right of / 0.3 m in front of the reference, yawed 30°, pitched.
        const geometry::Pose truth_rotation =
            geometry::query_pose({0, 0, 0}, {deg_to_rad(30), deg_to_rad(-5), deg_to_rad(3)});
        const Eigen::Vector3d dt(0.4, -0.3, 0.1);
        testing::SyntheticWeights w = mini_weights();
        testing::set_constant_pose_head(w, dt, geometry::network_rotation_target(truth_rotation));
        // Through a file, as the CLI loads it; the model fingerprint is the file content's.
        const auto path = out_dir / "known_pose.safetensors";
        w.write(path);
        const io::SafeTensors file(path);

        nn::SpvlocNetwork<Mini> encoder(file, 8);
        const auto refs =
            localize::prepare(home.scene, home.renderer, encoder, localize::reference_grid,
                              localize::model_fingerprint(file));
        // The fingerprint follows the weights' content: another model differs, a re-read agrees.
        mini_weights().write(out_dir / "random.safetensors");
        CHECK(refs.model_fingerprint == localize::model_fingerprint(io::SafeTensors(path)));
        CHECK(refs.model_fingerprint !=
              localize::model_fingerprint(io::SafeTensors(out_dir / "random.safetensors")));
        localize::Localizer<Mini> loc(file, refs, &home.renderer);
        const auto& q = refs.positions_m.front();
        const auto img = photo(home, q);
        localize::LocalizeOptions opt;
        opt.top_n = 3;
        const auto res = loc.localize(img, pi / 2, opt);
        REQUIRE(res.candidates.size() == 3);
        CHECK(res.scores.size() == std::size_t(refs.size()));
        CHECK(res.fov_rad == doctest::Approx(pi / 2));
        for (const auto& c : res.candidates) {
            const Eigen::Vector3d expect = refs.positions_m[std::size_t(c.reference_index)] + dt;
            CHECK((c.pose.position_m() - expect).norm() < 1e-5);
            CHECK((c.pose.rotation() - truth_rotation.rotation()).cwiseAbs().maxCoeff() < 1e-5);
            CHECK(c.score == res.scores[std::size_t(c.reference_index)]);
        }
        for (std::size_t i = 1; i < res.candidates.size(); ++i)
            CHECK(res.candidates[i - 1].score >= res.candidates[i].score);
        CHECK(res.candidates[0].score == *std::max_element(res.scores.begin(), res.scores.end()));
        CHECK(res.pose.position_m() == res.candidates[0].pose.position_m());

        // Refinement: each iteration renders at the previous estimate (inside a room here) and
        // adds the same Δt again.
        opt.refine_iterations = 2;
        const auto ref2 = loc.localize(img, pi / 2, opt);
        REQUIRE(ref2.chosen == 0);
        REQUIRE(ref2.refinement().size() == 2);
        CHECK(ref2.candidates[1].refinement.empty());
        Eigen::Vector3d prev = ref2.candidates[0].pose.position_m();
        for (const auto& step : ref2.refinement()) {
            const auto [at, room] = localize::refinement_position(home.scene, prev);
            CHECK((step.panorama_m - at).norm() < 1e-12);
            CHECK(step.room == room);
            CHECK((step.pose.position_m() - (step.panorama_m + dt)).norm() < 1e-5);
            CHECK((step.pose.rotation() - truth_rotation.rotation()).cwiseAbs().maxCoeff() < 1e-5);
            prev = step.pose.position_m();
        }
        CHECK(ref2.pose.position_m() == ref2.refinement().back().pose.position_m());
        CHECK(ref2.ranked_poses().front().position_m() == ref2.pose.position_m());

        // Re-ranking: all three candidates are refined, each from its own initial estimate, and
        // the final estimate is the one whose last step scores highest; the ranked list puts it
        // first and keeps the others in score order with their refined poses.
        opt.refine_candidates = 3;
        const auto rr = loc.localize(img, pi / 2, opt);
        REQUIRE(rr.candidates.size() == 3);
        float best = -1.0f;
        for (const auto& c : rr.candidates) {
            REQUIRE(c.refinement.size() == 2);
            const auto [at, room] = localize::refinement_position(home.scene, c.pose.position_m());
            CHECK((c.refinement.front().panorama_m - at).norm() < 1e-12);
            best = std::max(best, c.refinement.back().score);
        }
        CHECK(rr.refinement().back().score == best);
        CHECK(rr.pose.position_m() ==
              rr.candidates[std::size_t(rr.chosen)].final_pose().position_m());
        const auto ranked = rr.ranked_poses();
        REQUIRE(ranked.size() == 3);
        std::size_t slot = 1;
        for (int i = 0; i < 3; ++i)
            if (i != rr.chosen)
                CHECK(ranked[slot++].position_m() ==
                      rr.candidates[std::size_t(i)].final_pose().position_m());
        // Candidate 0's chain is the same whether or not the others are refined too.
        CHECK(rr.candidates[0].final_pose().position_m() == ref2.pose.position_m());
        opt.refine_candidates = 4;
        CHECK_THROWS_WITH_AS((void)loc.localize(img, pi / 2, opt),
                             doctest::Contains("refine_candidates"), config_error);
        opt.refine_candidates = 2; // re-ranking without refinement would silently do nothing
        opt.refine_iterations = 0;
        CHECK_THROWS_WITH_AS((void)loc.localize(img, pi / 2, opt),
                             doctest::Contains("refine_iterations is 0"), config_error);

        // Candidate spacing: the estimates are reference + Δt here, so the picks must be the
        // greedy choice over the references in score order, from the best 4 · top_n.
        opt.refine_candidates = 1;
        opt.candidate_spacing_m = 1.5; // passes over grid neighbours (1.2 m), keeps diagonals
        const auto spaced = loc.localize(img, pi / 2, opt);
        REQUIRE(spaced.candidates.size() == 3);
        std::vector<int> order(std::size_t(refs.size()));
        std::iota(order.begin(), order.end(), 0);
        std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
            return res.scores[std::size_t(a)] > res.scores[std::size_t(b)];
        });
        std::vector<int> expect, passed;
        for (std::size_t i = 0; i < std::min<std::size_t>(12, order.size()); ++i) {
            const Eigen::Vector3d& p = refs.positions_m[std::size_t(order[i])];
            const bool apart = std::all_of(expect.begin(), expect.end(), [&](int j) {
                return (refs.positions_m[std::size_t(j)] - p).head<2>().norm() >= 1.5;
            });
            if (expect.size() < 3)
                (apart ? expect : passed).push_back(order[i]);
        }
        for (std::size_t i = 0; expect.size() < 3 && i < passed.size(); ++i)
            expect.push_back(passed[i]);
        for (std::size_t i = 0; i < 3; ++i) {
            const auto& c = spaced.candidates[i];
            CHECK(c.reference_index == expect[i]);
            const Eigen::Vector3d at = refs.positions_m[std::size_t(c.reference_index)] + dt;
            CHECK((c.pose.position_m() - at).norm() < 1e-5);
        }
        CHECK(spaced.candidates[0].reference_index == res.candidates[0].reference_index);
        CHECK(expect != std::vector<int>{res.candidates[0].reference_index,
                                         res.candidates[1].reference_index,
                                         res.candidates[2].reference_index}); // the option acts
        opt.candidate_spacing_m = -1.0;
        CHECK_THROWS_WITH_AS((void)loc.localize(img, pi / 2, opt),
                             doctest::Contains("candidate_spacing_m"), config_error);
    }

    TEST_CASE("verification: render-and-compare agreement, re-ranking, confidence and ambiguity") {
        const Home home(11);
        const Eigen::Vector3d dt(0.3, -0.2, 0.0);
        const geometry::Pose truth_rotation =
            geometry::query_pose({0, 0, 0}, {deg_to_rad(40), 0, 0});
        testing::SyntheticWeights w = mini_weights();
        testing::set_constant_pose_head(w, dt, geometry::network_rotation_target(truth_rotation));
        nn::SpvlocNetwork<Mini> net(w, 8);
        const auto refs = localize::prepare(home.scene, home.renderer, net,
                                            localize::reference_grid, "verify-test");
        localize::Localizer<Mini> loc(w, refs, &home.renderer);
        const auto img = photo(home, refs.positions_m.front(), 120);
        localize::LocalizeOptions opt;
        opt.top_n = 4;
        opt.verify_candidates = 3;
        opt.verify_weight = 0.0;
        const auto res = loc.localize(img, pi / 2, opt);
        REQUIRE(res.candidates.size() == 4);

        // Each verified candidate's agreement, computed independently: the decoded classes of the
        // query (argmax of the semantic logits) against the room's semantics rendered at the
        // candidate's pose by a square FoV-90 camera of the decoder's size.
        nn::QueryFeatures q;
        net.encode_query(localize::preprocess_query(img, Mini::query_size).view(), q);
        tensor::Tensor<float> e, layout;
        net.embed(q, e);
        net.decode_layout(e, layout);
        constexpr int s = Mini::query_size;
        const auto cam = geometry::PinholeCamera::from_fov(pi / 2, s, s);
        for (int i = 0; i < 4; ++i) {
            const auto& c = res.candidates[std::size_t(i)];
            if (i == 3) {
                CHECK(c.verification < 0.0f); // beyond verify_candidates
                continue;
            }
            const auto at = localize::refinement_position(home.scene, c.pose.position_m()).first;
            const auto view = home.renderer.perspective(geometry::Pose(c.pose.rotation(), at), cam);
            std::size_t agree = 0;
            for (std::size_t j = 0; j < std::size_t(s * s); ++j) {
                int best = 0;
                for (int k = 1; k < 6; ++k)
                    if (layout.data()[std::size_t(3 + k) * s * s + j] >
                        layout.data()[std::size_t(3 + best) * s * s + j])
                        best = k;
                agree += view.semantic[j] == best;
            }
            CHECK(c.verification == doctest::Approx(double(agree) / (s * s)).epsilon(1e-3));
        }
        // Weight 0 keeps the score order; a large weight picks the best-verified candidate.
        CHECK(res.chosen == 0);
        opt.verify_weight = 1e6;
        const auto by_verification = loc.localize(img, pi / 2, opt);
        int most = 0;
        for (int i = 1; i < 3; ++i)
            if (res.candidates[std::size_t(i)].verification >
                res.candidates[std::size_t(most)].verification)
                most = i;
        CHECK(by_verification.chosen == most);
        CHECK(by_verification.pose.position_m() ==
              by_verification.candidates[std::size_t(most)].pose.position_m());

        // Features: each candidate's ranking score and its margins to the best two candidates at
        // distinct places from it; the result's are the chosen one's.
        opt.verify_weight = 1.0;
        const auto r = loc.localize(img, pi / 2, opt);
        const auto rank = [&](const localize::Candidate& c) {
            return double(c.score) + (c.verification < 0 ? 0.0 : double(c.verification));
        };
        for (const auto& c : r.candidates) {
            std::vector<double> elsewhere;
            for (const auto& o : r.candidates)
                if ((o.pose.position_m() - c.pose.position_m()).head<2>().norm() >= 1.0)
                    elsewhere.push_back(rank(o));
            std::sort(elsewhere.rbegin(), elsewhere.rend());
            elsewhere.resize(2, 0.0);
            CHECK(c.confidence_features.best == doctest::Approx(rank(c)));
            CHECK(c.confidence_features.margin2 == doctest::Approx(rank(c) - elsewhere[0]));
            CHECK(c.confidence_features.margin3 == doctest::Approx(rank(c) - elsewhere[1]));
            CHECK(std::isnan(c.confidence)); // these weights carry no confidence model
        }
        const auto& chosen = r.candidates[std::size_t(r.chosen)];
        CHECK(r.confidence_features.margin2 == chosen.confidence_features.margin2);
        CHECK(r.ambiguous == (r.confidence_features.margin2 < localize::ambiguity_margin));
        CHECK(std::isnan(r.confidence));

        // A confidence model in the metadata gives the logistic of the features, for the options
        // it was fitted with only.
        localize::ConfidenceModel m;
        m.weights = {1.5, 3.0, -0.5, -1.0};
        m.pipeline = localize::pipeline_key(opt);
        w.meta[localize::confidence_metadata_key] = m.to_json();
        localize::Localizer<Mini> calibrated(w, refs, &home.renderer);
        const auto rc = calibrated.localize(img, pi / 2, opt);
        const auto& f = rc.confidence_features;
        CHECK(rc.confidence ==
              doctest::Approx(1.0 / (1.0 + std::exp(-(1.5 * f.best + 3.0 * f.margin2 -
                                                      0.5 * f.margin3 - 1.0)))));
        CHECK(rc.confidence == rc.candidates[std::size_t(rc.chosen)].confidence);
        for (const auto& c : rc.candidates)
            CHECK(c.confidence == doctest::Approx(m(c.confidence_features)));
        opt.top_n = 5;
        CHECK(std::isnan(calibrated.localize(img, pi / 2, opt).confidence));
        w.meta[localize::confidence_metadata_key] = "{\"weights\": [1, 2]}";
        CHECK_THROWS_WITH_AS(localize::Localizer<Mini>(w, refs, &home.renderer),
                             doctest::Contains("confidence model"), format_error);

        // Bad options are refused by name.
        opt.verify_candidates = 6;
        CHECK_THROWS_WITH_AS((void)loc.localize(img, pi / 2, opt),
                             doctest::Contains("verify_candidates"), config_error);
        opt.verify_candidates = 2;
        opt.verify_weight = -1.0;
        CHECK_THROWS_WITH_AS((void)loc.localize(img, pi / 2, opt),
                             doctest::Contains("verify_weight"), config_error);
        opt.verify_weight = 1.0;
        localize::Localizer<Mini> no_scene(mini_weights(), refs);
        CHECK_THROWS_WITH_AS((void)no_scene.localize(img, pi / 2, opt),
                             doctest::Contains("verification needs the scene"), config_error);
    }

    TEST_CASE("spaced candidates: greedy in rank order, topped up with the passed-over ones") {
        const auto at = [](int id, double x, double y, double z = 1.4) {
            localize::Candidate c;
            c.pose = geometry::Pose(Eigen::Matrix3d::Identity(), {x, y, z});
            c.reference_index = id;
            return c;
        };
        const std::vector<localize::Candidate> ranked{at(0, 0, 0),  at(5, 0.5, 0, 3.0),
                                                      at(20, 2, 0), at(29, 2, 0.9),
                                                      at(3, 0, 3),  at(55, 5, 5)};
        const auto ids = [](const std::vector<localize::Candidate>& cs) {
            std::vector<int> v;
            for (const auto& c : cs)
                v.push_back(c.reference_index);
            return v;
        };
        // 1 m: (0.5, 0) is too close to (0, 0) (z does not count), (2, 0.9) to (2, 0).
        CHECK(ids(localize::spaced_candidates(ranked, 3, 1.0)) == std::vector<int>{0, 20, 3});
        CHECK(ids(localize::spaced_candidates(ranked, 4, 1.0)) == std::vector<int>{0, 20, 3, 55});
        // Exactly the spacing apart counts as apart.
        CHECK(ids(localize::spaced_candidates(ranked, 2, 0.5)) == std::vector<int>{0, 5});
        // Not enough distinct places: the passed-over ones follow in rank order.
        CHECK(ids(localize::spaced_candidates(ranked, 6, 4.0)) ==
              std::vector<int>{0, 55, 5, 20, 29, 3});
        // 0 keeps the first n.
        CHECK(ids(localize::spaced_candidates(ranked, 3, 0.0)) == std::vector<int>{0, 5, 20});
        CHECK(localize::spaced_candidates({}, 3, 1.0).empty());
    }

    TEST_CASE("random mini weights: shapes, viewport outputs and input errors") {
        const Home home(2);
        const auto& w = mini_weights();
        nn::SpvlocNetwork<Mini> encoder(w, 8);
        const auto refs =
            localize::prepare(home.scene, home.renderer, encoder, localize::room_grid, "random");
        localize::Localizer<Mini> loc(w, refs, &home.renderer);
        const auto img = photo(home, refs.positions_m.back(), 160);
        localize::LocalizeOptions opt;
        opt.top_n = refs.size() + 2; // more than there are: each reference once, no duplicates
        opt.viewport_mask = true;
        const auto res = loc.localize(img, geometry::PinholeCamera::from_fov(1.2, 160, 160), opt);
        REQUIRE(res.candidates.size() == std::size_t(refs.size()));
        std::set<int> distinct;
        for (const auto& c : res.candidates)
            distinct.insert(c.reference_index);
        CHECK(distinct.size() == std::size_t(refs.size()));
        CHECK(res.mask.size() == 128u * 256u);
        for (float v : res.box_px)
            CHECK(std::isfinite(v));
        CHECK(res.box_px[2] >= res.box_px[0]);
        CHECK(res.timing.total_ms > 0.0);
        for (const auto& c : res.candidates)
            CHECK(geometry::is_rotation_matrix(c.pose.rotation(), 1.0, 1e-5));
        // Non-square photos are accepted (padded).
        const auto wide = render::PhotoRenderer(home.scene)
                              .perspective(geometry::query_pose(refs.positions_m[0], {0, 0, 0}),
                                           geometry::PinholeCamera::from_fov(1.5, 120, 68));
        CHECK(loc.localize(wide, 1.5).candidates.size() == 3);

        CHECK_THROWS_AS((void)loc.localize(geometry::ImageU8{}, 1.0), shape_error);
        for (const auto& [w_px, h_px] : {std::pair{1, 1}, std::pair{400, 20}}) {
            const geometry::ImageU8 tiny{
                w_px, h_px, 3, std::vector<std::uint8_t>(std::size_t(w_px) * h_px * 3, 128)};
            CHECK_THROWS_WITH_AS((void)loc.localize(tiny, 1.0),
                                 doctest::Contains("too small to localize (at least 32 pixels"),
                                 shape_error);
        }
        CHECK_THROWS_AS((void)loc.localize(img, 0.0), config_error);
        CHECK_THROWS_AS((void)loc.localize(img, pi), config_error);
        localize::Localizer<Mini> no_scene(w, refs);
        opt.refine_iterations = 1;
        CHECK_THROWS_WITH_AS((void)no_scene.localize(img, 1.0, opt), doctest::Contains("scene"),
                             config_error);
        localize::ReferenceSet other = refs;
        other.architecture = "paper";
        CHECK_THROWS_AS(localize::Localizer<Mini>(w, other), config_error);
    }

    TEST_CASE("weights exported for other sizes or a later format are refused by name") {
        for (const auto& [key, value] :
             {std::pair{"query_size", "256"}, std::pair{"pano_size", "64x128"},
              std::pair{"classes", "7"}, std::pair{"format_version", "2"},
              std::pair{"query_normalization", "gray"}}) {
            testing::SyntheticWeights w = mini_weights();
            w.meta[key] = value;
            const std::string message = std::string("metadata '") + key + "' is '" + value;
            CHECK_THROWS_WITH_AS(nn::SpvlocNetwork<Mini>(w, 1), doctest::Contains(message.c_str()),
                                 config_error);
        }
        testing::SyntheticWeights same = mini_weights();
        same.meta = {{"query_size", "128"},
                     {"pano_size", "128x256"},
                     {"classes", "6"},
                     {"format_version", "1"},
                     {"query_normalization", "imagenet"}};
        CHECK_NOTHROW(nn::SpvlocNetwork<Mini>(same, 1));
    }

    TEST_CASE("CLI fixtures: weights, a home, a home without floors and query photos") {
        // Used by the localize_cli_* tests of tests/localize/tests.cmake.
        const auto dir = std::filesystem::path(SPVLOC_TEST_OUTPUT_DIR) / "localize_cli";
        std::filesystem::create_directories(dir / "queries");
        mini_weights().write(dir / "mini_a.safetensors");
        testing::random_weights<Mini>(4).write(dir / "mini_b.safetensors");
        const Home home(5);
        scene::write_scene(home.scene, dir / "home");
        const Eigen::Vector3d at = home.scene.panoramas.front().position_m;
        io::write_image((dir / "query.png").string(), photo(home, at, 128));
        io::write_image((dir / "queries" / "a.png").string(), photo(home, at, 100));
        io::write_image((dir / "queries" / "b.jpg").string(),
                        photo(home, at + Eigen::Vector3d(0.2, 0, 0), 90));
        std::ofstream(dir / "empty.png").close();
        std::ofstream(dir / "batch.txt") << "query.png\nempty.png\nqueries/a.png\n"; // one bad
        // A list with a FoV and a ground truth per photo (tab-separated fields), and a bad field.
        std::ofstream(dir / "fields.txt") << "query.png\tfov=90\tgt=1,1,1.4,30\n"
                                          << "# a comment\nqueries/a.png\tfov=75\n";
        std::ofstream(dir / "bad_field.txt") << "query.png\tfocal=24\n";
        // An equirectangular panorama (2:1) at the same place.
        io::write_image((dir / "pano.png").string(),
                        render::PhotoRenderer(home.scene).panorama(at, 256, 128));
        // A phone-like JPEG whose FoV comes from its EXIF (26 mm equivalent).
        testing::write_jpeg_with_exif(dir / "exif.jpg", photo(home, at, 128), {.focal_35mm = 26});
        scene::SceneBuilder b;
        const int w = b.add_wall({0, 0}, {3, 0}, 2.5);
        const int c =
            b.add_horizontal(scene::SemanticClass::ceiling, {{0, 0}, {3, 0}, {3, 3}, {0, 3}}, 2.5);
        b.add_room(1, "room", {w, c});
        scene::write_scene(b.scene(), dir / "no_floor");
        CHECK(std::filesystem::exists(dir / "no_floor" / "annotation_3d.json"));
    }
}
