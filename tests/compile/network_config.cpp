// SPDX-License-Identifier: Apache-2.0
/// @file Compile test of the NetworkConfig concept (tests/CMakeLists.txt builds it twice): with
/// SPVLOC_VALID_CONFIG the shipped MiniConfig must compile; without it, a configuration whose
/// query size is not a multiple of 32 must be refused where the network is named, with an error
/// that names the concept, rather than deep inside the backbones.
#include <spvloc/nn/network.hpp>

namespace nn = spvloc::nn;

#ifdef SPVLOC_VALID_CONFIG
using Config = nn::MiniConfig;
#else
struct Config : nn::MiniConfig {
    static constexpr int query_size = 100;
};
#endif

int main() {
    return sizeof(nn::SpvlocNetwork<Config>) > 0 ? 0 : 1;
}
