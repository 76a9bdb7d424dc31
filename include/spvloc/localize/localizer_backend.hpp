// SPDX-License-Identifier: Apache-2.0
/// @file LocalizerBackend: the real localizer as an EvaluationBackend (evaluate_test_set, what
/// `spvloc eval` runs). One BuildingLocalizer, so one network and one workspace, serves the
/// whole test set: each scene is made current with use_scene, each query localized with the
/// options given.
#pragma once

#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include <spvloc/core/units.hpp>
#include <spvloc/data/test_set.hpp>
#include <spvloc/geometry/pinhole.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/localize/building_localizer.hpp>
#include <spvloc/localize/evaluation.hpp>
#include <spvloc/localize/options.hpp>
#include <spvloc/localize/panorama.hpp>
#include <spvloc/scene/scene.hpp>

namespace spvloc::localize {

/// Per scene it reads the folder and prepares its references on `grid`; per query it returns
/// the top-n poses, the final estimate first (refined when refinement is on), with their
/// scores, refinement scores and verifications, and the final estimate's confidence; a
/// panorama query (FoV 2π) is localized with `panorama` and answers its hypotheses by support.
/// Rooms are the scene's.
class LocalizerBackend {
  public:
    /// Reads the weights at `model_path` (BuildingLocalizer's constructor, which throws naming
    /// the file; the network in `precision`). check_options refuses bad `options` here, before
    /// any scene is prepared.
    LocalizerBackend(const std::filesystem::path& model_path, const GridSpec& grid,
                     const LocalizeOptions& options, const PanoramaOptions& panorama,
                     tensor::GemmPrecision precision = tensor::GemmPrecision::fp32)
        : localizer_(model_path, precision), grid_(grid), options_(options), panorama_(panorama) {
        check_options(options_);
        check_options(panorama_.view_options);
    }

    std::vector<Eigen::Vector3d> prepare(const std::filesystem::path& folder) {
        localizer_.use_scene(folder, grid_);
        return localizer_.references().positions_m;
    }

    RankedEstimates localize(const io::Image& image, double fov_rad) {
        if (fov_rad >= deg_to_rad(data::panorama_fov_deg)) { // a panorama query
            const PanoramaResult p = localizer_.localize_panorama(image, panorama_);
            RankedEstimates answer;
            for (const PanoramaHypothesis& h : p.hypotheses) {
                answer.poses.push_back(h.pose());
                EstimateSignals s;
                s.score = h.support;
                answer.signals.push_back(s);
            }
            return answer;
        }
        const LocalizeResult r = localizer_.localize(
            image, geometry::PinholeCamera::from_fov(fov_rad, image.width, image.height), options_);
        RankedEstimates answer{r.ranked_poses()};
        for (std::size_t i : r.ranking()) {
            const Candidate& c = r.candidates[i];
            EstimateSignals s;
            s.score = c.score;
            if (!c.refinement.empty())
                s.refined_score = c.refinement.back().score;
            if (c.verification >= 0.0f)
                s.verification = c.verification;
            answer.signals.push_back(s);
        }
        answer.features = r.confidence_features;
        answer.confidence = r.confidence;
        return answer;
    }

    [[nodiscard]] int room_at(double x_m, double y_m) const {
        return scene::room_at(*localizer_.scene(), x_m, y_m);
    }

    /// The localizer: its weights, and the current scene's references.
    [[nodiscard]] const BuildingLocalizer& localizer() const noexcept { return localizer_; }

  private:
    BuildingLocalizer localizer_;
    GridSpec grid_;
    LocalizeOptions options_;
    PanoramaOptions panorama_;
};

} // namespace spvloc::localize
