// SPDX-License-Identifier: Apache-2.0
/// @file Photo-like RGB renders: determinism, bright windows, furniture, camera variation.
#include <doctest/doctest.h>

#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/render/photo.hpp>

#include "render/two_rooms.hpp"

namespace {

/// Mean of the three channels at a panorama direction.
float brightness(const spvloc::geometry::ImageU8& img, const Eigen::Vector3d& d) {
    const Eigen::Vector2d px = spvloc::geometry::equirect_pixel(d, img.width, img.height);
    const int c = (int(std::lround(px.x())) + img.width) % img.width;
    const int r = std::clamp(int(std::lround(px.y())), 0, img.height - 1);
    return (float(img.at(c, r, 0)) + float(img.at(c, r, 1)) + float(img.at(c, r, 2))) / 3.0f;
}

/// Room A of the two-room scene seen from its middle, without camera variation or sensor
/// noise, so that only the light options change a render.
struct LightScene {
    spvloc::scene::Scene scene = spvloc::test::two_rooms();
    spvloc::render::PhotoRenderer renderer{scene};
    spvloc::render::PhotoOptions o = [] {
        spvloc::render::PhotoOptions plain;
        plain.noise_sigma_max = 0.0f;
        plain.camera_variation = false;
        return plain;
    }();

    [[nodiscard]] spvloc::geometry::ImageU8 render() const {
        return renderer.panorama({2, 1.5, 1.3}, 128, 64, o);
    }
};

/// Channel values of `after` below those of `before`: extra light must leave none.
int darker_values(const spvloc::geometry::ImageU8& before, const spvloc::geometry::ImageU8& after) {
    int n = 0;
    for (std::size_t i = 0; i < before.pixels.size(); ++i)
        n += after.pixels[i] < before.pixels[i];
    return n;
}

} // namespace

TEST_SUITE("render") {
    TEST_CASE("photo panorama: deterministic per seed, bright window, furniture occludes") {
        auto scene = spvloc::test::two_rooms();
        spvloc::scene::ObjectBox box; // a 0.6 m cube in front of the wall x = 0
        box.id = 0;
        box.category = "cabinet";
        box.centroid_m = {0.6, 1.5, 0.4};
        box.half_size_m = {0.3, 0.3, 0.4};
        scene.objects.push_back(box);
        const spvloc::render::PhotoRenderer renderer(scene);
        const Eigen::Vector3d cam(2, 1.5, 1.3);
        spvloc::render::PhotoOptions o;
        o.seed = 3;
        const auto a = renderer.panorama(cam, 128, 64, o);
        const auto b = renderer.panorama(cam, 128, 64, o);
        REQUIRE(a.pixels.size() == 128u * 64u * 3u);
        CHECK(a.pixels == b.pixels);
        o.seed = 4;
        const auto c = renderer.panorama(cam, 128, 64, o);
        CHECK(a.pixels != c.pixels);

        // The window glass shows the bright exterior; walls are darker.
        CHECK(brightness(a, Eigen::Vector3d(1, 0, 1.6) - cam) >
              brightness(a, Eigen::Vector3d(3, 0, 1.3) - cam) + 20);

        // Towards the box: furnished and empty renders differ there, not on the opposite wall.
        o.seed = 3;
        o.noise_sigma_max = 0.0f;
        const auto full = renderer.panorama(cam, 128, 64, o);
        o.furnished = false;
        const auto empty = renderer.panorama(cam, 128, 64, o);
        const Eigen::Vector3d to_box = Eigen::Vector3d(0.6, 1.5, 0.3) - cam;
        CHECK(std::abs(brightness(full, to_box) - brightness(empty, to_box)) > 3);

        CHECK_THROWS_AS((void)renderer.panorama({-1, 1, 1}), spvloc::config_error);
    }

    TEST_CASE_FIXTURE(LightScene,
                      "fill light brightens every surface, and none renders as before") {
        o.seed = 3;
        const auto base = render();
        o.fill_light = 0.0f;
        CHECK(render().pixels == base.pixels);
        o.fill_light = 0.3f;
        const auto filled = render();
        o.fill_light = 0.6f;
        const auto more = render();
        // Mean over a band of rows (the top band sees the ceiling, the bottom one the floor),
        // leaving out the glowing lamp fixture, which no light changes.
        const auto mean = [&](const spvloc::geometry::ImageU8& img, int r0, int r1) {
            double sum = 0;
            int n = 0;
            for (int r = r0; r < r1; ++r)
                for (int c = 0; c < img.width; ++c)
                    for (int k = 0; k < 3; ++k)
                        if (base.at(c, r, k) < 250) {
                            sum += img.at(c, r, k);
                            ++n;
                        }
            return sum / std::max(n, 1);
        };
        for (const auto& [r0, r1] : {std::pair{2, 12}, std::pair{26, 38}, std::pair{52, 62}}) {
            CAPTURE(r0);
            CHECK(mean(filled, r0, r1) > 1.05 * mean(base, r0, r1));
            CHECK(mean(more, r0, r1) > mean(filled, r0, r1));
        }
    }

    TEST_CASE_FIXTURE(LightScene, "more light samples smooth the light and keep its level") {
        o.seed = 3;
        const auto one = render();
        o.light_samples = 16;
        const auto many = render();
        CHECK(render().pixels == many.pixels);
        // Grain: the mean step between horizontal neighbours over the walls' rows; level: their
        // mean, both leaving out the glowing lamp fixtures.
        const auto stats = [&](const spvloc::geometry::ImageU8& img) {
            double step = 0, level = 0;
            int n = 0;
            for (int r = 20; r < 44; ++r)
                for (int c = 1; c < img.width; ++c)
                    for (int k = 0; k < 3; ++k)
                        if (one.at(c, r, k) < 250 && one.at(c - 1, r, k) < 250) {
                            step += std::abs(int(img.at(c, r, k)) - int(img.at(c - 1, r, k)));
                            level += img.at(c, r, k);
                            ++n;
                        }
            return std::pair{step / std::max(n, 1), level / std::max(n, 1)};
        };
        const auto [grain_one, level_one] = stats(one);
        const auto [grain_many, level_many] = stats(many);
        CAPTURE(grain_one);
        CAPTURE(grain_many);
        CHECK(grain_many < 0.7 * grain_one); // edges keep their steps; the grain drops
        CHECK(std::abs(level_many - level_one) < 0.05 * level_one);
    }

    TEST_CASE_FIXTURE(LightScene,
                      "sunlight brightens patches seen through the window, and only them") {
        int sunny_seeds = 0;
        for (std::uint64_t seed = 0; seed < 12; ++seed) {
            CAPTURE(seed);
            o.seed = seed;
            o.sun = 0.0f;
            const auto base = render();
            o.sun = 4.0f;
            const auto sunny = render();
            int lit = 0;
            for (std::size_t i = 0; i < base.pixels.size(); ++i)
                lit += sunny.pixels[i] > base.pixels[i];
            CHECK(darker_values(base, sunny) == 0);
            CHECK(lit < int(base.pixels.size()) / 4); // patches, not the whole room
            sunny_seeds += lit > 0;
        }
        // The sun is aimed through a window of the camera's room, so most seeds light a patch.
        CHECK(sunny_seeds >= 6);
    }

    TEST_CASE_FIXTURE(LightScene,
                      "window light brightens the room with the window and never darkens") {
        o.seed = 5;
        const auto base = render();
        o.window_light = 1.0f;
        const auto daylit = render();
        double a = 0, b = 0;
        for (std::size_t i = 0; i < base.pixels.size(); ++i) {
            a += base.pixels[i];
            b += daylit.pixels[i];
        }
        CHECK(darker_values(base, daylit) == 0);
        CHECK(b > 1.02 * a);
    }

    TEST_CASE_FIXTURE(LightScene, "glass doors change the door's pixels only, for their share, "
                                  "and show what lies behind from either side") {
        // Looking at the door between the rooms (x = 4, y in [1, 2], z in [0, 2]) from the
        // living room, along its normal, or from the bedroom, against it.
        for (const bool from_bedroom : {false, true}) {
            CAPTURE(from_bedroom);
            const auto pose =
                from_bedroom ? spvloc::geometry::query_pose({6, 1.5, 1.0}, {-spvloc::pi / 2, 0, 0})
                             : spvloc::geometry::query_pose({2, 1.5, 1.0}, {spvloc::pi / 2, 0, 0});
            const auto cam =
                spvloc::geometry::PinholeCamera::from_fov(spvloc::deg_to_rad(70), 48, 48);
            const auto semantic =
                spvloc::render::SceneRenderer(scene)
                    .perspective(pose, cam, spvloc::render::Extent::home, {true, false, false})
                    .semantic;
            // The spread of the door's grey levels: a pane shows the other room's floor and walls,
            // a frame or an opaque door is one colour.
            const auto door_spread = [&](const spvloc::geometry::ImageU8& img) {
                double sum = 0, sq = 0;
                int n = 0;
                for (std::size_t i = 0; i < semantic.size(); ++i)
                    if (semantic[i] == std::uint8_t(spvloc::scene::SemanticClass::door)) {
                        const double v =
                            img.pixels[3 * i] + img.pixels[3 * i + 1] + img.pixels[3 * i + 2];
                        sum += v;
                        sq += v * v;
                        ++n;
                    }
                return std::sqrt(std::max(0.0, sq / n - (sum / n) * (sum / n)));
            };
            o.seed = 1;
            o.glass_doors = 1.0f;
            const double glass_spread = door_spread(renderer.perspective(pose, cam, o));
            o.glass_doors = 0.0f;
            const double opaque_spread = door_spread(renderer.perspective(pose, cam, o));
            CAPTURE(glass_spread);
            CAPTURE(opaque_spread);
            CHECK(glass_spread > 2 * opaque_spread);

            const auto changed = [&](std::uint64_t seed, float share) {
                o.seed = seed;
                o.glass_doors = 0.0f;
                const auto opaque = renderer.perspective(pose, cam, o);
                o.glass_doors = share;
                const auto glass = renderer.perspective(pose, cam, o);
                int door_pixels = 0, on_door = 0, elsewhere = 0;
                for (std::size_t i = 0; i < semantic.size(); ++i) {
                    const bool door =
                        semantic[i] == std::uint8_t(spvloc::scene::SemanticClass::door);
                    const bool differs =
                        !std::equal(opaque.pixels.begin() + std::ptrdiff_t(3 * i),
                                    opaque.pixels.begin() + std::ptrdiff_t(3 * i + 3),
                                    glass.pixels.begin() + std::ptrdiff_t(3 * i));
                    door_pixels += door;
                    (door ? on_door : elsewhere) += differs;
                }
                CHECK(door_pixels > 100);
                CHECK(elsewhere == 0); // the walls, floor and passage keep every pixel
                return double(on_door) / double(door_pixels);
            };
            CHECK(changed(1, 1.0f) > 0.8); // frame and panes: the whole door looks different
            CHECK(changed(1, 0.0f) == 0.0);
            int glass = 0;
            for (std::uint64_t seed = 0; seed < 16; ++seed)
                glass += changed(seed, 0.5f) > 0.8;
            CAPTURE(glass);
            CHECK(glass >= 4); // about half of the photos have this door in glass
            CHECK(glass <= 12);
        }
    }

    TEST_CASE("photo perspective view matches the panorama's content") {
        const auto scene = spvloc::test::two_rooms();
        const spvloc::render::PhotoRenderer renderer(scene);
        // Looking at the window (yaw −146°: from (2, 1.5) towards (1, 0)).
        const double yaw = std::atan2(1.0 - 2.0, 0.0 - 1.5);
        const auto pose = spvloc::geometry::query_pose({2, 1.5, 1.5}, {yaw, 0, 0});
        const auto cam = spvloc::geometry::PinholeCamera::from_fov(spvloc::deg_to_rad(40), 32, 32);
        const auto img = renderer.perspective(pose, cam);
        REQUIRE(img.width == 32);
        float centre = 0, corner = 0;
        for (int ch = 0; ch < 3; ++ch) {
            centre += img.at(16, 12, ch);
            corner += img.at(0, 31, ch);
        }
        CHECK(centre > corner);
    }
}
