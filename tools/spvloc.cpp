// SPDX-License-Identifier: Apache-2.0
/// @file Entry point of the spvloc CLI: dispatches to the registered subcommands.
#include <cstdio>
#include <exception>
#include <new>

#include "cli.hpp"

namespace {

void print_help() {
    std::fprintf(stderr, "usage: spvloc <command> [options]\n\ncommands:\n");
    for (auto& [name, command] : spvloc::cli::registry())
        std::fprintf(stderr, "  %-13s %s\n", name.c_str(), command.summary.c_str());
}

} // namespace

int main(int argc, char** argv) {
    using namespace spvloc::cli;
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        print_help();
        return argc < 2 ? 2 : 0;
    }
    const std::string name = argv[1];
    auto it = registry().find(name);
    if (it == registry().end()) {
        std::fprintf(stderr, "spvloc: unknown command '%s'\n", name.c_str());
        print_help();
        return 2;
    }
    const Command& command = it->second;
    try {
        Args args(std::vector<std::string>(argv + 2, argv + argc), command.flags);
        if (args.flag("help")) {
            std::printf("%s", help_text(command).c_str());
            return 0;
        }
        return command.run(args);
    } catch (const usage_error& e) {
        std::fprintf(stderr, "spvloc %s: %s\nusage: spvloc %s\n", name.c_str(), e.what(),
                     command.usage.c_str());
        return 2;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr,
                     "spvloc %s: error: out of memory: the inputs or options ask for more memory "
                     "than this machine has\n",
                     name.c_str());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "spvloc %s: error: %s\n", name.c_str(), e.what());
        return 1;
    }
}
