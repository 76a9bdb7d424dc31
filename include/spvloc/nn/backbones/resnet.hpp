// SPDX-License-Identifier: Apache-2.0
/// @file torchvision-layout ResNet with BasicBlocks (ResNet-18 and the mini config's small
/// variant), cut as SPVLoc's query encoder: `layers_1` = children[:6] (conv1, bn1, relu, maxpool,
/// layer1, layer2; stride 8) and `layers` = layer3, layer4 (stride 32).
#pragma once

#include <array>
#include <vector>

#include <spvloc/nn/layers.hpp>

namespace spvloc::nn {

/// Widths and depths of a BasicBlock ResNet (a structural type, usable as an NTTP).
struct ResNetSpec {
    std::array<int, 4> widths{64, 128, 256, 512};
    std::array<int, 4> blocks{2, 2, 2, 2};
    friend constexpr bool operator==(const ResNetSpec&, const ResNetSpec&) = default;
};

/// torchvision BasicBlock: conv1 3×3 (stride) → bn1 → ReLU → conv2 3×3 → bn2, + identity or
/// downsample (1×1 stride conv `downsample.0` + BN `downsample.1`), ReLU. BNs are folded.
class BasicBlock {
  public:
    BasicBlock() = default;
    BasicBlock(int in, int out, int stride)
        : conv1_(Conv2dSpec{
              .in_channels = in, .out_channels = out, .kernel = 3, .stride = stride, .padding = 1}),
          conv2_(Conv2dSpec{.in_channels = out, .out_channels = out, .kernel = 3, .padding = 1}),
          bn1_(out, 1e-5f), bn2_(out, 1e-5f), downsample_(stride != 1 || in != out) {
        if (downsample_) {
            down_ = Conv2d(
                Conv2dSpec{.in_channels = in, .out_channels = out, .kernel = 1, .stride = stride});
            down_bn_ = BatchNorm2d(out, 1e-5f);
        }
    }
    void bind(const Weights& w) {
        conv1_.bind(w["conv1"]);
        bn1_.bind(w["bn1"]);
        conv1_.fold(bn1_);
        conv2_.bind(w["conv2"]);
        bn2_.bind(w["bn2"]);
        conv2_.fold(bn2_);
        if (downsample_) {
            down_.bind(w["downsample"][0]);
            down_bn_.bind(w["downsample"][1]);
            down_.fold(down_bn_);
        }
    }
    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept {
        return conv2_.output_shape(conv1_.output_shape(in));
    }
    void forward(View4<const float> in, View4<float> out, Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        auto mid = ws.tensor(conv1_.output_shape(in.shape));
        conv1_.forward(in, mid, ws, Activation::relu);
        View4<const float> identity = in;
        if (downsample_) {
            auto d = ws.tensor(down_.output_shape(in.shape));
            down_.forward(in, d, ws);
            identity = d;
        }
        conv2_.forward(mid, out, ws, Activation::relu, nullptr, identity);
    }

  private:
    Conv2d conv1_, conv2_;
    BatchNorm2d bn1_, bn2_;
    bool downsample_ = false;
    Conv2d down_;
    BatchNorm2d down_bn_;
};

/// BasicBlock ResNet query backbone. x1 = layer2 output (widths[1] ch, stride 8),
/// x2 = layer4 output (widths[3] ch, stride 32).
class ResNetBackbone {
  public:
    explicit ResNetBackbone(const ResNetSpec& spec)
        : stem_(Conv2dSpec{.in_channels = 3,
                           .out_channels = spec.widths[0],
                           .kernel = 7,
                           .stride = 2,
                           .padding = 3},
                Activation::relu, 1e-5f) {
        int in = spec.widths[0];
        for (std::size_t l = 0; l < 4; ++l) {
            for (int b = 0; b < spec.blocks[l]; ++b) {
                const int stride = (l > 0 && b == 0) ? 2 : 1;
                layers_[l].emplace_back(in, spec.widths[l], stride);
                in = spec.widths[l];
            }
        }
    }

    void bind(const Weights& w) {
        // ConvBnAct binds `<p>.0` / `<p>.1`; the stem's conv1 and bn1 are layers_1.0 and .1.
        stem_.bind(w["layers_1"]);
        for (std::size_t l = 0; l < 4; ++l) {
            const Weights lw = l < 2 ? w["layers_1"][int(l) + 4] : w["layers"][int(l) - 2];
            for (std::size_t b = 0; b < layers_[l].size(); ++b)
                layers_[l][b].bind(lw[int(b)]);
        }
    }

    [[nodiscard]] Shape4 layer_shape(Shape4 in, std::size_t last_layer) const noexcept {
        in = pool_.output_shape(stem_.output_shape(in));
        for (std::size_t l = 0; l <= last_layer; ++l)
            for (const auto& b : layers_[l])
                in = b.output_shape(in);
        return in;
    }
    [[nodiscard]] Shape4 x1_shape(Shape4 in) const noexcept { return layer_shape(in, 1); }
    [[nodiscard]] Shape4 x2_shape(Shape4 in) const noexcept { return layer_shape(in, 3); }

    void forward(View4<const float> image, View4<float> x1, View4<float> x2,
                 Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        auto s = ws.tensor(stem_.output_shape(image.shape));
        stem_.forward(image, s, ws);
        auto p = ws.tensor(pool_.output_shape(s.shape));
        pool2d(s, p, pool_, PoolKind::max);
        View4<const float> cur = p;
        for (std::size_t l = 0; l < 4; ++l)
            for (std::size_t b = 0; b < layers_[l].size(); ++b) {
                const bool last = b + 1 == layers_[l].size();
                const auto shape = layers_[l][b].output_shape(cur.shape);
                auto y = (last && l == 1) ? x1 : (last && l == 3) ? x2 : ws.tensor(shape);
                layers_[l][b].forward(cur, y, ws);
                cur = y;
            }
    }

  private:
    ConvBnAct stem_;
    Pool2dSpec pool_{.kernel = 3, .stride = 2, .padding = 1};
    std::array<std::vector<BasicBlock>, 4> layers_;
};

} // namespace spvloc::nn
