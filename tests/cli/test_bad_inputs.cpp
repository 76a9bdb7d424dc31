// SPDX-License-Identifier: Apache-2.0
/// @file Table-driven bad-input tests of the spvloc CLI: every row of bad_inputs.txt runs the
/// binary once (with a timeout) and must end with the expected exit status and message; a
/// signal, a sanitizer report or a hang fails the row. A second case checks that every
/// registered subcommand has rows.
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include <doctest/doctest.h>

namespace {

namespace fs = std::filesystem;

/// One row: `name | exit status | expected output substring | arguments`.
struct Row {
    int line = 0;
    std::string name;
    int exit_status = 0;
    std::string expect;
    std::vector<std::string> args;
};

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
    return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
    for (auto p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
        s.replace(p, from.size(), to);
    return s;
}

const fs::path out_dir = fs::path(SPVLOC_TEST_OUTPUT_DIR) / "cli";

std::vector<Row> read_table() {
    std::ifstream in(fs::path(SPVLOC_SOURCE_DIR) / "tests" / "cli" / "bad_inputs.txt");
    REQUIRE(in);
    std::vector<Row> rows;
    std::string text;
    for (int line = 1; std::getline(in, text); ++line) {
        if (trim(text).empty() || trim(text)[0] == '#')
            continue;
        std::vector<std::string> cols;
        std::stringstream ss(text);
        for (std::string c; std::getline(ss, c, '|');)
            cols.push_back(trim(c));
        INFO("bad_inputs.txt line " << line << ": " << text);
        REQUIRE(cols.size() == 4);
        Row r{line, cols[0], std::stoi(cols[1]), cols[2], {}};
        std::stringstream args(cols[3]);
        for (std::string a; args >> a;)
            r.args.push_back(replace_all(replace_all(a, "@DATA@", SPVLOC_TEST_DATA_DIR), "@OUT@",
                                         out_dir.string()));
        rows.push_back(std::move(r));
    }
    return rows;
}

/// Result of one run: exit status (or -signal, or timed_out) and stdout + stderr.
struct Run {
    int status = 0;
    bool signalled = false, timed_out = false;
    std::string output;
};

Run run_cli(const std::vector<std::string>& args, double timeout_s = 60.0) {
    const fs::path log = out_dir / ("run_" + std::to_string(::getpid()) + ".log");
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(fd, 1);
        ::dup2(fd, 2);
        // A sanitizer report must not pass for an orderly exit 1.
        ::setenv("ASAN_OPTIONS", "abort_on_error=1:detect_leaks=1", 0);
        ::setenv("UBSAN_OPTIONS", "halt_on_error=1:abort_on_error=1:print_stacktrace=1", 0);
        std::vector<char*> argv{const_cast<char*>(SPVLOC_CLI_PATH)};
        for (const auto& a : args)
            argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    Run r;
    int wstatus = 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (::waitpid(pid, &wstatus, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, &wstatus, 0);
            r.timed_out = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    r.signalled = WIFSIGNALED(wstatus);
    r.status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -WTERMSIG(wstatus);
    std::ifstream in(log);
    r.output.assign(std::istreambuf_iterator<char>(in), {});
    return r;
}

} // namespace

TEST_SUITE("cli") {
    TEST_CASE("every bad input ends in its exit status and message, never a signal or a hang") {
        fs::remove_all(out_dir);
        fs::create_directories(out_dir);
        const std::vector<Row> rows = read_table();
        REQUIRE(rows.size() > 10);
        std::set<std::string> names;
        for (const Row& row : rows) {
            INFO("row '" << row.name << "' (bad_inputs.txt line " << row.line << ")");
            CHECK_MESSAGE(names.insert(row.name).second, "duplicate row name");
            const Run r = run_cli(row.args);
            INFO("output: " << r.output);
            CHECK_FALSE(r.timed_out);
            CHECK_FALSE(r.signalled);
            CHECK(r.status == row.exit_status);
            CHECK(r.output.find(row.expect) != std::string::npos);
            CHECK(r.output.find("Sanitizer") == std::string::npos);
            CHECK(r.output.find("runtime error:") == std::string::npos);
        }
    }

    TEST_CASE("every registered subcommand has bad-input rows") {
        fs::create_directories(out_dir);
        const Run help = run_cli({"--help"});
        REQUIRE(help.status == 0);
        std::set<std::string> covered;
        for (const Row& row : read_table())
            if (!row.args.empty())
                covered.insert(row.args[0]);
        std::stringstream ss(help.output);
        int commands = 0;
        for (std::string line; std::getline(ss, line);) {
            if (line.rfind("  ", 0) != 0)
                continue;
            std::stringstream words(line);
            std::string command;
            words >> command;
            ++commands;
            CHECK_MESSAGE(covered.count(command), "no rows for `spvloc " << command << "`");
        }
        CHECK(commands >= 5);
    }
}
