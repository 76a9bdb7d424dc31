// SPDX-License-Identifier: Apache-2.0
/// @file `spvloc version`: prints the library version.
#include <cstdio>

#include <spvloc/version.hpp>

#include "cli.hpp"

namespace {

const spvloc::cli::Registrar registrar{"version",
                                       {"version",
                                        "print the library version",
                                        {"help"},
                                        [](const spvloc::cli::Args& args) {
                                            args.allow_only({"help"});
                                            std::printf("spvloc %d.%d.%d\n", SPVLOC_VERSION_MAJOR,
                                                        SPVLOC_VERSION_MINOR, SPVLOC_VERSION_PATCH);
                                            return 0;
                                        },
                                        {}}};

} // namespace
