// SPDX-License-Identifier: Apache-2.0
/// @file Layers with weights, named and laid out as their torch.nn counterparts: Conv2d,
/// BatchNorm2d, Linear, SPVLoc's ConvBlock and torchvision's SqueezeExcitation.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <spvloc/nn/ops/conv2d.hpp>
#include <spvloc/nn/ops/pointwise.hpp>
#include <spvloc/nn/ops/pool.hpp>
#include <spvloc/nn/weights.hpp>
#include <spvloc/nn/workspace.hpp>
#include <spvloc/tensor/gemm.hpp>

namespace spvloc::nn {

/// BatchNorm2d in inference form, kept as a per-channel affine: scale = w / sqrt(var + eps),
/// shift = b − mean · scale. Binds weight, bias, running_mean, running_var.
class BatchNorm2d {
  public:
    BatchNorm2d() = default;
    BatchNorm2d(int channels, float eps) : channels_(channels), eps_(eps) {}

    void bind(const Weights& w) {
        const std::vector<std::int64_t> shape{channels_};
        const auto g = w.load("weight", shape), b = w.load("bias", shape);
        const auto m = w.load("running_mean", shape), v = w.load("running_var", shape);
        scale_.resize(std::size_t(channels_));
        shift_.resize(std::size_t(channels_));
        for (std::size_t c = 0; c < scale_.size(); ++c) {
            scale_[c] = float(double(g[c]) / std::sqrt(double(v[c]) + double(eps_)));
            shift_[c] = float(double(b[c]) - double(m[c]) * double(scale_[c]));
        }
    }
    [[nodiscard]] int channels() const noexcept { return channels_; }
    [[nodiscard]] const float* scale() const noexcept { return scale_.data(); }
    [[nodiscard]] const float* shift() const noexcept { return shift_.data(); }

    /// out = act(bn(in)) (DenseNet's pre-activation order); in may equal out.
    void forward(View4<const float> in, View4<float> out,
                 Activation act = Activation::none) const noexcept {
        if (out.empty())
            return;
        const int c = out.shape.c;
        for_planes(std::int64_t(out.shape.n) * c, out.shape.plane(), [&](std::int64_t i) {
            const int n = int(i / c), ch = int(i % c);
            const float* s = in.plane(n, ch);
            float* d = out.plane(n, ch);
            const float a = scale_[std::size_t(ch)], b = shift_[std::size_t(ch)];
            const std::int64_t count = out.shape.plane();
            if (act == Activation::relu)
                for (std::int64_t k = 0; k < count; ++k)
                    d[k] = std::max(0.f, s[k] * a + b);
            else
                for (std::int64_t k = 0; k < count; ++k)
                    d[k] = s[k] * a + b;
        });
    }

  private:
    int channels_ = 0;
    float eps_ = 1e-5f;
    std::vector<float> scale_, shift_;
};

/// torch.nn.Conv2d: binds `weight` [out, in/groups, k, k] and, with spec.bias, `bias` [out].
class Conv2d {
  public:
    Conv2d() = default;
    explicit Conv2d(Conv2dSpec spec) : spec_(spec) {}

    void bind(const Weights& w) {
        weight_ = w.load("weight", {spec_.out_channels, spec_.in_channels / spec_.groups,
                                    spec_.kernel, spec_.kernel});
        if (spec_.bias)
            bias_ = w.load("bias", {spec_.out_channels});
    }
    /// Folds a BatchNorm that directly follows this conv into its weights and bias (exact
    /// algebra: W' = W · scale, b' = b · scale + shift). Only valid for conv → BN.
    void fold(const BatchNorm2d& bn) {
        const std::size_t per_out = weight_.size() / std::size_t(spec_.out_channels);
        if (bias_.empty())
            bias_.assign(std::size_t(spec_.out_channels), 0.f);
        for (std::size_t o = 0; o < bias_.size(); ++o) {
            for (std::size_t k = 0; k < per_out; ++k)
                weight_[o * per_out + k] *= bn.scale()[o];
            bias_[o] = bias_[o] * bn.scale()[o] + bn.shift()[o];
        }
    }

    /// The convolution restricted to output channels first, first + step, … (`count` of them),
    /// e.g. the class-1 logits of a head whose two class outputs are interleaved per anchor.
    [[nodiscard]] Conv2d output_subset(int first, int step, int count) const {
        SPVLOC_ASSERT(spec_.groups == 1 && first + (count - 1) * step < spec_.out_channels);
        Conv2dSpec sub_spec = spec_;
        sub_spec.out_channels = count;
        Conv2d sub(sub_spec);
        const std::size_t per_out = weight_.size() / std::size_t(spec_.out_channels);
        for (int i = 0; i < count; ++i) {
            const std::size_t o = std::size_t(first + i * step);
            sub.weight_.insert(sub.weight_.end(), weight_.begin() + std::ptrdiff_t(o * per_out),
                               weight_.begin() + std::ptrdiff_t((o + 1) * per_out));
            if (!bias_.empty())
                sub.bias_.push_back(bias_[o]);
        }
        return sub;
    }

    [[nodiscard]] const Conv2dSpec& spec() const noexcept { return spec_; }
    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept { return spec_.output_shape(in); }
    [[nodiscard]] const float* weight() const noexcept { return weight_.data(); }
    [[nodiscard]] const float* bias() const noexcept {
        return bias_.empty() ? nullptr : bias_.data();
    }
    /// Multiply-accumulates for one input of shape `in`.
    [[nodiscard]] std::int64_t macs(Shape4 in) const noexcept {
        return output_shape(in).numel() * spec_.macs_per_output();
    }

    /// out = after(act(conv(in) + bias + residual)); `after` is an optional BatchNorm applied
    /// after the activation (SPVLoc's conv → ELU → BN order).
    void forward(View4<const float> in, View4<float> out, Workspace& ws,
                 Activation act = Activation::none, const BatchNorm2d* after = nullptr,
                 View4<const float> residual = {},
                 Residual order = Residual::before_act) const noexcept {
        Epilogue e{.bias = bias(), .residual = residual, .act = act, .residual_order = order};
        if (after) {
            e.scale = after->scale();
            e.shift = after->shift();
        }
        conv2d(in, out, weight(), spec_, e, ws);
    }

  private:
    Conv2dSpec spec_{};
    std::vector<float> weight_, bias_;
};

/// Conv → BN (folded into the conv at bind) → optional activation: torchvision's
/// Conv2dNormActivation, keys `<p>.0.weight` and `<p>.1.*`.
class ConvBnAct {
  public:
    ConvBnAct() = default;
    ConvBnAct(Conv2dSpec spec, Activation act, float eps)
        : conv_(spec), bn_(spec.out_channels, eps), act_(act) {}
    void bind(const Weights& w) {
        conv_.bind(w[0]);
        bn_.bind(w[1]);
        conv_.fold(bn_);
    }
    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept { return conv_.output_shape(in); }
    /// out = act(bn(conv(in))) + residual (torchvision adds a block's residual after its act).
    void forward(View4<const float> in, View4<float> out, Workspace& ws,
                 View4<const float> residual = {}) const noexcept {
        conv_.forward(in, out, ws, act_, nullptr, residual, Residual::after_act);
    }
    [[nodiscard]] const Conv2d& conv() const noexcept { return conv_; }

  private:
    Conv2d conv_;
    BatchNorm2d bn_;
    Activation act_ = Activation::none;
};

/// torch.nn.Linear on a batch of row vectors (n × in, row-major).
class Linear {
  public:
    Linear() = default;
    Linear(int in_features, int out_features) : in_(in_features), out_(out_features) {}

    /// Binds `weight` [out, in] (or [out, in, 1, 1] for a 1×1 conv on 1×1 maps when
    /// `as_conv1x1`), stored transposed for the GEMM, and `bias` [out].
    void bind(const Weights& w, bool as_conv1x1 = false) {
        const auto weight =
            as_conv1x1 ? w.load("weight", {out_, in_, 1, 1}) : w.load("weight", {out_, in_});
        bias_ = w.load("bias", {out_});
        weight_t_.resize(weight.size());
        for (int o = 0; o < out_; ++o)
            for (int i = 0; i < in_; ++i)
                weight_t_[std::size_t(i) * std::size_t(out_) + std::size_t(o)] =
                    weight[std::size_t(o) * std::size_t(in_) + std::size_t(i)];
    }
    [[nodiscard]] int in_features() const noexcept { return in_; }
    [[nodiscard]] int out_features() const noexcept { return out_; }

    /// y (n × out) = act(x (n × in) · Wᵀ + b).
    void forward(const float* x, float* y, int n,
                 Activation act = Activation::none) const noexcept {
        if (!y)
            return;
        tensor::gemm(n, out_, in_, x, in_, weight_t_.data(), out_, y, out_);
        const Epilogue e{.bias = bias_.data(), .act = act};
        for (int r = 0; r < n; ++r)
            for (int o = 0; o < out_; ++o)
                apply_epilogue(y + std::int64_t(r) * out_ + o, 1, o, e, nullptr);
    }

  private:
    int in_ = 0, out_ = 0;
    std::vector<float> weight_t_, bias_;
};

/// SPVLoc's ConvBlock: conv (with bias) → ELU → BatchNorm (the BN after the activation, so it
/// cannot be folded). Binds `conv.*` and `bn.*`.
class ConvBlock {
  public:
    ConvBlock() = default;
    ConvBlock(int in, int out, int padding)
        : conv(Conv2dSpec{.in_channels = in,
                          .out_channels = out,
                          .kernel = 3,
                          .padding = padding,
                          .bias = true}),
          bn(out, 1e-5f) {}

    void bind(const Weights& w) {
        conv.bind(w["conv"]);
        bn.bind(w["bn"]);
    }
    [[nodiscard]] Shape4 output_shape(Shape4 in) const noexcept { return conv.output_shape(in); }
    void forward(View4<const float> in, View4<float> out, Workspace& ws) const noexcept {
        conv.forward(in, out, ws, Activation::elu, &bn);
    }

    Conv2d conv;
    BatchNorm2d bn;
};

/// torchvision's SqueezeExcitation with SiLU and a sigmoid gate: x *= σ(fc2(silu(fc1(mean(x))))).
/// Binds `fc1` [s, C, 1, 1] and `fc2` [C, s, 1, 1] (both with bias).
class SqueezeExcitation {
  public:
    SqueezeExcitation() = default;
    SqueezeExcitation(int channels, int squeeze)
        : fc1_(channels, squeeze), fc2_(squeeze, channels) {}

    void bind(const Weights& w) {
        fc1_.bind(w["fc1"], true);
        fc2_.bind(w["fc2"], true);
    }

    /// Gates `x` in place.
    void forward(View4<float> x, Workspace& ws) const noexcept {
        WorkspaceScope scope(ws);
        const int n = x.shape.n, c = x.shape.c;
        float* pooled = ws.alloc(std::size_t(n) * c);
        float* hidden = ws.alloc(std::size_t(n) * fc1_.out_features());
        float* gate = ws.alloc(std::size_t(n) * c);
        if (x.empty())
            return;
        global_average_pool(x, pooled);
        fc1_.forward(pooled, hidden, n, Activation::silu);
        fc2_.forward(hidden, gate, n, Activation::sigmoid);
        for_planes(std::int64_t(n) * c, x.shape.plane(), [&](std::int64_t i) {
            float* p = x.plane(int(i / c), int(i % c));
            const float g = gate[i];
            for (std::int64_t k = 0; k < x.shape.plane(); ++k)
                p[k] *= g;
        });
    }

  private:
    Linear fc1_, fc2_;
};

} // namespace spvloc::nn
