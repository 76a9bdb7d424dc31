// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/nn.hpp>

namespace {

using namespace spvloc;
using nn::Conv2dSpec;
using tensor::Shape4;

std::vector<float> random_values(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> d(0.f, 1.f);
    std::vector<float> v(n);
    for (auto& x : v)
        x = d(rng);
    return v;
}

/// Direct convolution, the textbook formula, for reference.
std::vector<float> naive_conv(const std::vector<float>& in, Shape4 s, const std::vector<float>& w,
                              const std::vector<float>& bias, const Conv2dSpec& c) {
    const Shape4 o = c.output_shape(s);
    const int cin_g = c.in_channels / c.groups, cout_g = c.out_channels / c.groups;
    std::vector<float> out(std::size_t(o.numel()));
    for (int n = 0; n < o.n; ++n)
        for (int oc = 0; oc < o.c; ++oc)
            for (int y = 0; y < o.h; ++y)
                for (int x = 0; x < o.w; ++x) {
                    double acc = bias.empty() ? 0.0 : bias[std::size_t(oc)];
                    const int g = oc / cout_g;
                    for (int ic = 0; ic < cin_g; ++ic)
                        for (int i = 0; i < c.kernel; ++i)
                            for (int j = 0; j < c.kernel; ++j) {
                                const int sy = y * c.stride - c.padding + i;
                                const int sx = x * c.stride - c.padding + j;
                                if (sy < 0 || sy >= s.h || sx < 0 || sx >= s.w)
                                    continue;
                                const int cc = g * cin_g + ic;
                                acc +=
                                    double(
                                        in[std::size_t(((n * s.c + cc) * s.h + sy) * s.w + sx)]) *
                                    w[std::size_t(((oc * cin_g + ic) * c.kernel + i) * c.kernel +
                                                  j)];
                            }
                    out[std::size_t(((n * o.c + oc) * o.h + y) * o.w + x)] = float(acc);
                }
    return out;
}

double max_abs_diff(const float* a, const std::vector<float>& b) {
    double m = 0;
    for (std::size_t i = 0; i < b.size(); ++i)
        m = std::max(m, double(std::abs(a[i] - b[i])));
    return m;
}

/// A WeightSource over a map of named tensors (for layer tests).
struct MapSource {
    std::map<std::string, std::pair<std::vector<std::int64_t>, std::vector<float>>> tensors;
    [[nodiscard]] std::optional<tensor::WeightView> find(std::string_view name) const {
        const auto it = tensors.find(std::string(name));
        if (it == tensors.end())
            return std::nullopt;
        return tensor::WeightView{it->second.second, it->second.first};
    }
};
static_assert(nn::WeightSource<MapSource>);

/// Runs `op(in, out, ws)` through a planned workspace, as the networks do: once on shape-only
/// views, then on `in` (shape s) into an output of shape o.
template <class Op>
std::vector<float> run_planned(const std::vector<float>& in, Shape4 s, Shape4 o, Op&& op) {
    nn::Workspace ws;
    op(nn::View4<const float>{nullptr, s}, nn::View4<float>{nullptr, o}, ws);
    ws.commit();
    std::vector<float> out(std::size_t(o.numel()));
    op(nn::View4<const float>{in.data(), s}, nn::View4<float>{out.data(), o}, ws);
    return out;
}

/// Runs conv2d through a planned workspace.
std::vector<float> run_conv(const std::vector<float>& in, Shape4 s, const std::vector<float>& w,
                            const std::vector<float>& bias, const Conv2dSpec& c) {
    const nn::Epilogue e{.bias = bias.empty() ? nullptr : bias.data()};
    return run_planned(in, s, c.output_shape(s), [&](auto x, auto y, nn::Workspace& ws) {
        nn::conv2d(x, y, w.data(), c, e, ws);
    });
}

} // namespace

TEST_SUITE("nn") {
    TEST_CASE("nn/conv2d: matches the direct formula for every kernel path") {
        struct Case {
            Shape4 in;
            Conv2dSpec spec;
        };
        const Case cases[] = {
            {{1, 5, 9, 11}, {.in_channels = 5, .out_channels = 7, .kernel = 1}}, // 1×1 GEMM
            {{6, 5, 3, 4},
             {.in_channels = 5, .out_channels = 7, .kernel = 1, .bias = true}}, // 1×1 batched
            {{2, 3, 17, 13}, {.in_channels = 3, .out_channels = 4, .kernel = 3, .padding = 1}},
            {{3, 4, 7, 15},
             {.in_channels = 4, .out_channels = 6, .kernel = 3, .padding = 1, .bias = true}},
            {{1, 4, 7, 7}, {.in_channels = 4, .out_channels = 4, .kernel = 3, .padding = 0}},
            {{2, 3, 16, 20},
             {.in_channels = 3, .out_channels = 5, .kernel = 3, .stride = 2, .padding = 1}},
            {{1, 1, 20, 24},
             {.in_channels = 1,
              .out_channels = 3,
              .kernel = 7,
              .stride = 2,
              .padding = 3,
              .bias = true}},
            {{2, 6, 9, 8},
             {.in_channels = 6, .out_channels = 4, .kernel = 3, .padding = 1, .groups = 2}},
            {{2, 6, 9, 8},
             {.in_channels = 6,
              .out_channels = 6,
              .kernel = 3,
              .stride = 2,
              .padding = 1,
              .groups = 6}},
            {{1, 8, 5, 5},
             {.in_channels = 8, .out_channels = 8, .kernel = 3, .padding = 1, .groups = 8}},
            // Depth-wise as EfficientNet's MBConv runs it (8-float rows, stride 2 on even and
            // odd maps), a 5×5 kernel with stride 2, no padding, and more planes than slots.
            {{1, 40, 8, 8},
             {.in_channels = 40,
              .out_channels = 40,
              .kernel = 3,
              .padding = 1,
              .groups = 40,
              .bias = true}},
            {{2, 24, 32, 32},
             {.in_channels = 24,
              .out_channels = 24,
              .kernel = 3,
              .stride = 2,
              .padding = 1,
              .groups = 24}},
            {{1, 3, 9, 11},
             {.in_channels = 3,
              .out_channels = 3,
              .kernel = 3,
              .stride = 2,
              .padding = 1,
              .groups = 3}},
            {{2, 4, 13, 10},
             {.in_channels = 4,
              .out_channels = 4,
              .kernel = 5,
              .stride = 2,
              .padding = 2,
              .groups = 4}},
            {{3, 5, 7, 15},
             {.in_channels = 5, .out_channels = 5, .kernel = 3, .padding = 0, .groups = 5}},
            {{1, 2, 300, 40},
             {.in_channels = 2, .out_channels = 3, .kernel = 3, .padding = 1}}, // big map
            {{40, 16, 8, 18}, // the pair stage: implicit-GEMM panels span samples
             {.in_channels = 16, .out_channels = 13, .kernel = 3, .padding = 1, .bias = true}},
            {{3, 5, 9, 10}, {.in_channels = 5, .out_channels = 7, .kernel = 5, .padding = 2}},
            {{2, 20, 30, 30}, {.in_channels = 20, .out_channels = 8, .kernel = 3, .padding = 1}},
        };
        unsigned seed = 1;
        for (const auto& c : cases) {
            CAPTURE(c.in.str());
            const auto in = random_values(std::size_t(c.in.numel()), seed++);
            const auto w = random_values(std::size_t(c.spec.out_channels) *
                                             (c.spec.in_channels / c.spec.groups) * c.spec.kernel *
                                             c.spec.kernel,
                                         seed++);
            const auto b = c.spec.bias ? random_values(std::size_t(c.spec.out_channels), seed++)
                                       : std::vector<float>{};
            const auto ref = naive_conv(in, c.in, w, b, c.spec);
            const auto got = run_conv(in, c.in, w, b, c.spec);
            CHECK(max_abs_diff(got.data(), ref) < 1e-4);
        }
    }

    TEST_CASE("nn/conv2d: wide 3×3 layers by Winograd F(2×2, 3×3) and F(4×4, 3×3) match the "
              "direct formula") {
        // Odd and even sizes, one tile, more than 16 tiles per row (two vectors), the pair
        // stage's 7×15 (several planes per vector) and 8×18 maps, a query encoder's 64×64, odd
        // channel counts, and enough samples to need several sample groups.
        struct Case {
            Shape4 in;
            int out_channels;
        };
        const Case cases[] = {{{1, 128, 1, 1}, 128},   {{2, 128, 5, 6}, 128},
                              {{1, 160, 33, 35}, 136}, {{40, 128, 7, 15}, 128},
                              {{3, 144, 8, 18}, 128},  {{1, 48, 64, 64}, 192},
                              {{2, 129, 7, 15}, 131}, // odd channels: a vector's planes short
                              {{3, 130, 9, 70}, 128}, // 35 / 18 tiles per row
                              {{3, 128, 7, 15}, 128}, // F(4×4): 24 columns, a short vector
                              {{5, 128, 5, 13}, 128}, // F(4×4): a short last tile row
                              {{60, 128, 30, 30}, 128}};
        unsigned seed = 100;
        for (const auto& [s, out_channels] : cases) {
            CAPTURE(s.str());
            const Conv2dSpec spec{.in_channels = s.c,
                                  .out_channels = out_channels,
                                  .kernel = 3,
                                  .padding = 1,
                                  .bias = true};
            CHECK(nn::winograd_pays(3, 1, 1, 1, spec.in_channels, spec.out_channels) ==
                  nn::winograd_available);
            const auto in = random_values(std::size_t(s.numel()), seed++);
            const auto w =
                random_values(std::size_t(spec.out_channels) * spec.in_channels * 9, seed++);
            const auto b = random_values(std::size_t(spec.out_channels), seed++);
            const auto ref = naive_conv(in, s, w, b, spec);
            double scale = 0;
            for (float v : ref)
                scale = std::max(scale, double(std::abs(v)));
            const auto got = run_conv(in, s, w, b, spec); // the dispatch, whichever m it picks
            CHECK(max_abs_diff(got.data(), ref) < 2e-5 * scale);
#if defined(__AVX512F__)
            // Each tile size on its own (F(4×4) where a tile row is a multiple of 4 tiles), to
            // the rounding its transforms allow: F(4×4)'s coefficients (up to 5 in, 8 out) lose
            // about 8× F(2×2)'s fp32 precision.
            const nn::Epilogue e{.bias = b.data()};
            const auto winograd = [&]<int M>() {
                const auto out = run_planned(
                    in, s, spec.output_shape(s), [&](auto x, auto y, nn::Workspace& ws) {
                        nn::conv2d_winograd<M>(x, y, w.data(), s.c, out_channels, e, ws);
                    });
                return max_abs_diff(out.data(), ref);
            };
            CHECK(winograd.template operator()<2>() < 2e-6 * scale);
            if (nn::detail::winograd::winograd_quads_fit(s.w))
                CHECK(winograd.template operator()<4>() < 2e-5 * scale);
#endif
        }
    }

    TEST_CASE("nn/conv2d: output shape follows PyTorch arithmetic") {
        constexpr Conv2dSpec stem{
            .in_channels = 3, .out_channels = 64, .kernel = 7, .stride = 2, .padding = 3};
        static_assert(stem.output_shape({1, 3, 256, 256}) == Shape4{1, 64, 128, 128});
        static_assert(stem.output_shape({1, 3, 255, 257}) == Shape4{1, 64, 128, 129});
        constexpr Conv2dSpec f{.in_channels = 640, .out_channels = 640, .kernel = 3, .padding = 0};
        static_assert(f.output_shape({1, 640, 7, 7}) == Shape4{1, 640, 5, 5});
    }

    TEST_CASE("nn/depthwise correlation: one query kernel shared by every panorama") {
        const Shape4 s{3, 4, 7, 15};
        const auto in = random_values(std::size_t(s.numel()), 11);
        const auto k = random_values(4 * 9, 12);
        const auto out = run_planned(in, s, s, [&](auto x, auto y, nn::Workspace& ws) {
            nn::depthwise_conv2d(x, y, k.data(), 0, 3, 1, 1, {}, ws);
        });
        // Per sample this is a grouped convolution with groups = C and the same kernel.
        const Conv2dSpec dw{
            .in_channels = 4, .out_channels = 4, .kernel = 3, .padding = 1, .groups = 4};
        const auto ref = naive_conv(in, s, k, {}, dw);
        CHECK(max_abs_diff(out.data(), ref) < 1e-5);
    }

    TEST_CASE("nn/epilogue: bias, residual order, activation and post-BN affine") {
        const float bias[] = {0.5f}, scale[] = {2.f}, shift[] = {-1.f};
        const float res[] = {1.f, -3.f};
        float v[] = {-1.f, 2.f};
        nn::Epilogue e{.bias = bias, .act = nn::Activation::relu, .scale = scale, .shift = shift};
        nn::apply_epilogue(v, 2, 0, e, res);
        // relu(-1 + .5 + 1) * 2 - 1 = 0, relu(2 + .5 - 3) * 2 - 1 = -1
        CHECK(v[0] == doctest::Approx(0.f));
        CHECK(v[1] == doctest::Approx(-1.f));
        float u[] = {-1.f, 2.f};
        e.residual_order = nn::Residual::after_act;
        nn::apply_epilogue(u, 2, 0, e, res);
        CHECK(u[0] == doctest::Approx((0.f + 1.f) * 2 - 1)); // relu(-0.5) + 1
        CHECK(u[1] == doctest::Approx((2.5f - 3.f) * 2 - 1));
        CHECK(nn::activate<nn::Activation::elu>(-1.f) == doctest::Approx(std::expm1(-1.f)));
        CHECK(nn::activate<nn::Activation::silu>(1.f) ==
              doctest::Approx(1.f / (1.f + std::exp(-1.f))));
    }

    TEST_CASE("nn/epilogue: every activation agrees with the double-precision formula") {
        // Runs of 16-lane vectors and a masked tail; inputs from tiny to saturating magnitudes,
        // where expm1 must keep its relative precision and exp must saturate like expf.
        std::vector<float> x;
        for (float m = 1e-7f; m < 120.f; m *= 1.01f)
            x.insert(x.end(), {m, -m});
        x.insert(x.end(), {0.f, -0.f, 0.3465f, -0.3467f, 88.7f, -87.3f, -103.f});
        using A = nn::Activation;
        const auto reference = [](A act, double v) {
            switch (act) {
            case A::relu:
                return v > 0 ? v : 0.0;
            case A::silu:
                return v / (1 + std::exp(-v));
            case A::elu:
                return v > 0 ? v : std::expm1(v);
            case A::sigmoid:
                return 1 / (1 + std::exp(-v));
            case A::tanh:
                return std::tanh(v);
            case A::none:
                break;
            }
            return v;
        };
        for (const A act : {A::none, A::relu, A::silu, A::elu, A::sigmoid, A::tanh}) {
            std::vector<float> y = x;
            nn::apply_epilogue(y.data(), std::int64_t(y.size()), 0, nn::Epilogue{.act = act},
                               nullptr);
            double worst = 0;
            for (std::size_t i = 0; i < x.size(); ++i) {
                const double ref = reference(act, double(x[i]));
                const double err = std::abs(double(y[i]) - ref);
                // relative error in float ulps; absolute below 1e-30, where float results
                // become subnormal or flush to 0 (e^89 overflows float, as in expf)
                worst = std::max(worst, err / std::max(std::abs(ref), 1e-30) / 0x1p-24);
            }
            CAPTURE(int(act));
            CHECK(worst <= 4.0);
        }
    }

    TEST_CASE("nn/batchnorm: folding into the preceding conv equals conv then BN") {
        const Conv2dSpec spec{.in_channels = 3, .out_channels = 4, .kernel = 3, .padding = 1};
        MapSource src;
        src.tensors["c.weight"] = {{4, 3, 3, 3}, random_values(108, 21)};
        src.tensors["b.weight"] = {{4}, {1.2f, 0.7f, 1.f, 0.9f}};
        src.tensors["b.bias"] = {{4}, {0.1f, -0.2f, 0.f, 0.3f}};
        src.tensors["b.running_mean"] = {{4}, {0.05f, -0.1f, 0.2f, 0.f}};
        src.tensors["b.running_var"] = {{4}, {0.6f, 1.3f, 1.f, 0.8f}};
        const nn::Weights w(src);
        nn::Conv2d conv(spec), folded(spec);
        nn::BatchNorm2d bn(4, 1e-5f);
        conv.bind(w["c"]);
        folded.bind(w["c"]);
        bn.bind(w["b"]);
        folded.fold(bn);
        const Shape4 s{2, 3, 6, 5};
        const auto in = random_values(std::size_t(s.numel()), 22);
        std::vector<float> a(std::size_t(conv.output_shape(s).numel())), b(a.size());
        nn::Workspace ws;
        conv.forward({nullptr, s}, {nullptr, conv.output_shape(s)}, ws);
        ws.commit();
        conv.forward({in.data(), s}, {a.data(), conv.output_shape(s)}, ws);
        bn.forward({a.data(), conv.output_shape(s)}, {a.data(), conv.output_shape(s)});
        folded.forward({in.data(), s}, {b.data(), conv.output_shape(s)}, ws);
        CHECK(max_abs_diff(a.data(), b) < 1e-5);
    }

    TEST_CASE("nn/weights: missing names and wrong shapes throw with the key and both shapes") {
        MapSource src;
        src.tensors["x.weight"] = {{2, 3}, std::vector<float>(6)};
        const nn::Weights w(src);
        nn::Linear ok(3, 2);
        CHECK_THROWS_WITH_AS(ok.bind(w["x"]), doctest::Contains("x.bias"), spvloc::config_error);
        nn::Linear wrong(2, 3);
        CHECK_THROWS_WITH_AS(wrong.bind(w["x"]), doctest::Contains("[2, 3], expected [3, 2]"),
                             spvloc::shape_error);
    }

    TEST_CASE("nn/weights: a NaN or infinite weight is refused with its key and index") {
        MapSource src;
        src.tensors["x.weight"] = {{2, 3}, {0, 1, 2, 3, std::nanf(""), 5}};
        src.tensors["x.bias"] = {{2}, {0, std::numeric_limits<float>::infinity()}};
        const nn::Weights w(src);
        nn::Linear bad(3, 2);
        CHECK_THROWS_WITH_AS(bad.bind(w["x"]),
                             doctest::Contains("tensor 'x.weight' holds NaN at flat index 4"),
                             spvloc::config_error);
        src.tensors["x.weight"].second[4] = 4;
        CHECK_THROWS_WITH_AS(bad.bind(nn::Weights(src)["x"]),
                             doctest::Contains("tensor 'x.bias' holds an infinity at flat index 1"),
                             spvloc::config_error);
    }

    TEST_CASE("nn/weights: errors name the file of a source that has one") {
        struct FileSource : MapSource {
            [[nodiscard]] std::string path() const { return "dir/w.safetensors"; }
        };
        FileSource src;
        src.tensors["x.weight"] = {{2, 3}, std::vector<float>(6)};
        const nn::Weights w(src);
        nn::Linear ok(3, 2);
        CHECK_THROWS_WITH_AS(ok.bind(w["x"]),
                             "weights 'dir/w.safetensors': missing tensor 'x.bias' (expected "
                             "shape [2])",
                             spvloc::config_error);
        nn::Linear wrong(2, 3);
        CHECK_THROWS_WITH_AS(wrong.bind(w["x"]), doctest::Contains("weights 'dir/w.safetensors'"),
                             spvloc::shape_error);
        CHECK(nn::describe_source(MapSource{}) == "weights");
    }

    TEST_CASE("nn/resize: bilinear and nearest follow torch.nn.functional.interpolate") {
        // Reference values from torch 1.13: F.interpolate(x, size=..., mode=...,
        // align_corners=False).
        std::vector<float> x(32 * 32);
        for (int h = 0; h < 32; ++h)
            for (int w = 0; w < 32; ++w)
                x[std::size_t(h * 32 + w)] = float((h * w) % 7) + 0.25f * float(h);
        std::vector<float> y(49);
        nn::resize_bilinear({x.data(), {1, 1, 32, 32}}, {y.data(), {1, 1, 7, 7}});
        const std::vector<float> down{3.635205f, 3.798468f, 2.35459f,  3.125001f, 5.28826f,
                                      3.415812f, 2.614799f, 4.941325f, 2.002551f, 3.563774f,
                                      5.124998f, 2.186224f, 3.747447f};
        for (std::size_t i = 0; i < down.size(); ++i)
            CHECK(y[i] == doctest::Approx(down[i]).epsilon(1e-5));
        CHECK(y[48] == doctest::Approx(8.778065f).epsilon(1e-5));

        std::vector<float> z(7 * 15);
        for (int h = 0; h < 7; ++h)
            for (int w = 0; w < 15; ++w)
                z[std::size_t(h * 15 + w)] = float((h * w + 3) % 5) - 0.5f * float(w);
        std::vector<float> up(8 * 18);
        nn::resize_bilinear({z.data(), {1, 1, 7, 15}}, {up.data(), {1, 1, 8, 18}});
        const std::vector<float> up_row1{3.0f,       3.234375f,  1.125f,
                                         -0.307292f, -0.046875f, 0.213542f};
        for (std::size_t i = 0; i < up_row1.size(); ++i)
            CHECK(up[18 + i] == doctest::Approx(up_row1[i]).epsilon(1e-5));
        CHECK(up[17] == doctest::Approx(-4.0f));

        std::vector<float> near(16 * 37);
        nn::resize_nearest({z.data(), {1, 1, 7, 15}}, {near.data(), {1, 1, 16, 37}});
        const int twice[] = {6, 6, 6, 5, 5, 4, 4, 4, 3, 3, 2, 2, 2, 1, 1, 0, 0, 0, -1};
        for (std::size_t i = 0; i < std::size(twice); ++i)
            CHECK(int(near[i] * 2) == twice[i]);
    }

    TEST_CASE("nn/pool: max 3×3 s2 p1, average 2×2 s1 and global average") {
        const Shape4 s{1, 2, 5, 6};
        const auto in = random_values(std::size_t(s.numel()), 31);
        const nn::Pool2dSpec mp{.kernel = 3, .stride = 2, .padding = 1};
        const Shape4 mo = mp.output_shape(s);
        CHECK(mo == Shape4{1, 2, 3, 3});
        std::vector<float> m(std::size_t(mo.numel()));
        nn::pool2d({in.data(), s}, {m.data(), mo}, mp, nn::PoolKind::max);
        // Output (1, 1) of channel 1 covers rows 1..3, cols 1..3.
        float best = -1e30f;
        for (int i = 1; i <= 3; ++i)
            for (int j = 1; j <= 3; ++j)
                best = std::max(best, in[std::size_t(30 + i * 6 + j)]);
        CHECK(m[9 + 4] == best);
        const nn::Pool2dSpec ap{.kernel = 2, .stride = 1};
        const Shape4 ao = ap.output_shape(s);
        CHECK(ao == Shape4{1, 2, 4, 5});
        std::vector<float> a(std::size_t(ao.numel()));
        nn::pool2d({in.data(), s}, {a.data(), ao}, ap, nn::PoolKind::average);
        CHECK(a[6] == doctest::Approx((in[7] + in[8] + in[13] + in[14]) / 4));
        float g[2];
        nn::global_average_pool({in.data(), s}, g);
        double sum = 0;
        for (int k = 0; k < 30; ++k)
            sum += in[std::size_t(k)];
        CHECK(g[0] == doctest::Approx(sum / 30));
    }

    TEST_CASE("nn/workspace: the planning pass sizes the arena exactly") {
        nn::Workspace ws;
        CHECK(ws.planning());
        {
            nn::WorkspaceScope s(ws);
            CHECK(ws.alloc(10) == nullptr);
            CHECK(ws.alloc(20) == nullptr);
        }
        CHECK(ws.alloc(5) == nullptr);
        ws.release(0);
        CHECK(ws.peak() == 16 + 32);
        ws.commit();
        CHECK_FALSE(ws.planning());
        float* a = ws.alloc(10);
        float* b = ws.alloc(20);
        CHECK(b - a == 16);
        CHECK(reinterpret_cast<std::uintptr_t>(a) % 64 == 0);
    }

    TEST_CASE("nn/anchors: layout and examples of reference section 3") {
        const auto a = nn::make_anchors(8, 18);
        REQUIRE(a.size() == 5040);
        auto size = [](const std::array<float, 4>& b) {
            return std::pair{b[2] - b[0], b[3] - b[1]};
        };
        CHECK(size(a[0]).first == doctest::Approx(31.62).epsilon(1e-3));
        CHECK(size(a[0]).second == doctest::Approx(12.65).epsilon(1e-3));
        CHECK(size(a[27]).first == doctest::Approx(140.f));
        CHECK(size(a[34]).first == doctest::Approx(127.8).epsilon(1e-3));
        // Location (y=7, x=17) centre (280, 120).
        const auto& last = a[5039];
        CHECK((last[0] + last[2]) / 2 == doctest::Approx(280.f));
        CHECK((last[1] + last[3]) / 2 == doctest::Approx(120.f));
        const float zero[4] = {0, 0, 0, 0};
        const auto d = nn::decode_box(a[21], zero);
        CHECK(d[0] == doctest::Approx(a[21][0]));
        const float shift[4] = {1.f, 0.f, 0.f, std::log(2.f) / 0.2f};
        const auto e = nn::decode_box(a[21], shift);
        CHECK((e[0] + e[2]) / 2 == doctest::Approx(8.f + 0.1f * 20.f));
        CHECK(e[3] - e[1] == doctest::Approx(40.f));
    }
}
