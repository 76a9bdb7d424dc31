// SPDX-License-Identifier: Apache-2.0
/// @file Compile test of the ReferenceGrid concept (tests/CMakeLists.txt builds it twice): with
/// SPVLOC_VALID_GRID a user-supplied grid policy must compile; without it, a policy whose points
/// are bare positions (no room) must be refused where the references are prepared, with an
/// error that names the concept.
#include <vector>

#include <spvloc/localize/localizer.hpp>

namespace localize = spvloc::localize;

struct Grid {
#ifdef SPVLOC_VALID_GRID
    std::vector<localize::GridPoint> points(const spvloc::scene::Scene&) const {
        return {};
    }
#else
    std::vector<Eigen::Vector3d> points(const spvloc::scene::Scene&) const {
        return {};
    }
#endif
    localize::GridSpec spec() const {
        return localize::ListedGrid::spec();
    }
};

int main() {
    using Localizer = localize::Localizer<spvloc::nn::MiniConfig>;
    // Instantiated, not run: the test is whether it compiles.
    auto prepare = [](Localizer& l, const spvloc::render::SceneRenderer& r) {
        return l.prepare_references(r, Grid{}, "");
    };
    return sizeof(prepare) > 0 ? 0 : 1;
}
