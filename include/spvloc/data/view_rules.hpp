// SPDX-License-Identifier: Apache-2.0
/// @file The view rules training samples and test sets share (reference sections 5 and 8): the
/// yaws that face into the room (FILTER_VALID_YAW) and the semantic filter a view must pass to
/// be used (FILTER_PANO_SAMPLES for training, the test-set filter of generate_test_dataset.py),
/// written once.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <Eigen/Core>

#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::data {

/// Yaws facing into the room (reference `FILTER_VALID_YAW`): a 16×32 depth panorama of the room
/// at `position_m`, row 7 (≈ 5.6° above the horizon), nearest-resampled to 360 columns (column
/// j reads source column ⌊32j/360⌋, as cv2.resize INTER_NEAREST), clipped to [0.1, 10] m (no
/// hit counts as near, as np.clip); the columns farther than the mean give yaw j − 180 (integer
/// degrees). All 360 when none does. Throws config_error for a position outside the model.
[[nodiscard]] inline std::vector<int> facing_yaws_deg(const render::SceneRenderer& renderer,
                                                      const Eigen::Vector3d& position_m) {
    constexpr int width = 32, height = 16, row = 7, columns = 360;
    const render::GBuffer g = renderer.panorama(position_m, width, height, render::Extent::room,
                                                {.semantic = false, .depth = true});
    std::array<double, columns> distance{};
    double sum = 0.0;
    for (int j = 0; j < columns; ++j) {
        const int c = j * width / columns;
        distance[std::size_t(j)] =
            std::clamp(double(g.depth_m[std::size_t(row * width + c)]), 0.1, 10.0);
        sum += distance[std::size_t(j)];
    }
    const double mean = sum / columns;
    std::vector<int> yaws;
    for (int j = 0; j < columns; ++j)
        if (distance[std::size_t(j)] > mean)
            yaws.push_back(j - 180);
    if (yaws.empty())
        for (int j = 0; j < columns; ++j)
            yaws.push_back(j - 180);
    return yaws;
}

/// Fraction of the pixels of each semantic class 0..5 in a rendered view.
[[nodiscard]] inline std::array<double, scene::semantic_class_count>
class_fractions(std::span<const std::uint8_t> semantic) {
    std::array<double, scene::semantic_class_count> f{};
    for (std::uint8_t id : semantic)
        f[std::min<std::size_t>(id, f.size() - 1)] += 1.0;
    for (double& v : f)
        v /= double(std::max<std::size_t>(semantic.size(), 1));
    return f;
}

/// What a view must show to be used: little void, several classes, not all door or window.
struct ViewFilter {
    double max_void_fraction = 0.05;   ///< rendered void below this fraction
    int min_classes = 3;               ///< at least this many of classes 1–5 ...
    double min_class_fraction = 0.002; ///< ... each covering more than this fraction
    double max_door_fraction = std::numeric_limits<double>::infinity();   ///< door below this
    double max_window_fraction = std::numeric_limits<double>::infinity(); ///< window below this
};

/// The training batch filter of the reference (FILTER_PANO_SAMPLES): door and window below 70 %.
inline constexpr ViewFilter training_view_filter{0.05, 3, 0.002, 0.7, 0.7};
/// The test-set filter of the reference's generate_test_dataset.py: no door or window limit.
inline constexpr ViewFilter test_view_filter{};

/// Whether the semantic view passes `filter`.
[[nodiscard]] inline bool passes_view_filter(std::span<const std::uint8_t> semantic,
                                             const ViewFilter& filter) {
    const auto f = class_fractions(semantic);
    int classes = 0;
    for (std::size_t c = 1; c < f.size(); ++c)
        classes += f[c] > filter.min_class_fraction;
    return f[0] < filter.max_void_fraction && classes >= filter.min_classes &&
           f[std::size_t(scene::SemanticClass::door)] < filter.max_door_fraction &&
           f[std::size_t(scene::SemanticClass::window)] < filter.max_window_fraction;
}

} // namespace spvloc::data
