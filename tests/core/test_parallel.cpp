// SPDX-License-Identifier: Apache-2.0
#include <atomic>
#include <cstdlib>
#include <sched.h>
#include <string>
#include <thread>
#include <vector>

#include <doctest/doctest.h>

#include <spvloc/core.hpp>
#include <spvloc/testing/thread_count_guard.hpp>

using spvloc::testing::ThreadCountGuard;

TEST_SUITE("core") {
    TEST_CASE("core/parallel_for: visits every index exactly once, for any team size and grain") {
        const ThreadCountGuard guard;
        for (const int threads : {1, 2, 4})
            for (const std::int64_t grain : {1, 3, 64, 5000}) {
                CAPTURE(threads);
                CAPTURE(grain);
                spvloc::set_thread_count(threads);
                CHECK(spvloc::thread_count() == threads);
                std::vector<std::atomic<int>> hits(1000);
                spvloc::parallel_for(
                    7, 1000, [&](std::int64_t i) { hits[std::size_t(i)]++; }, grain);
                for (std::size_t i = 0; i < hits.size(); ++i)
                    CHECK(hits[i].load() == (i >= 7 ? 1 : 0));
            }
        int calls = 0;
        spvloc::parallel_for(5, 5, [&](std::int64_t) { ++calls; });
        spvloc::parallel_for(5, 3, [&](std::int64_t) { ++calls; });
        CHECK(calls == 0);
    }

    TEST_CASE("core/parallel_for: many short loops in a row finish (no lost wake-up)") {
        const ThreadCountGuard guard;
        spvloc::set_thread_count(3);
        std::atomic<std::int64_t> sum{0};
        for (int loop = 0; loop < 20000; ++loop)
            spvloc::parallel_for(0, 4, [&](std::int64_t i) { sum += i; });
        CHECK(sum.load() == 20000 * 6);
    }

    TEST_CASE("core/parallel_for: a nested loop runs serially in its caller's thread") {
        const ThreadCountGuard guard;
        spvloc::set_thread_count(4);
        std::atomic<int> mismatches{0}, inner{0};
        spvloc::parallel_for(0, 64, [&](std::int64_t) {
            const auto outer = std::this_thread::get_id();
            spvloc::parallel_for(0, 16, [&](std::int64_t) {
                inner++;
                if (std::this_thread::get_id() != outer)
                    mismatches++;
            });
        });
        CHECK(inner.load() == 64 * 16);
        CHECK(mismatches.load() == 0);
    }

    TEST_CASE("core/parallel_for: an exception stops the loop, reaches the caller, and the team "
              "keeps working") {
        const ThreadCountGuard guard;
        for (const int threads : {1, 2}) {
            CAPTURE(threads);
            spvloc::set_thread_count(threads);
            std::atomic<int> after_throw{0};
            CHECK_THROWS_WITH_AS(spvloc::parallel_for(0, 100000,
                                                      [&](std::int64_t i) {
                                                          if (i == 10)
                                                              throw spvloc::format_error("item 10");
                                                          if (i > 50000)
                                                              after_throw++;
                                                      }),
                                 "item 10", spvloc::format_error);
            CHECK(after_throw.load() < 50000); // chunks not yet started were skipped
            std::atomic<int> count{0};
            spvloc::parallel_for(0, 1000, [&](std::int64_t) { count++; });
            CHECK(count.load() == 1000);
        }
    }

    TEST_CASE("core/parallel_for: callers in several threads at once each get all their work") {
        const ThreadCountGuard guard;
        spvloc::set_thread_count(2);
        std::vector<std::int64_t> sums(4, 0);
        std::vector<std::thread> callers;
        for (std::size_t c = 0; c < sums.size(); ++c)
            callers.emplace_back([&, c] {
                for (int loop = 0; loop < 500; ++loop) {
                    std::atomic<std::int64_t> sum{0};
                    spvloc::parallel_for(0, 100, [&](std::int64_t i) { sum += i; });
                    sums[c] += sum.load();
                }
            });
        for (auto& t : callers)
            t.join();
        for (const std::int64_t s : sums)
            CHECK(s == 500 * 4950);
    }

    TEST_CASE("core/default_thread_count: OMP_NUM_THREADS, else the CPUs this thread may use") {
        const char* saved = std::getenv("OMP_NUM_THREADS");
        const std::string before = saved ? saved : "";
        ::setenv("OMP_NUM_THREADS", "3", 1);
        CHECK(spvloc::default_thread_count() == 3);
        ::setenv("OMP_NUM_THREADS", "0", 1); // not a positive count: ignored
        const int cpus = spvloc::default_thread_count();
        CHECK(cpus >= 1);
        CHECK(cpus <= int(std::max(1u, std::thread::hardware_concurrency())));
        ::unsetenv("OMP_NUM_THREADS");
        CHECK(spvloc::default_thread_count() == cpus);
        // Pinned to one CPU, a thread is given one thread.
        int pinned = 0;
        std::thread([&] {
            cpu_set_t one;
            CPU_ZERO(&one);
            CPU_SET(sched_getcpu(), &one);
            REQUIRE(sched_setaffinity(0, sizeof one, &one) == 0);
            pinned = spvloc::default_thread_count();
        }).join();
        CHECK(pinned == 1);
        if (saved)
            ::setenv("OMP_NUM_THREADS", before.c_str(), 1);
    }

    TEST_CASE("core/units: conversions") {
        CHECK(spvloc::mm_to_m(1500.0) == doctest::Approx(1.5));
        CHECK(spvloc::rad_to_deg(spvloc::deg_to_rad(37.0)) == doctest::Approx(37.0));
    }

    TEST_CASE("core/error: typed errors derive from spvloc::error") {
        CHECK_THROWS_AS(throw spvloc::format_error("x"), spvloc::error);
    }
}
