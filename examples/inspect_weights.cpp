// SPDX-License-Identifier: Apache-2.0
/// @file Example: inspect a safetensors weight file: metadata, tensors, parameter count, and
/// which network configuration its `architecture` entry selects.
///
///   example_inspect_weights [FILE]   without FILE it writes and inspects a tiny example file
#include <cstdio>
#include <string>
#include <vector>

#include <spvloc/io/safetensors.hpp>
#include <spvloc/nn/config.hpp>

int main(int argc, char** argv) {
    std::string path = argc > 1 ? argv[1] : "inspect_weights_example.safetensors";
    if (argc <= 1) {
        // Weight files are plain safetensors: float32 tensors plus string metadata.
        const std::vector<float> w(2 * 3, 0.5f), b{1.0f, -1.0f};
        spvloc::io::write_safetensors(path,
                                      {{"pose_estimator_mlp.fc4_1.weight", {2, 3}, w},
                                       {"pose_estimator_mlp.fc4_1.bias", {2}, b}},
                                      {{"architecture", "mini"}, {"format_version", "1"}});
    }
    try {
        const spvloc::io::SafeTensors file(path);
        std::printf("%s\nmetadata:\n", path.c_str());
        for (const auto& [key, value] : file.metadata())
            std::printf("  %s = %s\n", key.c_str(), value.c_str());
        std::size_t params = 0;
        const auto names = file.names();
        for (const auto& name : names) {
            const auto t = *file.find(name);
            params += t.data.size();
        }
        std::printf("%zu tensors, %zu parameters (%.1f MiB as float32)\n", names.size(), params,
                    double(params) * 4 / (1 << 20));
        for (std::size_t i = 0; i < names.size() && i < 5; ++i)
            std::printf("  %s %s\n", names[i].c_str(),
                        spvloc::tensor::shape_string(file.find(names[i])->shape).c_str());
        const std::string arch = file.metadata("architecture").value_or("(none)");
        const bool known = spvloc::nn::is_shipped_config(arch);
        std::printf("architecture '%s': %s\n", arch.c_str(),
                    known ? "loads into the configuration of that name (docs/networks.md)"
                          : "not a shipped configuration");
        return known ? 0 : 1;
    } catch (const spvloc::error& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
