// SPDX-License-Identifier: Apache-2.0
/// @file Query preprocessing (reference section 7.5): an 8-bit RGB photo becomes the network's
/// (1, 3, S, S) normalised input. Non-square photos are zero-padded to a square first (the
/// reference pads its 16:9 queries with zeros), centred, then resized with an antialiased
/// bilinear (triangle) filter as torchvision Resize(antialias=True) and PIL do. The weights say
/// which normalisation (nn::QueryNormalization): ImageNet's happens before padding, so padded
/// pixels are 0 in network units (the ImageNet mean colour); per-image standardisation pads with
/// the photo's mean colour and standardises after the resize, as training does.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/nn/weights.hpp>
#include <spvloc/tensor/tensor.hpp>

namespace spvloc::localize {

/// ImageNet channel means and standard deviations (torchvision).
inline constexpr std::array<float, 3> imagenet_mean{0.485f, 0.456f, 0.406f};
inline constexpr std::array<float, 3> imagenet_std{0.229f, 0.224f, 0.225f};
/// Per-image standardisation divides by at least this standard deviation ([0, 1] units), so
/// that a nearly flat photo is not blown up into noise (spvloc_train.data.normalise_query).
inline constexpr float per_image_std_floor = 0.02f;

/// Per output sample: first input index and normalised weights of the antialiased triangle
/// filter (PIL's ImagingResample with the bilinear filter, support = max(in/out, 1)).
struct ResampleTaps {
    std::vector<int> first;
    std::vector<int> count;
    std::vector<float> weights; ///< `max_taps` per output sample
    int max_taps = 0;
};

/// Filter taps resampling `in_size` samples to `out_size` (both positive), written into `t`
/// (its buffers are reused).
inline void resample_taps(int in_size, int out_size, ResampleTaps& t) {
    SPVLOC_ASSERT(in_size > 0 && out_size > 0);
    const double scale = double(in_size) / out_size;
    const double filter_scale = std::max(scale, 1.0);
    const double support = filter_scale; // bilinear support 1, scaled when downsampling
    t.max_taps = int(std::ceil(support)) * 2 + 1;
    t.first.resize(std::size_t(out_size));
    t.count.resize(std::size_t(out_size));
    t.weights.assign(std::size_t(out_size) * std::size_t(t.max_taps), 0.0f);
    for (int o = 0; o < out_size; ++o) {
        const double centre = (o + 0.5) * scale;
        const int lo = std::max(int(centre - support + 0.5), 0);
        const int hi = std::min(int(centre + support + 0.5), in_size);
        // Two passes over the taps (their sum, then each tap over it): no buffer per pixel.
        const auto tap = [&](int i) {
            const double x = std::abs((i - centre + 0.5) / filter_scale);
            return x < 1.0 ? 1.0 - x : 0.0;
        };
        double total = 0.0;
        for (int i = lo; i < hi; ++i)
            total += tap(i);
        t.first[std::size_t(o)] = lo;
        t.count[std::size_t(o)] = std::max(hi - lo, 0);
        float* w = t.weights.data() + std::size_t(o) * std::size_t(t.max_taps);
        for (int i = lo; i < hi; ++i)
            w[i - lo] = float(total > 0.0 ? tap(i) / total : 0.0);
    }
}

/// resample_taps into a new ResampleTaps.
[[nodiscard]] inline ResampleTaps resample_taps(int in_size, int out_size) {
    ResampleTaps t;
    resample_taps(in_size, out_size, t);
    return t;
}

/// Offsets (columns, rows) of the photo inside its zero-padded square of side max(W, H).
struct SquarePadding {
    int side = 0;
    int left = 0;
    int top = 0;
};

[[nodiscard]] inline SquarePadding square_padding(int width, int height) noexcept {
    const int side = std::max(width, height);
    return {side, (side - width) / 2, (side - height) / 2};
}

/// The camera of the padded square image: same focal lengths, principal point shifted by the
/// padding. Its horizontal FoV is what the network is conditioned on.
[[nodiscard]] inline geometry::PinholeCamera padded_camera(const geometry::PinholeCamera& camera) {
    const SquarePadding p = square_padding(camera.width(), camera.height());
    Eigen::Matrix3d k = camera.k();
    k(0, 2) += p.left;
    k(1, 2) += p.top;
    return geometry::PinholeCamera::from_k(k, p.side, p.side);
}

/// Buffers of preprocess_query that a caller keeps between photos.
struct QueryScratch {
    ResampleTaps taps;
    std::vector<float> mid; ///< the first pass's output, 3 × min(W, H) × size
};

/// The network input (1, 3, size, size) of an 8-bit RGB photo: zero-padded to a centred square,
/// antialiased resize, normalised as `normalization` says. per_image standardises each channel
/// over the photo's part of the resized square (all of it for a square photo, as the training
/// queries are). The padded square is never built: the separable resize reads the photo and the
/// padding value directly, along the photo's longer side first, so memory beyond the photo is
/// O(min(W, H) · size) for any aspect ratio.
/// Throws shape_error for an empty or non-RGB image.
/// This form writes into `out` and keeps its buffers in `scratch`: once they have grown to a
/// photo size, preprocessing another photo of that size allocates nothing (the Localizer's).
inline void preprocess_query(const geometry::ImageU8& image, int size,
                             nn::QueryNormalization normalization, tensor::Tensor<float>& out_t,
                             QueryScratch& scratch) {
    if (image.width <= 0 || image.height <= 0 || image.channels != 3 ||
        image.pixels.size() != std::size_t(image.width) * std::size_t(image.height) * 3)
        throw shape_error("query image: " + std::to_string(image.height) + "x" +
                          std::to_string(image.width) + "x" + std::to_string(image.channels) +
                          " with " + std::to_string(image.pixels.size()) +
                          " bytes is not a non-empty RGB image");
    if (size <= 0)
        throw shape_error("query size " + std::to_string(size) + " must be positive");
    const bool per_image = normalization == nn::QueryNormalization::per_image;
    const SquarePadding pad = square_padding(image.width, image.height);
    // Input values: ImageNet-normalised pixels padded with 0 (the ImageNet mean colour), or raw
    // [0, 1] pixels padded with the photo's mean colour (standardised after the resize).
    std::array<float, 3> fill{0.0f, 0.0f, 0.0f}, offset{0.0f, 0.0f, 0.0f}, scale{1.0f, 1.0f, 1.0f};
    if (per_image) {
        std::array<double, 3> sum{};
        for (std::size_t i = 0; i < image.pixels.size(); ++i)
            sum[i % 3] += image.pixels[i];
        const double n = double(image.width) * image.height;
        for (std::size_t ch = 0; ch < 3; ++ch)
            fill[ch] = float(sum[ch] / n / 255.0);
    } else {
        offset = imagenet_mean;
        scale = {1.0f / imagenet_std[0], 1.0f / imagenet_std[1], 1.0f / imagenet_std[2]};
    }
    // The square and its filter are symmetric, so a portrait photo is resized as its transpose
    // (and the result transposed back): the first pass always runs along the longer side, and
    // its intermediate holds min(W, H) × size values per channel.
    const bool tall = image.height > image.width;
    const int rows = tall ? image.width : image.height, cols = tall ? image.height : image.width;
    const int row_pad = tall ? pad.left : pad.top, col_pad = tall ? pad.top : pad.left;
    const auto value = [&](int r, int c, std::size_t ch) {
        const std::uint8_t v = tall ? image.at(r, c, int(ch)) : image.at(c, r, int(ch));
        return (v / 255.0f - offset[ch]) * scale[ch];
    };
    ResampleTaps& taps = scratch.taps;
    resample_taps(pad.side, size, taps);
    const std::size_t n_out = std::size_t(size) * std::size_t(size);
    // Along the rows of the photo (padded rows are `fill` after it).
    std::vector<float>& mid = scratch.mid;
    mid.resize(3 * std::size_t(rows) * std::size_t(size));
    for (int r = 0; r < rows; ++r)
        for (int o = 0; o < size; ++o) {
            const float* wt = taps.weights.data() + std::size_t(o) * std::size_t(taps.max_taps);
            std::array<float, 3> acc{};
            for (int k = 0; k < taps.count[std::size_t(o)]; ++k) {
                const int c = taps.first[std::size_t(o)] + k - col_pad;
                for (std::size_t ch = 0; ch < 3; ++ch)
                    acc[ch] += wt[k] * (c >= 0 && c < cols ? value(r, c, ch) : fill[ch]);
            }
            for (std::size_t ch = 0; ch < 3; ++ch)
                mid[(ch * std::size_t(rows) + std::size_t(r)) * std::size_t(size) +
                    std::size_t(o)] = acc[ch];
        }
    // Across them.
    out_t.resize(tensor::Shape4{1, 3, size, size});
    float* out = out_t.data();
    std::fill_n(out, out_t.size(), 0.0f);
    for (std::size_t ch = 0; ch < 3; ++ch)
        for (int o = 0; o < size; ++o) {
            float* dst = out + ch * n_out + std::size_t(o) * std::size_t(size);
            const float* wt = taps.weights.data() + std::size_t(o) * std::size_t(taps.max_taps);
            for (int k = 0; k < taps.count[std::size_t(o)]; ++k) {
                const int r = taps.first[std::size_t(o)] + k - row_pad;
                if (r < 0 || r >= rows) {
                    for (int x = 0; x < size; ++x)
                        dst[x] += wt[k] * fill[ch];
                    continue;
                }
                const float* src =
                    mid.data() + (ch * std::size_t(rows) + std::size_t(r)) * std::size_t(size);
                for (int x = 0; x < size; ++x)
                    dst[x] += wt[k] * src[x];
            }
        }
    if (tall)
        for (std::size_t ch = 0; ch < 3; ++ch)
            for (int r = 0; r < size; ++r)
                for (int c = r + 1; c < size; ++c)
                    std::swap(
                        out[ch * n_out + std::size_t(r) * std::size_t(size) + std::size_t(c)],
                        out[ch * n_out + std::size_t(c) * std::size_t(size) + std::size_t(r)]);
    if (per_image) {
        // The photo's rows and columns in the resized square.
        const double ratio = double(size) / pad.side;
        const int r0 = int(std::floor(pad.top * ratio));
        const int r1 = std::clamp(int(std::ceil((pad.top + image.height) * ratio)), r0 + 1, size);
        const int c0 = int(std::floor(pad.left * ratio));
        const int c1 = std::clamp(int(std::ceil((pad.left + image.width) * ratio)), c0 + 1, size);
        for (std::size_t ch = 0; ch < 3; ++ch) {
            float* p = out + ch * n_out;
            double sum = 0.0, sum_sq = 0.0;
            for (int r = r0; r < r1; ++r)
                for (int c = c0; c < c1; ++c) {
                    const double v = p[std::size_t(r) * std::size_t(size) + std::size_t(c)];
                    sum += v;
                    sum_sq += v * v;
                }
            const double n = double(r1 - r0) * (c1 - c0);
            const double mean = sum / n;
            const double sd = std::sqrt(std::max(sum_sq / n - mean * mean, 0.0));
            const float inv = 1.0f / std::max(float(sd), per_image_std_floor);
            for (std::size_t i = 0; i < n_out; ++i)
                p[i] = (p[i] - float(mean)) * inv;
        }
    }
}

/// preprocess_query into a new tensor.
[[nodiscard]] inline tensor::Tensor<float>
preprocess_query(const geometry::ImageU8& image, int size,
                 nn::QueryNormalization normalization = nn::QueryNormalization::imagenet) {
    tensor::Tensor<float> out;
    QueryScratch scratch;
    preprocess_query(image, size, normalization, out, scratch);
    return out;
}

} // namespace spvloc::localize
