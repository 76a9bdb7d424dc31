// SPDX-License-Identifier: Apache-2.0
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/io/safetensors.hpp>
#include <spvloc/nn/network.hpp>

namespace {

namespace fs = std::filesystem;
using spvloc::io::SafeTensors;

fs::path out_path(const std::string& name) {
    return fs::path(SPVLOC_TEST_OUTPUT_DIR) / name;
}

/// Writes a raw safetensors file: header JSON text and data bytes as given (for bad inputs).
fs::path write_raw(const std::string& name, const std::string& header,
                   const std::vector<unsigned char>& data, std::uint64_t header_len = 0) {
    const auto p = out_path(name);
    std::ofstream f(p, std::ios::binary);
    const std::uint64_t len = header_len ? header_len : header.size();
    f.write(reinterpret_cast<const char*>(&len), 8);
    f.write(header.data(), std::streamsize(header.size()));
    f.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
    return p;
}

std::string error_of(const fs::path& p) {
    try {
        SafeTensors st(p);
    } catch (const spvloc::format_error& e) {
        return e.what();
    }
    return "";
}

} // namespace

TEST_SUITE("io") {
    TEST_CASE("io/safetensors: write then read round-trips tensors and metadata") {
        const std::vector<float> a{1.f, -2.f, 3.5f, 4.f, 5.f, 6.f}, b{7.f};
        const auto p = out_path("roundtrip.safetensors");
        spvloc::io::write_safetensors(p, {{"layer.weight", {2, 3}, a}, {"layer.bias", {1}, b}},
                                      {{"architecture", "mini"}, {"format_version", "1"}});
        const SafeTensors st(p);
        const auto w = st.find("layer.weight");
        REQUIRE(w.has_value());
        CHECK(std::vector<std::int64_t>(w->shape.begin(), w->shape.end()) ==
              std::vector<std::int64_t>{2, 3});
        CHECK(std::vector<float>(w->data.begin(), w->data.end()) == a);
        CHECK(st.find("layer.bias")->data[0] == 7.f);
        CHECK_FALSE(st.find("missing").has_value());
        CHECK(st.metadata("architecture") == "mini");
        CHECK(st.names().size() == 2);
        CHECK_NOTHROW(st.require_architecture("mini"));
        CHECK_THROWS_AS(st.require_architecture("paper"), spvloc::config_error);
    }

    TEST_CASE("io/safetensors: F16 and BF16 are widened to float32") {
        // 1.0, -2.0, 0.5 and a subnormal (2^-24) in F16; 1.0 and -3.0 in BF16.
        const std::vector<unsigned char> data{0x00, 0x3c, 0x00, 0xc0, 0x00, 0x38,
                                              0x01, 0x00, 0x80, 0x3f, 0x40, 0xc0};
        const auto p = write_raw("half.safetensors",
                                 R"({"h":{"dtype":"F16","shape":[4],"data_offsets":[0,8]},)"
                                 R"("b":{"dtype":"BF16","shape":[2],"data_offsets":[8,12]}})",
                                 data);
        const SafeTensors st(p);
        const auto h = st.find("h")->data;
        CHECK(h[0] == 1.f);
        CHECK(h[1] == -2.f);
        CHECK(h[2] == 0.5f);
        CHECK(h[3] == doctest::Approx(5.960464477539063e-08));
        CHECK(st.find("b")->data[0] == 1.f);
        CHECK(st.find("b")->data[1] == -3.f);
    }

    TEST_CASE("io/safetensors: bad files are rejected with a clear error") {
        const std::vector<unsigned char> four(4, 0);
        SUBCASE("truncated file") {
            const auto p = out_path("truncated.safetensors");
            std::ofstream(p, std::ios::binary).write("abc", 3);
            CHECK(error_of(p).find("truncated") != std::string::npos);
        }
        SUBCASE("header length past the end") {
            const auto p = write_raw("long_header.safetensors", "{}", {}, 1000);
            CHECK(error_of(p).find("runs past the end") != std::string::npos);
        }
        SUBCASE("invalid JSON") {
            const auto p = write_raw("bad_json.safetensors", "{\"a\":", {});
            CHECK(error_of(p).find("invalid JSON") != std::string::npos);
        }
        SUBCASE("unsupported dtype") {
            const auto p = write_raw("i64.safetensors",
                                     R"({"t":{"dtype":"I64","shape":[1],"data_offsets":[0,8]}})",
                                     std::vector<unsigned char>(8, 0));
            const auto e = error_of(p);
            CHECK(e.find("'t'") != std::string::npos);
            CHECK(e.find("I64") != std::string::npos);
        }
        SUBCASE("offsets out of range") {
            const auto p =
                write_raw("range.safetensors",
                          R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", four);
            CHECK(error_of(p).find("outside") != std::string::npos);
        }
        SUBCASE("shape disagrees with the byte range") {
            const auto p =
                write_raw("size.safetensors",
                          R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})", four);
            CHECK(error_of(p).find("needs 8 bytes") != std::string::npos);
        }
        SUBCASE("overlapping tensors") {
            const auto p = write_raw("overlap.safetensors",
                                     R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                     R"("b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                                     std::vector<unsigned char>(8, 0));
            CHECK(error_of(p).find("overlap") != std::string::npos);
        }
        SUBCASE("missing file") {
            CHECK_THROWS_AS(SafeTensors(out_path("does_not_exist.safetensors")), spvloc::io_error);
        }
    }

    TEST_CASE("io/safetensors: a file of another architecture is refused by the network") {
        const std::vector<float> one{1.f};
        const auto p = out_path("arch.safetensors");
        spvloc::io::write_safetensors(p, {{"x", {1}, one}}, {{"architecture", "mini"}});
        const SafeTensors st(p);
        try {
            spvloc::nn::SpvlocNetwork<spvloc::nn::PaperConfig> net(st);
            FAIL("no error");
        } catch (const spvloc::config_error& e) {
            const std::string msg = e.what();
            CHECK(msg.find("'mini'") != std::string::npos);
            CHECK(msg.find("'paper'") != std::string::npos);
        }
    }

    TEST_CASE("io/safetensors: a missing or mis-shaped weight names the key and both shapes") {
        const std::vector<float> w(24 * 3 * 3 * 3, 0.f), small(4, 0.f);
        const auto p = out_path("partial.safetensors");
        spvloc::io::write_safetensors(p, {{"query_embedder.layers_1.0.0.weight", {24, 3, 3, 3}, w}},
                                      {{"architecture", "paper"}});
        try {
            spvloc::nn::SpvlocNetwork<spvloc::nn::PaperConfig> net(SafeTensors{p});
            FAIL("no error");
        } catch (const spvloc::config_error& e) {
            CHECK(std::string(e.what()).find("query_embedder.layers_1.0.1.weight") !=
                  std::string::npos);
        }
        const auto q = out_path("misshaped.safetensors");
        spvloc::io::write_safetensors(q, {{"query_embedder.layers_1.0.0.weight", {2, 2}, small}});
        try {
            spvloc::nn::SpvlocNetwork<spvloc::nn::PaperConfig> net(SafeTensors{q});
            FAIL("no error");
        } catch (const spvloc::shape_error& e) {
            const std::string msg = e.what();
            CHECK(msg.find("query_embedder.layers_1.0.0.weight") != std::string::npos);
            CHECK(msg.find("[2, 2]") != std::string::npos);
            CHECK(msg.find("[24, 3, 3, 3]") != std::string::npos);
        }
    }
}
