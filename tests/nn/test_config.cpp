// SPDX-License-Identifier: Apache-2.0
/// @file The shipped configurations' one list: dispatch by name, the names, and the refusal of
/// another name.
#include <string>
#include <string_view>

#include <doctest/doctest.h>

#include <spvloc/nn/config.hpp>

using namespace spvloc;

TEST_SUITE("nn") {
    TEST_CASE("dispatch picks each shipped configuration by name and refuses another") {
        CHECK(nn::shipped_config_names() ==
              "paper, resnet18, mini, mini-deep, mini-wide, mini-q256");
        const auto name_of = []<class Config>() { return std::string(Config::name); };
        for (std::string_view name :
             {"paper", "resnet18", "mini", "mini-deep", "mini-wide", "mini-q256"}) {
            CHECK(nn::is_shipped_config(name));
            CHECK(nn::dispatch(name, name_of) == name);
        }
        CHECK(nn::dispatch("paper", []<class Config>() { return Config::query_size; }) == 256);
        CHECK(nn::dispatch("mini", []<class Config>() { return Config::query_size; }) == 128);
        static_assert(!nn::is_shipped_config("alexnet") && !nn::is_shipped_config(""));
        CHECK_THROWS_WITH_AS(
            (void)nn::dispatch("alexnet", name_of, "--arch"),
            "--arch 'alexnet' is not one of paper, resnet18, mini, mini-deep, mini-wide, mini-q256",
            config_error);
    }
}
