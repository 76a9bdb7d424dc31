// SPDX-License-Identifier: Apache-2.0
/// @file Workspace: a bump arena, sized once by a planning pass, that holds every activation.
#pragma once

#include <algorithm>
#include <cstddef>
#include <map>
#include <memory>
#include <new>
#include <unordered_map>
#include <utility>
#include <vector>

#include <spvloc/core/assert.hpp>
#include <spvloc/tensor/gemm.hpp>
#include <spvloc/tensor/view.hpp>

namespace spvloc::nn {

/// Stack-like arena of floats. A network first runs its forward code on shape-only views in
/// planning mode (no buffer; `alloc` returns null and records the peak), then `commit()`
/// allocates the peak once. In running mode `alloc` never touches the heap.
class Workspace {
  public:
    /// Starts in planning mode.
    Workspace() = default;

    /// A marker of the current top, restored by `release`.
    using Mark = std::size_t;

    [[nodiscard]] bool planning() const noexcept { return !buffer_; }
    [[nodiscard]] Mark mark() const noexcept { return top_; }
    void release(Mark m) noexcept { top_ = m; }

    /// `count` floats, 64-byte aligned; null while planning.
    [[nodiscard]] float* alloc(std::size_t count) noexcept {
        const std::size_t begin = top_;
        top_ += (count + 15) / 16 * 16;
        peak_ = std::max(peak_, top_);
        if (!buffer_)
            return nullptr;
        SPVLOC_ASSERT(top_ <= capacity_);
        return buffer_.get() + begin;
    }
    /// An NCHW tensor view of shape `s` in the arena.
    [[nodiscard]] tensor::View4<float> tensor(tensor::Shape4 s) noexcept {
        return {alloc(std::size_t(s.numel())), s};
    }

    /// Ends planning: allocates the recorded peak (in floats) once.
    void commit() {
        capacity_ = peak_;
        buffer_.reset(new (std::align_val_t(64)) float[capacity_ + 16]);
        top_ = 0;
    }
    /// Peak size in floats recorded so far.
    [[nodiscard]] std::size_t peak() const noexcept { return peak_; }

    /// How the convolutions computed in this workspace multiply (tensor::GemmPrecision; fp32
    /// unless the network's owner opts in to bf16).
    [[nodiscard]] tensor::GemmPrecision precision() const noexcept { return precision_; }
    void set_precision(tensor::GemmPrecision p) {
        if (p != precision_)
            packed_.clear();
        precision_ = p;
    }

    /// `weight` (m×k, row-major: a convolution's [out, in·k·k]) packed for the blocked GEMM in
    /// this workspace's precision: packed at its first use and kept, since a network's weights
    /// neither move nor change once bound (tensor::PackedA). Null while planning and where the
    /// build has no kernel that reads packed panels.
    [[nodiscard]] const tensor::PackedA* packed(const float* weight, int m, int k) {
        if (planning() || !tensor::PackedA::available)
            return nullptr;
        auto [it, inserted] = packed_.try_emplace(weight);
        if (inserted || !it->second.fits(m, k, precision_))
            it->second = tensor::PackedA(m, k, weight, k, precision_);
        return &it->second;
    }

    /// A tensor computed once from `weight` by `make()` (returning std::vector<float>, e.g. a
    /// Winograd-transformed kernel; `kind` tells apart several made from one weight) and kept,
    /// like `packed`, for as long as the workspace. Null while planning.
    template <class Make>
    [[nodiscard]] const float* derived(const float* weight, int kind, Make&& make) {
        if (planning())
            return nullptr;
        auto [it, inserted] = derived_.try_emplace({weight, kind});
        if (inserted)
            it->second = make();
        return it->second.data();
    }

  private:
    struct Deleter {
        void operator()(float* p) const noexcept { ::operator delete[](p, std::align_val_t(64)); }
    };
    std::unique_ptr<float[], Deleter> buffer_;
    std::size_t capacity_ = 0;
    std::size_t top_ = 0;
    tensor::GemmPrecision precision_ = tensor::GemmPrecision::fp32;
    std::size_t peak_ = 0;
    std::unordered_map<const float*, tensor::PackedA> packed_;
    std::map<std::pair<const float*, int>, std::vector<float>> derived_;
};

/// Restores the workspace top when it goes out of scope.
class WorkspaceScope {
  public:
    explicit WorkspaceScope(Workspace& ws) noexcept : ws_(ws), mark_(ws.mark()) {}
    ~WorkspaceScope() { ws_.release(mark_); }
    WorkspaceScope(const WorkspaceScope&) = delete;
    WorkspaceScope& operator=(const WorkspaceScope&) = delete;

  private:
    Workspace& ws_;
    Workspace::Mark mark_;
};

} // namespace spvloc::nn
