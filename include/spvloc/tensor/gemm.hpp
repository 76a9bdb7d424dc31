// SPDX-License-Identifier: Apache-2.0
/// @file Single-precision GEMM on raw row-major buffers. With AVX-512 a cache-blocked GEMM with
/// packed panels and a 6×64 register-tile micro-kernel (BLIS's loop structure); elsewhere, and
/// for products too small to pay for the packing, Eigen. With AVX512-BF16, an opt-in bf16 mode
/// (GemmPrecision::bf16) rounds both operands to bfloat16 while packing them and accumulates
/// in fp32 (vdpbf16ps: twice the multiply rate of fp32 FMAs).
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string_view>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <spvloc/core/parallel.hpp>
#include <spvloc/core/simd.hpp>

namespace spvloc::tensor {

/// How gemm() multiplies: fp32 throughout, or (opt-in) both operands rounded to bfloat16 (round
/// to nearest even) with fp32 accumulation and output, as oneDNN's bf16 fpmath mode. bf16 needs
/// AVX512-BF16 at compile time (bf16_gemm_available); without it, and for products too small
/// for the blocked kernel, gemm() computes fp32.
enum class GemmPrecision : std::uint8_t { fp32, bf16 };

/// "fp32" or "bf16".
[[nodiscard]] constexpr const char* gemm_precision_name(GemmPrecision p) noexcept {
    return p == GemmPrecision::bf16 ? "bf16" : "fp32";
}

/// The precision named "fp32" or "bf16", or nullopt for any other name.
[[nodiscard]] constexpr std::optional<GemmPrecision> gemm_precision_named(std::string_view name) {
    if (name == "fp32")
        return GemmPrecision::fp32;
    if (name == "bf16")
        return GemmPrecision::bf16;
    return std::nullopt;
}

/// Whether GemmPrecision::bf16 has its kernel in this build (AVX512-BF16 enabled, e.g. by
/// -march=native on a CPU that has it).
inline constexpr bool bf16_gemm_available =
#if defined(__AVX512BF16__)
    true;
#else
    false;
#endif

/// What gemm() computes when asked for `p` in this build: bf16 without its kernel
/// (bf16_gemm_available) is fp32. Callers report this, not what was asked.
[[nodiscard]] constexpr GemmPrecision effective_precision(GemmPrecision p) noexcept {
    return p == GemmPrecision::bf16 && !bf16_gemm_available ? GemmPrecision::fp32 : p;
}

/// Read-only k×n right-hand side of a GEMM, possibly virtual: element (p, j) lies at
/// row(p)[(j / group_cols)·group_stride + j % group_cols]. A row-major matrix has
/// row(p) = data + p·ld and one group of columns. A stride-1 convolution's implicit im2col
/// (row p = channel c, tap i, j of a taps×taps kernel) has row(p) = data + c·ld + i·tap_pitch + j
/// into the zero-padded input, and one group of columns per sample.
struct GemmB {
    const float* data = nullptr;
    std::int64_t ld = 0;                                                ///< row (channel) stride
    int taps = 1;                                                       ///< kernel size, 1: plain
    std::int64_t tap_pitch = 0;                                         ///< padded row width
    std::int64_t group_cols = std::numeric_limits<std::int64_t>::max(); ///< columns per group
    std::int64_t group_stride = 0; ///< offset between consecutive groups

    [[nodiscard]] const float* row(int p) const noexcept {
        if (taps == 1)
            return data + p * ld;
        const int per_channel = taps * taps;
        return data + (p / per_channel) * ld + (p / taps % taps) * tap_pitch + p % taps;
    }
    /// Calls fn(offset, at, len) for each run of columns [j, j + count) that is contiguous in
    /// memory: the `len` columns from position `at` lie at row(p) + offset, for every row p.
    template <class Fn> void for_each_run(std::int64_t j, int count, Fn&& fn) const {
        for (int at = 0; at < count;) {
            const std::int64_t col = j + at, g = col / group_cols, q = col % group_cols;
            const int len = int(std::min<std::int64_t>(count - at, group_cols - q));
            fn(g * group_stride + q, at, len);
            at += len;
        }
    }
    /// Copies columns [j, j + count) of row p to dst.
    void copy_row(int p, std::int64_t j, int count, float* dst) const noexcept {
        const float* r = row(p);
        for_each_run(j, count, [&](std::int64_t offset, int at, int len) {
            std::memcpy(dst + at, r + offset, std::size_t(len) * sizeof(float));
        });
    }
};

namespace detail {
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMatrix, Eigen::Unaligned, Eigen::OuterStride<>>;
using Map = Eigen::Map<RowMatrix, Eigen::Unaligned, Eigen::OuterStride<>>;

/// C = A·B (or C += A·B) through Eigen on the calling thread.
inline void gemm_eigen(int m, int n, int k, const float* a, std::int64_t lda, const float* b,
                       std::int64_t ldb, float* c, std::int64_t ldc, bool accumulate) {
    ConstMap am(a, m, k, Eigen::OuterStride<>(lda));
    ConstMap bm(b, k, n, Eigen::OuterStride<>(ldb));
    Map cm(c, m, n, Eigen::OuterStride<>(ldc));
    if (accumulate)
        cm.noalias() += am * bm;
    else
        cm.noalias() = am * bm;
}

/// Columns [j0, j1) of C (+)= A·B through Eigen, gathering a virtual B into a dense buffer.
inline void gemm_eigen(int m, std::int64_t j0, std::int64_t j1, int k, const float* a,
                       std::int64_t lda, const GemmB& b, float* c, std::int64_t ldc,
                       bool accumulate) {
    const int n = int(j1 - j0);
    if (b.taps == 1 && j1 <= b.group_cols) {
        gemm_eigen(m, n, k, a, lda, b.data + j0, b.ld, c + j0, ldc, accumulate);
        return;
    }
    // Gathered in column slices of at most 2^20 floats, however large k·n.
    const int slice = std::clamp((1 << 20) / std::max(k, 1), 1, n);
    thread_local std::vector<float> dense;
    dense.resize(std::size_t(k) * std::size_t(slice));
    for (int j = 0; j < n; j += slice) {
        const int w = std::min(slice, n - j);
        for (int p = 0; p < k; ++p)
            b.copy_row(p, j0 + j, w, dense.data() + std::int64_t(p) * w);
        gemm_eigen(m, w, k, a, lda, dense.data(), w, c + j0 + j, ldc, accumulate);
    }
}

/// Register tile of the blocked kernel (rows of A × columns of B); also the alignment of the
/// per-thread parts in gemm().
inline constexpr int tile_rows = 6, tile_cols = 64;

#if defined(__AVX512F__)
/// Blocked AVX-512 GEMM. Register tile mr×nr = 6×64 (24 zmm accumulators; per k step 4 loads
/// of B and 6 broadcasts of A feed 24 FMAs). A is packed in mc×kc blocks (L2), B in kc×nc
/// blocks whose kc×nr micro-panels are reused by every micro-kernel call of a block.
namespace avx512 {
inline constexpr int mr = tile_rows, nr = tile_cols, kc = 256, mc = 240, nc = 3072;

/// The accumulators of one register tile: mr rows of nr / 16 vectors.
using Tile = __m512[mr][nr / 16];

/// C[0:rows, 0:cols] = acc (or += when `accumulate`), masked at the tile's edges.
inline void store_tile(const Tile& acc, float* c, std::int64_t ldc, int rows, int cols,
                       bool accumulate) noexcept {
    for (int r = 0; r < rows; ++r)
        for (int v = 0; v < nr / 16; ++v) {
            const __mmask16 mask = simd::first_lanes(cols - 16 * v);
            float* dst = c + r * ldc + 16 * v;
            const __m512 sum =
                accumulate ? _mm512_add_ps(_mm512_maskz_loadu_ps(mask, dst), acc[r][v]) : acc[r][v];
            _mm512_mask_storeu_ps(dst, mask, sum);
        }
}

/// A run of contiguous B columns in an nr-column panel: `len` columns at panel position `at`,
/// at `offset` from each row pointer.
struct Run {
    std::int64_t offset;
    int at, len;
};
using PanelRuns = Run[nr + 1];

/// The runs of B columns [j, j + cols), found once per panel, then the zero padding up to nr as
/// a last run (read through an empty mask); returns their count.
inline int panel_runs(const GemmB& b, std::int64_t j, int cols, PanelRuns& runs) noexcept {
    int count = 0;
    b.for_each_run(j, cols, [&](std::int64_t offset, int at, int len) {
        runs[count++] = {offset, at, len};
    });
    runs[count++] = {0, cols, nr - cols};
    return count;
}

/// The fp32 kernel for blocked_gemm: one k per packed element.
struct Fp32Kernel {
    using Packed = float;
    static constexpr int k_per_element = 1;

    /// Rows [0, m) × cols [0, k) of A into mr-row panels, k-major, zero rows past m.
    static void pack_a(int m, int k, const float* a, std::int64_t lda, float* dst) noexcept {
        for (int i = 0; i < m; i += mr) {
            const int rows = std::min(mr, m - i);
            for (int p = 0; p < k; ++p, dst += mr) {
                for (int r = 0; r < rows; ++r)
                    dst[r] = a[(i + r) * lda + p];
                std::fill(dst + rows, dst + mr, 0.f);
            }
        }
    }

    /// Rows [p0, p0 + k) × cols [j0, j0 + n) of B into nr-column panels, k-major, zero columns
    /// past n. Row pointers and each panel's runs of contiguous columns are found once, so the
    /// inner loop is masked 16-lane copies.
    static void pack_b(const GemmB& b, int p0, int k, std::int64_t j0, int n, float* dst) noexcept {
        const float* rows[kc];
        for (int p = 0; p < k; ++p)
            rows[p] = b.row(p0 + p);
        for (int j = 0; j < n; j += nr) {
            PanelRuns runs;
            const int count = panel_runs(b, j0 + j, std::min(nr, n - j), runs);
            for (int p = 0; p < k; ++p, dst += nr)
                for (int r = 0; r < count; ++r) {
                    const Run& run = runs[r];
                    const float* src = rows[p] + run.offset;
                    const bool zero = r == count - 1;
                    for (int o = 0; o < run.len; o += 16) {
                        const __mmask16 mask = simd::first_lanes(run.len - o);
                        const __m512 v =
                            zero ? _mm512_setzero_ps() : _mm512_maskz_loadu_ps(mask, src + o);
                        _mm512_mask_storeu_ps(dst + run.at + o, mask, v);
                    }
                }
        }
    }

    /// C[0:rows, 0:cols] (+)= packed A panel · packed B panel over k steps.
    static void micro_kernel(int k, const float* __restrict ap, const float* __restrict bp,
                             float* c, std::int64_t ldc, int rows, int cols,
                             bool accumulate) noexcept {
        constexpr int vecs = nr / 16;
        Tile acc;
        for (auto& row : acc)
            for (auto& v : row)
                v = _mm512_setzero_ps();
        for (int p = 0; p < k; ++p, ap += mr, bp += nr) {
            __m512 bv[vecs];
            for (int v = 0; v < vecs; ++v)
                bv[v] = _mm512_loadu_ps(bp + 16 * v);
            for (int r = 0; r < mr; ++r) {
                const __m512 av = _mm512_set1_ps(ap[r]);
                for (int v = 0; v < vecs; ++v)
                    acc[r][v] = _mm512_fmadd_ps(av, bv[v], acc[r][v]);
            }
        }
        store_tile(acc, c, ldc, rows, cols, accumulate);
    }
};

/// Columns [j0, j1) of C (+)= A·B on the calling thread with `Kernel`'s packing and micro-kernel
/// (BLIS's loops: nc columns, kc deep, mc rows, then nr × mr tiles), into per-thread buffers.
/// `packed(pc, i)`, when given, returns A's panel of rows [i, i + mr) in the kc slice at pc,
/// packed once beforehand (PackedA), instead of packing A here.
template <class Kernel, class PackedPanels>
void blocked_gemm(int m, std::int64_t j0, std::int64_t j1, int k, const float* a, std::int64_t lda,
                  const GemmB& b, float* c, std::int64_t ldc, bool accumulate,
                  const PackedPanels& packed) {
    using Packed = typename Kernel::Packed;
    constexpr int per = Kernel::k_per_element;
    thread_local std::vector<Packed> a_pack(std::size_t(mc) * (kc / per));
    thread_local std::vector<Packed> b_pack(std::size_t(kc / per) * (nc + nr));
    for (std::int64_t jc = j0; jc < j1; jc += nc) {
        const int ncur = int(std::min<std::int64_t>(nc, j1 - jc));
        for (int pc = 0; pc < k; pc += kc) {
            const int kcur = std::min(kc, k - pc), depth = (kcur + per - 1) / per;
            Kernel::pack_b(b, pc, kcur, jc, ncur, b_pack.data());
            for (int ic = 0; ic < m; ic += mc) {
                const int mcur = std::min(mc, m - ic);
                const Packed* ap = packed(pc, ic);
                if (!ap) {
                    Kernel::pack_a(mcur, kcur, a + ic * lda + pc, lda, a_pack.data());
                    ap = a_pack.data();
                }
                for (int jr = 0; jr < ncur; jr += nr)
                    for (int ir = 0; ir < mcur; ir += mr)
                        Kernel::micro_kernel(depth, ap + std::int64_t(ir) * depth,
                                             b_pack.data() + std::int64_t(jr) * depth,
                                             c + (ic + ir) * ldc + jc + jr, ldc,
                                             std::min(mr, mcur - ir), std::min(nr, ncur - jr),
                                             accumulate || pc > 0);
            }
        }
    }
}
#if defined(__AVX512BF16__)
/// bf16 bits of x rounded to nearest even (NaN stays NaN), as vcvtneps2bf16.
[[nodiscard]] inline std::uint32_t to_bf16(float x) noexcept {
    std::uint32_t u = 0;
    std::memcpy(&u, &x, sizeof u);
    if ((u & 0x7fffffffu) > 0x7f800000u)
        return (u >> 16) | 0x40u;
    return (u + 0x7fffu + ((u >> 16) & 1u)) >> 16;
}

/// The bf16 kernel for blocked_gemm: the same loops and 6×64 register tile as fp32, but A and
/// B are packed as pairs of consecutive k (two bf16 in one 32-bit lane, the even k in the low
/// half), and each vdpbf16ps step adds two products per lane.
struct Bf16Kernel {
    using Packed = std::uint32_t;
    static constexpr int k_per_element = 2;

    /// Rows [0, m) × cols [0, k) of A into mr-row panels of k pairs, zero rows past m and a zero
    /// high half past an odd k.
    static void pack_a(int m, int k, const float* a, std::int64_t lda,
                       std::uint32_t* dst) noexcept {
        for (int i = 0; i < m; i += mr) {
            const int rows = std::min(mr, m - i);
            for (int p = 0; p < k; p += 2, dst += mr) {
                for (int r = 0; r < rows; ++r) {
                    const float* row = a + (i + r) * lda + p;
                    dst[r] = to_bf16(row[0]) | (p + 1 < k ? to_bf16(row[1]) << 16 : 0u);
                }
                std::fill(dst + rows, dst + mr, 0u);
            }
        }
    }

    /// Rows [p0, p0 + k) × cols [j0, j0 + n) of B into nr-column panels of k pairs: lane j of a
    /// pair holds (B[p][j], B[p + 1][j]). Zero columns past n and a zero odd row past k.
    static void pack_b(const GemmB& b, int p0, int k, std::int64_t j0, int n,
                       std::uint32_t* dst) noexcept {
        const float* rows[kc];
        for (int p = 0; p < k; ++p)
            rows[p] = b.row(p0 + p);
        // Interleaves the 16 converted lanes of the even row (elements 0-15 of cvtne2ps) with those
        // of the odd row (16-31).
        alignas(64) static constexpr std::uint16_t pairs[32] = {
            0, 16, 1, 17, 2,  18, 3,  19, 4,  20, 5,  21, 6,  22, 7,  23,
            8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
        const __m512i interleave = _mm512_load_si512(pairs);
        for (int j = 0; j < n; j += nr) {
            PanelRuns runs;
            const int count = panel_runs(b, j0 + j, std::min(nr, n - j), runs);
            for (int p = 0; p < k; p += 2, dst += nr)
                for (int r = 0; r < count; ++r) {
                    const Run& run = runs[r];
                    const bool zero = r == count - 1, odd = p + 1 < k;
                    for (int o = 0; o < run.len; o += 16) {
                        const __mmask16 mask = simd::first_lanes(run.len - o);
                        __m512i v = _mm512_setzero_si512();
                        if (!zero) {
                            const __m512 even =
                                _mm512_maskz_loadu_ps(mask, rows[p] + run.offset + o);
                            const __m512 next =
                                odd ? _mm512_maskz_loadu_ps(mask, rows[p + 1] + run.offset + o)
                                    : _mm512_setzero_ps();
                            v = _mm512_permutexvar_epi16(
                                interleave,
                                std::bit_cast<__m512i>(_mm512_cvtne2ps_pbh(next, even)));
                        }
                        _mm512_mask_storeu_epi32(dst + run.at + o, mask, v);
                    }
                }
        }
    }

    /// C[0:rows, 0:cols] (+)= packed A panel · packed B panel over `pairs` pairs of k.
    static void micro_kernel(int pairs, const std::uint32_t* __restrict ap,
                             const std::uint32_t* __restrict bp, float* c, std::int64_t ldc,
                             int rows, int cols, bool accumulate) noexcept {
        constexpr int vecs = nr / 16;
        Tile acc;
        for (auto& row : acc)
            for (auto& v : row)
                v = _mm512_setzero_ps();
        for (int p = 0; p < pairs; ++p, ap += mr, bp += nr) {
            __m512bh bv[vecs];
            for (int v = 0; v < vecs; ++v)
                bv[v] = std::bit_cast<__m512bh>(_mm512_loadu_si512(bp + 16 * v));
            for (int r = 0; r < mr; ++r) {
                const __m512bh av = std::bit_cast<__m512bh>(_mm512_set1_epi32(int(ap[r])));
                for (int v = 0; v < vecs; ++v)
                    acc[r][v] = _mm512_dpbf16_ps(acc[r][v], av, bv[v]);
            }
        }
        store_tile(acc, c, ldc, rows, cols, accumulate);
    }
};
#endif
} // namespace avx512
#endif

} // namespace detail

/// A GEMM's left operand (m×k) packed once for the blocked kernel in one precision: per kc-deep
/// slice of k, every mr-row panel k-major (bf16: k pairs), the layout the blocked GEMM
/// otherwise packs at every call, for every nc block of columns and every thread. A network
/// packs each convolution's weights once (nn::Workspace::packed). Empty where the blocked
/// kernel is not built (no AVX-512) or lacks the precision (bf16 without AVX512-BF16).
class PackedA {
  public:
    PackedA() = default;
    PackedA(int m, int k, const float* a, std::int64_t lda, GemmPrecision precision)
        : m_(m), k_(k), precision_(effective_precision(precision)) {
#if defined(__AVX512F__)
        if (precision_ == GemmPrecision::fp32)
            pack<detail::avx512::Fp32Kernel>(a, lda, fp32_);
#if defined(__AVX512BF16__)
        else
            pack<detail::avx512::Bf16Kernel>(a, lda, bf16_);
#endif
#else
        (void)a, (void)lda;
#endif
    }

    /// Whether this build has the blocked kernel that reads packed panels (AVX-512).
    static constexpr bool available =
#if defined(__AVX512F__)
        true;
#else
        false;
#endif

    /// Whether it holds A packed for a GEMM of this shape and precision.
    [[nodiscard]] bool fits(int m, int k, GemmPrecision precision) const noexcept {
        return (!fp32_.empty() || !bf16_.empty()) && m == m_ && k == k_ &&
               effective_precision(precision) == precision_;
    }
    [[nodiscard]] GemmPrecision precision() const noexcept {
        return precision_;
    }

    /// The panel of rows [i, i + mr) (i a multiple of mr) in the kc slice of k at pc.
    template <class Packed> [[nodiscard]] const Packed* panel(int pc, int i) const noexcept {
        const auto& data = [&]() -> const std::vector<Packed>& {
            if constexpr (std::is_same_v<Packed, float>)
                return fp32_;
            else
                return bf16_;
        }();
        return data.data() + slice_offset_[std::size_t(pc / slice_k)] +
               std::int64_t(i) * slice_depth(pc);
    }

  private:
#if defined(__AVX512F__)
    static constexpr int slice_k = detail::avx512::kc, panel_rows = detail::avx512::mr;
#else
    static constexpr int slice_k = 1, panel_rows = 1;
#endif
    /// Packed elements per row in the slice at pc (k pairs in bf16).
    [[nodiscard]] int slice_depth(int pc) const noexcept {
        const int per = precision_ == GemmPrecision::bf16 ? 2 : 1;
        return (std::min(slice_k, k_ - pc) + per - 1) / per;
    }
    template <class Kernel, class Packed>
    void pack(const float* a, std::int64_t lda, std::vector<Packed>& data) {
        const std::int64_t rows = (m_ + panel_rows - 1) / panel_rows * panel_rows;
        std::int64_t size = 0;
        for (int pc = 0; pc < k_; pc += slice_k) {
            slice_offset_.push_back(size);
            size += rows * slice_depth(pc);
        }
        data.resize(std::size_t(size));
        for (int pc = 0, s = 0; pc < k_; pc += slice_k, ++s)
            Kernel::pack_a(m_, std::min(slice_k, k_ - pc), a + pc, lda,
                           data.data() + slice_offset_[std::size_t(s)]);
    }

    int m_ = 0, k_ = 0;
    GemmPrecision precision_ = GemmPrecision::fp32;
    std::vector<float> fp32_;
    std::vector<std::uint32_t> bf16_;
    std::vector<std::int64_t> slice_offset_;
};

namespace detail {
/// Single-threaded columns [j0, j1) of C (+)= A·B with the fastest kernel for the shape. A's
/// rows are rows [row0, row0 + m) of `packed` when that fits (row0 a multiple of the tile rows).
inline void gemm_serial(int m, std::int64_t j0, std::int64_t j1, int k, const float* a,
                        std::int64_t lda, const GemmB& b, float* c, std::int64_t ldc,
                        bool accumulate, GemmPrecision precision = GemmPrecision::fp32,
                        const PackedA* packed = nullptr, int row0 = 0) {
#if defined(__AVX512F__)
    // Packing costs O(mk + kn); below these sizes it outweighs the faster kernel.
    if (m >= avx512::mr && j1 - j0 >= avx512::nr / 2 && k >= 16) {
        const auto run = [&]<class Kernel>() {
            using Packed = typename Kernel::Packed;
            const auto panels = [&](int pc, int i) -> const Packed* {
                return packed ? packed->panel<Packed>(pc, row0 + i) : nullptr;
            };
            avx512::blocked_gemm<Kernel>(m, j0, j1, k, a, lda, b, c, ldc, accumulate, panels);
        };
#if defined(__AVX512BF16__)
        if (precision == GemmPrecision::bf16) {
            run.template operator()<avx512::Bf16Kernel>();
            return;
        }
#endif
        run.template operator()<avx512::Fp32Kernel>();
        return;
    }
#endif
    (void)precision, (void)packed, (void)row0;
    gemm_eigen(m, j0, j1, k, a, lda, b, c, ldc, accumulate);
}

/// Columns (or rows) per thread: a multiple of `align`, at least 2·align.
[[nodiscard]] inline std::int64_t split_chunk(std::int64_t extent, int parts, int align) noexcept {
    return std::max<std::int64_t>(2 * align,
                                  ((extent + parts - 1) / parts + align - 1) / align * align);
}
} // namespace detail

/// C (m×n, row stride ldc) = A (m×k, lda) · B (k×n), or C += A·B when `accumulate`. Row-major.
/// Split over parallel_for by columns when the product is wide, by rows when it is tall; every
/// part runs single-threaded. `packed`, when it fits (PackedA::fits), is A packed beforehand,
/// and the blocked kernel reads it instead of packing A.
inline void gemm(int m, std::int64_t n, int k, const float* a, std::int64_t lda, const GemmB& b,
                 float* c, std::int64_t ldc, bool accumulate = false,
                 GemmPrecision precision = GemmPrecision::fp32, const PackedA* packed = nullptr) {
    if (m == 0 || n == 0)
        return;
    if (packed && !packed->fits(m, k, precision))
        packed = nullptr;
    const int threads = thread_count();
    constexpr int col_align = detail::tile_cols, row_align = detail::tile_rows;
    if (threads > 1 && n >= 4 * col_align && n >= m) {
        const std::int64_t chunk = detail::split_chunk(n, threads, col_align);
        parallel_for(0, (n + chunk - 1) / chunk, [&](std::int64_t p) {
            detail::gemm_serial(m, p * chunk, std::min(n, (p + 1) * chunk), k, a, lda, b, c, ldc,
                                accumulate, precision, packed);
        });
        return;
    }
    if (threads > 1 && m >= 4 * row_align) {
        const int chunk = int(detail::split_chunk(m, threads, row_align));
        parallel_for(0, (m + chunk - 1) / chunk, [&](std::int64_t p) {
            const int i0 = int(p) * chunk, i1 = std::min(m, i0 + chunk);
            detail::gemm_serial(i1 - i0, 0, n, k, a + i0 * lda, lda, b, c + i0 * ldc, ldc,
                                accumulate, precision, packed, i0);
        });
        return;
    }
    detail::gemm_serial(m, 0, n, k, a, lda, b, c, ldc, accumulate, precision, packed);
}

/// C (m×n, ldc) = A (m×k, lda) · B (k×n, ldb) for plain row-major B (or C += A·B).
inline void gemm(int m, int n, int k, const float* a, std::int64_t lda, const float* b,
                 std::int64_t ldb, float* c, std::int64_t ldc, bool accumulate = false,
                 GemmPrecision precision = GemmPrecision::fp32, const PackedA* packed = nullptr) {
    gemm(m, std::int64_t(n), k, a, lda, GemmB{.data = b, .ld = ldb}, c, ldc, accumulate, precision,
         packed);
}

} // namespace spvloc::tensor
