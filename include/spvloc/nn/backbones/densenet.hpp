// SPDX-License-Identifier: Apache-2.0
/// @file SPVLoc's modified DenseNet panorama encoder (`PanoFeatExtract`): a biased 1-channel
/// conv0 (`backdense_0.0`), torchvision DenseNet features (`backdense_1.0..10`) with
/// transition3 pooling 2×2 stride 1 and no ReLU after norm5, then `c1` 1×1 → ELU → `n1` BN.
#pragma once

#include <array>
#include <vector>

#include <spvloc/nn/layers.hpp>

namespace spvloc::nn {

/// DenseNet hyper-parameters (torchvision names; a structural type).
struct DenseNetSpec {
    int growth = 32;
    std::array<int, 4> blocks{6, 12, 24, 16};
    int init_features = 64;
    int bn_size = 4;
    friend constexpr bool operator==(const DenseNetSpec&, const DenseNetSpec&) = default;
    /// Channels after denseblock `b` (0-based), before its transition.
    [[nodiscard]] constexpr int block_out(int b) const noexcept {
        int c = init_features;
        for (int i = 0; i <= b; ++i) {
            c += blocks[std::size_t(i)] * growth;
            if (i < b)
                c /= 2;
        }
        return c;
    }
    /// Channels of norm5 (the encoder's backbone output).
    [[nodiscard]] constexpr int out_channels() const noexcept { return block_out(3); }
};

/// torchvision _DenseLayer: norm1 → ReLU → conv1 1×1 → norm2 → ReLU → conv2 3×3; norm2 is
/// folded into conv1 (conv → BN), norm1 stays a separate pass (it precedes its conv).
class DenseLayer {
  public:
    DenseLayer() = default;
    DenseLayer(int in, const DenseNetSpec& s)
        : norm1_(in, 1e-5f),
          conv1_(Conv2dSpec{.in_channels = in, .out_channels = s.bn_size * s.growth, .kernel = 1}),
          norm2_(s.bn_size * s.growth, 1e-5f),
          conv2_(Conv2dSpec{.in_channels = s.bn_size * s.growth,
                            .out_channels = s.growth,
                            .kernel = 3,
                            .padding = 1}) {}
    void bind(const Weights& w) {
        norm1_.bind(w["norm1"]);
        conv1_.bind(w["conv1"]);
        norm2_.bind(w["norm2"]);
        conv1_.fold(norm2_);
        conv2_.bind(w["conv2"]);
    }
    /// Reads `in` (all previous features), writes `growth` channels into `out`.
    void forward(View4<const float> in, View4<float> out, Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        auto a = ws.tensor(in.shape);
        norm1_.forward(in, a, Activation::relu);
        auto b = ws.tensor(conv1_.output_shape(in.shape));
        conv1_.forward(a, b, ws, Activation::relu);
        conv2_.forward(b, out, ws);
    }

  private:
    BatchNorm2d norm1_;
    Conv2d conv1_;
    BatchNorm2d norm2_;
    Conv2d conv2_;
};

/// torchvision _Transition: norm → ReLU → conv 1×1 (C → C/2) → AvgPool(2, stride).
/// The 1×1 conv and the average pool are both linear and commute, so the pool runs first on
/// the activations (4× fewer multiply-adds for stride 2; identical up to rounding).
class Transition {
  public:
    Transition() = default;
    Transition(int in, int pool_stride)
        : norm_(in, 1e-5f),
          conv_(Conv2dSpec{.in_channels = in, .out_channels = in / 2, .kernel = 1}),
          pool_{.kernel = 2, .stride = pool_stride} {}
    void bind(const Weights& w) {
        norm_.bind(w["norm"]);
        conv_.bind(w["conv"]);
    }
    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept {
        return conv_.output_shape(pool_.output_shape(in));
    }
    void forward(View4<const float> in, View4<float> out, Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        auto a = ws.tensor(in.shape);
        norm_.forward(in, a, Activation::relu);
        auto p = ws.tensor(pool_.output_shape(in.shape));
        pool2d(a, p, pool_, PoolKind::average);
        conv_.forward(p, out, ws);
    }

  private:
    BatchNorm2d norm_;
    Conv2d conv_;
    Pool2dSpec pool_{};
};

/// The panorama encoder, input (P, 1, H, W) class ids as floats, output (P, C, H/16−1, W/16−1).
class PanoEncoder {
  public:
    PanoEncoder(const DenseNetSpec& s, int out_channels)
        : spec_(s), conv0_(Conv2dSpec{.in_channels = 1,
                                      .out_channels = s.init_features,
                                      .kernel = 7,
                                      .stride = 2,
                                      .padding = 3,
                                      .bias = true}),
          norm0_(s.init_features, 1e-5f), norm5_(s.out_channels(), 1e-5f),
          c1_(Conv2dSpec{.in_channels = s.out_channels(),
                         .out_channels = out_channels,
                         .kernel = 1,
                         .bias = true}),
          n1_(out_channels, 1e-5f) {
        int c = s.init_features;
        for (std::size_t b = 0; b < 4; ++b) {
            for (int l = 0; l < s.blocks[b]; ++l)
                layers_[b].emplace_back(c + l * s.growth, s);
            c += s.blocks[b] * s.growth;
            if (b < 3) {
                transitions_[b] = Transition(c, b == 2 ? 1 : 2);
                c /= 2;
            }
        }
    }

    /// Binds `backdense_0`, `backdense_1`, `c1`, `n1` under the given prefix
    /// (`panorama_embedder`).
    void bind(const Weights& w) {
        conv0_.bind(w["backdense_0"][0]);
        const Weights f = w["backdense_1"];
        norm0_.bind(f[0]);
        for (std::size_t b = 0; b < 4; ++b) {
            const Weights block = f[3 + 2 * int(b)];
            for (std::size_t l = 0; l < layers_[b].size(); ++l)
                layers_[b][l].bind(block["denselayer" + std::to_string(l + 1)]);
            if (b < 3)
                transitions_[b].bind(f[4 + 2 * int(b)]);
        }
        norm5_.bind(f[10]);
        c1_.bind(w["c1"]);
        n1_.bind(w["n1"]);
    }

    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept {
        Shape4 s = pool0_.output_shape(conv0_.output_shape(in));
        for (std::size_t b = 0; b < 3; ++b)
            s = transitions_[b].output_shape({s.n, spec_.block_out(int(b)), s.h, s.w});
        return {in.n, c1_.spec().out_channels, s.h, s.w};
    }

    void forward(View4<const float> pano, View4<float> out, Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        auto x0 = ws.tensor(conv0_.output_shape(pano.shape));
        conv0_.forward(pano, x0, ws);
        norm0_.forward(x0, x0, Activation::relu);
        Shape4 s = pool0_.output_shape(x0.shape);
        // Each dense block works in one buffer holding all of its concatenated features.
        auto buf = ws.tensor({s.n, spec_.block_out(0), s.h, s.w});
        pool2d(x0, buf.channels(0, spec_.init_features), pool0_, PoolKind::max);
        int c = spec_.init_features;
        for (std::size_t b = 0; b < 4; ++b) {
            for (const auto& layer : layers_[b]) {
                layer.forward(buf.channels(0, c), buf.channels(c, spec_.growth), ws);
                c += spec_.growth;
            }
            if (b == 3)
                break;
            const Shape4 ts = transitions_[b].output_shape(buf.shape);
            auto next = ws.tensor({ts.n, spec_.block_out(int(b) + 1), ts.h, ts.w});
            transitions_[b].forward(buf, next.channels(0, ts.c), ws);
            buf = next;
            c = ts.c;
        }
        norm5_.forward(buf, buf);
        c1_.forward(buf, out, ws, Activation::elu, &n1_);
    }

  private:
    DenseNetSpec spec_;
    Conv2d conv0_;
    BatchNorm2d norm0_;
    Pool2dSpec pool0_{.kernel = 3, .stride = 2, .padding = 1};
    std::array<std::vector<DenseLayer>, 4> layers_;
    std::array<Transition, 3> transitions_;
    BatchNorm2d norm5_;
    Conv2d c1_;
    BatchNorm2d n1_;
};

} // namespace spvloc::nn
