// SPDX-License-Identifier: Apache-2.0
/// @file Localizer: one photo against a ReferenceSet (reference sections 1.0 and 7): preprocess,
/// encode once, score every reference (the query-only parts F̂ and F̃ computed once), take the
/// top n, run the pose head on them, compose world poses, and optionally refine by rendering a
/// new panorama at the estimate. Refining more than the top-1 candidate and keeping the one whose
/// refinement scores best (`refine_candidates`) and spacing the candidates apart
/// (`candidate_spacing_m`) are extensions of the reference, off by default.
///
/// Thread-safety: a Localizer owns its network, whose workspace makes it single-threaded. Use
/// one Localizer per thread; they may share one immutable ReferenceSet and one SceneRenderer
/// (its renders are const). Localizing many photos of one scene reuses the same Localizer.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/error.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/geometry/pose.hpp>
#include <spvloc/localize/confidence.hpp>
#include <spvloc/localize/options.hpp>
#include <spvloc/localize/preprocess.hpp>
#include <spvloc/localize/reference_set.hpp>
#include <spvloc/nn/network.hpp>
#include <spvloc/render/scene_renderer.hpp>

namespace spvloc::localize {

/// One refinement iteration: the panorama rendered at the previous estimate and its result.
struct RefinementStep {
    Eigen::Vector3d panorama_m = Eigen::Vector3d::Zero(); ///< where the panorama was rendered
    int room = -1;                                        ///< whose geometry it shows
    float score = 0.0f;
    Eigen::Vector3d delta_t_m = Eigen::Vector3d::Zero();
    geometry::Pose pose; ///< panorama_m + Δt, rotation from the new prediction
};

/// One pose hypothesis from one reference panorama.
struct Candidate {
    geometry::Pose pose;                                 ///< world_from_camera, OpenCV axes
    float score = 0.0f;                                  ///< max anchor probability
    int reference_index = -1;                            ///< into ReferenceSet
    Eigen::Vector3d delta_t_m = Eigen::Vector3d::Zero(); ///< network Δt, world axes
    Eigen::Vector3d log_q = Eigen::Vector3d::Zero();     ///< network rotation output
    std::vector<RefinementStep> refinement;              ///< empty unless it was refined
    /// Fraction of the photo's pixels whose rendered class at final_pose() is the decoded
    /// query class, in [0, 1]; negative unless it was verified.
    float verification = -1.0f;
    ConfidenceFeatures confidence_features; ///< its ranking score and margins (rate())
    /// Probability that final_pose() lies within 1 m of the truth; NaN without a model fitted
    /// for the options used (LocalizeResult::confidence).
    double confidence = std::numeric_limits<double>::quiet_NaN();

    /// The estimate after its refinement: the last step's pose, or the initial one.
    [[nodiscard]] const geometry::Pose& final_pose() const noexcept {
        return refinement.empty() ? pose : refinement.back().pose;
    }
};

/// Wall-clock time of each stage in milliseconds.
struct LocalizeTiming {
    double preprocess_ms = 0, encode_ms = 0, score_ms = 0, pose_ms = 0, viewport_ms = 0,
           refine_ms = 0, verify_ms = 0, total_ms = 0;
};

/// The outcome of one localization.
struct LocalizeResult {
    std::vector<Candidate> candidates; ///< top n, best score first (spaced ones first if spaced)
    std::vector<float> scores;         ///< score of every reference, ReferenceSet order
    /// The candidate giving the final estimate (0 unless re-ranked by refinement or
    /// verification).
    int chosen = 0;
    geometry::Pose pose; ///< the final estimate: candidates[chosen].final_pose()
    /// Best anchor's decoded box in the top-1 panorama (x1, y1, x2, y2) in panorama pixels;
    /// x2 > 256 when it crosses the seam. All zero when not requested.
    std::array<float, 4> box_px{};
    /// Viewport mask of the top-1 panorama (128×256, 0/1), empty unless requested.
    std::vector<std::uint8_t> mask;
    double fov_rad = 0.0;                   ///< horizontal FoV the network was conditioned on
    ConfidenceFeatures confidence_features; ///< of the final estimate
    /// Probability that the final estimate lies within 1 m of the truth, from the weights'
    /// ConfidenceModel (the chosen candidate's); NaN when the weights have none or it was
    /// fitted for other options.
    double confidence = std::numeric_limits<double>::quiet_NaN();
    /// The best candidate at a distinct place ranks within ambiguity_margin of the final one.
    bool ambiguous = false;
    LocalizeTiming timing;

    [[nodiscard]] int best_reference() const noexcept {
        return candidates.empty() ? -1 : candidates.front().reference_index;
    }

    /// The refinement steps of the final estimate.
    [[nodiscard]] const std::vector<RefinementStep>& refinement() const {
        return candidates.at(std::size_t(chosen)).refinement;
    }

    /// Candidate indices, the final estimate's first, then the others in score order.
    [[nodiscard]] std::vector<std::size_t> ranking() const {
        std::vector<std::size_t> order{std::size_t(chosen)};
        for (std::size_t i = 0; i < candidates.size(); ++i)
            if (i != std::size_t(chosen))
                order.push_back(i);
        return order;
    }

    /// The candidates' final poses in ranking() order: the list the evaluation scores.
    [[nodiscard]] std::vector<geometry::Pose> ranked_poses() const {
        std::vector<geometry::Pose> poses;
        for (std::size_t i : ranking())
            poses.push_back(candidates[i].final_pose());
        return poses;
    }
};

/// The first n of `ranked` (best first) whose estimates lie at least `spacing_m` apart in the
/// floor plane from every earlier pick, in rank order; when fewer than n qualify, the passed-over
/// ones follow in rank order. spacing_m = 0 keeps the first n.
[[nodiscard]] inline std::vector<Candidate> spaced_candidates(const std::vector<Candidate>& ranked,
                                                              int n, double spacing_m) {
    std::vector<Candidate> picked, passed;
    picked.reserve(std::size_t(std::max(n, 0)));
    for (const Candidate& c : ranked) {
        if (int(picked.size()) == n)
            break;
        const bool apart = std::all_of(picked.begin(), picked.end(), [&](const Candidate& p) {
            return (p.pose.position_m() - c.pose.position_m()).head<2>().norm() >= spacing_m;
        });
        (apart ? picked : passed).push_back(c);
    }
    for (std::size_t i = 0; int(picked.size()) < n && i < passed.size(); ++i)
        picked.push_back(passed[i]);
    return picked;
}

/// Where a refinement panorama is rendered for an estimate: the estimate itself when its (x, y)
/// lies on a room floor, otherwise the closest floor point of the nearest room (moved 5 cm
/// inside); z is clamped into the scene's height range. Returns the position and its room.
[[nodiscard]] inline std::pair<Eigen::Vector3d, int>
refinement_position(const scene::Scene& scene, const Eigen::Vector3d& estimate_m) {
    const scene::Bounds b = scene::scene_bounds(scene);
    Eigen::Vector3d p = estimate_m;
    p.z() = std::clamp(p.z(), b.min_m.z() + 0.05, b.max_m.z() - 0.05);
    int room = scene::room_at(scene, p.x(), p.y());
    if (room >= 0)
        return {p, room};
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector2d best_xy = p.head<2>();
    const Eigen::Vector2d q = p.head<2>();
    for (int r = 0; r < int(scene.rooms.size()); ++r)
        for (const auto& loop : detail::floor_loops(scene, r))
            for (std::size_t i = 0, n = loop.size(); i < n; ++i) {
                const Eigen::Vector2d a = loop[i], ab = loop[(i + 1) % n] - a;
                const double t =
                    std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-18), 0.0, 1.0);
                const Eigen::Vector2d c = a + t * ab;
                if ((c - q).norm() >= best)
                    continue;
                // Step 5 cm into the room, along the edge normal that lands on its floor.
                const Eigen::Vector2d nrm = Eigen::Vector2d(-ab.y(), ab.x()).normalized() * 0.05;
                for (const Eigen::Vector2d& cand :
                     {Eigen::Vector2d(c + nrm), Eigen::Vector2d(c - nrm)})
                    if (scene::room_contains(scene, r, cand.x(), cand.y())) {
                        best = (c - q).norm();
                        best_xy = cand;
                        room = r;
                        break;
                    }
            }
    if (room < 0)
        throw config_error("refinement: no room floor near the estimate (" +
                           std::to_string(estimate_m.x()) + ", " + std::to_string(estimate_m.y()) +
                           ") m");
    return {{best_xy.x(), best_xy.y(), p.z()}, room};
}

/// A photo narrower or lower than this carries too little of the room to localize: the
/// localizer refuses it rather than returning a pose for it (a 1×1 image used to get one).
inline constexpr int min_query_side_px = 32;

/// Localizes photos against one ReferenceSet with network configuration `Config`.
template <nn::NetworkConfig Config> class Localizer {
  public:
    using Network = nn::SpvlocNetwork<Config>;

    /// Builds the network from `weights` (throws config_error for another architecture); it
    /// localizes once it has references (prepare_references or use_references).
    template <nn::WeightSource S>
    explicit Localizer(const S& weights, int max_batch = 8) : net_(weights, max_batch) {
        if constexpr (nn::HasMetadata<S>)
            if (const auto m = weights.metadata(confidence_metadata_key))
                confidence_ = ConfidenceModel::from_json(*m, nn::describe_source(weights));
    }

    /// Builds the network from `weights` and localizes against `refs` (use_references).
    template <nn::WeightSource S>
    Localizer(const S& weights, const ReferenceSet& refs,
              const render::SceneRenderer* renderer = nullptr, int max_batch = 8)
        : Localizer(weights, max_batch) {
        use_references(refs, renderer);
    }

    /// Renders and encodes the references of `renderer`'s scene at the points of `grid` (any
    /// ReferenceGrid policy) with this network (localize::prepare), recording `model_fp` as
    /// their model fingerprint. The Localizer localizes against them once they are given to
    /// use_references.
    template <ReferenceGrid Grid>
    [[nodiscard]] ReferenceSet prepare_references(const render::SceneRenderer& renderer,
                                                  const Grid& grid, std::string model_fp,
                                                  const Progress& progress = {},
                                                  PrepareTiming* timing = nullptr) {
        return prepare(renderer.scene(), renderer, net_, grid, std::move(model_fp), progress,
                       timing);
    }

    /// Localizes against `refs` from now on, keeping the network and its workspace (a new scene
    /// needs no new Localizer). Checks that `refs` was encoded by this architecture (a finer
    /// model check is the cache's, see check_reference_cache). `renderer` (of the scene the
    /// references come from) is needed only for refinement and verification; `refs` and
    /// `renderer` must outlive their use.
    void use_references(const ReferenceSet& refs, const render::SceneRenderer* renderer) {
        if (refs.architecture != Config::name)
            throw config_error("reference set was encoded by a '" + refs.architecture +
                               "' model, the localizer runs '" + std::string(Config::name) + "'");
        if (refs.size() == 0)
            throw config_error("reference set is empty");
        const auto s = refs.features.shape4();
        if (!(s == Network::pano_feature_shape(refs.size())))
            throw shape_error("reference features " + s.str() + ", expected " +
                              Network::pano_feature_shape(refs.size()).str());
        net_.pair_terms(refs.features.view(), pair_terms_);
        refs_ = &refs;
        renderer_ = renderer;
    }

    [[nodiscard]] Network& network() noexcept { return net_; }
    /// The references it localizes against; config_error before use_references.
    [[nodiscard]] const ReferenceSet& references() const {
        if (!refs_)
            throw config_error("the localizer has no references yet (use_references)");
        return *refs_;
    }

    /// Localizes a photo whose full horizontal FoV (over its width) is `hfov_rad`.
    /// Throws config_error for a FoV outside (0, π) and shape_error for an empty image.
    [[nodiscard]] LocalizeResult localize(const geometry::ImageU8& image, double hfov_rad,
                                          const LocalizeOptions& options = {}) {
        check_image(image);
        return localize(
            image, geometry::PinholeCamera::from_fov(hfov_rad, image.width, image.height), options);
    }

    /// Localizes a photo taken with intrinsics `camera` (its size must be the image's).
    [[nodiscard]] LocalizeResult localize(const geometry::ImageU8& image,
                                          const geometry::PinholeCamera& camera,
                                          const LocalizeOptions& options = {}) {
        using clock = std::chrono::steady_clock;
        const auto ms = [](clock::time_point a, clock::time_point b) {
            return std::chrono::duration<double, std::milli>(b - a).count();
        };
        check_image(image);
        if (camera.width() != image.width || camera.height() != image.height)
            throw config_error("camera is " + std::to_string(camera.height()) + "x" +
                               std::to_string(camera.width()) + " but the image is " +
                               std::to_string(image.height) + "x" + std::to_string(image.width));
        check_options(options);
        if (!refs_)
            throw config_error("the localizer has no references yet (use_references)");
        if (options.refine_iterations > 0 && !renderer_)
            throw config_error("refinement needs the scene (a SceneRenderer), none was given");
        if (options.verify_candidates > 0 && !renderer_)
            throw config_error("verification needs the scene (a SceneRenderer), none was given");
        LocalizeResult res;
        const auto t0 = clock::now();
        preprocess_query(image, Config::query_size, net_.query_normalization(), input_,
                         input_scratch_);
        res.fov_rad = padded_camera(camera).horizontal_fov_rad();
        const auto t1 = clock::now();
        net_.encode_query(input_.view(), query_);
        const auto t2 = clock::now();
        const int p = refs_->size();
        res.scores.assign(std::size_t(p), 0.0f);
        net_.score(query_, refs_->features.view(), res.scores, &pair_terms_);
        const auto t3 = clock::now();

        // Top n by score, descending; ties keep reference order. n is at most the reference
        // count: the reference repeats the last one instead, which gives the same recalls and
        // (for a large --top) dozens of duplicates. With a candidate spacing the pose head runs
        // on a larger pool, and the spaced candidates are picked from its estimates.
        const int n = std::min(options.top_n, p);
        const int pool = options.candidate_spacing_m > 0.0
                             ? std::max(n, std::min(p, candidate_pool_factor * n))
                             : n;
        order_.resize(std::size_t(p));
        std::iota(order_.begin(), order_.end(), 0);
        std::partial_sort(order_.begin(), order_.begin() + pool, order_.end(), [&](int a, int b) {
            // ties by index: the stable order, without stable_sort's buffer
            const float sa = res.scores[std::size_t(a)], sb = res.scores[std::size_t(b)];
            return sa > sb || (sa == sb && a < b);
        });
        order_.resize(std::size_t(pool)); // the pool, best first
        gather(order_);
        net_.correlate(query_, selected_.view(), nullptr, r_star_, r_star_up_);
        net_.pose(r_star_up_, float(res.fov_rad), pose_out_);
        ranked_.clear();
        for (int i = 0; i < pool; ++i) {
            Candidate c;
            c.reference_index = order_[std::size_t(i)];
            c.score = res.scores[std::size_t(c.reference_index)];
            c.delta_t_m = row(pose_out_.delta_t, i);
            c.log_q = row(pose_out_.log_q, i);
            c.pose = geometry::pose_from_network(
                c.log_q, refs_->positions_m[std::size_t(c.reference_index)], c.delta_t_m);
            ranked_.push_back(c);
        }
        res.candidates = spaced_candidates(ranked_, n, options.candidate_spacing_m);
        res.pose = res.candidates.front().pose;
        const auto t4 = clock::now();
        if (options.viewport_box || options.viewport_mask)
            viewport(options, res);
        const auto t5 = clock::now();
        if (options.refine_iterations > 0) {
            for (int i = 0; i < std::min(options.refine_candidates, n); ++i) {
                Candidate& c = res.candidates[std::size_t(i)];
                for (int k = 0; k < options.refine_iterations; ++k)
                    c.refinement.push_back(refine(c.final_pose(), float(res.fov_rad)));
                if (c.refinement.back().score >
                    res.candidates[std::size_t(res.chosen)].refinement.back().score)
                    res.chosen = i;
            }
            res.pose = res.candidates[std::size_t(res.chosen)].final_pose();
        }
        const auto t6 = clock::now();
        if (options.verify_candidates > 0) {
            verify(camera, std::min(options.verify_candidates, n), res);
            res.chosen = 0;
            for (int i = 1; i < std::min(options.verify_candidates, n); ++i)
                if (ranking_score(res.candidates[std::size_t(i)], options) >
                    ranking_score(res.candidates[std::size_t(res.chosen)], options))
                    res.chosen = i;
            res.pose = res.candidates[std::size_t(res.chosen)].final_pose();
        }
        rate(options, res);
        const auto t7 = clock::now();
        res.timing = {ms(t0, t1), ms(t1, t2), ms(t2, t3), ms(t3, t4),
                      ms(t4, t5), ms(t5, t6), ms(t6, t7), ms(t0, t7)};
        return res;
    }

    /// What the final estimate is chosen by: the last refinement step's score when the
    /// candidate was refined (otherwise its reference's), plus verify_weight · verification
    /// when it was verified.
    [[nodiscard]] static double ranking_score(const Candidate& c,
                                              const LocalizeOptions& options) noexcept {
        const double matching =
            c.refinement.empty() ? double(c.score) : double(c.refinement.back().score);
        return c.verification < 0.0f ? matching
                                     : matching + options.verify_weight * double(c.verification);
    }

  private:
    static void check_image(const geometry::ImageU8& image) {
        if (image.width <= 0 || image.height <= 0 || image.pixels.empty())
            throw shape_error("query image is empty (" + std::to_string(image.height) + "x" +
                              std::to_string(image.width) + ")");
        if (std::min(image.width, image.height) < min_query_side_px)
            throw shape_error("query image is " + std::to_string(image.height) + "x" +
                              std::to_string(image.width) + ": too small to localize (at least " +
                              std::to_string(min_query_side_px) + " pixels a side)");
    }

    static Eigen::Vector3d row(const tensor::Tensor<float, 2>& t, int i) {
        const float* d = t.data() + std::size_t(i) * 3;
        return {d[0], d[1], d[2]};
    }

    /// Copies the features of the chosen references into one batch.
    void gather(const std::vector<int>& chosen) {
        const auto s = refs_->features.shape4();
        selected_.resize(tensor::Shape4{int(chosen.size()), s.c, s.h, s.w});
        const std::size_t chw = std::size_t(s.chw());
        for (std::size_t i = 0; i < chosen.size(); ++i)
            std::copy_n(refs_->features.data() + std::size_t(chosen[i]) * chw, chw,
                        selected_.data() + i * chw);
    }

    /// Box of the best anchor and (optionally) the mask of the top-1 panorama, whose R* and R*↑
    /// are the first entries of the last correlate().
    void viewport(const LocalizeOptions& options, LocalizeResult& res) {
        const auto s = r_star_.shape4(), su = r_star_up_.shape4();
        auto& rs = viewport_r_star_;
        auto& ru = viewport_r_star_up_;
        rs.resize(tensor::Shape4{1, s.c, s.h, s.w});
        ru.resize(tensor::Shape4{1, su.c, su.h, su.w});
        std::copy_n(r_star_.data(), rs.size(), rs.data());
        std::copy_n(r_star_up_.data(), ru.size(), ru.data());
        if (options.viewport_box) {
            auto &cls = cls_, &boxes = boxes_;
            net_.heads(ru, cls, reg_);
            net_.decode_boxes(reg_, boxes);
            int best = 0;
            for (int a = 1; a < Network::anchor_count; ++a)
                if (cls.data()[2 * a + 1] > cls.data()[2 * best + 1])
                    best = a;
            std::copy_n(boxes.data() + 4 * best, 4, res.box_px.begin());
        }
        if (options.viewport_mask) {
            auto& logits = mask_logits_;
            net_.mask(rs, logits);
            res.mask.resize(logits.size());
            for (std::size_t i = 0; i < logits.size(); ++i)
                res.mask[i] = logits.data()[i] > 0.0f ? 1 : 0; // sigmoid > 0.5
        }
    }

    /// Every candidate's ConfidenceFeatures (against the candidates at distinct places from
    /// it) and, with a model fitted for these options, its confidence; the final estimate's
    /// features, confidence and ambiguity.
    void rate(const LocalizeOptions& options, LocalizeResult& res) const {
        const bool calibrated = confidence_ && confidence_->pipeline == pipeline_key(options);
        for (Candidate& c : res.candidates) {
            const double own = ranking_score(c, options);
            // The two best ranking scores of the candidates at other places (a missing
            // competitor scores 0).
            std::array<double, 2> elsewhere{0.0, 0.0};
            int found = 0;
            for (const Candidate& o : res.candidates) {
                if ((o.final_pose().position_m() - c.final_pose().position_m()).head<2>().norm() <
                    distinct_place_m)
                    continue;
                const double v = ranking_score(o, options);
                if (found == 0 || v > elsewhere[0])
                    elsewhere = {v, elsewhere[0]};
                else if (found == 1 || v > elsewhere[1])
                    elsewhere[1] = v;
                ++found;
            }
            c.confidence_features = {own, own - elsewhere[0], own - elsewhere[1]};
            if (calibrated)
                c.confidence = (*confidence_)(c.confidence_features);
        }
        const Candidate& chosen = res.candidates[std::size_t(res.chosen)];
        res.confidence_features = chosen.confidence_features;
        res.confidence = chosen.confidence;
        res.ambiguous = res.confidence_features.margin2 < ambiguity_margin;
    }

    /// Render-and-compare of the first `k` candidates (Candidate::verification): the layout
    /// decoder's per-pixel classes of the query (argmax of its semantic logits, S×S over the
    /// padded square) against the semantic view of the candidate's room at its final pose,
    /// rendered with the padded camera scaled to S×S (at refinement_position, so that an
    /// estimate off every floor is rendered from the nearest one); only the photo's pixels of
    /// the square count.
    void verify(const geometry::PinholeCamera& camera, int k, LocalizeResult& res) {
        constexpr int s = Config::query_size;
        net_.embed(query_, embedding_);
        net_.decode_layout(embedding_, layout_);
        const float* logits = layout_.data() + 3 * s * s; // after the 3 normal channels
        decoded_.resize(std::size_t(s) * s);
        for (std::size_t i = 0; i < decoded_.size(); ++i) {
            int best = 0;
            for (int c = 1; c < scene::semantic_class_count; ++c)
                if (logits[std::size_t(c) * s * s + i] > logits[std::size_t(best) * s * s + i])
                    best = c;
            decoded_[i] = std::uint8_t(best);
        }
        const geometry::PinholeCamera square = padded_camera(camera);
        const double scale = double(s) / double(square.width());
        const geometry::PinholeCamera small = square.scaled(scale, s, s);
        const SquarePadding pad = square_padding(camera.width(), camera.height());
        const auto inside = [&](int px, double start, int extent) {
            const double x = (px + 0.5) / scale - 0.5; // pixel centre in the padded square
            return x >= start - 0.5 && x < start + extent - 0.5;
        };
        for (int i = 0; i < k; ++i) {
            Candidate& c = res.candidates[std::size_t(i)];
            const geometry::Pose& estimate = c.final_pose();
            const Eigen::Vector3d at =
                refinement_position(renderer_->scene(), estimate.position_m()).first;
            const render::GBuffer view = renderer_->perspective(
                geometry::Pose(estimate.rotation(), at), small, render::Extent::room);
            std::size_t agree = 0, counted = 0;
            for (int r = 0; r < s; ++r) {
                if (!inside(r, pad.top, camera.height()))
                    continue;
                for (int col = 0; col < s; ++col)
                    if (inside(col, pad.left, camera.width())) {
                        const std::size_t j = std::size_t(r) * s + std::size_t(col);
                        agree += view.semantic[j] == decoded_[j];
                        ++counted;
                    }
            }
            c.verification = counted ? float(double(agree) / double(counted)) : 0.0f;
        }
    }

    /// One refinement iteration from `estimate` (reference section 7.9): render a panorama at
    /// the estimate, encode it, score it, run the pose head; new position = render position + Δt.
    RefinementStep refine(const geometry::Pose& estimate, float fov_rad) {
        RefinementStep step;
        std::tie(step.panorama_m, step.room) =
            refinement_position(renderer_->scene(), estimate.position_m());
        pano_.resize(tensor::Shape4{1, 1, nn::NetworkSizes::height, nn::NetworkSizes::width});
        render::render_reference_panorama(*renderer_, reference_rays(), step.panorama_m, step.room,
                                          pano_.span());
        net_.encode_panoramas(pano_.view(), selected_);
        net_.score(query_, selected_.view(), std::span<float>(&step.score, 1));
        net_.correlate(query_, selected_.view(), nullptr, r_star_, r_star_up_);
        net_.pose(r_star_up_, fov_rad, pose_out_);
        step.delta_t_m = row(pose_out_.delta_t, 0);
        step.pose =
            geometry::pose_from_network(row(pose_out_.log_q, 0), step.panorama_m, step.delta_t_m);
        return step;
    }

    Network net_;
    tensor::Tensor<float> pair_terms_; ///< the references' query-independent pair part
    const ReferenceSet* refs_ = nullptr;
    const render::SceneRenderer* renderer_ = nullptr;
    nn::QueryFeatures query_;
    nn::PoseOutputs pose_out_;
    tensor::Tensor<float> selected_, r_star_, r_star_up_, pano_, embedding_, layout_;
    std::vector<std::uint8_t> decoded_; ///< the query's decoded classes (verify)
    // Per-query buffers kept between queries, so that a query allocates only its result.
    tensor::Tensor<float> input_; ///< the preprocessed photo
    QueryScratch input_scratch_;
    std::vector<int> order_;        ///< references by score; then the pool, best first
    std::vector<Candidate> ranked_; ///< the pool's candidates, best first
    tensor::Tensor<float> viewport_r_star_, viewport_r_star_up_, mask_logits_;
    tensor::Tensor<float, 3> cls_, reg_, boxes_;
    std::optional<ConfidenceModel> confidence_; ///< from the weights' metadata
};

} // namespace spvloc::localize
