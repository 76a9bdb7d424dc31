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
/// architecture metadata and returns its result. Throws config_error naming the file when the
/// metadata is missing or names no shipped configuration.
template <class Fn> decltype(auto) with_architecture(const io::SafeTensors& weights, Fn&& fn) {
    const auto arch = weights.metadata("architecture");
    if (!arch)
        throw config_error(
            weights.path() +
            ": no 'architecture' metadata; expected paper, resnet18, mini or mini-deep");
    if (*arch == nn::PaperConfig::name)
        return fn.template operator()<nn::PaperConfig>();
    if (*arch == nn::ResNet18Config::name)
        return fn.template operator()<nn::ResNet18Config>();
    if (*arch == nn::MiniConfig::name)
        return fn.template operator()<nn::MiniConfig>();
    if (*arch == nn::MiniDeepConfig::name)
        return fn.template operator()<nn::MiniDeepConfig>();
    throw config_error(weights.path() + ": architecture '" + *arch +
                       "' is not one of paper, resnet18, mini, mini-deep");
}

/// Localizes photos and panoramas in one building. Movable, not copyable; calls on one object
/// are serialised (it holds one network workspace), separate objects run concurrently.
class BuildingLocalizer {
  public:
    /// Reads the weights at `model_path` and the scene at `scene_path` (a Structured3D folder
    /// or its annotation_3d.json), then renders and encodes the references on `grid`,
    /// reporting (done, total) to `progress`. Throws io_error, format_error or config_error
    /// naming the file at fault.
    [[nodiscard]] static BuildingLocalizer from_scene(const std::filesystem::path& model_path,
                                                      const std::filesystem::path& scene_path,
                                                      const GridSpec& grid = reference_grid,
                                                      const Progress& progress = {}) {
        auto s = std::make_unique<State>(model_path);
        s->scene = std::make_unique<scene::Scene>(scene::read_scene(scene_path.string()));
        s->renderer = std::make_unique<render::SceneRenderer>(*s->scene);
        with_architecture(s->weights, [&]<class Config>() {
            nn::SpvlocNetwork<Config> encoder(s->weights, 8);
            s->refs = prepare(*s->scene, *s->renderer, encoder, grid, model_fingerprint(s->weights),
                              progress, &s->prepare_timing);
        });
        s->refs.scene_path = std::filesystem::absolute(scene_path).string();
        return BuildingLocalizer(std::move(s));
    }

    /// Reads the weights at `model_path` and the references `spvloc prepare` wrote to
    /// `cache_path`, refusing a cache of another model. With `load_scene` the scene the cache
    /// names is read too (refinement, verification, room names and the picture need it) and
    /// the cache is checked against it; a missing scene is then a config_error.
    [[nodiscard]] static BuildingLocalizer from_cache(const std::filesystem::path& model_path,
                                                      const std::filesystem::path& cache_path,
                                                      bool load_scene = true) {
        auto s = std::make_unique<State>(model_path);
        const std::string what = "reference cache '" + cache_path.string() + "'";
        s->refs = read_reference_cache(cache_path);
        check_reference_cache(s->refs,
                              {s->weights.metadata("architecture").value_or(""),
                               model_fingerprint(s->weights), std::nullopt, std::nullopt},
                              what);
        if (load_scene) {
            const std::string& scene_path = s->refs.scene_path;
            if (scene_path.empty() || !std::filesystem::exists(scene_path))
                throw config_error(what + ": its scene '" + scene_path +
                                   "' is not available (needed for refinement, verification "
                                   "(on by default: the CLI's --verify 0 goes without) and the "
                                   "picture)");
            s->scene = std::make_unique<scene::Scene>(scene::read_scene(scene_path));
            check_reference_cache(s->refs,
                                  {s->refs.architecture, s->refs.model_fingerprint,
                                   scene_fingerprint(*s->scene), std::nullopt},
                                  what);
            check_reference_positions(s->refs, *s->scene, what);
            s->renderer = std::make_unique<render::SceneRenderer>(*s->scene);
        }
        return BuildingLocalizer(std::move(s));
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
    /// Time spent rendering and encoding the references (zero for a cache).
    [[nodiscard]] const PrepareTiming& prepare_timing() const noexcept {
        return state_->prepare_timing;
    }
    [[nodiscard]] double prepare_ms() const noexcept {
        return state_->prepare_timing.render_ms + state_->prepare_timing.encode_ms;
    }

  private:
    /// The network behind one architecture.
    struct Engine {
        virtual ~Engine() = default;
        virtual LocalizeResult localize(const geometry::ImageU8&, const geometry::PinholeCamera&,
                                        const LocalizeOptions&) = 0;
        virtual PanoramaResult localize_panorama(const geometry::ImageU8&,
                                                 const PanoramaOptions&) = 0;
    };
    template <nn::NetworkConfig Config> struct EngineOf final : Engine {
        Localizer<Config> localizer;
        EngineOf(const io::SafeTensors& w, const ReferenceSet& refs,
                 const render::SceneRenderer* renderer)
            : localizer(w, refs, renderer) {}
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
        explicit State(const std::filesystem::path& model_path) : weights(model_path) {}
        io::SafeTensors weights;
        std::unique_ptr<scene::Scene> scene;
        std::unique_ptr<render::SceneRenderer> renderer;
        ReferenceSet refs;
        PrepareTiming prepare_timing;
        std::unique_ptr<Engine> engine;
        std::mutex busy;
    };

    explicit BuildingLocalizer(std::unique_ptr<State> s) : state_(std::move(s)) {
        state_->engine = with_architecture(state_->weights, [&]<class Config>() {
            return std::unique_ptr<Engine>(std::make_unique<EngineOf<Config>>(
                state_->weights, state_->refs, state_->renderer.get()));
        });
    }

    std::unique_ptr<State> state_;
};

} // namespace spvloc::localize
