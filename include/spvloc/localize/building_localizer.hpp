// SPDX-License-Identifier: Apache-2.0
/// @file BuildingLocalizer: the way in for localizing photos of one building with a weight
/// file of any shipped architecture. It owns what a Localizer needs and outlives: the weights,
/// the scene and its renderer (when available), the references (prepared from the scene or
/// read from a cache) and the network, picked at run time by the file's `architecture`
/// metadata (with_architecture). `spvloc localize` and the Python module run through it.
#pragma once

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include <spvloc/core/error.hpp>
#include <spvloc/io/safetensors.hpp>
#include <spvloc/localize/grid.hpp>
#include <spvloc/localize/localizer.hpp>
#include <spvloc/localize/panorama.hpp>
#include <spvloc/localize/reference_cache.hpp>
#include <spvloc/localize/reference_set.hpp>
#include <spvloc/nn/config.hpp>
#include <spvloc/render/scene_renderer.hpp>
#include <spvloc/scene/s3d.hpp>

namespace spvloc::localize {

/// Calls `fn.template operator()<Config>()` with the configuration named by the file's
/// architecture metadata (nn::dispatch) and returns its result. Throws config_error naming the
/// file when the metadata is missing or names no shipped configuration.
template <class Fn> decltype(auto) with_architecture(const io::SafeTensors& weights, Fn&& fn) {
    const auto arch = weights.metadata("architecture");
    if (!arch)
        throw config_error(weights.path() + ": no 'architecture' metadata; expected one of " +
                           nn::shipped_config_names());
    return nn::dispatch(*arch, fn, weights.path() + ": architecture");
}

/// Localizes photos and panoramas in one building. Movable, not copyable; calls on one object
/// are serialised (it holds one network workspace), separate objects run concurrently.
class BuildingLocalizer {
  public:
    /// Reads the weights at `model_path` and builds the one network that prepares the
    /// references and localizes against them, its convolutions multiplying in `precision`
    /// (tensor::GemmPrecision: fp32, or opt-in bf16); it localizes once it has a scene
    /// (use_scene). Throws io_error, format_error or config_error naming the file.
    explicit BuildingLocalizer(const std::filesystem::path& model_path,
                               tensor::GemmPrecision precision = tensor::GemmPrecision::fp32)
        : state_(std::make_unique<State>(model_path)) {
        state_->precision = precision;
        state_->engine = with_architecture(state_->weights, [&]<class Config>() {
            return std::unique_ptr<Engine>(
                std::make_unique<EngineOf<Config>>(state_->weights, precision));
        });
    }

    /// Reads the weights at `model_path` and the scene at `scene_path` (a Structured3D folder
    /// or its annotation_3d.json), then renders and encodes the references at the points of
    /// `grid` (a lattice GridSpec, a ListedGrid or any ReferenceGrid policy), reporting (done,
    /// total) to `progress`, the network in `precision`. Throws io_error, format_error or
    /// config_error naming the file at fault.
    template <ReferenceGrid Grid = GridSpec>
    [[nodiscard]] static BuildingLocalizer
    from_scene(const std::filesystem::path& model_path, const std::filesystem::path& scene_path,
               const Grid& grid = reference_grid, const Progress& progress = {},
               tensor::GemmPrecision precision = tensor::GemmPrecision::fp32) {
        scene::Scene scene = scene::read_scene(scene_path.string()); // before the network
        BuildingLocalizer b(model_path, precision);
        b.use_scene(std::move(scene), grid, progress,
                    std::filesystem::absolute(scene_path).string());
        return b;
    }

    /// As above, for a scene in memory (a generated home, one built with scene::SceneBuilder).
    template <ReferenceGrid Grid = GridSpec>
    [[nodiscard]] static BuildingLocalizer
    from_scene(const std::filesystem::path& model_path, scene::Scene scene,
               const Grid& grid = reference_grid, const Progress& progress = {},
               tensor::GemmPrecision precision = tensor::GemmPrecision::fp32) {
        BuildingLocalizer b(model_path, precision);
        b.use_scene(std::move(scene), grid, progress);
        return b;
    }

    /// Reads the weights at `model_path` and the references `spvloc prepare` wrote to
    /// `cache_path`. With `load_scene` the scene the cache names is read too (refinement,
    /// verification, room names and the picture need it). The cache is checked once against
    /// the model and, with the scene, against the scene (check_reference_cache names every
    /// field that differs; check_reference_positions); a missing scene is then a config_error.
    /// The network localizes in `precision`.
    [[nodiscard]] static BuildingLocalizer
    from_cache(const std::filesystem::path& model_path, const std::filesystem::path& cache_path,
               bool load_scene = true,
               tensor::GemmPrecision precision = tensor::GemmPrecision::fp32) {
        ReferenceSet refs = read_reference_cache(cache_path); // before the network
        BuildingLocalizer b(model_path, precision);
        State& s = *b.state_;
        const std::string what = "reference cache '" + cache_path.string() + "'";
        s.refs = std::move(refs);
        const std::string& scene_path = s.refs.scene_path;
        if (load_scene && !scene_path.empty() && std::filesystem::exists(scene_path))
            s.scene = std::make_unique<scene::Scene>(scene::read_scene(scene_path));
        check_reference_cache(s.refs,
                              {s.weights.metadata("architecture").value_or(""), s.model_fingerprint,
                               s.scene ? std::optional(scene_fingerprint(*s.scene)) : std::nullopt,
                               std::nullopt},
                              what);
        if (load_scene && !s.scene)
            throw config_error(what + ": its scene '" + scene_path +
                               "' is not available (needed for refinement, verification "
                               "(on by default: the CLI's --verify 0 goes without) and the "
                               "picture)");
        if (s.scene) {
            check_reference_positions(s.refs, *s.scene, what);
            s.renderer = std::make_unique<render::SceneRenderer>(*s.scene);
        }
        s.engine->use_references(s.refs, s.renderer.get());
        return b;
    }

    /// Makes the scene at `scene_path` current: reads it, renders and encodes its references on
    /// `grid` with the same network (its workspace kept) and localizes against them from now
    /// on. Throws as from_scene; on a throw the previous scene stays current.
    template <ReferenceGrid Grid = GridSpec>
    void use_scene(const std::filesystem::path& scene_path, const Grid& grid = reference_grid,
                   const Progress& progress = {}) {
        use_scene(scene::read_scene(scene_path.string()), grid, progress,
                  std::filesystem::absolute(scene_path).string());
    }

    /// As above, for a scene in memory; `scene_path` is recorded in the references
    /// (ReferenceSet::scene_path, informational).
    template <ReferenceGrid Grid = GridSpec>
    void use_scene(scene::Scene scene, const Grid& grid = reference_grid,
                   const Progress& progress = {}, std::string scene_path = {}) {
        const std::lock_guard lock(state_->busy);
        auto owned = std::make_unique<scene::Scene>(std::move(scene));
        auto renderer = std::make_unique<render::SceneRenderer>(*owned);
        PrepareTiming timing;
        ReferenceSet refs;
        try {
            refs = state_->engine->prepare_references(*renderer, {grid.points(*owned), grid.spec()},
                                                      state_->model_fingerprint, progress, &timing);
        } catch (const config_error& e) { // the grid's: name the scene
            throw config_error(scene_path.empty() ? e.what() : scene_path + ": " + e.what());
        }
        refs.scene_path = std::move(scene_path);
        // Prepared by this network, and make_grid keeps at least one point: use_references'
        // checks hold.
        state_->refs = std::move(refs);
        state_->scene = std::move(owned);
        state_->renderer = std::move(renderer);
        state_->prepare_timing = timing;
        state_->engine->use_references(state_->refs, state_->renderer.get());
    }

    /// Localizes a photo taken with intrinsics `camera` (Localizer::localize).
    [[nodiscard]] LocalizeResult localize(const geometry::ImageU8& image,
                                          const geometry::PinholeCamera& camera,
                                          const LocalizeOptions& options = {}) {
        const std::lock_guard lock(state_->busy);
        return state_->engine->localize(image, camera, options);
    }

    /// Localizes an upright equirectangular panorama (localize_panorama).
    [[nodiscard]] PanoramaResult localize_panorama(const geometry::ImageU8& pano,
                                                   const PanoramaOptions& options = {}) {
        const std::lock_guard lock(state_->busy);
        return state_->engine->localize_panorama(pano, options);
    }

    [[nodiscard]] const ReferenceSet& references() const noexcept { return state_->refs; }
    /// The scene, or null when it was not loaded (from_cache without load_scene).
    [[nodiscard]] const scene::Scene* scene() const noexcept { return state_->scene.get(); }
    /// The scene's renderer, or null without the scene.
    [[nodiscard]] const render::SceneRenderer* renderer() const noexcept {
        return state_->renderer.get();
    }
    [[nodiscard]] const io::SafeTensors& weights() const noexcept { return state_->weights; }
    /// How the network's convolutions multiply (as constructed).
    [[nodiscard]] tensor::GemmPrecision precision() const noexcept { return state_->precision; }
    /// Time spent rendering and encoding the references (zero for a cache).
    [[nodiscard]] const PrepareTiming& prepare_timing() const noexcept {
        return state_->prepare_timing;
    }
    [[nodiscard]] double prepare_ms() const noexcept {
        return state_->prepare_timing.render_ms + state_->prepare_timing.encode_ms;
    }

  private:
    /// A grid whose points are made (by use_scene's grid, before the engine's virtual call).
    struct MadeGrid {
        std::vector<GridPoint> made;
        GridSpec recorded;
        [[nodiscard]] const std::vector<GridPoint>& points(const scene::Scene&) const {
            return made;
        }
        [[nodiscard]] GridSpec spec() const { return recorded; }
    };
    /// The Localizer of one architecture.
    struct Engine {
        virtual ~Engine() = default;
        virtual ReferenceSet prepare_references(const render::SceneRenderer&, const MadeGrid&,
                                                std::string, const Progress&, PrepareTiming*) = 0;
        virtual void use_references(const ReferenceSet&, const render::SceneRenderer*) = 0;
        virtual LocalizeResult localize(const geometry::ImageU8&, const geometry::PinholeCamera&,
                                        const LocalizeOptions&) = 0;
        virtual PanoramaResult localize_panorama(const geometry::ImageU8&,
                                                 const PanoramaOptions&) = 0;
    };
    template <nn::NetworkConfig Config> struct EngineOf final : Engine {
        Localizer<Config> localizer;
        EngineOf(const io::SafeTensors& w, tensor::GemmPrecision precision) : localizer(w) {
            localizer.network().set_precision(precision);
        }
        ReferenceSet prepare_references(const render::SceneRenderer& renderer, const MadeGrid& grid,
                                        std::string model_fp, const Progress& progress,
                                        PrepareTiming* timing) override {
            return localizer.prepare_references(renderer, grid, std::move(model_fp), progress,
                                                timing);
        }
        void use_references(const ReferenceSet& refs,
                            const render::SceneRenderer* renderer) override {
            localizer.use_references(refs, renderer);
        }
        LocalizeResult localize(const geometry::ImageU8& image,
                                const geometry::PinholeCamera& camera,
                                const LocalizeOptions& options) override {
            return localizer.localize(image, camera, options);
        }
        PanoramaResult localize_panorama(const geometry::ImageU8& pano,
                                         const PanoramaOptions& options) override {
            return localize::localize_panorama(localizer, pano, options);
        }
    };
    /// Everything the engine points into, on the heap so that moving the object moves none of it.
    struct State {
        explicit State(const std::filesystem::path& model_path)
            : weights(model_path), model_fingerprint(localize::model_fingerprint(weights)) {}
        io::SafeTensors weights;
        std::string model_fingerprint;
        std::unique_ptr<scene::Scene> scene;
        std::unique_ptr<render::SceneRenderer> renderer;
        ReferenceSet refs;
        PrepareTiming prepare_timing;
        tensor::GemmPrecision precision = tensor::GemmPrecision::fp32;
        std::unique_ptr<Engine> engine;
        std::mutex busy;
    };

    std::unique_ptr<State> state_;
};

} // namespace spvloc::localize
