// SPDX-License-Identifier: Apache-2.0
/// @file SpvlocNetwork: the reference's PerspectiveImageFromLayout for one compile-time
/// configuration, split so that a localizer encodes a query once, encodes (and caches)
/// panoramas once, scores many (query, panorama) pairs, and runs the pose head on a few.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/nn/anchors.hpp>
#include <spvloc/nn/config.hpp>
#include <spvloc/nn/layers.hpp>
#include <spvloc/nn/ops/resize.hpp>
#include <spvloc/nn/weights.hpp>
#include <spvloc/nn/workspace.hpp>
#include <spvloc/tensor/tensor.hpp>

namespace spvloc::nn {

using tensor::Tensor;

/// Everything the pair stage needs from one query, computed once per query.
struct QueryFeatures {
    Tensor<float> x1;      ///< backbone stride-8 features (1, C1, S/8, S/8)
    Tensor<float> x2;      ///< backbone stride-32 features (1, C2, S/32, S/32)
    Tensor<float> F;       ///< correlation feature (1, C, 7, 7)
    Tensor<float> f_hat;   ///< f_conv2(f_conv1(F)): the depth-wise kernel (1, C, 3, 3)
    Tensor<float> f_tilde; ///< global average of F (1, C, 1, 1)
    /// r3's query-only part b3 − W3 ∗ F̃ (F̃ as a zero-padded constant 7×15 map), (1, R, 7, 15):
    /// r3's conv is linear in pano − F̃, so its panorama part can be cached (pair_terms).
    Tensor<float> r3_query;
};

/// Pose-branch outputs for n selected pairs.
struct PoseOutputs {
    Tensor<float, 2> pose_feat; ///< FeatureCompression output, flattened (C,H,W) (n, K)
    Tensor<float, 2> pose_in;   ///< L2-normalised pose_feat × FoV in radians (n, K)
    Tensor<float, 2> delta_t;   ///< translation query − panorama, metres, world axes (n, 3)
    Tensor<float, 2> log_q;     ///< absolute world-to-camera log-quaternion (n, 3)
};

/// Optional metadata lookup of a weight source (io::SafeTensors has it).
template <class S>
concept HasMetadata = requires(const S& s, std::string_view key) {
    { s.metadata(key) } -> std::convertible_to<std::optional<std::string>>;
};

/// The SPVLoc network for configuration `Config` (PaperConfig, ResNet18Config, MiniConfig, ...).
/// Owns its weights (BatchNorms folded where exact) and one workspace sized at construction for
/// batches of up to `max_batch` panoramas; larger batches are processed in chunks. Not
/// thread-safe: use one instance per thread.
template <NetworkConfig Config> class SpvlocNetwork {
  public:
    using config = Config;
    using backbone = typename Config::query_backbone;
    static constexpr HeadSpec head = Config::head;
    static constexpr int corr_dim = head.corr_dim;
    static constexpr int query_size = Config::query_size;
    static constexpr bool has_dim_adaption =
        backbone::x1_channels + backbone::x2_channels != corr_dim;
    static constexpr int anchor_count = NetworkSizes::anchors;
    /// Length of the flattened pose feature: compress[2] × (8/2/2) × (18/2/2).
    static constexpr int pose_dim =
        head.compress[2] * (NetworkSizes::head_h / 4) * (NetworkSizes::head_w / 4);
    static_assert(head.layout[3] > 0 && head.mask[4] > 0 && pose_dim > 0);

    /// Binds every tensor by its reference state_dict key. Throws config_error when the source
    /// carries an `architecture` metadata entry other than Config::name, a `format_version`,
    /// `query_size`, `pano_size`, `classes` or `query_normalization` it cannot honour, a missing
    /// key or a non-finite weight, and shape_error on a shape mismatch.
    template <WeightSource S>
    explicit SpvlocNetwork(const S& source, int max_batch = 8)
        : backbone_(backbone::make()), pano_(Config::pano, corr_dim), max_batch_(max_batch) {
        if constexpr (HasMetadata<S>) {
            const auto arch = source.metadata("architecture");
            if (arch && *arch != Config::name)
                throw config_error(describe_source(source) + " are for architecture '" + *arch +
                                   "' but the network is configured as '" +
                                   std::string(Config::name) + "'");
            query_normalization_ = query_normalization_of(source.metadata("query_normalization"),
                                                          describe_source(source));
            // The sizes the file was exported for (spvloc_train.export), when it says them.
            const std::pair<const char*, std::string> expected[] = {
                {"format_version", "1"},
                {"query_size", std::to_string(query_size)},
                {"pano_size",
                 std::to_string(NetworkSizes::height) + "x" + std::to_string(NetworkSizes::width)},
                {"classes", "6"}};
            for (const auto& [key, value] : expected)
                if (const auto got = source.metadata(key); got && *got != value)
                    throw config_error(describe_source(source) + ": metadata '" + key + "' is '" +
                                       *got + "', the " + std::string(Config::name) +
                                       " network needs '" + value + "'");
        }
        build();
        bind(Weights(source));
        anchors_ = make_anchors(NetworkSizes::head_h, NetworkSizes::head_w);
        plan();
    }

    /// How the weights expect query photos to be normalised (localize::preprocess_query).
    [[nodiscard]] QueryNormalization query_normalization() const noexcept {
        return query_normalization_;
    }

    /// Encodes one normalised query (1, 3, S, S) into x1, x2, F, F̂ and F̃.
    void encode_query(tensor::View4<const float> image, QueryFeatures& q) {
        check_shape("query image", image.shape, {1, 3, query_size, query_size});
        q.x1.resize(x1_shape(image.shape));
        q.x2.resize(x2_shape(image.shape));
        q.F.resize(query_feature_shape(corr_dim));
        q.f_hat.resize(query_kernel_shape());
        q.f_tilde.resize(Shape4{1, corr_dim, 1, 1});
        q.r3_query.resize(pair_terms_shape(1));
        query_impl(image, q.x1.view(), q.x2.view(), q.F.view(), q.f_hat.view(), q.f_tilde.data(),
                   q.r3_query.view());
    }

    /// Query embedding E (1, D, S/32, S/32), read only by the layout decoder.
    void embed(const QueryFeatures& q, Tensor<float>& e) {
        e.resize(embedding_conv_.output_shape(q.x2.shape4()));
        embedding_conv_.forward(q.x2.view(), e.view(), ws_, Activation::elu, &embedding_norm_);
    }

    /// Layout decoder: (1, 9, S, S) = [normals tanh (3), semantic logits (6)].
    void decode_layout(const Tensor<float>& e, Tensor<float>& out) {
        out.resize(Shape4{e.shape4().n, 9, query_size, query_size});
        layout_impl(e.view(), out.view());
    }

    /// Encodes semantic panoramas (P, 1, 128, 256) into features (P, C, 7, 15) (cacheable).
    void encode_panoramas(tensor::View4<const float> panos, Tensor<float>& features) {
        check_shape("panoramas", panos.shape,
                    {panos.shape.n, 1, NetworkSizes::height, NetworkSizes::width});
        features.resize(pano_feature_shape(panos.shape.n));
        for_chunks(panos.shape.n, [&](int n0, int nb) {
            pano_.forward(panos.batch(n0, nb), features.view().batch(n0, nb), ws_);
        });
    }

    /// The query-independent part of the pair stage for P panoramas (r3's convolution W3 ∗ pano,
    /// no bias), (P, R, 7, 15): cache it next to the features and pass it to score().
    void pair_terms(tensor::View4<const float> pano_features, Tensor<float>& terms) {
        check_features(pano_features);
        terms.resize(pair_terms_shape(pano_features.shape.n));
        for_chunks(pano_features.shape.n, [&](int n0, int nb) {
            pair_terms_impl(pano_features.batch(n0, nb), terms.view().batch(n0, nb));
        });
    }

    /// Correlation stage for P pairs (the query with each panorama): depth-wise correlation,
    /// R* (P, R, 7, 15) and R*↑ (P, R, 8, 18). `corr` may be null.
    void correlate(const QueryFeatures& q, tensor::View4<const float> pano_features,
                   Tensor<float>* corr, Tensor<float>& r_star, Tensor<float>& r_star_up) {
        check_features(pano_features);
        const int p = pano_features.shape.n;
        if (corr)
            corr->resize(pano_features.shape);
        r_star.resize(r_star_shape(p));
        r_star_up.resize(r_star_up_shape(p));
        for_chunks(p, [&](int n0, int nb) {
            correlate_impl(q, pano_features.batch(n0, nb),
                           corr ? corr->view().batch(n0, nb) : View4<float>{},
                           r_star.view().batch(n0, nb));
            resize_bilinear(r_star.view().batch(n0, nb), r_star_up.view().batch(n0, nb));
        });
    }

    /// Classification (after sigmoid, (P, 5040, 2)) and regression deltas (P, 5040, 4).
    void heads(const Tensor<float>& r_star_up, Tensor<float, 3>& cls, Tensor<float, 3>& reg) {
        const int p = r_star_up.shape4().n;
        cls.resize({std::size_t(p), std::size_t(anchor_count), 2});
        reg.resize({std::size_t(p), std::size_t(anchor_count), 4});
        for_chunks(p, [&](int n0, int nb) {
            head_impl(classification_, r_star_up.view().batch(n0, nb),
                      cls.data() + n0 * anchor_count * 2, true);
            head_impl(regression_, r_star_up.view().batch(n0, nb),
                      reg.data() + n0 * anchor_count * 4, false);
        });
    }

    /// Decodes regression deltas (P, 5040, 4) against the anchors into boxes (x1, y1, x2, y2).
    void decode_boxes(const Tensor<float, 3>& reg, Tensor<float, 3>& boxes) const {
        boxes.resize(reg.shape());
        const std::size_t p = reg.shape()[0];
        for (std::size_t i = 0; i < p * std::size_t(anchor_count); ++i) {
            const auto b = decode_box(anchors_[i % std::size_t(anchor_count)], reg.data() + 4 * i);
            std::copy(b.begin(), b.end(), boxes.data() + 4 * i);
        }
    }

    /// Viewport-mask logits (P, 1, 128, 256) from R* (pre-resize).
    void mask(const Tensor<float>& r_star, Tensor<float>& out) {
        const int p = r_star.shape4().n;
        out.resize(Shape4{p, 1, NetworkSizes::height, NetworkSizes::width});
        for_chunks(p, [&](int n0, int nb) {
            mask_impl(r_star.view().batch(n0, nb), out.view().batch(n0, nb));
        });
    }

    /// Pose branch on R*↑ of n selected pairs; `fov_rad` is the query's full horizontal FoV.
    void pose(const Tensor<float>& r_star_up, float fov_rad, PoseOutputs& out) {
        const int n = r_star_up.shape4().n;
        for (auto* t : {&out.pose_feat, &out.pose_in})
            t->resize({std::size_t(n), std::size_t(pose_dim)});
        out.delta_t.resize({std::size_t(n), 3});
        out.log_q.resize({std::size_t(n), 3});
        for_chunks(n, [&](int n0, int nb) {
            pose_impl(r_star_up.view().batch(n0, nb), fov_rad, out.pose_feat.data() + n0 * pose_dim,
                      out.pose_in.data() + n0 * pose_dim, out.delta_t.data() + n0 * 3,
                      out.log_q.data() + n0 * 3);
        });
    }

    /// Scores of P pairs: max over anchors of the class-1 probability. Runs only correlation,
    /// R*, its resize and the classification head's class-1 outputs (no mask, no regression),
    /// in batches. `terms` (pair_terms of the same panoramas) skips r3's convolution.
    void score(const QueryFeatures& q, tensor::View4<const float> pano_features,
               std::span<float> scores, const Tensor<float>* terms = nullptr) {
        check_features(pano_features);
        const int p = pano_features.shape.n;
        if (scores.size() != std::size_t(p))
            throw shape_error("score: " + std::to_string(scores.size()) + " outputs for " +
                              std::to_string(p) + " panoramas");
        if (terms)
            check_shape("pair terms", terms->shape4(), pair_terms_shape(p));
        for_chunks(p, [&](int n0, int nb) {
            const View4<const float> t = terms ? terms->view().batch(n0, nb) : View4<float>{};
            score_impl(q, pano_features.batch(n0, nb), scores.data() + n0, terms ? &t : nullptr);
        });
    }

    /// Shape of the features of `n` panoramas.
    [[nodiscard]] static constexpr Shape4 pano_feature_shape(int n) noexcept {
        return {n, corr_dim, NetworkSizes::feature_h, NetworkSizes::feature_w};
    }
    /// Shape of the pair terms of `n` panoramas.
    [[nodiscard]] static constexpr Shape4 pair_terms_shape(int n) noexcept {
        return {n, head.r_dim, NetworkSizes::feature_h, NetworkSizes::feature_w};
    }
    /// The 5040 anchors (x1, y1, x2, y2) in panorama pixels.
    [[nodiscard]] const std::vector<std::array<float, 4>>& anchors() const noexcept {
        return anchors_;
    }
    /// Floats held by the workspace.
    [[nodiscard]] std::size_t workspace_floats() const noexcept { return ws_.peak(); }
    /// How the convolutions multiply from now on: fp32 (the default, PyTorch parity) or
    /// bfloat16 operands with fp32 accumulation (tensor::GemmPrecision; fp32 where the build
    /// has no bf16 kernel).
    void set_precision(tensor::GemmPrecision p) noexcept { ws_.set_precision(p); }
    [[nodiscard]] tensor::GemmPrecision precision() const noexcept { return ws_.precision(); }
    [[nodiscard]] int max_batch() const noexcept { return max_batch_; }

  private:
    /// Shapes of the query's correlation feature F (`c` channels) and depth-wise kernel f̂.
    static constexpr Shape4 query_feature_shape(int c) noexcept {
        return {1, c, NetworkSizes::query_feature, NetworkSizes::query_feature};
    }
    static constexpr Shape4 query_kernel_shape() noexcept {
        return {1, corr_dim, NetworkSizes::query_kernel, NetworkSizes::query_kernel};
    }
    /// Shapes of R* of `n` panoramas and of R*↑, its resize to the heads' grid.
    static constexpr Shape4 r_star_shape(int n) noexcept {
        return {n, head.r_star_dim, NetworkSizes::feature_h, NetworkSizes::feature_w};
    }
    static constexpr Shape4 r_star_up_shape(int n) noexcept {
        return {n, head.r_star_dim, NetworkSizes::head_h, NetworkSizes::head_w};
    }

    using Net = typename backbone::network;

    void build() {
        constexpr int x1c = backbone::x1_channels, x2c = backbone::x2_channels;
        if constexpr (has_dim_adaption)
            dim_adaption_ = Conv2d(
                {.in_channels = x1c + x2c, .out_channels = corr_dim, .kernel = 1, .bias = true});
        embedding_conv_ =
            Conv2d({.in_channels = x2c, .out_channels = head.embed_dim, .kernel = 1, .bias = true});
        embedding_norm_ = BatchNorm2d(head.embed_dim, 1e-5f);
        int in = head.embed_dim;
        for (std::size_t i = 0; i < 4; ++i) {
            layout_convs_[i] = Conv2d({.in_channels = in,
                                       .out_channels = head.layout[i],
                                       .kernel = 3,
                                       .padding = 1,
                                       .bias = true});
            layout_bns_[i] = BatchNorm2d(head.layout[i], 1e-5f);
            in = head.layout[i];
        }
        for (auto& h : layout_heads_) {
            h.conv = Conv2d(
                {.in_channels = in, .out_channels = in, .kernel = 3, .padding = 1, .bias = true});
            h.bn = BatchNorm2d(in, 1e-5f);
        }
        layout_heads_[0].out =
            Conv2d({.in_channels = in, .out_channels = 6, .kernel = 1, .bias = true});
        layout_heads_[1].out =
            Conv2d({.in_channels = in, .out_channels = 3, .kernel = 1, .bias = true});

        f_conv1_ = ConvBlock(corr_dim, corr_dim, 0);
        f_conv2_ = ConvBlock(corr_dim, corr_dim, 0);
        r1_ = ConvBlock(corr_dim, head.r_dim, 1);
        r2_ = ConvBlock(corr_dim, head.r_dim, 1);
        r3_ = ConvBlock(corr_dim, head.r_dim, 1);
        r_star_ = ConvBlock(3 * head.r_dim, head.r_star_dim, 1);
        in = head.r_star_dim;
        for (std::size_t i = 0; i < 5; ++i) {
            mask_blocks_[i] = ConvBlock(in, head.mask[i], 1);
            in = head.mask[i];
        }
        seg_out_ =
            Conv2d({.in_channels = in, .out_channels = 1, .kernel = 3, .padding = 1, .bias = true});
        for (auto* h : {&classification_, &regression_}) {
            in = head.r_star_dim;
            for (auto& c : h->convs) {
                c = Conv2d({.in_channels = in,
                            .out_channels = head.head_features,
                            .kernel = 3,
                            .padding = 1,
                            .bias = true});
                in = head.head_features;
            }
        }
        classification_.output = Conv2d(
            {.in_channels = in, .out_channels = 35 * 2, .kernel = 3, .padding = 1, .bias = true});
        regression_.output = Conv2d(
            {.in_channels = in, .out_channels = 35 * 4, .kernel = 3, .padding = 1, .bias = true});
        in = head.r_star_dim;
        for (std::size_t i = 0; i < 3; ++i) {
            compress_[i] = Conv2d({.in_channels = in,
                                   .out_channels = head.compress[i],
                                   .kernel = 3,
                                   .padding = 1,
                                   .bias = true});
            in = head.compress[i];
        }
        mlp_[0] = Linear(pose_dim, head.mlp[0]);
        mlp_[1] = Linear(head.mlp[0], head.mlp[1]);
        mlp_[2] = Linear(head.mlp[1], head.mlp[2]);
        mlp_[3] = Linear(head.mlp[2], 3);
        mlp_[4] = Linear(head.mlp[2], 3);
    }

    void bind(const Weights& w) {
        const Weights qe = w["query_embedder"];
        backbone_.bind(qe);
        if constexpr (has_dim_adaption)
            dim_adaption_.bind(qe["dim_adaption"]);
        embedding_conv_.bind(qe["embedding"]["embedding_conv"]);
        embedding_norm_.bind(qe["embedding"]["embedding_norm"]);
        const Weights ld = w["layout_decoder"];
        for (int i = 0; i < 4; ++i) {
            layout_convs_[std::size_t(i)].bind(ld["decov_layers"][4 * i + 1]);
            layout_bns_[std::size_t(i)].bind(ld["decov_layers"][4 * i + 3]);
        }
        for (std::size_t i = 0; i < 2; ++i) {
            const Weights h = ld[i == 0 ? "semantic_head" : "layout_head"];
            layout_heads_[i].conv.bind(h[0]);
            layout_heads_[i].bn.bind(h[2]);
            layout_heads_[i].out.bind(h[3]);
        }
        pano_.bind(w["panorama_embedder"]);
        const Weights cm = w["bounding_box_decoder"]["correlation_model"];
        f_conv1_.bind(cm["f_conv1"]);
        f_conv2_.bind(cm["f_conv2"]);
        r1_.bind(cm["r1_conv"]);
        r2_.bind(cm["r2_conv"]);
        r3_.bind(cm["r3_conv"]);
        r_star_.bind(cm["r_star_conv"]);
        for (int i = 0; i < 5; ++i)
            mask_blocks_[std::size_t(i)].bind(cm["mask_decoder"]["block" + std::to_string(i + 1)]);
        seg_out_.bind(cm["mask_decoder"]["seg_out"]);
        for (auto [h, name] : {std::pair{&classification_, "classification"},
                               std::pair{&regression_, "regression"}}) {
            const Weights hw = w["bounding_box_decoder"][name];
            for (int i = 0; i < 4; ++i)
                h->convs[std::size_t(i)].bind(hw["conv" + std::to_string(i + 1)]);
            h->output.bind(hw["output"]);
        }
        score_output_ = classification_.output.output_subset(1, 2, 35);
        for (int i = 0; i < 3; ++i)
            compress_[std::size_t(i)].bind(w["pano_bb_compress"]["conv" + std::to_string(i + 1)]);
        const char* fc[] = {"fc1", "fc2", "fc3", "fc4_1", "fc4_2"};
        for (std::size_t i = 0; i < 5; ++i)
            mlp_[i].bind(w["pose_estimator_mlp"][fc[i]]);
    }

    /// Runs every stage on shape-only views at the largest batch, then allocates the peak.
    void plan() {
        const Shape4 img{1, 3, query_size, query_size};
        const Shape4 feats = pano_feature_shape(max_batch_);
        QueryFeatures none;
        query_impl({nullptr, img}, {nullptr, x1_shape(img)}, {nullptr, x2_shape(img)},
                   {nullptr, query_feature_shape(corr_dim)}, {nullptr, query_kernel_shape()},
                   nullptr, {nullptr, pair_terms_shape(1)});
        const Shape4 e = embedding_conv_.output_shape(x2_shape(img));
        layout_impl({nullptr, e}, {nullptr, {1, 9, query_size, query_size}});
        pano_.forward({nullptr, {max_batch_, 1, NetworkSizes::height, NetworkSizes::width}},
                      {nullptr, feats}, ws_);
        const Shape4 rs = r_star_shape(max_batch_);
        const Shape4 ru = r_star_up_shape(max_batch_);
        correlate_impl(none, {nullptr, feats}, {nullptr, feats}, {nullptr, rs});
        pair_terms_impl({nullptr, feats}, {nullptr, pair_terms_shape(max_batch_)});
        head_impl(classification_, {nullptr, ru}, nullptr, true);
        head_impl(regression_, {nullptr, ru}, nullptr, false);
        mask_impl({nullptr, rs},
                  {nullptr, {max_batch_, 1, NetworkSizes::height, NetworkSizes::width}});
        pose_impl({nullptr, ru}, 1.f, nullptr, nullptr, nullptr, nullptr);
        score_impl(none, {nullptr, feats}, nullptr);
        const View4<const float> terms{nullptr, pair_terms_shape(max_batch_)};
        score_impl(none, {nullptr, feats}, nullptr, &terms);
        ws_.commit();
    }

    template <class Fn> void for_chunks(int n, Fn&& fn) {
        for (int n0 = 0; n0 < n; n0 += max_batch_)
            fn(n0, std::min(max_batch_, n - n0));
    }

    static void check_shape(const char* what, Shape4 got, Shape4 want) {
        if (!(got == want))
            throw shape_error(std::string(what) + ": shape " + got.str() + ", expected " +
                              want.str() + " for the '" + std::string(Config::name) + "' network");
    }
    void check_features(tensor::View4<const float> f) const {
        check_shape("panorama features", f.shape, pano_feature_shape(f.shape.n));
    }

    [[nodiscard]] Shape4 x1_shape(Shape4 img) const { return backbone_.x1_shape(img); }
    [[nodiscard]] Shape4 x2_shape(Shape4 img) const { return backbone_.x2_shape(img); }

    void query_impl(View4<const float> image, View4<float> x1, View4<float> x2, View4<float> f,
                    View4<float> f_hat, float* f_tilde, View4<float> r3_query) {
        WorkspaceScope scope(ws_);
        backbone_.forward(image, x1, x2, ws_);
        constexpr int x1c = backbone::x1_channels, x2c = backbone::x2_channels;
        // F = dim_adaption([resize(x2), resize(x1)]): bilinear, align_corners=False, to 7×7.
        View4<float> cat = has_dim_adaption ? ws_.tensor(query_feature_shape(x1c + x2c)) : f;
        resize_bilinear(x2, cat.channels(0, x2c));
        resize_bilinear(x1, cat.channels(x2c, x1c));
        if constexpr (has_dim_adaption)
            dim_adaption_.forward(cat, f, ws_);
        auto t = ws_.tensor(f_conv1_.output_shape(f.shape));
        f_conv1_.forward(f, t, ws_);
        f_conv2_.forward(t, f_hat, ws_);
        global_average_pool(f, f_tilde);
        // r3_query = b3 − W3 ∗ (F̃ broadcast over the 7×15 pair map, zero-padded at its border).
        auto m = ws_.tensor(pano_feature_shape(1));
        if (!m.empty())
            for (int c = 0; c < corr_dim; ++c)
                std::fill_n(m.plane(0, c), m.shape.plane(), f_tilde[c]);
        conv2d(m, r3_query, r3_.conv.weight(), r3_.conv.spec(), {}, ws_);
        if (r3_query.empty())
            return;
        for (int c = 0; c < head.r_dim; ++c) {
            float* v = r3_query.plane(0, c);
            for (std::int64_t k = 0; k < r3_query.shape.plane(); ++k)
                v[k] = r3_.conv.bias()[c] - v[k];
        }
    }

    void layout_impl(View4<const float> e, View4<float> out) {
        WorkspaceScope scope(ws_);
        View4<const float> x = e;
        for (std::size_t i = 0; i < 4; ++i) {
            auto up = ws_.tensor({x.shape.n, x.shape.c, 2 * x.shape.h, 2 * x.shape.w});
            resize_bilinear(x, up);
            auto y = ws_.tensor(layout_convs_[i].output_shape(up.shape));
            layout_convs_[i].forward(up, y, ws_, Activation::relu, &layout_bns_[i]);
            x = y;
        }
        auto full = ws_.tensor({x.shape.n, x.shape.c, query_size, query_size});
        resize_bilinear(x, full);
        for (std::size_t i = 0; i < 2; ++i) {
            const auto& h = layout_heads_[i];
            WorkspaceScope inner(ws_);
            auto y = ws_.tensor(full.shape);
            h.conv.forward(full, y, ws_, Activation::relu, &h.bn);
            // Output order: [layout normals (3, tanh), semantic logits (6)].
            if (i == 0)
                h.out.forward(y, out.channels(3, 6), ws_);
            else
                h.out.forward(y, out.channels(0, 3), ws_, Activation::tanh);
        }
    }

    void pair_terms_impl(View4<const float> feats, View4<float> terms) {
        conv2d(feats, terms, r3_.conv.weight(), r3_.conv.spec(), {}, ws_);
    }

    /// R* of the pairs; with `terms` (W3 ∗ pano), r3 = BN(ELU(terms + r3_query)) needs no conv.
    void correlate_impl(const QueryFeatures& q, View4<const float> feats, View4<float> corr,
                        View4<float> r_star, const View4<const float>* terms = nullptr) {
        WorkspaceScope scope(ws_);
        const Shape4 s = feats.shape;
        const int r = head.r_dim;
        auto c = corr.shape == s ? corr : ws_.tensor(s);
        depthwise_conv2d(feats, c, q.f_hat.data(), 0, 3, 1, 1, {}, ws_);
        auto cat = ws_.tensor({s.n, 3 * r, s.h, s.w});
        auto tmp = ws_.tensor(s);
        // R* input order [r2 (pano · F̃), r3 (pano − F̃), r1 (correlation)].
        if (!tmp.empty())
            broadcast_channels(feats, q.f_tilde.data(), Broadcast::mul, tmp);
        r2_.forward(tmp, cat.channels(0, r), ws_);
        if (terms) {
            if (!cat.empty()) // r3_query is one map shared by every pair: batch stride 0
                pointwise(*terms, cat.channels(r, r),
                          {.residual = {q.r3_query.data(), terms->shape, 0},
                           .act = Activation::elu,
                           .scale = r3_.bn.scale(),
                           .shift = r3_.bn.shift()});
        } else {
            if (!tmp.empty())
                broadcast_channels(feats, q.f_tilde.data(), Broadcast::sub, tmp);
            r3_.forward(tmp, cat.channels(r, r), ws_);
        }
        r1_.forward(c, cat.channels(2 * r, r), ws_);
        r_star_.forward(cat, r_star, ws_);
    }

    struct Head {
        std::array<Conv2d, 4> convs;
        Conv2d output;
    };

    /// The four conv + ELU layers of a head on R*↑, in the caller's workspace scope.
    View4<const float> head_trunk(const Head& h, View4<const float> x) {
        const Shape4 s = x.shape;
        auto a = ws_.tensor({s.n, head.head_features, s.h, s.w});
        auto b = ws_.tensor({s.n, head.head_features, s.h, s.w});
        View4<const float> cur = x;
        for (std::size_t i = 0; i < 4; ++i) {
            auto dst = i % 2 == 0 ? a : b;
            h.convs[i].forward(cur, dst, ws_, Activation::elu);
            cur = dst;
        }
        return cur;
    }

    /// Head convs on R*↑; writes (n, 5040, k) with anchor index (y·18 + x)·35 + a.
    void head_impl(const Head& h, View4<const float> x, float* out, bool sigmoid) {
        WorkspaceScope scope(ws_);
        const Shape4 s = x.shape;
        const View4<const float> cur = head_trunk(h, x);
        auto o = ws_.tensor(h.output.output_shape(cur.shape));
        h.output.forward(cur, o, ws_, sigmoid ? Activation::sigmoid : Activation::none);
        if (!out)
            return;
        const int ch = o.shape.c, hw = int(o.shape.plane());
        for (int n = 0; n < s.n; ++n)
            for (int c = 0; c < ch; ++c) {
                const float* src = o.plane(n, c);
                float* dst = out + std::int64_t(n) * hw * ch + c;
                for (int p = 0; p < hw; ++p)
                    dst[std::int64_t(p) * ch] = src[p];
            }
    }

    void mask_impl(View4<const float> r_star, View4<float> out) {
        WorkspaceScope scope(ws_);
        View4<const float> x = r_star;
        for (std::size_t i = 0; i < 5; ++i) {
            if (i == 4) {
                auto up =
                    ws_.tensor({x.shape.n, x.shape.c, NetworkSizes::height, NetworkSizes::width});
                resize_nearest(x, up);
                x = up;
            }
            auto y = ws_.tensor(mask_blocks_[i].output_shape(x.shape));
            mask_blocks_[i].forward(x, y, ws_);
            x = y;
            if (i < 3) {
                auto up = ws_.tensor({x.shape.n, x.shape.c, 2 * x.shape.h, 2 * x.shape.w});
                resize_nearest(x, up);
                x = up;
            }
        }
        seg_out_.forward(x, out, ws_);
    }

    void pose_impl(View4<const float> r_up, float fov_rad, float* feat, float* pose_in,
                   float* delta_t, float* log_q) {
        WorkspaceScope scope(ws_);
        const int n = r_up.shape.n;
        View4<const float> x = r_up;
        View4<float> y;
        for (std::size_t i = 0; i < 3; ++i) {
            y = ws_.tensor(compress_[i].output_shape(x.shape));
            compress_[i].forward(x, y, ws_);
            if (i < 2) {
                // conv → MaxPool 2×2 → ELU (pool before activation, as the reference).
                const Pool2dSpec pool{.kernel = 2, .stride = 2};
                auto p = ws_.tensor(pool.output_shape(y.shape));
                pool2d(y, p, pool, PoolKind::max);
                y = p;
            }
            pointwise(y, y, {.act = Activation::elu});
            x = y;
        }
        float* h1 = ws_.alloc(std::size_t(n) * head.mlp[0]);
        float* h2 = ws_.alloc(std::size_t(n) * head.mlp[1]);
        float* h3 = ws_.alloc(std::size_t(n) * head.mlp[2]);
        if (!feat)
            return;
        std::copy_n(y.data, std::int64_t(n) * pose_dim, feat);
        for (int i = 0; i < n; ++i) {
            const float* v = feat + std::int64_t(i) * pose_dim;
            double ss = 0;
            for (int k = 0; k < pose_dim; ++k)
                ss += double(v[k]) * v[k];
            const float scale = fov_rad / std::max(float(std::sqrt(ss)), 1e-12f);
            for (int k = 0; k < pose_dim; ++k)
                pose_in[std::int64_t(i) * pose_dim + k] = v[k] * scale;
        }
        mlp_[0].forward(pose_in, h1, n, Activation::relu);
        mlp_[1].forward(h1, h2, n, Activation::relu);
        mlp_[2].forward(h2, h3, n, Activation::relu);
        mlp_[3].forward(h3, delta_t, n);
        mlp_[4].forward(h3, log_q, n);
    }

    /// Max class-1 probability per pair = sigmoid of the max class-1 logit (sigmoid is
    /// monotonic), so only the 35 class-1 output channels are computed.
    void score_impl(const QueryFeatures& q, View4<const float> feats, float* scores,
                    const View4<const float>* terms = nullptr) {
        WorkspaceScope scope(ws_);
        const int n = feats.shape.n;
        auto rs = ws_.tensor(r_star_shape(n));
        auto ru = ws_.tensor(r_star_up_shape(n));
        correlate_impl(q, feats, {}, rs, terms);
        resize_bilinear(rs, ru);
        const View4<const float> trunk = head_trunk(classification_, ru);
        auto logits = ws_.tensor(score_output_.output_shape(trunk.shape));
        score_output_.forward(trunk, logits, ws_);
        if (!scores)
            return;
        for (int i = 0; i < n; ++i) {
            const float* l = logits.sample(i);
            scores[i] = activate<Activation::sigmoid>(*std::max_element(l, l + logits.shape.chw()));
        }
    }

    struct LayoutHead {
        Conv2d conv;
        BatchNorm2d bn;
        Conv2d out;
    };

    Net backbone_;
    Conv2d dim_adaption_;
    Conv2d embedding_conv_;
    BatchNorm2d embedding_norm_;
    std::array<Conv2d, 4> layout_convs_;
    std::array<BatchNorm2d, 4> layout_bns_;
    std::array<LayoutHead, 2> layout_heads_; ///< semantic_head, layout_head
    PanoEncoder pano_;
    ConvBlock f_conv1_, f_conv2_, r1_, r2_, r3_, r_star_;
    std::array<ConvBlock, 5> mask_blocks_;
    Conv2d seg_out_;
    Head classification_, regression_;
    Conv2d score_output_; ///< the class-1 channels of classification_.output
    std::array<Conv2d, 3> compress_;
    std::array<Linear, 5> mlp_; ///< fc1, fc2, fc3, fc4_1 (translation), fc4_2 (rotation)
    std::vector<std::array<float, 4>> anchors_;
    int max_batch_;
    QueryNormalization query_normalization_ = QueryNormalization::imagenet;
    Workspace ws_;
};

} // namespace spvloc::nn
