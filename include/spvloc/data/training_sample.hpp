// SPDX-License-Identifier: Apache-2.0
/// @file Training-sample synthesis (reference section 5, `Structured3DPlans_Perspective`) on
/// procedurally generated homes: a photo-like query with its decoder targets, near and far
/// reference panoramas, viewport masks and boxes, and the pose targets, a whole batch per call.
///
/// Deterministic: a sample depends only on its home seed, the batch seed and its index in the
/// batch, never on the thread count. Random numbers come from Rng.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/core/rng.hpp>
#include <spvloc/core/units.hpp>
#include <spvloc/data/view_rules.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/geometry/query_rotation.hpp>
#include <spvloc/render/photo.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/render/viewport.hpp>
#include <spvloc/scene/home_generator.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::data {

/// Settings of the sample synthesis; defaults are the reference's training settings with the
/// mini model's query size.
struct TrainingSampleOptions {
    int query_size = 128; ///< square query image edge, pixels (semantics, normals, viewport)
    /// Edge of the query photo as rendered (0: query_size). Larger values supersample it; the
    /// trainer then resizes it to query_size with an antialiased filter, as test crops are.
    int photo_size = 0;
    int pano_height = 128;   ///< reference panorama rows
    int pano_width = 256;    ///< reference panorama columns
    double fov_min_deg = 45; ///< full horizontal FoV, uniform in [min, max]
    double fov_max_deg = 135;
    /// With this probability the FoV is drawn from [fov_focus_min_deg, fov_focus_max_deg]
    /// instead (test sets and photos are mostly near 90°); 0 draws nothing extra.
    double fov_focus_prob = 0;
    double fov_focus_min_deg = 75;
    double fov_focus_max_deg = 105;
    int pitch_range_deg = 10; ///< pitch = randint(−range, range): integers in [−range, range)
    int roll_range_deg = 10;  ///< roll likewise
    bool valid_yaw = true;    ///< the reference's FILTER_VALID_YAW rule; else yaw = randint(±180)
    geometry::RollAxis roll_axis = geometry::RollAxis::corrected;
    double furnished_prob = 0.5; ///< probability that the query photo shows furniture
    double capture_min_m = 1.2;  ///< query (capture) height range, absolute z
    double capture_max_m = 1.8;
    double wall_margin_m = 0.3; ///< query positions keep this distance to the room outline
    int near_samples = 4;       ///< references around the query, same room
    int far_samples = 1;        ///< references ≥ far_min_distance_m away, any room
    Eigen::Vector3d near_offsets_m{1.4, 1.4, 0.3}; ///< half extents of the near-sample box
    double far_min_distance_m = 1.4;
    double far_border_m = 0.25;   ///< far samples avoid this border of the scene bounds
    int placement_attempts = 100; ///< tries per reference position before the fallback
    bool filter = true;           ///< the reference's batch filter (FILTER_PANO_SAMPLES)
    int filter_attempts = 10;     ///< query re-draws before the last one is kept anyway
    render::PhotoOptions photo;   ///< photo quality knobs; seed and furnished are set per sample
    int home_max_rooms = scene::SynthOptions{}.max_rooms; ///< generator's room count upper bound
    /// Probability that a training home is redrawn in the plain finish of real apartments
    /// (scene::apply_plain_finish; decided per home seed); 0 keeps the generator's palette.
    double plain_finish_prob = 0;
    /// Probability that a query photo gets extra bounce light (render::PhotoOptions::fill_light,
    /// drawn uniformly from [0, fill_light_max]): real interiors are lit more evenly than the photo
    /// renderer's lamps and windows light them. Decided from the photo's seed, so the poses
    /// and panoramas of a sample do not depend on it.
    double fill_light_prob = 0;
    float fill_light_max = 1.0f;
    /// Probability that a query photo has sunlight through its windows (render::PhotoOptions::sun,
    /// drawn uniformly from [0, sun_max], its direction from the photo's seed): real daylit rooms
    /// have bright patches on floors and walls, which the network must not take for windows.
    double sun_prob = 0;
    float sun_max = 6.0f;
    /// Probability that a query photo has daylight from its room's windows (render::PhotoOptions::
    /// window_light, drawn uniformly from [0, window_light_max]).
    double window_light_prob = 0;
    float window_light_max = 2.0f;
    /// Probability that a query photo has glass doors (render::PhotoOptions::glass_doors, the
    /// share of doors drawn uniformly from [0, glass_door_max]): real apartments' balcony and
    /// patio doors are glass, which a network trained on opaque doors reads as windows.
    double glass_door_prob = 0;
    float glass_door_max = 1.0f;
};

/// One reference panorama of a sample.
struct TrainingReference {
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    int room = -1;                      ///< room index of the panorama
    bool near = true;                   ///< near samples enter the pose loss, far ones do not
    std::vector<std::uint8_t> semantic; ///< pano_height × pano_width class ids, own room only
    render::Viewport viewport;          ///< mask (0/1) and seam-aware box of the query's view
    Eigen::Vector3d delta_t_m = Eigen::Vector3d::Zero(); ///< query − panorama, world axes
};

/// One query with its references and targets.
struct TrainingSample {
    std::uint64_t home_seed = 0;
    int room = -1;              ///< room index of the query
    bool furnished = false;     ///< whether the photo shows furniture
    bool passed_filter = true;  ///< false when filter_attempts ran out
    double fov_rad = 0.0;       ///< full horizontal FoV
    geometry::YawPitchRoll ypr; ///< the drawn angles (radians; integer degrees)
    geometry::Pose pose;        ///< world_from_camera, OpenCV axes
    Eigen::Vector3d log_q = Eigen::Vector3d::Zero(); ///< network rotation target
    geometry::ImageU8 rgb;                           ///< query photo, photo size², RGB
    std::vector<std::uint8_t> semantic;  ///< query semantics (query room only), row-major
    std::vector<Eigen::Vector3f> normal; ///< camera-frame normals [right, up, forward], 0 if none
    std::vector<TrainingReference> references; ///< near samples first, then far ones
};

/// A generated home with its renderers (built once, used by many samples; thread-safe).
class TrainingHome {
  public:
    /// Generates the furnished home of `seed` (furniture only shows in furnished photos) and
    /// builds its renderers. Throws what scene::generate_home and the renderers throw.
    /// `max_rooms` widens or narrows the generator's room count (its default: 10);
    /// `plain_finish` redraws its materials with scene::apply_plain_finish.
    explicit TrainingHome(std::uint64_t seed, int max_rooms = scene::SynthOptions{}.max_rooms,
                          bool plain_finish = false)
        : seed_(seed),
          scene_(std::make_unique<scene::Scene>(home_of(seed, max_rooms, plain_finish))),
          semantic_(std::make_unique<render::SceneRenderer>(*scene_)),
          photo_(std::make_unique<render::PhotoRenderer>(*scene_)),
          bounds_(scene::scene_bounds(*scene_)) {
        for (int r = 0; r < int(scene_->rooms.size()); ++r)
            if (scene::room_floor_area_m2(*scene_, r) > 0.5)
                rooms_.push_back(r);
        if (rooms_.empty())
            throw config_error("training home " + std::to_string(seed) + ": no room with a floor");
    }

    [[nodiscard]] std::uint64_t seed() const noexcept { return seed_; }
    [[nodiscard]] const scene::Scene& scene() const noexcept { return *scene_; }
    [[nodiscard]] const render::SceneRenderer& renderer() const noexcept { return *semantic_; }
    [[nodiscard]] const render::PhotoRenderer& photo() const noexcept { return *photo_; }
    [[nodiscard]] const scene::Bounds& bounds() const noexcept { return bounds_; }
    /// Rooms with a usable floor (index into scene().rooms).
    [[nodiscard]] const std::vector<int>& rooms() const noexcept { return rooms_; }

    /// Whether the home of `seed` gets the plain finish, with probability `prob` (a fixed
    /// draw per seed, so a home looks the same in every batch).
    [[nodiscard]] static bool plain_finish_of(std::uint64_t seed, double prob) {
        return prob > 0 && Rng(seed ^ 0x9A1B5EEDull).chance(prob);
    }

  private:
    static scene::Scene home_of(std::uint64_t seed, int max_rooms, bool plain_finish) {
        scene::Scene home = scene::generate_home(seed, {true, 1, max_rooms});
        if (plain_finish)
            scene::apply_plain_finish(home, seed);
        return home;
    }

    std::uint64_t seed_;
    std::unique_ptr<scene::Scene> scene_;
    std::unique_ptr<render::SceneRenderer> semantic_;
    std::unique_ptr<render::PhotoRenderer> photo_;
    scene::Bounds bounds_;
    std::vector<int> rooms_;
};

namespace detail {

/// randint(−range, range) as numpy: integers in [−range, range − 1] (0 when range is 0).
inline int randint_symmetric(Rng& rng, int range) {
    return range > 0 ? rng.integer(-range, range - 1) : 0;
}

/// A position in `room` at least `margin` inside its outline (checked at the 4 axis offsets).
inline bool pick_position_in_room(const TrainingHome& home, int room, double margin, Rng& rng,
                                  int attempts, Eigen::Vector2d& out) {
    const auto& floor = home.scene().rooms[std::size_t(room)].floor_xy;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e30), hi = Eigen::Vector2d::Constant(-1e30);
    for (const auto& p : floor) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    if (floor.empty())
        return false;
    for (int a = 0; a < attempts; ++a) {
        const double x = rng.uniform(lo.x(), hi.x()); // draws sequenced for determinism
        const Eigen::Vector2d p(x, rng.uniform(lo.y(), hi.y()));
        bool ok = scene::room_at(home.scene(), p.x(), p.y()) == room;
        for (const Eigen::Vector2d& off : {Eigen::Vector2d(margin, 0), Eigen::Vector2d(-margin, 0),
                                           Eigen::Vector2d(0, margin), Eigen::Vector2d(0, -margin)})
            ok = ok && scene::room_at(home.scene(), p.x() + off.x(), p.y() + off.y()) == room;
        if (ok) {
            out = p;
            return true;
        }
    }
    return false;
}

/// World normals to the camera frame the layout decoder learns: [right, up, forward].
inline std::vector<Eigen::Vector3f> camera_normals(const std::vector<Eigen::Vector3f>& world,
                                                   const geometry::Pose& pose) {
    const Eigen::Matrix3f to_cam = pose.rotation().transpose().cast<float>();
    std::vector<Eigen::Vector3f> out(world.size(), Eigen::Vector3f::Zero());
    for (std::size_t i = 0; i < world.size(); ++i) {
        if (world[i].squaredNorm() == 0.0f)
            continue;
        const Eigen::Vector3f n = to_cam * world[i]; // OpenCV: right, down, forward
        out[i] = {n.x(), -n.y(), n.z()};
    }
    return out;
}

inline bool inside_height(const TrainingHome& home, double z) {
    return z > home.bounds().min_m.z() + 1e-3 && z < home.bounds().max_m.z() - 1e-3;
}

} // namespace detail

/// Synthesises one training sample in `home`, drawing everything from `rng`.
[[nodiscard]] inline TrainingSample make_training_sample(const TrainingHome& home, Rng& rng,
                                                         const TrainingSampleOptions& o) {
    using namespace detail;
    if (o.query_size <= 0 || o.pano_height <= 0 || o.pano_width <= 0)
        throw config_error("training sample: query_size, pano_height and pano_width must be "
                           "positive");
    if (o.photo_size < 0)
        throw config_error("training sample: photo_size must be 0 (query_size) or positive");
    if (!(o.fov_min_deg > 0.0 && o.fov_max_deg < 180.0 && o.fov_min_deg <= o.fov_max_deg))
        throw config_error("training sample: FoV range [" + std::to_string(o.fov_min_deg) + ", " +
                           std::to_string(o.fov_max_deg) + "] deg must lie in (0, 180)");
    if (!(o.fov_focus_prob >= 0.0 && o.fov_focus_prob <= 1.0) ||
        (o.fov_focus_prob > 0.0 && !(o.fov_focus_min_deg > 0.0 && o.fov_focus_max_deg < 180.0 &&
                                     o.fov_focus_min_deg <= o.fov_focus_max_deg)))
        throw config_error("training sample: fov_focus_prob must lie in [0, 1] and the focus "
                           "FoV range [" +
                           std::to_string(o.fov_focus_min_deg) + ", " +
                           std::to_string(o.fov_focus_max_deg) + "] deg in (0, 180)");
    TrainingSample s;
    s.home_seed = home.seed();
    const render::SceneRenderer& renderer = home.renderer();
    const int attempts = o.filter ? std::max(1, o.filter_attempts) : 1;
    for (int attempt = 0; attempt < attempts; ++attempt) {
        // Capture position: a random usable room, a random point away from its walls.
        int room = rng.pick(home.rooms());
        Eigen::Vector2d xy;
        if (!pick_position_in_room(home, room, o.wall_margin_m, rng, o.placement_attempts, xy) &&
            !pick_position_in_room(home, room, 0.0, rng, o.placement_attempts, xy))
            continue;
        const double z = std::clamp(rng.uniform(o.capture_min_m, o.capture_max_m),
                                    home.bounds().min_m.z() + 0.05, home.bounds().max_m.z() - 0.05);
        const Eigen::Vector3d position(xy.x(), xy.y(), z);
        const double yaw_deg = o.valid_yaw ? double(rng.pick(facing_yaws_deg(renderer, position)))
                                           : double(randint_symmetric(rng, 180));
        s.ypr = {deg_to_rad(yaw_deg), deg_to_rad(double(randint_symmetric(rng, o.pitch_range_deg))),
                 deg_to_rad(double(randint_symmetric(rng, o.roll_range_deg)))};
        const bool focus = o.fov_focus_prob > 0.0 && rng.chance(o.fov_focus_prob);
        s.fov_rad = deg_to_rad(focus ? rng.uniform(o.fov_focus_min_deg, o.fov_focus_max_deg)
                                     : rng.uniform(o.fov_min_deg, o.fov_max_deg));
        s.pose = geometry::query_pose(position, s.ypr, o.roll_axis);
        s.room = room;
        const auto camera =
            geometry::PinholeCamera::from_fov(s.fov_rad, o.query_size, o.query_size);
        render::GBuffer g =
            renderer.perspective(s.pose, camera, render::Extent::room, {true, false, true});
        s.semantic = std::move(g.semantic);
        s.normal = camera_normals(g.normal, s.pose);
        s.passed_filter = passes_view_filter(s.semantic, training_view_filter);
        if (s.passed_filter)
            break;
    }
    if (s.room < 0)
        throw config_error("training home " + std::to_string(home.seed()) +
                           ": no query position found in any room");
    s.log_q = geometry::network_rotation_target(s.pose);
    s.furnished = rng.chance(o.furnished_prob);
    const auto camera = geometry::PinholeCamera::from_fov(s.fov_rad, o.query_size, o.query_size);
    render::PhotoOptions photo = o.photo;
    photo.seed = std::uint64_t(rng.unit() * 0x1.0p53);
    photo.furnished = s.furnished;
    if (hash01(photo.seed, 0xf111) < o.fill_light_prob)
        photo.fill_light = o.fill_light_max * hash01(photo.seed, 0xf112);
    if (hash01(photo.seed, 0xf113) < o.sun_prob)
        photo.sun = o.sun_max * hash01(photo.seed, 0xf114);
    if (hash01(photo.seed, 0xf115) < o.window_light_prob)
        photo.window_light = o.window_light_max * hash01(photo.seed, 0xf116);
    if (hash01(photo.seed, 0xf117) < o.glass_door_prob)
        photo.glass_doors = o.glass_door_max * hash01(photo.seed, 0xf118);
    const int photo_size = o.photo_size > 0 ? o.photo_size : o.query_size;
    s.rgb = home.photo().perspective(
        s.pose, geometry::PinholeCamera::from_fov(s.fov_rad, photo_size, photo_size), photo);

    // Reference positions: near ones in a box around the query, same room; far ones anywhere.
    const Eigen::Vector3d q = s.pose.position_m();
    std::vector<std::pair<Eigen::Vector3d, bool>> refs;
    for (int k = 0; k < o.near_samples; ++k) {
        Eigen::Vector3d p = q;
        for (int a = 0; a < o.placement_attempts; ++a) {
            Eigen::Vector3d u;
            for (int d = 0; d < 3; ++d)
                u[d] = rng.uniform(-1.0, 1.0);
            const Eigen::Vector3d c = q + u.cwiseProduct(o.near_offsets_m);
            if (scene::room_at(home.scene(), c.x(), c.y()) == s.room &&
                inside_height(home, c.z())) {
                p = c;
                break;
            }
        }
        refs.emplace_back(p, true);
    }
    const auto& b = home.bounds();
    for (int k = 0; k < o.far_samples; ++k) {
        Eigen::Vector3d best = q;
        double best_d = -1.0;
        for (int a = 0; a < o.placement_attempts; ++a) {
            const double x =
                rng.uniform(b.min_m.x() + o.far_border_m, b.max_m.x() - o.far_border_m);
            const Eigen::Vector3d c(
                x, rng.uniform(b.min_m.y() + o.far_border_m, b.max_m.y() - o.far_border_m), q.z());
            if (scene::room_at(home.scene(), c.x(), c.y()) < 0)
                continue;
            const double d = (c - q).norm();
            if (d > best_d) {
                best = c;
                best_d = d;
            }
            if (d >= o.far_min_distance_m)
                break;
        }
        refs.emplace_back(best, false);
    }
    render::ViewportOptions vo;
    vo.width = o.pano_width;
    vo.height = o.pano_height;
    for (const auto& [p, near] : refs) {
        TrainingReference r;
        r.position_m = p;
        r.near = near;
        r.room = renderer.room_of(p);
        r.semantic = renderer.panorama(p, o.pano_width, o.pano_height).semantic;
        r.viewport = render::viewport_truth(renderer, s.pose, camera, p, vo);
        r.delta_t_m = q - p;
        s.references.push_back(std::move(r));
    }
    return s;
}

/// A batch in flat row-major arrays (what the Python binding hands to numpy). B queries,
/// K = near + far references each, S = query size, H×W = panorama size.
struct TrainingBatch {
    int batch = 0, references = 0, query_size = 0, photo_size = 0, pano_height = 0, pano_width = 0;
    std::vector<std::uint8_t> query_rgb;      ///< B×P×P×3, P = photo_size
    std::vector<std::uint8_t> query_semantic; ///< B×S×S
    std::vector<float> query_normal;          ///< B×S×S×3, [right, up, forward]
    std::vector<float> fov_rad;               ///< B
    std::vector<float> query_position_m;      ///< B×3
    std::vector<float> query_rotation;        ///< B×3×3 world_from_camera (OpenCV), row-major
    std::vector<float> ypr_deg;               ///< B×3 yaw, pitch, roll
    std::vector<float> log_q;                 ///< B×3
    std::vector<std::int32_t> query_room;     ///< B
    std::vector<std::uint8_t> furnished;      ///< B
    std::vector<std::uint8_t> passed_filter;  ///< B
    std::vector<std::int64_t> home_seed;      ///< B
    std::vector<std::uint8_t> pano_semantic;  ///< B×K×H×W
    std::vector<std::uint8_t> viewport_mask;  ///< B×K×H×W
    std::vector<float> box;                   ///< B×K×4 (x1, y1, x2, y2), inclusive pixels
    std::vector<std::int32_t> box_label;      ///< B×K: 1 when the mask is non-empty
    std::vector<float> pano_position_m;       ///< B×K×3
    std::vector<std::int32_t> pano_room;      ///< B×K
    std::vector<float> delta_t;               ///< B×K×3 query − panorama, metres
    std::vector<std::uint8_t> near;           ///< B×K
};

/// Synthesises a batch: sample i lives in home `home_seeds[i]` and draws its random numbers
/// from (seed, i). Homes are built once per distinct seed; homes and samples are spread over
/// threads with parallel_for. Throws the first error any sample threw.
[[nodiscard]] inline TrainingBatch make_training_batch(std::span<const std::uint64_t> home_seeds,
                                                       std::uint64_t seed,
                                                       const TrainingSampleOptions& o) {
    if (!(o.plain_finish_prob >= 0.0 && o.plain_finish_prob <= 1.0))
        throw config_error("training batch: plain_finish_prob must lie in [0, 1], got " +
                           std::to_string(o.plain_finish_prob));
    const auto check_light = [](const char* name, double prob, float max, float limit) {
        if (!(prob >= 0.0 && prob <= 1.0))
            throw config_error("training batch: " + std::string(name) +
                               "_prob must lie in [0, 1], got " + std::to_string(prob));
        if (!(max >= 0.0f && max <= limit))
            throw config_error("training batch: " + std::string(name) + "_max must lie in [0, " +
                               std::to_string(int(limit)) + "], got " + std::to_string(max));
    };
    check_light("fill_light", o.fill_light_prob, o.fill_light_max, render::max_fill_light);
    check_light("sun", o.sun_prob, o.sun_max, render::max_sun);
    check_light("window_light", o.window_light_prob, o.window_light_max, render::max_window_light);
    check_light("glass_door", o.glass_door_prob, o.glass_door_max, 1.0f);
    std::vector<std::uint64_t> unique(home_seeds.begin(), home_seeds.end());
    std::sort(unique.begin(), unique.end());
    unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
    std::vector<std::unique_ptr<TrainingHome>> homes(unique.size());
    std::vector<std::exception_ptr> errors(std::max(unique.size(), home_seeds.size()));
    parallel_for(0, std::int64_t(unique.size()), [&](std::int64_t i) {
        try {
            homes[std::size_t(i)] = std::make_unique<TrainingHome>(
                unique[std::size_t(i)], o.home_max_rooms,
                TrainingHome::plain_finish_of(unique[std::size_t(i)], o.plain_finish_prob));
        } catch (...) {
            errors[std::size_t(i)] = std::current_exception();
        }
    });
    for (auto& e : errors)
        if (e)
            std::rethrow_exception(e);

    const std::size_t n = home_seeds.size();
    std::vector<TrainingSample> samples(n);
    parallel_for(0, std::int64_t(n), [&](std::int64_t i) {
        try {
            const auto it =
                std::lower_bound(unique.begin(), unique.end(), home_seeds[std::size_t(i)]);
            Rng rng(mix64(mix64(seed) ^ (0x7261696E00000000ull + std::uint64_t(i))));
            samples[std::size_t(i)] =
                make_training_sample(*homes[std::size_t(it - unique.begin())], rng, o);
        } catch (...) {
            errors[std::size_t(i)] = std::current_exception();
        }
    });
    for (auto& e : errors)
        if (e)
            std::rethrow_exception(e);

    TrainingBatch t;
    const int k = o.near_samples + o.far_samples;
    const std::size_t s2 = std::size_t(o.query_size) * std::size_t(o.query_size);
    t.batch = int(n);
    t.references = k;
    t.query_size = o.query_size;
    t.photo_size = o.photo_size > 0 ? o.photo_size : o.query_size;
    t.pano_height = o.pano_height;
    t.pano_width = o.pano_width;
    for (const TrainingSample& s : samples) {
        t.query_rgb.insert(t.query_rgb.end(), s.rgb.pixels.begin(), s.rgb.pixels.end());
        t.query_semantic.insert(t.query_semantic.end(), s.semantic.begin(), s.semantic.end());
        for (std::size_t p = 0; p < s2; ++p)
            for (int c = 0; c < 3; ++c)
                t.query_normal.push_back(s.normal[p][c]);
        t.fov_rad.push_back(float(s.fov_rad));
        for (int c = 0; c < 3; ++c) {
            t.query_position_m.push_back(float(s.pose.position_m()[c]));
            t.log_q.push_back(float(s.log_q[c]));
            for (int d = 0; d < 3; ++d)
                t.query_rotation.push_back(float(s.pose.rotation()(c, d)));
        }
        t.ypr_deg.insert(t.ypr_deg.end(),
                         {float(rad_to_deg(s.ypr.yaw_rad)), float(rad_to_deg(s.ypr.pitch_rad)),
                          float(rad_to_deg(s.ypr.roll_rad))});
        t.query_room.push_back(s.room);
        t.furnished.push_back(s.furnished ? 1 : 0);
        t.passed_filter.push_back(s.passed_filter ? 1 : 0);
        t.home_seed.push_back(std::int64_t(s.home_seed));
        for (const TrainingReference& r : s.references) {
            t.pano_semantic.insert(t.pano_semantic.end(), r.semantic.begin(), r.semantic.end());
            t.viewport_mask.insert(t.viewport_mask.end(), r.viewport.mask.begin(),
                                   r.viewport.mask.end());
            t.box.insert(t.box.end(), {float(r.viewport.box.x1), float(r.viewport.box.y1),
                                       float(r.viewport.box.x2), float(r.viewport.box.y2)});
            t.box_label.push_back(r.viewport.empty() ? 0 : 1);
            for (int c = 0; c < 3; ++c) {
                t.pano_position_m.push_back(float(r.position_m[c]));
                t.delta_t.push_back(float(r.delta_t_m[c]));
            }
            t.pano_room.push_back(r.room);
            t.near.push_back(r.near ? 1 : 0);
        }
    }
    return t;
}

} // namespace spvloc::data
