// SPDX-License-Identifier: Apache-2.0
/// @file Shared plumbing of the spvloc CLI: argument parsing and self-registering subcommands.
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/core/parallel.hpp>
#include <spvloc/scene/s3d.hpp>
#include <spvloc/tensor/gemm.hpp>

namespace spvloc::cli {

/// Bad command-line usage; main prints it with the subcommand's usage and exits 2.
class usage_error : public spvloc::error {
  public:
    using spvloc::error::error;
};

/// A finite number, or usage_error saying that `what` (a flag, or a field of a list line)
/// expects one.
[[nodiscard]] inline double parse_number(const std::string& what, const std::string& text) {
    double value = 0;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value))
        throw usage_error(what + " expects a finite number, got '" + text + "'");
    return value;
}

/// Comma-separated finite numbers ("1.0,2,3"), exactly `count` of them, or usage_error naming
/// `what`.
[[nodiscard]] inline std::vector<double> parse_numbers(const std::string& what,
                                                       const std::string& text, std::size_t count) {
    std::vector<double> out;
    for (std::size_t start = 0;;) {
        const auto comma = text.find(',', start);
        out.push_back(parse_number(what, text.substr(start, comma - start)));
        if (comma == std::string::npos)
            break;
        start = comma + 1;
    }
    if (out.size() != count)
        throw usage_error(what + " expects " + std::to_string(count) +
                          " comma-separated numbers, got '" + text + "'");
    return out;
}

/// Parsed arguments: positionals, `--key value` options and `--flag` switches.
/// Each subcommand declares which names are flags; everything else after `--` takes a value.
class Args {
  public:
    Args(std::vector<std::string> argv, const std::set<std::string>& flags) {
        for (std::size_t i = 0; i < argv.size(); ++i) {
            const std::string& a = argv[i];
            if (a.rfind("--", 0) == 0 && a.size() > 2) {
                std::string key = a.substr(2);
                if (const auto eq = key.find('='); eq != std::string::npos) {
                    options_[key.substr(0, eq)] = key.substr(eq + 1);
                } else if (flags.count(key)) {
                    flags_.insert(key);
                } else if (i + 1 >= argv.size()) {
                    without_value_ = key; // allow_only() says first whether it is known at all
                } else {
                    options_[key] = argv[++i];
                }
            } else {
                positional_.push_back(a);
            }
        }
    }

    [[nodiscard]] const std::vector<std::string>& positional() const noexcept {
        return positional_;
    }
    [[nodiscard]] bool flag(const std::string& name) const { return flags_.count(name) > 0; }
    [[nodiscard]] bool has(const std::string& name) const { return options_.count(name) > 0; }

    /// The option's text, or throws usage_error when it is missing.
    [[nodiscard]] std::string str(const std::string& name) const {
        auto it = options_.find(name);
        if (it == options_.end())
            throw usage_error("missing required option --" + name);
        return it->second;
    }
    [[nodiscard]] std::string str(const std::string& name, std::string fallback) const {
        return has(name) ? str(name) : fallback;
    }

    /// A finite number, or throws usage_error naming the option.
    [[nodiscard]] double number(const std::string& name) const {
        return parse_number("--" + name, str(name));
    }
    [[nodiscard]] double number(const std::string& name, double fallback) const {
        return has(name) ? number(name) : fallback;
    }
    [[nodiscard]] long integer(const std::string& name, long fallback) const {
        if (!has(name))
            return fallback;
        const std::string text = str(name);
        long value = 0;
        auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
        if (ec != std::errc() || end != text.data() + text.size())
            throw usage_error("--" + name + " expects an integer, got '" + text + "'");
        return value;
    }
    /// An integer option in [lo, hi], or throws usage_error naming the option and the bounds.
    [[nodiscard]] long integer(const std::string& name, long fallback, long lo, long hi) const {
        const long value = integer(name, fallback);
        if (value < lo || value > hi)
            throw usage_error("--" + name + " must be in [" + std::to_string(lo) + ", " +
                              std::to_string(hi) + "], got " + std::to_string(value));
        return value;
    }

    /// Comma-separated finite numbers ("1.0,2,3"), exactly `count` of them.
    [[nodiscard]] std::vector<double> numbers(const std::string& name, std::size_t count) const {
        return parse_numbers("--" + name, str(name), count);
    }

    /// Rejects options the subcommand does not know, naming the first one, then a last option
    /// without its value.
    void allow_only(const std::set<std::string>& names) const {
        for (auto& [key, value] : options_)
            if (!names.count(key))
                throw usage_error("unknown option --" + key);
        for (auto& key : flags_)
            if (!names.count(key))
                throw usage_error("unknown option --" + key);
        if (!without_value_.empty()) {
            if (!names.count(without_value_))
                throw usage_error("unknown option --" + without_value_);
            throw usage_error("option --" + without_value_ + " needs a value");
        }
    }

  private:
    std::vector<std::string> positional_;
    std::map<std::string, std::string> options_;
    std::set<std::string> flags_;
    std::string without_value_; ///< a last `--key` with nothing after it
};

/// Applies `--threads N` when given: N in [1, 4 x this machine's CPUs] (each thread is a
/// stack), else a usage error naming the bound. Absent: spvloc::default_thread_count().
inline void apply_threads(const Args& args) {
    if (!args.has("threads"))
        return;
    const unsigned cpus = std::max(1u, std::thread::hardware_concurrency());
    const long most = 4L * long(cpus), n = args.integer("threads", 0);
    if (n < 1 || n > most)
        throw usage_error("--threads must be in [1, " + std::to_string(most) + "] (4 x this " +
                          "machine's " + std::to_string(cpus) + " CPUs), got " + std::to_string(n));
    spvloc::set_thread_count(int(n));
}

/// `--precision fp32|bf16` (default fp32): how the network's convolutions multiply
/// (tensor::GemmPrecision). bf16 without its kernel in this build says so on stderr and
/// computes fp32.
[[nodiscard]] inline tensor::GemmPrecision precision_from_args(const Args& args) {
    const std::string p = args.str("precision", "fp32");
    const auto precision = tensor::gemm_precision_named(p);
    if (!precision)
        throw usage_error("--precision must be fp32 or bf16, got '" + p + "'");
    const tensor::GemmPrecision effective = tensor::effective_precision(*precision);
    if (effective != *precision)
        std::fprintf(stderr, "note: --precision bf16 needs AVX512-BF16, which this build lacks; "
                             "computing in fp32\n");
    return effective;
}

/// The files a scene argument (a folder or its annotation_3d.json) is read from.
[[nodiscard]] inline std::vector<std::filesystem::path> scene_inputs(const std::string& scene) {
    const scene::SceneFiles f = scene::scene_files(scene);
    std::vector<std::filesystem::path> out{f.annotation};
    for (const auto& p : {f.objects, f.appearance})
        if (!p.empty())
            out.push_back(p);
    return out;
}

/// Refuses (usage error naming --`flag`) an output path that is one of the command's inputs:
/// `prepare --model m.st --out m.st` would replace the model by a cache.
inline void refuse_overwriting(const std::string& out, const std::string& flag,
                               const std::vector<std::filesystem::path>& inputs) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path target = fs::weakly_canonical(out, ec);
    for (const fs::path& in : inputs) {
        const bool same = fs::exists(out, ec) && fs::exists(in, ec)
                              ? fs::equivalent(out, in, ec)
                              : target == fs::weakly_canonical(in, ec);
        if (same)
            throw usage_error("--" + flag + " " + out + " is one of the inputs (" + in.string() +
                              "); writing it would destroy it");
    }
}

/// One option of a subcommand as `--help` explains it: its spelling with its value
/// ("--top N") and what it does, with its default.
struct OptionHelp {
    std::string option;
    std::string text;
};

/// The options of several lists, in order.
[[nodiscard]] inline std::vector<OptionHelp>
joined(std::initializer_list<std::vector<OptionHelp>> parts) {
    std::vector<OptionHelp> out;
    for (const auto& part : parts)
        out.insert(out.end(), part.begin(), part.end());
    return out;
}

/// Options shared by the commands that run the network: its threads and precision.
inline const std::vector<OptionHelp> compute_help{
    {"--threads N", "worker threads of the network and the renderer (default: OMP_NUM_THREADS, "
                    "else the CPUs this process may use)"},
    {"--precision P", "fp32 (default) or bf16: the convolutions' operands rounded to bfloat16, "
                      "fp32 accumulation (faster on CPUs with AVX512-BF16; fp32 without)"}};

/// A subcommand: its usage line, the switches that take no value, its body (returns the exit
/// code), and what each of its options does (printed by `--help`).
struct Command {
    std::string usage;
    std::string summary;
    std::set<std::string> flags;
    std::function<int(const Args&)> run;
    std::vector<OptionHelp> options;
};

/// `spvloc NAME --help`: the usage line, the summary and every option.
[[nodiscard]] inline std::string help_text(const Command& c) {
    std::string out = "usage: spvloc " + c.usage + "\n\n" + c.summary + "\n";
    if (!c.options.empty())
        out += "\noptions:\n";
    for (const OptionHelp& o : c.options) {
        const std::string pad(o.option.size() < 26 ? 26 - o.option.size() : 1, ' ');
        out += "  " + o.option + pad + o.text + "\n";
    }
    return out;
}

/// All subcommands by name; each commands/<name>.cpp adds itself with a static Registrar.
inline std::map<std::string, Command>& registry() {
    static std::map<std::string, Command> commands;
    return commands;
}

struct Registrar {
    Registrar(const std::string& name, Command command) { registry()[name] = std::move(command); }
};

} // namespace spvloc::cli
