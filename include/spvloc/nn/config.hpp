// SPDX-License-Identifier: Apache-2.0
/// @file Compile-time network configurations (docs/networks.md): query-backbone policies, head
/// widths, the presets paper, resnet18, mini, mini-deep, mini-wide and mini-q256, and their one
/// list (ShippedConfigs, dispatch).
#pragma once

#include <array>
#include <concepts>
#include <string>
#include <string_view>

#include <spvloc/core/error.hpp>
#include <spvloc/nn/backbones/densenet.hpp>
#include <spvloc/nn/backbones/efficientnet_v2_s.hpp>
#include <spvloc/nn/backbones/resnet.hpp>

namespace spvloc::nn {

/// Query-backbone policy: the EfficientNetV2-S cut of the paper.
struct EfficientNetV2S {
    static constexpr std::string_view name = "efficientnet_v2_s";
    static constexpr int x1_channels = EfficientNetV2SBackbone::x1_channels;
    static constexpr int x2_channels = EfficientNetV2SBackbone::x2_channels;
    using network = EfficientNetV2SBackbone;
    [[nodiscard]] static network make() { return {}; }
};

/// Query-backbone policy: a torchvision-layout BasicBlock ResNet of the given widths/depths.
template <ResNetSpec Spec> struct ResNetQuery {
    static constexpr std::string_view name = "resnet";
    static constexpr int x1_channels = Spec.widths[1];
    static constexpr int x2_channels = Spec.widths[3];
    using network = ResNetBackbone;
    [[nodiscard]] static network make() { return network(Spec); }
};

/// What the network needs from a query backbone: x1 at stride 8, x2 at stride 32.
template <class B>
concept QueryBackbone = requires(const typename B::network& net, tensor::Shape4 s) {
    { B::name } -> std::convertible_to<std::string_view>;
    { B::x1_channels } -> std::convertible_to<int>;
    { B::x2_channels } -> std::convertible_to<int>;
    { B::make() } -> std::same_as<typename B::network>;
    { net.x1_shape(s) } -> std::same_as<tensor::Shape4>;
    { net.x2_shape(s) } -> std::same_as<tensor::Shape4>;
}
&&(B::x1_channels > 0) && (B::x2_channels > 0);

/// Widths of everything after the backbones (docs/networks.md, one column per preset).
struct HeadSpec {
    int corr_dim;                ///< C: F, pano features, correlation
    int embed_dim;               ///< D: query embedding E (layout decoder input)
    std::array<int, 4> layout;   ///< layout decoder conv widths (last = head width)
    int r_dim;                   ///< r1/r2/r3 output channels
    int r_star_dim;              ///< R* channels
    std::array<int, 5> mask;     ///< mask decoder block1..block5 output channels
    int head_features;           ///< classification / regression feature size
    std::array<int, 3> compress; ///< pano_bb_compress conv1..conv3 channels
    std::array<int, 3> mlp;      ///< pose_estimator_mlp fc1..fc3 widths
};

/// Paper configuration: EfficientNetV2-S query, DenseNet-121 panorama, 640-d correlation.
struct PaperConfig {
    static constexpr std::string_view name = "paper";
    using query_backbone = EfficientNetV2S;
    static constexpr int query_size = 256;
    static constexpr DenseNetSpec pano{32, {6, 12, 24, 16}, 64, 4};
    static constexpr HeadSpec head{640,
                                   256,
                                   {128, 64, 32, 32},
                                   256,
                                   512,
                                   {256, 128, 64, 32, 16},
                                   256,
                                   {320, 160, 80},
                                   {1280, 640, 128}};
};

/// The paper's ablation with a ResNet-18 query backbone (128 + 512 = 640: no dim_adaption).
struct ResNet18Config {
    static constexpr std::string_view name = "resnet18";
    using query_backbone = ResNetQuery<ResNetSpec{{64, 128, 256, 512}, {2, 2, 2, 2}}>;
    static constexpr int query_size = 256;
    static constexpr DenseNetSpec pano = PaperConfig::pano;
    static constexpr HeadSpec head = PaperConfig::head;
};

/// The small shipped model: same graph, narrow backbones and heads, 128² queries.
struct MiniConfig {
    static constexpr std::string_view name = "mini";
    using query_backbone = ResNetQuery<ResNetSpec{{16, 32, 64, 128}, {1, 1, 1, 1}}>;
    static constexpr int query_size = 128;
    static constexpr DenseNetSpec pano{16, {2, 2, 2, 2}, 32, 2};
    static constexpr HeadSpec head{64, 64,           {32, 16, 8, 8}, 32, 64, {32, 16, 8, 8, 8},
                                   64, {48, 32, 16}, {256, 128, 64}};
};

/// The mini model with two residual blocks per query stage (the model issue's capacity lever),
/// grown from a mini file without changing its outputs (`python -m spvloc_train.grow`).
struct MiniDeepConfig {
    static constexpr std::string_view name = "mini-deep";
    using query_backbone = ResNetQuery<ResNetSpec{{16, 32, 64, 128}, {2, 2, 2, 2}}>;
    static constexpr int query_size = MiniConfig::query_size;
    static constexpr DenseNetSpec pano = MiniConfig::pano;
    static constexpr HeadSpec head = MiniConfig::head;
};

/// The mini model with a 128-channel correlation (F, panorama feature, correlation: the model
/// issue's width lever), grown from a mini file without changing its outputs
/// (`python -m spvloc_train.grow`).
struct MiniWideConfig {
    static constexpr std::string_view name = "mini-wide";
    using query_backbone = MiniConfig::query_backbone;
    static constexpr int query_size = MiniConfig::query_size;
    static constexpr DenseNetSpec pano = MiniConfig::pano;
    static constexpr HeadSpec head = [] {
        HeadSpec h = MiniConfig::head;
        h.corr_dim = 128;
        return h;
    }();
};

/// The mini model on 256² queries (the paper's query size; the model issue's query-size lever),
/// started from a mini file's tensors unchanged (`python -m spvloc_train.grow`).
struct MiniQ256Config {
    static constexpr std::string_view name = "mini-q256";
    using query_backbone = MiniConfig::query_backbone;
    static constexpr int query_size = 256;
    static constexpr DenseNetSpec pano = MiniConfig::pano;
    static constexpr HeadSpec head = MiniConfig::head;
};

/// Tensor sizes every configuration shares: the semantic panorama input, its feature map, the
/// heads' grid and the query's correlation feature and kernel.
struct NetworkSizes {
    static constexpr int height = 128, width = 256;
    static constexpr int feature_h = 7, feature_w = 15; ///< DenseNet output with stride-1 trans3
    /// R* resized by int(size · 1.2) (PANO_BB_EXTENSION_FACTOR) for the heads: 8×18.
    static constexpr int head_h = feature_h * 12 / 10, head_w = feature_w * 12 / 10;
    static constexpr int anchors = head_h * head_w * 35;
    static constexpr int query_feature = 7; ///< F is resized to 7×7
    /// f̂ = f_conv2(f_conv1(F)): two unpadded 3×3 convolutions take F's 7×7 to 3×3.
    static constexpr int query_kernel = query_feature - 4;
};
static_assert(NetworkSizes::head_h == 8 && NetworkSizes::head_w == 18 &&
              NetworkSizes::anchors == 5040 && NetworkSizes::query_kernel == 3);

/// A complete network configuration.
template <class C>
concept NetworkConfig = requires {
    { C::name } -> std::convertible_to<std::string_view>;
    { C::query_size } -> std::convertible_to<int>;
    { C::pano } -> std::convertible_to<DenseNetSpec>;
    { C::head } -> std::convertible_to<HeadSpec>;
}
&&QueryBackbone<typename C::query_backbone> && (C::query_size % 32 == 0) && (C::head.r_dim > 0) &&
    (C::head.corr_dim > 0);

/// A list of configurations (types only).
template <NetworkConfig... C> struct ConfigList {};

/// The shipped configurations, in one place: every name-to-type switch (dispatch) and every
/// list of names (shipped_config_names) is made from it.
using ShippedConfigs = ConfigList<PaperConfig, ResNet18Config, MiniConfig, MiniDeepConfig,
                                  MiniWideConfig, MiniQ256Config>;

/// The shipped configurations' names, "paper, resnet18, mini, mini-deep, mini-wide, mini-q256".
[[nodiscard]] inline std::string shipped_config_names() {
    return []<class... C>(ConfigList<C...>) {
        std::string out;
        ((out += (out.empty() ? "" : ", ") + std::string(C::name)), ...);
        return out;
    }(ShippedConfigs{});
}

/// Whether `name` names a shipped configuration.
[[nodiscard]] constexpr bool is_shipped_config(std::string_view name) {
    return []<class... C>(ConfigList<C...>, std::string_view n) {
        return ((n == C::name) || ...);
    }(ShippedConfigs{}, name);
}

namespace detail {
template <class Fn, class First, class... Rest>
decltype(auto) dispatch_in(ConfigList<First, Rest...>, std::string_view name, Fn& fn,
                           const std::string& what) {
    if (name == First::name)
        return fn.template operator()<First>();
    if constexpr (sizeof...(Rest) > 0)
        return dispatch_in(ConfigList<Rest...>{}, name, fn, what);
    else
        throw config_error(what + " '" + std::string(name) + "' is not one of " +
                           shipped_config_names());
}
} // namespace detail

/// Calls `fn.template operator()<Config>()` with the shipped configuration named `name` and
/// returns its result (the same type for every configuration). Throws config_error "`what`
/// 'name' is not one of paper, resnet18, mini, mini-deep, mini-wide, mini-q256" for another name.
template <class Fn>
decltype(auto) dispatch(std::string_view name, Fn&& fn, const std::string& what = "configuration") {
    return detail::dispatch_in(ShippedConfigs{}, name, fn, what);
}

} // namespace spvloc::nn
