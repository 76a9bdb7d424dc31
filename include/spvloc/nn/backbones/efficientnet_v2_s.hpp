// SPDX-License-Identifier: Apache-2.0
/// @file torchvision's EfficientNetV2-S `features`, cut as SPVLoc's query encoder does:
/// `layers_1` = features[0:4] (stride 8, 64 ch) and `layers` = features[4:8] (stride 32, 1280 ch).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <spvloc/nn/layers.hpp>

namespace spvloc::nn {

/// One stage of torchvision's EfficientNetV2 (`_efficientnet_conf`).
struct EfficientStageSpec {
    bool fused;  ///< FusedMBConv (true) or MBConv + SE (false)
    int expand;  ///< expansion ratio
    int stride;  ///< stride of the first block
    int in, out; ///< channels
    int layers;  ///< number of blocks
};

/// EfficientNetV2-S stages 1–6 (features[1..6]); features[0] is the 3→24 stem, features[7] the
/// 256→1280 head conv.
inline constexpr std::array<EfficientStageSpec, 6> efficientnet_v2_s_stages{{
    {true, 1, 1, 24, 24, 2},
    {true, 4, 2, 24, 48, 4},
    {true, 4, 2, 48, 64, 4},
    {false, 4, 2, 64, 128, 6},
    {false, 6, 1, 128, 160, 9},
    {false, 6, 2, 160, 256, 15},
}};

/// FusedMBConv or MBConv block of EfficientNetV2 (stochastic depth is the identity at inference).
class EfficientBlock {
  public:
    EfficientBlock() = default;
    EfficientBlock(const EfficientStageSpec& s, int in, int stride) : fused_(s.fused) {
        constexpr float eps = 1e-3f;
        const int out = s.out, mid = in * s.expand;
        residual_ = stride == 1 && in == out;
        auto conv = [](int i, int o, int k, int st, int groups) {
            return Conv2dSpec{.in_channels = i,
                              .out_channels = o,
                              .kernel = k,
                              .stride = st,
                              .padding = (k - 1) / 2,
                              .groups = groups};
        };
        if (fused_) {
            if (s.expand == 1) {
                layers_.emplace_back(conv(in, out, 3, stride, 1), Activation::silu, eps);
            } else {
                layers_.emplace_back(conv(in, mid, 3, stride, 1), Activation::silu, eps);
                layers_.emplace_back(conv(mid, out, 1, 1, 1), Activation::none, eps);
            }
        } else {
            layers_.emplace_back(conv(in, mid, 1, 1, 1), Activation::silu, eps);
            layers_.emplace_back(conv(mid, mid, 3, stride, mid), Activation::silu, eps);
            layers_.emplace_back(conv(mid, out, 1, 1, 1), Activation::none, eps);
            se_ = SqueezeExcitation(mid, std::max(1, in / 4));
        }
    }

    /// Keys `block.{0,1,...}` as torchvision numbers them (the SE is block.2 in MBConv).
    void bind(const Weights& w) {
        const Weights b = w["block"];
        if (fused_) {
            for (std::size_t i = 0; i < layers_.size(); ++i)
                layers_[i].bind(b[int(i)]);
        } else {
            layers_[0].bind(b[0]);
            layers_[1].bind(b[1]);
            se_.bind(b[2]);
            layers_[2].bind(b[3]);
        }
    }
    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept {
        for (const auto& l : layers_)
            in = l.output_shape(in);
        return in;
    }
    void forward(View4<const float> in, View4<float> out, Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        View4<const float> x = in;
        for (std::size_t i = 0; i + 1 < layers_.size(); ++i) {
            auto y = ws.tensor(layers_[i].output_shape(x.shape));
            layers_[i].forward(x, y, ws);
            if (!fused_ && i == 1)
                se_.forward(y, ws);
            x = y;
        }
        layers_.back().forward(x, out, ws, residual_ ? in : View4<const float>{});
    }

  private:
    bool fused_ = true;
    bool residual_ = false;
    std::vector<ConvBnAct> layers_;
    SqueezeExcitation se_;
};

/// A torchvision Sequential of blocks (one EfficientNet stage).
class EfficientStage {
  public:
    EfficientStage() = default;
    explicit EfficientStage(const EfficientStageSpec& s) {
        for (int i = 0; i < s.layers; ++i)
            blocks_.emplace_back(s, i == 0 ? s.in : s.out, i == 0 ? s.stride : 1);
    }
    void bind(const Weights& w) {
        for (std::size_t i = 0; i < blocks_.size(); ++i)
            blocks_[i].bind(w[int(i)]);
    }
    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept {
        for (const auto& b : blocks_)
            in = b.output_shape(in);
        return in;
    }
    void forward(View4<const float> in, View4<float> out, Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        View4<const float> x = in;
        for (std::size_t i = 0; i < blocks_.size(); ++i) {
            const auto shape = blocks_[i].output_shape(x.shape);
            auto y = i + 1 == blocks_.size() ? out : ws.tensor(shape);
            blocks_[i].forward(x, y, ws);
            x = y;
        }
    }

  private:
    std::vector<EfficientBlock> blocks_;
};

/// The EfficientNetV2-S query backbone: forward gives x1 (64 ch, stride 8) and x2 (1280 ch,
/// stride 32). Binds `layers_1.{0..3}` and `layers.{0..3}` under the given prefix.
class EfficientNetV2SBackbone {
  public:
    static constexpr int x1_channels = 64;
    static constexpr int x2_channels = 1280;

    EfficientNetV2SBackbone()
        : stem_(
              Conv2dSpec{
                  .in_channels = 3, .out_channels = 24, .kernel = 3, .stride = 2, .padding = 1},
              Activation::silu, 1e-3f),
          head_(Conv2dSpec{.in_channels = 256, .out_channels = 1280, .kernel = 1}, Activation::silu,
                1e-3f) {
        for (std::size_t i = 0; i < stages_.size(); ++i)
            stages_[i] = EfficientStage(efficientnet_v2_s_stages[i]);
    }

    void bind(const Weights& w) {
        stem_.bind(w["layers_1"][0]);
        for (int i = 0; i < 3; ++i)
            stages_[std::size_t(i)].bind(w["layers_1"][i + 1]);
        for (int i = 3; i < 6; ++i)
            stages_[std::size_t(i)].bind(w["layers"][i - 3]);
        head_.bind(w["layers"][3]);
    }

    [[nodiscard]] Shape4 x1_shape(Shape4 in) const noexcept {
        in = stem_.output_shape(in);
        for (int i = 0; i < 3; ++i)
            in = stages_[std::size_t(i)].output_shape(in);
        return in;
    }
    [[nodiscard]] Shape4 x2_shape(Shape4 in) const noexcept {
        in = x1_shape(in);
        for (int i = 3; i < 6; ++i)
            in = stages_[std::size_t(i)].output_shape(in);
        return head_.output_shape(in);
    }

    void forward(View4<const float> image, View4<float> x1, View4<float> x2,
                 Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        auto x = ws.tensor(stem_.output_shape(image.shape));
        stem_.forward(image, x, ws);
        View4<const float> cur = x;
        for (int i = 0; i < 6; ++i) {
            const auto& st = stages_[std::size_t(i)];
            auto y = i == 2 ? x1 : ws.tensor(st.output_shape(cur.shape));
            st.forward(cur, y, ws);
            cur = y;
        }
        head_.forward(cur, x2, ws);
    }

  private:
    ConvBnAct stem_;
    std::array<EfficientStage, 6> stages_;
    ConvBnAct head_;
};

} // namespace spvloc::nn
