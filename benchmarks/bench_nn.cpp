// SPDX-License-Identifier: Apache-2.0
/// @file Times the CNN runtime's stages on given weights and inputs (the parity files of
/// python/tools/make_parity.py) and prints one `name ms` line per stage, median of the runs:
/// the query encoder, one panorama, one (query, panorama) pair, P cached pairs, the pose branch
/// on the top 3. benchmarks/compare_torch.sh runs PyTorch on the same files and compares.
/// `--precision bf16` runs the network's convolutions with bf16 operands (tensor::GemmPrecision)
/// and also prints the largest deviation of each output from the fp32 network's.
///
/// spvloc_bench_nn CONFIG WEIGHTS IO [--panos P] [--reps N] [--precision fp32|bf16]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <spvloc/core/parallel.hpp>
#include <spvloc/io/safetensors.hpp>
#include <spvloc/nn/network.hpp>

namespace {

using namespace spvloc;

double median_ms(int reps, const std::function<void()>& fn) {
    fn(); // warm-up
    std::vector<double> t;
    for (int i = 0; i < reps; ++i) {
        const auto a = std::chrono::steady_clock::now();
        fn();
        const auto b = std::chrono::steady_clock::now();
        t.push_back(std::chrono::duration<double, std::milli>(b - a).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

tensor::View4<const float> view_of(const io::SafeTensors& st, const char* name) {
    const auto w = st.find(name);
    if (!w || w->shape.size() != 4)
        throw format_error(std::string("io file lacks a 4-d tensor '") + name + "'");
    return {w->data.data(),
            {int(w->shape[0]), int(w->shape[1]), int(w->shape[2]), int(w->shape[3])}};
}

/// Largest |a − b| over the largest |b|: how far bf16 outputs lie from fp32 ones.
double relative_deviation(std::span<const float> a, std::span<const float> b) {
    double diff = 0, size = 1e-30;
    for (std::size_t i = 0; i < a.size(); ++i) {
        diff = std::max(diff, double(std::abs(a[i] - b[i])));
        size = std::max(size, double(std::abs(b[i])));
    }
    return diff / size;
}

template <class Config>
void run(const io::SafeTensors& weights, const io::SafeTensors& io, int panos, int reps,
         tensor::GemmPrecision precision) {
    nn::SpvlocNetwork<Config> net(weights, 8);
    net.set_precision(precision);
    const auto query = view_of(io, "query");
    const auto pano = view_of(io, "pano").batch(0, 1);
    nn::QueryFeatures q;
    tensor::Tensor<float> one, feats(nn::SpvlocNetwork<Config>::pano_feature_shape(panos));
    std::printf("query_ms %.3f\n", median_ms(reps, [&] { net.encode_query(query, q); }));
    std::printf("pano_ms %.3f\n", median_ms(reps, [&] { net.encode_panoramas(pano, one); }));
    // P cached panorama features: copies of the encoded one (the cost does not depend on values).
    for (int p = 0; p < panos; ++p)
        std::copy_n(one.data(), one.size(), feats.data() + std::size_t(p) * one.size());
    std::vector<float> scores(static_cast<std::size_t>(panos)), one_score(1);
    std::printf("pair_ms %.3f\n", median_ms(reps, [&] { net.score(q, one.view(), one_score); }));
    // Cached panoramas come with their query-independent pair terms (r3's panorama part).
    tensor::Tensor<float> terms;
    net.pair_terms(feats.view(), terms);
    std::printf("pairs_ms %.3f\n", median_ms(std::max(1, reps / 2),
                                             [&] { net.score(q, feats.view(), scores, &terms); }));
    tensor::Tensor<float> rs, ru;
    nn::PoseOutputs pose;
    std::printf("pose3_ms %.3f\n", median_ms(reps, [&] {
                    net.correlate(q, feats.view().batch(0, 3), nullptr, rs, ru);
                    net.pose(ru, 1.2f, pose);
                }));
    std::printf("workspace_mib %.1f\n", double(net.workspace_floats()) * 4 / (1 << 20));
    if (precision == tensor::GemmPrecision::fp32)
        return;
    nn::SpvlocNetwork<Config> exact(weights, 8);
    nn::QueryFeatures eq;
    tensor::Tensor<float> eone;
    std::vector<float> escores(scores.size());
    exact.encode_query(query, eq);
    exact.encode_panoramas(pano, eone);
    exact.score(eq, feats.view(), escores, &terms);
    std::printf("bf16_deviation query %.2e pano %.2e scores %.2e (largest |bf16 - fp32| over the "
                "largest |fp32|)\n",
                relative_deviation(q.f_hat.span(), eq.f_hat.span()),
                relative_deviation(one.span(), eone.span()), relative_deviation(scores, escores));
}

} // namespace

int main(int argc, char** argv) {
    if (argc < 4) {
        std::fprintf(stderr,
                     "usage: %s CONFIG WEIGHTS IO [--panos P] [--reps N] [--precision fp32|bf16]  "
                     "(CONFIG: %s)\n",
                     argv[0], nn::shipped_config_names().c_str());
        return 2;
    }
    int panos = 40, reps = 5;
    auto precision = tensor::GemmPrecision::fp32;
    for (int i = 4; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--panos"))
            panos = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--reps"))
            reps = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--precision") && !std::strcmp(argv[i + 1], "bf16"))
            precision = tensor::GemmPrecision::bf16;
    }
    try {
        const std::string config = argv[1];
        const io::SafeTensors weights(argv[2]), io(argv[3]);
        std::printf("threads %d\nprecision %s\n", thread_count(),
                    tensor::gemm_precision_name(precision));
        nn::dispatch(config,
                     [&]<class Config>() { run<Config>(weights, io, panos, reps, precision); });
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
