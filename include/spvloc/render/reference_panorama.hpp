// SPDX-License-Identifier: Apache-2.0
/// @file The reference panorama: the semantic equirectangular panorama that the network encodes
/// for a grid point, of its own room only (reference sections 1.0 and 9).
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/assert.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/render/raycaster.hpp>
#include <spvloc/render/scene_renderer.hpp>

namespace spvloc::render {

/// The semantic panorama (class ids as floats) at `position_m` along the rays of `table`,
/// showing only room `room`, written to `out` (table.width() × table.height(), row-major).
inline void render_reference_panorama(const SceneRenderer& renderer,
                                      const geometry::EquirectRayTable& table,
                                      const Eigen::Vector3d& position_m, int room,
                                      std::span<float> out) {
    const int w = table.width(), h = table.height();
    SPVLOC_ASSERT(out.size() == std::size_t(w) * std::size_t(h));
    const MeshBvh& g = renderer.geometry(Extent::room, room, true);
    std::vector<Hit> hits(out.size());
    cast_image(g.bvh, position_m.cast<float>(), table.rays(), w, h, hits);
    for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = hits[i].valid() ? float(g.mesh.semantic[hits[i].triangle]) : 0.0f;
}

} // namespace spvloc::render
