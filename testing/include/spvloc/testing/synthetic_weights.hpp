// SPDX-License-Identifier: Apache-2.0
/// @file Synthetic network weights for tests and benchmarks while no trained model exists: the
/// tensor names and shapes of a configuration (discovered from the network's own "missing
/// tensor" errors, so they can never drift from nn/), filled with seeded He-scaled random
/// values, identity BatchNorms, and optionally a pose head whose outputs are known constants.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <regex>
#include <string>
#include <string_view>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/io/safetensors.hpp>
#include <spvloc/nn/network.hpp>

namespace spvloc::testing {

/// An in-memory weight source (nn::WeightSource with metadata).
struct SyntheticWeights {
    struct Entry {
        std::vector<std::int64_t> shape;
        std::vector<float> data;
    };
    std::map<std::string, Entry, std::less<>> tensors;
    std::map<std::string, std::string> meta;

    [[nodiscard]] std::optional<tensor::WeightView> find(std::string_view name) const {
        const auto it = tensors.find(name);
        if (it == tensors.end())
            return std::nullopt;
        return tensor::WeightView{it->second.data, it->second.shape};
    }
    [[nodiscard]] std::optional<std::string> metadata(std::string_view key) const {
        const auto it = meta.find(std::string(key));
        return it == meta.end() ? std::nullopt : std::optional<std::string>(it->second);
    }

    /// Writes the tensors (name order) and metadata as a safetensors file.
    void write(const std::filesystem::path& path) const {
        std::vector<io::TensorRecord> records;
        for (const auto& [name, e] : tensors)
            records.push_back({name, e.shape, e.data});
        io::write_safetensors(path, records, meta);
    }
};

/// Names and shapes of every tensor configuration `Config` binds, in binding order, found by
/// constructing the network against a growing source and reading each "missing tensor" error.
template <nn::NetworkConfig Config> [[nodiscard]] SyntheticWeights discover_weights() {
    SyntheticWeights w;
    w.meta["architecture"] = std::string(Config::name);
    const std::regex missing(R"(missing tensor '([^']+)' \(expected shape \[([0-9, ]*)\]\))");
    for (;;) {
        try {
            nn::SpvlocNetwork<Config> probe(w, 1);
            return w;
        } catch (const config_error& e) {
            std::cmatch m;
            const std::string what = e.what();
            if (!std::regex_search(what.c_str(), m, missing))
                throw;
            SyntheticWeights::Entry entry;
            std::int64_t count = 1;
            const std::string dims = m[2].str();
            for (std::size_t at = 0; at < dims.size();) {
                const std::size_t comma = dims.find(',', at);
                entry.shape.push_back(std::stoll(dims.substr(at, comma - at)));
                count *= entry.shape.back();
                at = comma == std::string::npos ? dims.size() : comma + 1;
            }
            entry.data.assign(std::size_t(count), 0.0f);
            w.tensors[m[1].str()] = std::move(entry);
        }
    }
}

/// Seeded random weights of `Config`: He-normal convolutions and linear layers, zero biases,
/// identity BatchNorms (weight 1, bias 0, mean 0, var 1).
template <nn::NetworkConfig Config>
[[nodiscard]] SyntheticWeights random_weights(std::uint64_t seed = 1) {
    SyntheticWeights w = discover_weights<Config>();
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    const auto ends_with = [](const std::string& s, std::string_view suffix) {
        return s.size() >= suffix.size() &&
               s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    for (auto& [name, e] : w.tensors) {
        if (ends_with(name, "running_var") || (e.shape.size() == 1 && ends_with(name, "weight"))) {
            std::fill(e.data.begin(), e.data.end(), 1.0f);
        } else if (e.shape.size() >= 2) {
            std::int64_t fan_in = 1;
            for (std::size_t d = 1; d < e.shape.size(); ++d)
                fan_in *= e.shape[d];
            const float sd = std::sqrt(2.0f / float(std::max<std::int64_t>(fan_in, 1)));
            for (float& v : e.data)
                v = sd * normal(rng);
        }
    }
    return w;
}

/// Makes the pose head output constants: the last layers' weights are zeroed and their biases
/// set to Δt (metres, world axes) and the log-quaternion, whatever the input.
inline void set_constant_pose_head(SyntheticWeights& w, const Eigen::Vector3d& delta_t_m,
                                   const Eigen::Vector3d& log_q) {
    for (auto [layer, value] : {std::pair{"fc4_1", delta_t_m}, std::pair{"fc4_2", log_q}}) {
        const std::string base = std::string("pose_estimator_mlp.") + layer;
        auto& weight = w.tensors.at(base + ".weight").data;
        std::fill(weight.begin(), weight.end(), 0.0f);
        auto& bias = w.tensors.at(base + ".bias").data;
        for (int a = 0; a < 3; ++a)
            bias[std::size_t(a)] = float(value[a]);
    }
}

} // namespace spvloc::testing
