// SPDX-License-Identifier: Apache-2.0
/// @file parallel_for over one persistent team of threads, built on the standard library.
///
/// Why not OpenMP: an OpenMP loop ends at a barrier that every thread of the team must reach,
/// so on a busy machine each loop waits for a thread the OS has not scheduled yet, once per
/// network layer (the paper network took 11× TorchScript's time under load). Here a loop ends
/// when every *claimed* chunk is done: the caller works too and takes the chunks a late worker
/// has not claimed, and a worker that wakes after the loop finds nothing left. Idle workers
/// spin for a few microseconds (layers follow each other that fast), then sleep on a futex
/// (std::atomic::wait), so they cost nothing between queries. docs/runtime.md, "Threads".
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#if defined(__linux__)
#include <sched.h>
#endif
#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace spvloc {

/// Threads parallel_for uses unless set_thread_count says otherwise: OMP_NUM_THREADS when it is
/// a positive number (the variable users already set to limit a process), else the CPUs this
/// process may run on (its affinity mask), capped by its cgroup's CPU quota (a container's
/// `--cpus`). Read once, at the first parallel_for.
[[nodiscard]] inline int default_thread_count() {
    if (const char* env = std::getenv("OMP_NUM_THREADS")) {
        char* end = nullptr;
        const long n = std::strtol(env, &end, 10);
        if (end != env && n > 0)
            return int(std::min<long>(n, 1024));
    }
    int cpus = int(std::max(1u, std::thread::hardware_concurrency()));
#if defined(__linux__)
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set) == 0)
        cpus = std::max(1, CPU_COUNT(&set));
    std::ifstream quota_file("/sys/fs/cgroup/cpu.max"); // cgroup v2: "QUOTA PERIOD" or "max ..."
    std::string quota;
    double period = 0;
    if (quota_file >> quota >> period && quota != "max" && period > 0) {
        const double share = std::atof(quota.c_str()) / period;
        if (share > 0)
            cpus = std::min(cpus, std::max(1, int(share + 0.999)));
    }
#endif
    return cpus;
}

namespace detail {

/// True on the team's workers and in a caller while its loop runs: a nested parallel_for runs
/// serially in the thread that calls it.
inline thread_local bool inside_parallel_for = false;

/// The process's one team: workers are started on first use and joined at exit; one loop runs
/// on it at a time (a second caller meanwhile runs its loop alone, serially).
class ThreadTeam {
  public:
    static ThreadTeam& instance() {
        static ThreadTeam team;
        return team;
    }

    ThreadTeam(const ThreadTeam&) = delete;
    ThreadTeam& operator=(const ThreadTeam&) = delete;

    ~ThreadTeam() {
        stop_.store(true);
        generation_.fetch_add(1, std::memory_order_release);
        generation_.notify_all();
        for (std::thread& t : workers_)
            t.join();
    }

    [[nodiscard]] int size() const noexcept { return size_.load(std::memory_order_relaxed); }
    void resize(int n) noexcept { size_.store(std::max(1, n), std::memory_order_relaxed); }

    /// Runs fn(i) for i in [begin, end) in chunks of `grain`, the caller included; rethrows
    /// the first exception fn threw (chunks not yet started are skipped). False, with nothing
    /// run, when another thread's loop holds the team.
    template <class Fn> bool run(std::int64_t begin, std::int64_t end, std::int64_t grain, Fn& fn) {
        std::unique_lock busy(run_mutex_, std::try_to_lock);
        if (!busy)
            return false;
        const int helpers = size() - 1;
        while (int(workers_.size()) < helpers)
            workers_.emplace_back([this, w = int(workers_.size())] { work(w); });
        // At most 2^31 chunks, so the count of chunks left fits the futex word.
        grain = std::max(
            {grain, std::int64_t(1), (end - begin) / std::numeric_limits<std::int32_t>::max() + 1});
        const std::uint32_t id = generation_.load(std::memory_order_relaxed) + 1;
        {
            std::lock_guard lock(job_mutex_);
            job_ = Job{.call = [](void* f, std::int64_t i) { (*static_cast<Fn*>(f))(i); },
                       .fn = &fn,
                       .next = begin,
                       .end = end,
                       .grain = grain,
                       .helpers = helpers,
                       .id = id};
            error_ = nullptr;
            chunks_left_.store(std::int32_t((end - begin + grain - 1) / grain),
                               std::memory_order_relaxed);
            generation_.store(id, std::memory_order_release);
        }
        generation_.notify_all();
        inside_parallel_for = true;
        drain(-1, id);
        inside_parallel_for = false;
        for (std::int32_t left; (left = chunks_left_.load(std::memory_order_acquire)) != 0;)
            if (!spin_until([&] { return chunks_left_.load(std::memory_order_acquire) != left; }))
                chunks_left_.wait(left, std::memory_order_acquire);
        if (error_)
            std::rethrow_exception(error_);
        return true;
    }

  private:
    ThreadTeam() : size_(default_thread_count()) {}

    /// The loop being run; guarded by job_mutex_.
    struct Job {
        void (*call)(void*, std::int64_t) = nullptr;
        void* fn = nullptr;
        std::int64_t next = 0, end = 0, grain = 1;
        int helpers = 0;      ///< workers 0 … helpers − 1 take part (the team may have more)
        std::uint32_t id = 0; ///< the generation that published it
    };

    /// Spins (pausing) for up to ~50 µs until done() holds; false if it did not.
    template <class Done> static bool spin_until(Done&& done) {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::microseconds(50);
        for (int i = 1;; ++i) {
            if (done())
                return true;
#if defined(__x86_64__)
            _mm_pause();
#else
            std::this_thread::yield();
#endif
            if (i % 64 == 0 && std::chrono::steady_clock::now() > deadline)
                return false;
        }
    }

    void work(int w) {
        inside_parallel_for = true;
        std::uint32_t seen = 0;
        for (;;) {
            if (!spin_until([&] { return generation_.load(std::memory_order_acquire) != seen; }))
                generation_.wait(seen, std::memory_order_acquire);
            seen = generation_.load(std::memory_order_acquire);
            if (stop_.load())
                return;
            drain(w, seen);
        }
    }

    /// Claims and runs chunks of loop `id` until none is left (worker −1 is the caller).
    void drain(int w, std::uint32_t id) {
        for (;;) {
            std::int64_t lo, hi;
            void (*call)(void*, std::int64_t);
            void* fn;
            {
                std::lock_guard lock(job_mutex_);
                if (job_.id != id || w >= job_.helpers || job_.next >= job_.end)
                    return;
                lo = job_.next;
                hi = std::min(job_.end, lo + job_.grain);
                job_.next = hi;
                call = job_.call;
                fn = job_.fn;
            }
            std::int32_t finished = 1;
            try {
                for (std::int64_t i = lo; i < hi; ++i)
                    call(fn, i);
            } catch (...) {
                std::lock_guard lock(job_mutex_);
                if (!error_)
                    error_ = std::current_exception();
                // The chunks nobody claimed yet are skipped: count them as finished.
                finished += std::int32_t((job_.end - job_.next + job_.grain - 1) / job_.grain);
                job_.next = job_.end;
            }
            if (chunks_left_.fetch_sub(finished, std::memory_order_acq_rel) == finished)
                chunks_left_.notify_all();
        }
    }

    std::mutex run_mutex_; ///< held by the caller of the running loop
    std::mutex job_mutex_; ///< guards job_ and error_
    Job job_;
    std::exception_ptr error_;
    std::atomic<std::uint32_t> generation_{0}; ///< the newest loop's id; workers wait on it
    std::atomic<std::int32_t> chunks_left_{0}; ///< chunks of the running loop not yet finished
    std::atomic<bool> stop_{false};
    std::atomic<int> size_;
    std::vector<std::thread> workers_; ///< only grows; changed under run_mutex_
};

} // namespace detail

/// Calls fn(i) for i in [begin, end), split over the thread team in dynamically claimed chunks
/// of `grain`; fn must be safe to call concurrently. Nested calls (and a call while another
/// thread's loop runs) run serially in the calling thread. An exception from fn stops the
/// loop (chunks not yet started are skipped) and is rethrown here.
template <class Fn>
void parallel_for(std::int64_t begin, std::int64_t end, Fn&& fn, std::int64_t grain = 1) {
#if !defined(SPVLOC_NO_THREADS)
    if (end - begin > std::max<std::int64_t>(grain, 1) && !detail::inside_parallel_for) {
        detail::ThreadTeam& team = detail::ThreadTeam::instance();
        if (team.size() > 1 && team.run(begin, end, grain, fn))
            return;
    }
#endif
    for (std::int64_t i = begin; i < end; ++i)
        fn(i);
}

/// Number of threads parallel_for uses, the caller included (1 with SPVLOC_NO_THREADS).
[[nodiscard]] inline int thread_count() noexcept {
#if defined(SPVLOC_NO_THREADS)
    return 1;
#else
    return detail::ThreadTeam::instance().size();
#endif
}

/// Sets the number of threads parallel_for uses; n <= 0 keeps the current setting.
inline void set_thread_count(int n) noexcept {
#if !defined(SPVLOC_NO_THREADS)
    if (n > 0)
        detail::ThreadTeam::instance().resize(n);
#else
    (void)n;
#endif
}

} // namespace spvloc
