// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc eval`: localizes every query of a test set with a model and prints the paper's
/// Table 1 columns (6-D and 2-D), the top-3 recall, the failures split by room, a chance level
/// and timings; `--json` writes the report (see localize/evaluation.hpp).
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <spvloc/core/file.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/io/image.hpp>
#include <spvloc/io/safetensors.hpp>
#include <spvloc/localize.hpp>

#include "cli.hpp"
#include "localize_common.hpp"

namespace {

using spvloc::cli::Args;
using spvloc::cli::usage_error;
namespace fs = std::filesystem;
namespace loc = spvloc::localize;

/// --fit-confidence: fits the confidence model on the report's queries and writes the weights
/// with it as their `confidence` metadata (tensors and the other metadata unchanged).
void fit_confidence(const loc::EvaluationReport& report, const spvloc::io::SafeTensors& weights,
                    const loc::LocalizeOptions& options, const std::string& out) {
    std::vector<loc::ConfidenceFeatures> x;
    std::vector<std::uint8_t> hit;
    for (const loc::QueryRecord& q : report.records) {
        x.push_back(q.features);
        hit.push_back(q.hit());
    }
    const loc::ConfidenceModel m = loc::fit_confidence(x, hit, loc::pipeline_key(options));
    std::vector<double> fitted;
    for (const auto& f : x)
        fitted.push_back(m(f));
    const loc::Calibration c = loc::calibration(fitted, hit);
    std::map<std::string, std::string> metadata = weights.metadata();
    metadata[loc::confidence_metadata_key] = m.to_json();
    std::vector<spvloc::io::TensorRecord> tensors;
    for (const std::string& name : weights.names()) {
        const auto t = *weights.find(name);
        tensors.push_back({name, {t.shape.begin(), t.shape.end()}, t.data});
    }
    spvloc::io::write_safetensors(out, tensors, metadata);
    std::printf("confidence fitted on %zu queries for '%s': weights %.4f %.4f %.4f bias %.4f; "
                "on these queries ECE %.3f, AUROC %.3f; written to %s\n",
                x.size(), m.pipeline.c_str(), m.weights[0], m.weights[1], m.weights[2],
                m.weights[3], c.ece, c.auroc, out.c_str());
}

int run(const Args& args) {
    std::set<std::string> allowed{"testset",        "model",       "json",
                                  "threads",        "precision",   "limit",
                                  "fit-confidence", "reliability", "help"};
    allowed.insert(spvloc::cli::grid_options.begin(), spvloc::cli::grid_options.end());
    allowed.insert(spvloc::cli::ranking_options.begin(), spvloc::cli::ranking_options.end());
    allowed.insert(spvloc::cli::panorama_options.begin(), spvloc::cli::panorama_options.end());
    args.allow_only(allowed);
    const loc::GridSpec grid = spvloc::cli::grid_from_args(args);
    loc::LocalizeOptions options = spvloc::cli::ranking_from_args(args);
    options.viewport_box = false;
    const loc::PanoramaOptions panorama = spvloc::cli::panorama_from_args(args, options);
    spvloc::cli::apply_threads(args);
    const auto precision = spvloc::cli::precision_from_args(args);
    const long limit = args.integer("limit", 0);
    if (limit < 0)
        throw usage_error("--limit must be at least 0 (0: every query)");

    const std::string model = args.str("model");
    spvloc::data::TestSet set = spvloc::data::read_test_set(args.str("testset"));
    for (const char* out : {"json", "fit-confidence", "reliability"})
        if (args.has(out))
            spvloc::cli::refuse_overwriting(args.str(out), out,
                                            {model, set.folder / "testset.csv"});
    if (limit > 0 && std::size_t(limit) < set.queries.size())
        set.queries.resize(std::size_t(limit));
    loc::LocalizerBackend backend(model, grid, options, panorama, precision);
    const spvloc::io::SafeTensors& weights = backend.localizer().weights();
    const std::string arch = weights.metadata("architecture").value_or("");

    loc::EvaluationOptions eval_options;
    std::size_t last_percent = 0;
    eval_options.progress = [&](std::size_t done, std::size_t total) {
        const std::size_t percent = 100 * done / total;
        if (percent / 10 != last_percent / 10 || done == total) {
            std::fprintf(stderr, "eval: %zu/%zu queries\n", done, total);
            last_percent = percent;
        }
    };
    std::fprintf(stderr,
                 "eval: %zu queries, model %s (%s), %s grid %.2f m at z %.2f m, top %d, "
                 "refine %d (of %d candidates), candidate spacing %.2f m, verify %d (weight "
                 "%.2f)\n",
                 set.queries.size(), model.c_str(), arch.c_str(),
                 std::string(loc::grid_scheme_name(grid.scheme)).c_str(), grid.step_mm * 1e-3,
                 grid.height_mm * 1e-3, options.top_n, options.refine_iterations,
                 options.refine_candidates, options.candidate_spacing_m, options.verify_candidates,
                 options.verify_weight);
    const loc::EvaluationReport report = loc::evaluate_test_set(set, backend, eval_options);
    std::printf("%s", loc::format_report(report).c_str());
    if (args.has("json")) {
        const std::string path = args.str("json");
        spvloc::write_file_atomic(path, loc::report_json(report).dump(2) + "\n");
    }
    if (args.has("reliability")) {
        if (!report.calibration)
            throw spvloc::config_error("--reliability: the model has no confidence for these "
                                       "options (fit one with --fit-confidence)");
        spvloc::io::write_image(args.str("reliability"),
                                loc::reliability_diagram(*report.calibration));
    }
    if (args.has("fit-confidence"))
        fit_confidence(report, weights, options, args.str("fit-confidence"));
    return 0;
}

const spvloc::cli::Registrar registrar{
    "eval",
    {"eval --testset DIR --model M.safetensors [--grid global|rooms] [--grid-step M] "
     "[--height M] [--protocol recommended|paper] [--top N] [--refine K] "
     "[--refine-candidates M] [--candidate-spacing D] [--verify M] [--verify-weight W] "
     "[--views N] [--json OUT] [--reliability OUT.png] [--fit-confidence OUT.safetensors] "
     "[--threads N] [--precision P] [--limit N]",
     "localize every query of a test set; recalls, medians, chance level, timing",
     {"help"},
     run,
     spvloc::cli::joined(
         {{{"--testset DIR", "the test set folder (testset.csv, spvloc testset)"},
           {"--model M.safetensors", "the network's weights"}},
          spvloc::cli::grid_help,
          spvloc::cli::ranking_help,
          spvloc::cli::panorama_help,
          {{"--json OUT", "write the report as JSON: the tables, the room split, per-scene "
                          "results, a record per query and the confidence's calibration"},
           {"--reliability OUT.png", "draw the confidence's reliability diagram (needs a model "
                                     "with a confidence for these options)"},
           {"--fit-confidence OUT.safetensors",
            "fit the confidence model on this evaluation's queries (use the selection set) and "
            "write the weights with it"},
           {"--limit N", "evaluate the first N queries only (default 0: all)"}},
          spvloc::cli::compute_help})}};

} // namespace
