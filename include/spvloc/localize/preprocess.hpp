// SPDX-License-Identifier: Apache-2.0
/// @file Query preprocessing (reference section 7.5): an 8-bit RGB photo becomes the network's
/// (1, 3, S, S) ImageNet-normalised input. Non-square photos are zero-padded to a square first
/// (the reference pads its 16:9 queries with zeros), centred, then resized with an antialiased
/// bilinear (triangle) filter as torchvision Resize(antialias=True) and PIL do. Padding happens
/// after normalisation, so padded pixels are 0 in network units (the ImageNet mean colour).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/geometry/perspective_crop.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/tensor/tensor.hpp>

namespace spvloc::localize {

/// ImageNet channel means and standard deviations (torchvision).
inline constexpr std::array<float, 3> imagenet_mean{0.485f, 0.456f, 0.406f};
inline constexpr std::array<float, 3> imagenet_std{0.229f, 0.224f, 0.225f};

/// Per output sample: first input index and normalised weights of the antialiased triangle
/// filter (PIL's ImagingResample with the bilinear filter, support = max(in/out, 1)).
struct ResampleTaps {
    std::vector<int> first;
    std::vector<int> count;
    std::vector<float> weights; ///< `max_taps` per output sample
    int max_taps = 0;
};

/// Filter taps resampling `in_size` samples to `out_size` (both positive).
[[nodiscard]] inline ResampleTaps resample_taps(int in_size, int out_size) {
    SPVLOC_ASSERT(in_size > 0 && out_size > 0);
    const double scale = double(in_size) / out_size;
    const double filter_scale = std::max(scale, 1.0);
    const double support = filter_scale; // bilinear support 1, scaled when downsampling
    ResampleTaps t;
    t.max_taps = int(std::ceil(support)) * 2 + 1;
    t.first.resize(std::size_t(out_size));
    t.count.resize(std::size_t(out_size));
    t.weights.assign(std::size_t(out_size) * std::size_t(t.max_taps), 0.0f);
    for (int o = 0; o < out_size; ++o) {
        const double centre = (o + 0.5) * scale;
        const int lo = std::max(int(centre - support + 0.5), 0);
        const int hi = std::min(int(centre + support + 0.5), in_size);
        double total = 0.0;
        std::vector<double> w;
        for (int i = lo; i < hi; ++i) {
            const double x = std::abs((i - centre + 0.5) / filter_scale);
            w.push_back(x < 1.0 ? 1.0 - x : 0.0);
            total += w.back();
        }
        t.first[std::size_t(o)] = lo;
        t.count[std::size_t(o)] = int(w.size());
        for (std::size_t k = 0; k < w.size(); ++k)
            t.weights[std::size_t(o) * std::size_t(t.max_taps) + k] =
                float(total > 0.0 ? w[k] / total : 0.0);
    }
    return t;
}

/// Antialiased bilinear resize of a planar float image (channels × h × w) to out_h × out_w,
/// separable (horizontal pass, then vertical), as torchvision's antialiased tensor resize.
[[nodiscard]] inline std::vector<float> resize_antialias(const std::vector<float>& planes,
                                                         int channels, int h, int w, int out_h,
                                                         int out_w) {
    const ResampleTaps tx = resample_taps(w, out_w), ty = resample_taps(h, out_h);
    std::vector<float> mid(std::size_t(channels) * std::size_t(h) * std::size_t(out_w));
    for (int c = 0; c < channels; ++c)
        for (int r = 0; r < h; ++r) {
            const float* src = planes.data() + (std::size_t(c) * h + std::size_t(r)) * w;
            float* dst = mid.data() + (std::size_t(c) * h + std::size_t(r)) * out_w;
            for (int o = 0; o < out_w; ++o) {
                const float* wt = tx.weights.data() + std::size_t(o) * std::size_t(tx.max_taps);
                float s = 0.0f;
                for (int k = 0; k < tx.count[std::size_t(o)]; ++k)
                    s += wt[k] * src[tx.first[std::size_t(o)] + k];
                dst[o] = s;
            }
        }
    std::vector<float> out(std::size_t(channels) * std::size_t(out_h) * std::size_t(out_w));
    for (int c = 0; c < channels; ++c)
        for (int o = 0; o < out_h; ++o) {
            float* dst = out.data() + (std::size_t(c) * out_h + std::size_t(o)) * out_w;
            const float* wt = ty.weights.data() + std::size_t(o) * std::size_t(ty.max_taps);
            for (int k = 0; k < ty.count[std::size_t(o)]; ++k) {
                const float* src =
                    mid.data() +
                    (std::size_t(c) * h + std::size_t(ty.first[std::size_t(o)] + k)) * out_w;
                for (int x = 0; x < out_w; ++x)
                    dst[x] += wt[k] * src[x];
            }
        }
    return out;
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

/// The network input (1, 3, size, size) of an 8-bit RGB photo: ImageNet-normalised, zero-padded
/// to a centred square, antialiased resize. Throws shape_error for an empty or non-RGB image.
[[nodiscard]] inline tensor::Tensor<float> preprocess_query(const geometry::ImageU8& image,
                                                            int size) {
    if (image.width <= 0 || image.height <= 0 || image.channels != 3 ||
        image.pixels.size() != std::size_t(image.width) * std::size_t(image.height) * 3)
        throw shape_error("query image: " + std::to_string(image.height) + "x" +
                          std::to_string(image.width) + "x" + std::to_string(image.channels) +
                          " with " + std::to_string(image.pixels.size()) +
                          " bytes is not a non-empty RGB image");
    if (size <= 0)
        throw shape_error("query size " + std::to_string(size) + " must be positive");
    const SquarePadding pad = square_padding(image.width, image.height);
    const std::size_t side = std::size_t(pad.side);
    std::vector<float> planes(3 * side * side, 0.0f);
    for (int r = 0; r < image.height; ++r)
        for (int c = 0; c < image.width; ++c)
            for (int ch = 0; ch < 3; ++ch) {
                const float v = image.at(c, r, ch) / 255.0f;
                planes[(std::size_t(ch) * side + std::size_t(r + pad.top)) * side +
                       std::size_t(c + pad.left)] =
                    (v - imagenet_mean[std::size_t(ch)]) / imagenet_std[std::size_t(ch)];
            }
    const std::vector<float> out =
        pad.side == size ? planes : resize_antialias(planes, 3, pad.side, pad.side, size, size);
    tensor::Tensor<float> t(tensor::Shape4{1, 3, size, size});
    std::copy(out.begin(), out.end(), t.data());
    return t;
}

} // namespace spvloc::localize
