// SPDX-License-Identifier: Apache-2.0
/// @file Parity check of one network configuration against the PyTorch model's stage outputs
/// (python/tools/make_parity.py; files found through SPVLOC_PARITY_DIR).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/io/safetensors.hpp>
#include <spvloc/nn/network.hpp>

namespace spvloc::testing {

/// Relative L2 error ||ours − ref|| / ||ref|| and the max-abs error of one stage; prints both.
inline double check_stage(const std::string& config, const std::string& stage,
                          std::span<const float> ours, const tensor::WeightView& ref,
                          double tolerance = 1e-4) {
    REQUIRE_MESSAGE(ours.size() == ref.data.size(),
                    stage << ": " << ours.size() << " values, reference has " << ref.data.size());
    double diff = 0, norm = 0, max_abs = 0;
    for (std::size_t i = 0; i < ours.size(); ++i) {
        const double d = double(ours[i]) - double(ref.data[i]);
        diff += d * d;
        norm += double(ref.data[i]) * ref.data[i];
        max_abs = std::max(max_abs, std::abs(d));
    }
    const double rel = std::sqrt(diff) / std::max(std::sqrt(norm), 1e-30);
    MESSAGE(config << " " << stage << ": rel " << rel << ", max-abs " << max_abs);
    CHECK_MESSAGE(rel <= tolerance, config << " " << stage << " relative error " << rel);
    return rel;
}

/// The reference tensor `name` of the io file, as an NCHW view (missing dims are 1).
inline tensor::View4<const float> as_view(const tensor::WeightView& w) {
    int d[4] = {1, 1, 1, 1};
    const std::size_t r = w.shape.size();
    for (std::size_t i = 0; i < r && i < 4; ++i)
        d[4 - r + i] = int(w.shape[i]);
    return {w.data.data(), {d[0], d[1], d[2], d[3]}};
}

/// Runs every stage of configuration `Config` in `precision` and compares it with the
/// reference, each stage within `tolerance` (relative L2). Returns the largest stage error.
template <class Config>
double run_parity(tensor::GemmPrecision precision = tensor::GemmPrecision::fp32,
                  double tolerance = 1e-4) {
    const char* dir = std::getenv("SPVLOC_PARITY_DIR");
    REQUIRE_MESSAGE(dir != nullptr, "SPVLOC_PARITY_DIR is not set (run through ctest)");
    const std::string config(Config::name);
    const auto base = std::filesystem::path(dir);
    REQUIRE_MESSAGE(std::filesystem::exists(base / (config + ".safetensors")),
                    "missing parity weights " << (base / (config + ".safetensors")).string());
    const io::SafeTensors weights(base / (config + ".safetensors"));
    const io::SafeTensors ref(base / (config + "_io.safetensors"));
    auto get = [&](const std::string& key) {
        const auto t = ref.find(key);
        REQUIRE_MESSAGE(t.has_value(), "reference stage '" << key << "' is missing");
        return *t;
    };

    nn::SpvlocNetwork<Config> net(weights, 8); // batches of 8: the pair stage's widest paths
    net.set_precision(precision);
    const std::string name =
        std::string(Config::name) + " " + tensor::gemm_precision_name(precision);
    double worst = 0;
    const auto check = [&](const std::string& stage, std::span<const float> ours,
                           const tensor::WeightView& reference) {
        worst = std::max(worst, check_stage(name, stage, ours, reference, tolerance));
    };
    nn::QueryFeatures q;
    net.encode_query(as_view(get("query")), q);
    check("x1", q.x1.span(), get("x1"));
    check("x2", q.x2.span(), get("x2"));
    check("F", q.F.span(), get("F"));
    check("f_hat", q.f_hat.span(), get("f_hat"));
    check("f_tilde", q.f_tilde.span(), get("f_tilde"));

    tensor::Tensor<float> e, layout;
    net.embed(q, e);
    check("E", e.span(), get("E"));
    net.decode_layout(e, layout);
    check("layout", layout.span(), get("layout"));

    tensor::Tensor<float> feats;
    net.encode_panoramas(as_view(get("pano")), feats);
    check("pano_feat", feats.span(), get("pano_feat"));

    // Later stages start from the reference's inputs so that each stage is judged on its own.
    tensor::Tensor<float> corr, r_star, r_star_up;
    net.correlate(q, as_view(get("pano_feat")), &corr, r_star, r_star_up);
    check("corr", corr.span(), get("corr"));
    check("r_star", r_star.span(), get("r_star"));
    check("r_star_up", r_star_up.span(), get("r_star_up"));

    tensor::Tensor<float> ref_r_star(as_view(get("r_star")).shape);
    std::copy_n(get("r_star").data.data(), ref_r_star.size(), ref_r_star.data());
    tensor::Tensor<float> ref_r_up(as_view(get("r_star_up")).shape);
    std::copy_n(get("r_star_up").data.data(), ref_r_up.size(), ref_r_up.data());

    tensor::Tensor<float, 3> cls, reg, boxes;
    net.heads(ref_r_up, cls, reg);
    check("cls", cls.span(), get("cls"));
    check("reg", reg.span(), get("reg"));
    net.decode_boxes(reg, boxes);
    check("boxes", boxes.span(), get("boxes"));

    std::vector<float> scores(std::size_t(feats.shape4().n));
    net.score(q, as_view(get("pano_feat")), scores);
    check("score", scores, get("score"));
    // The cached path (r3's panorama part precomputed) gives the same scores.
    tensor::Tensor<float> terms;
    net.pair_terms(as_view(get("pano_feat")), terms);
    net.score(q, as_view(get("pano_feat")), scores, &terms);
    check("score (cached pair terms)", scores, get("score"));
    // The references repeated to a batch of 8 pairs, the localizer's batch, where the pair
    // stage's products are widest (Winograd F(4×4) in AVX-512 fp32 builds): the same scores.
    {
        const auto pano_feat = as_view(get("pano_feat"));
        const auto plane = std::size_t(pano_feat.shape.numel() / pano_feat.shape.n);
        tensor::Tensor<float> batch(
            tensor::Shape4{8, pano_feat.shape.c, pano_feat.shape.h, pano_feat.shape.w});
        std::vector<float> expected(8), batch_scores(8);
        const auto reference_scores = get("score").data;
        for (std::size_t i = 0; i < 8; ++i) {
            const std::size_t k = i % std::size_t(pano_feat.shape.n);
            std::copy_n(pano_feat.data + k * plane, plane, batch.data() + i * plane);
            expected[i] = reference_scores[k];
        }
        net.score(q, std::as_const(batch).view(), batch_scores);
        const std::int64_t shape[] = {8};
        check("score (a batch of 8)", batch_scores, {expected, shape});
    }

    tensor::Tensor<float> mask;
    net.mask(ref_r_star, mask);
    check("mask", mask.span(), get("mask"));

    nn::PoseOutputs pose;
    net.pose(ref_r_up, get("fov").data[0], pose);
    check("pose_feat", pose.pose_feat.span(), get("pose_feat"));
    check("pose_in", pose.pose_in.span(), get("pose_in"));
    check("delta_t", pose.delta_t.span(), get("delta_t"));
    check("log_q", pose.log_q.span(), get("log_q"));
    return worst;
}

} // namespace spvloc::testing
