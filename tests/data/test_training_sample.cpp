// SPDX-License-Identifier: Apache-2.0
/// @file Tests of the training-sample synthesis (filter, valid yaw, sample invariants, batches).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/data/training_sample.hpp>

using namespace spvloc;

namespace {
/// Sample options with small images (32×64 panoramas), so that a sample renders quickly.
data::TrainingSampleOptions small_options(int query_size) {
    data::TrainingSampleOptions o;
    o.query_size = query_size;
    o.pano_height = 32;
    o.pano_width = 64;
    return o;
}
} // namespace

TEST_SUITE("data") {
    TEST_CASE("class fractions, the training filter and the test-set filter") {
        std::vector<std::uint8_t> sem(1000, 3); // all wall
        CHECK(data::class_fractions(sem)[3] == doctest::Approx(1.0));
        CHECK_FALSE(data::passes_view_filter(sem, data::training_view_filter)); // one class only
        for (int i = 0; i < 300; ++i)
            sem[std::size_t(i)] = 1;
        for (int i = 300; i < 400; ++i)
            sem[std::size_t(i)] = 2;
        CHECK(data::passes_view_filter(sem, data::training_view_filter)); // floor, ceiling, wall
        for (int i = 0; i < 50; ++i)
            sem[std::size_t(i)] = 0;
        CHECK_FALSE(
            data::passes_view_filter(sem, data::training_view_filter)); // void = 5 % is not < 5 %
        sem.assign(1000, 4);
        for (int i = 0; i < 150; ++i)
            sem[std::size_t(i)] = std::uint8_t(1 + i % 3);
        CHECK_FALSE(data::passes_view_filter(sem, data::training_view_filter)); // door 85 %
        CHECK(data::passes_view_filter(sem, data::test_view_filter)); // no door limit there
        for (int i = 150; i < 1000; ++i)
            sem[std::size_t(i)] = 5;
        CHECK_FALSE(data::passes_view_filter(sem, data::training_view_filter)); // window 85 %
        CHECK(data::passes_view_filter(sem, data::test_view_filter));
    }

    TEST_CASE("training samples: ranges, references, viewport invariants, determinism") {
        const data::TrainingHome home(5);
        data::TrainingSampleOptions o = small_options(48);
        Rng rng_a(17), rng_b(17);
        const data::TrainingSample a = data::make_training_sample(home, rng_a, o);
        const data::TrainingSample b = data::make_training_sample(home, rng_b, o);
        CHECK(a.rgb.pixels == b.rgb.pixels);
        CHECK(a.semantic == b.semantic);

        CHECK(a.fov_rad >= deg_to_rad(45.0) - 1e-12);
        CHECK(a.fov_rad <= deg_to_rad(135.0) + 1e-12);
        const double pitch_deg = rad_to_deg(a.ypr.pitch_rad);
        CHECK(std::abs(pitch_deg - std::round(pitch_deg)) < 1e-9);
        CHECK(std::abs(pitch_deg) <= 10.0);
        CHECK(a.rgb.width == 48);
        CHECK(a.semantic.size() == 48u * 48u);
        REQUIRE(a.references.size() == 5);
        const Eigen::Vector3d q = a.pose.position_m();
        CHECK(scene::room_at(home.scene(), q.x(), q.y()) == a.room);
        for (std::size_t k = 0; k < a.references.size(); ++k) {
            const auto& r = a.references[k];
            CHECK(r.near == (k < 4));
            CHECK((r.delta_t_m - (q - r.position_m)).norm() < 1e-12);
            CHECK(r.semantic.size() == 32u * 64u);
            if (r.near) {
                CHECK(r.room == a.room);
                CHECK(std::abs(r.delta_t_m.x()) <= 1.4);
                CHECK(std::abs(r.delta_t_m.z()) <= 0.3);
            }
            if (r.room != a.room)
                CHECK(r.viewport.empty());
            // Every mask pixel lies inside the (possibly seam-wrapped) box.
            for (int row = 0; row < 32; ++row)
                for (int col = 0; col < 64; ++col) {
                    if (!r.viewport.mask[std::size_t(row * 64 + col)])
                        continue;
                    const int c = col < r.viewport.box.x1 ? col + 64 : col;
                    CHECK((row >= r.viewport.box.y1 && row <= r.viewport.box.y2));
                    CHECK((c >= r.viewport.box.x1 && c <= r.viewport.box.x2));
                }
        }
        // The rotation target is the network's (geometry module).
        CHECK((a.log_q - geometry::network_rotation_target(a.pose)).norm() < 1e-12);
    }

    TEST_CASE("training batches do not depend on the thread count") {
        const std::vector<std::uint64_t> seeds{3, 4, 3};
        data::TrainingSampleOptions o;
        o.query_size = 32;
        o.pano_height = 16;
        o.pano_width = 32;
        const int threads = thread_count();
        set_thread_count(1);
        const data::TrainingBatch one = data::make_training_batch(seeds, 9, o);
        set_thread_count(2);
        const data::TrainingBatch two = data::make_training_batch(seeds, 9, o);
        set_thread_count(threads);
        CHECK(one.query_rgb == two.query_rgb);
        CHECK(one.viewport_mask == two.viewport_mask);
        CHECK(one.delta_t == two.delta_t);
        CHECK(one.batch == 3);
        CHECK(one.pano_semantic.size() == 3u * 5u * 16u * 32u);
        // Samples 0 and 2 share a home but not their random draws.
        CHECK(one.query_position_m[0] != one.query_position_m[6]);
    }

    TEST_CASE("training samples: supersampled photo, FoV focus, wider homes") {
        const data::TrainingHome home(5);
        data::TrainingSampleOptions o = small_options(32);
        Rng rng_a(3), rng_b(3);
        const data::TrainingSample plain = data::make_training_sample(home, rng_a, o);
        o.photo_size = 80;
        const data::TrainingSample big = data::make_training_sample(home, rng_b, o);
        CHECK(plain.rgb.width == 32);
        CHECK(big.rgb.width == 80);
        CHECK(big.rgb.height == 80);
        CHECK(big.semantic == plain.semantic); // the photo size draws no random numbers
        CHECK(big.pose.position_m() == plain.pose.position_m());
        CHECK(big.semantic.size() == 32u * 32u);

        o.photo_size = 0;
        o.fov_focus_prob = 1.0;
        o.fov_focus_min_deg = 85;
        o.fov_focus_max_deg = 95;
        Rng rng(9);
        for (int i = 0; i < 8; ++i) {
            const double fov = rad_to_deg(data::make_training_sample(home, rng, o).fov_rad);
            CHECK(fov >= 85.0 - 1e-9);
            CHECK(fov <= 95.0 + 1e-9);
        }
        o.fov_focus_prob = 2.0;
        CHECK_THROWS_AS((void)data::make_training_sample(home, rng, o), config_error);
        o.fov_focus_prob = 0.5;
        o.fov_focus_min_deg = 100;
        CHECK_THROWS_AS((void)data::make_training_sample(home, rng, o), config_error);
        o = {};
        o.photo_size = -2;
        CHECK_THROWS_AS((void)data::make_training_sample(home, rng, o), config_error);

        int small = 0, wide = 0;
        for (std::uint64_t s = 40; s < 50; ++s) {
            small += int(data::TrainingHome(s).scene().rooms.size());
            wide += int(data::TrainingHome(s, 20).scene().rooms.size());
        }
        CHECK(wide > small + 20);
    }

    TEST_CASE("fill light, sunlight, window light and glass doors change the photos only, for "
              "their share") {
        struct Lever {
            const char* name;
            double data::TrainingSampleOptions::*prob;
            float data::TrainingSampleOptions::*max;
            float max_limit;
            int min_changed; ///< of 8 photos (every fill shows; the sun only through a window)
            bool brightens;  ///< a light: it never darkens a photo
        };
        for (const Lever& lever :
             {Lever{"fill_light", &data::TrainingSampleOptions::fill_light_prob,
                    &data::TrainingSampleOptions::fill_light_max, 10, 7, true},
              Lever{"sun", &data::TrainingSampleOptions::sun_prob,
                    &data::TrainingSampleOptions::sun_max, 20, 1, true},
              Lever{"window_light", &data::TrainingSampleOptions::window_light_prob,
                    &data::TrainingSampleOptions::window_light_max, 10, 4, true},
              Lever{"glass_door", &data::TrainingSampleOptions::glass_door_prob,
                    &data::TrainingSampleOptions::glass_door_max, 1, 1, false}}) {
            CAPTURE(lever.name);
            data::TrainingSampleOptions o = small_options(16);
            const std::vector<std::uint64_t> seeds{3, 3, 8, 8, 11, 11, 12, 12};
            const data::TrainingBatch plain = data::make_training_batch(seeds, 1, o);
            o.*lever.prob = 1.0;
            const data::TrainingBatch lit = data::make_training_batch(seeds, 1, o);
            CHECK(lit.query_position_m == plain.query_position_m);
            CHECK(lit.query_semantic == plain.query_semantic);
            CHECK(lit.pano_semantic == plain.pano_semantic);
            const std::size_t per_photo = plain.query_rgb.size() / seeds.size();
            int changed = 0, darker = 0;
            for (std::size_t i = 0; i < seeds.size(); ++i) {
                double a = 0, b = 0;
                for (std::size_t k = i * per_photo; k < (i + 1) * per_photo; ++k) {
                    a += plain.query_rgb[k];
                    b += lit.query_rgb[k];
                }
                changed += b != a;
                darker += b < a;
            }
            if (lever.brightens)
                CHECK(darker == 0); // extra light never darkens a photo
            CHECK(changed >= lever.min_changed);
            o.*lever.prob = 0.5;
            const data::TrainingBatch half = data::make_training_batch(seeds, 1, o);
            int unchanged = 0;
            for (std::size_t i = 0; i < seeds.size(); ++i)
                unchanged +=
                    std::equal(half.query_rgb.begin() + std::ptrdiff_t(i * per_photo),
                               half.query_rgb.begin() + std::ptrdiff_t((i + 1) * per_photo),
                               plain.query_rgb.begin() + std::ptrdiff_t(i * per_photo));
            CHECK(unchanged > 0);
            const std::string prob_error = std::string(lever.name) + "_prob must lie in [0, 1]";
            const std::string max_error = std::string(lever.name) + "_max must lie in [0, " +
                                          std::to_string(int(lever.max_limit)) + "]";
            for (double bad : {-0.1, 1.5, std::nan("")}) {
                o.*lever.prob = bad;
                CHECK_THROWS_WITH_AS((void)data::make_training_batch(seeds, 1, o),
                                     doctest::Contains(prob_error.c_str()), config_error);
            }
            o.*lever.prob = 0.5;
            o.*lever.max = lever.max_limit + 1;
            CHECK_THROWS_WITH_AS((void)data::make_training_batch(seeds, 1, o),
                                 doctest::Contains(max_error.c_str()), config_error);
        }
    }

    TEST_CASE("the plain finish is decided per home seed with the requested share") {
        int plain = 0;
        for (std::uint64_t s = 0; s < 2000; ++s) {
            const bool p = data::TrainingHome::plain_finish_of(s, 0.3);
            CHECK(p == data::TrainingHome::plain_finish_of(s, 0.3)); // a fixed draw per seed
            plain += p;
            CHECK_FALSE(data::TrainingHome::plain_finish_of(s, 0.0));
            CHECK(data::TrainingHome::plain_finish_of(s, 1.0));
        }
        CHECK(plain > 520); // 600 expected, sd 20
        CHECK(plain < 680);
        CHECK(data::TrainingHome(5, 10, true).scene().appearance.door.kind == "paint");
        CHECK(data::TrainingHome(5, 10, false).scene().appearance.door.kind == "wood");

        data::TrainingSampleOptions o = small_options(16);
        const std::vector<std::uint64_t> seeds{3};
        for (double bad : {-0.1, 1.5, std::nan("")}) {
            o.plain_finish_prob = bad;
            CHECK_THROWS_WITH_AS((void)data::make_training_batch(seeds, 1, o),
                                 doctest::Contains("plain_finish_prob must lie in [0, 1]"),
                                 config_error);
        }
    }
}
