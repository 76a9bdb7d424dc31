// SPDX-License-Identifier: Apache-2.0
/// @file ReferenceSet: the reference panoramas of one scene encoded once by one model (positions,
/// rooms, features (P, C, 7, 15)), the fingerprints of the model and scene they come from, and
/// `prepare`, which renders and encodes them. localize/reference_cache.hpp stores them.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/fingerprint.hpp>
#include <spvloc/geometry/equirect.hpp>
#include <spvloc/io/safetensors.hpp>
#include <spvloc/localize/grid.hpp>
#include <spvloc/nn/network.hpp>
#include <spvloc/render/reference_panorama.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/scene/scene.hpp>
#include <spvloc/tensor/tensor.hpp>

namespace spvloc::localize {

/// Fingerprint of a weight file's content: every tensor's name, shape and float data in name
/// order, plus the architecture metadata (file layout and other metadata do not matter).
[[nodiscard]] inline std::string model_fingerprint(const io::SafeTensors& weights) {
    Fingerprint f;
    f.text(weights.metadata("architecture").value_or(""));
    for (const auto& name : weights.names()) {
        const auto t = *weights.find(name);
        f.text(name);
        for (auto d : t.shape)
            f.value(d);
        f.bytes(t.data.data(), t.data.size_bytes());
    }
    return f.hex();
}

/// Fingerprint of what the reference panoramas see: every polygon (class, vertices and holes
/// quantised to 0.1 mm, hole fills) and every room's polygon list.
[[nodiscard]] inline std::string scene_fingerprint(const scene::Scene& scene) {
    Fingerprint f;
    const auto loop = [&](const std::vector<Eigen::Vector3d>& pts) {
        f.value(pts.size());
        for (const auto& p : pts)
            for (int a = 0; a < 3; ++a)
                f.value(std::int64_t(std::llround(p[a] * 1e4)));
    };
    f.value(scene.polygons.size());
    for (const auto& poly : scene.polygons) {
        f.value(std::uint8_t(poly.semantic));
        loop(poly.outer);
        f.value(poly.holes.size());
        for (const auto& h : poly.holes)
            loop(h);
        for (int fill : poly.hole_fill)
            f.value(fill);
    }
    f.value(scene.rooms.size());
    for (const auto& room : scene.rooms) {
        f.value(room.polygon_indices.size());
        for (int pi : room.polygon_indices)
            f.value(pi);
    }
    return f.hex();
}

/// Reference panoramas of one scene encoded by one model. Immutable once built: any number of
/// Localizers (one per thread) may share one instance.
struct ReferenceSet {
    std::string architecture;      ///< network configuration name ("paper", "resnet18", "mini")
    std::string model_fingerprint; ///< of the weights that encoded the features
    std::string scene_fingerprint; ///< of the scene the panoramas were rendered from
    std::string scene_path;        ///< where the scene was read from (informational, may be empty)
    GridSpec grid;
    std::vector<Eigen::Vector3d> positions_m; ///< panorama centres, world metres
    std::vector<int> rooms;                   ///< room index of each panorama
    tensor::Tensor<float> features;           ///< (P, C, 7, 15)

    [[nodiscard]] int size() const noexcept { return int(positions_m.size()); }
};

/// Progress of long work: (done, total).
using Progress = std::function<void(int, int)>;

/// Timing of `prepare` in milliseconds.
struct PrepareTiming {
    double render_ms = 0.0;
    double encode_ms = 0.0;
};
/// Rays of the network's panorama size (built once): what every reference panorama is cast along.
[[nodiscard]] inline const geometry::EquirectRayTable& reference_rays() {
    static const geometry::EquirectRayTable table(nn::NetworkSizes::width,
                                                  nn::NetworkSizes::height);
    return table;
}

/// Renders and encodes the reference panorama of every point of `grid` (any ReferenceGrid
/// policy; batches of the network's max_batch). `model_fp` is recorded as the model fingerprint
/// (see model_fingerprint), `grid.spec()` as the grid.
template <nn::NetworkConfig Config, ReferenceGrid Grid>
[[nodiscard]] ReferenceSet prepare(const scene::Scene& scene, const render::SceneRenderer& renderer,
                                   nn::SpvlocNetwork<Config>& network, const Grid& grid,
                                   std::string model_fp, const Progress& progress = {},
                                   PrepareTiming* timing = nullptr) {
    using clock = std::chrono::steady_clock;
    const std::vector<GridPoint> points = grid.points(scene);
    ReferenceSet refs;
    refs.architecture = std::string(Config::name);
    refs.model_fingerprint = std::move(model_fp);
    refs.scene_fingerprint = scene_fingerprint(scene);
    refs.grid = grid.spec();
    for (const auto& p : points) {
        refs.positions_m.push_back(p.position_m);
        refs.rooms.push_back(p.room);
    }
    const int n = int(points.size());
    constexpr int pano_px = nn::NetworkSizes::width * nn::NetworkSizes::height;
    const int batch = network.max_batch();
    refs.features.resize(nn::SpvlocNetwork<Config>::pano_feature_shape(n));
    tensor::Tensor<float> panos, feats;
    PrepareTiming t;
    for (int b0 = 0; b0 < n; b0 += batch) {
        const int nb = std::min(batch, n - b0);
        const auto t0 = clock::now();
        panos.resize(tensor::Shape4{nb, 1, nn::NetworkSizes::height, nn::NetworkSizes::width});
        for (int i = 0; i < nb; ++i)
            render::render_reference_panorama(
                renderer, reference_rays(), points[std::size_t(b0 + i)].position_m,
                points[std::size_t(b0 + i)].room,
                panos.span().subspan(std::size_t(i) * pano_px, pano_px));
        const auto t1 = clock::now();
        network.encode_panoramas(panos.view(), feats);
        std::copy(feats.span().begin(), feats.span().end(),
                  refs.features.data() + std::size_t(b0) * feats.size() / std::size_t(nb));
        const auto t2 = clock::now();
        t.render_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
        t.encode_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
        if (progress)
            progress(b0 + nb, n);
    }
    if (timing)
        *timing = t;
    return refs;
}
} // namespace spvloc::localize
