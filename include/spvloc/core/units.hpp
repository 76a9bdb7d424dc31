// SPDX-License-Identifier: Apache-2.0
/// @file Unit conversions: files are in millimetres and degrees, the API in metres and radians.
#pragma once

#include <numbers>

namespace spvloc {

inline constexpr double pi = std::numbers::pi;

[[nodiscard]] constexpr double mm_to_m(double mm) noexcept {
    return mm * 1e-3;
}
[[nodiscard]] constexpr double m_to_mm(double m) noexcept {
    return m * 1e3;
}
[[nodiscard]] constexpr double deg_to_rad(double deg) noexcept {
    return deg * (pi / 180.0);
}
[[nodiscard]] constexpr double rad_to_deg(double rad) noexcept {
    return rad * (180.0 / pi);
}

} // namespace spvloc
