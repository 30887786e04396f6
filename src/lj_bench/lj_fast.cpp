#include "particle_organ_model/lj_bench/lj_fast.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <sstream>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

// GCC 12 warns about _mm512_undefined_pd() inside its own intrinsics headers (a false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace particle_organ_model {
namespace core {

namespace {

// Runtime-dispatched clones of the hot loops (GCC function multi-versioning). Each clone is
// deterministic; clones differ only by FMA contraction, so results are reproducible per machine.
// Not under the sanitizers: the clones' ifunc resolvers run while the dynamic loader relocates the
// library, before the sanitizer runtime is initialised; an instrumented resolver then crashes
// every TSan binary before main (SIGSEGV in libtsan from _dl_relocate_object).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define POM_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define POM_CLONES
#endif
#define POM_INLINE inline __attribute__((always_inline))

constexpr int kLanes = 8;
typedef double V8 __attribute__((vector_size(kLanes * sizeof(double))));
constexpr double kFar = 1.0e20;  // coordinate of the padding atom: r^2 ~ 1e40, masked out

struct KernelArgs {
  const double *x, *y, *z;     // owned atoms
  const double *ex, *ey, *ez;  // extended atoms (+ dummy)
  const double* exyz;          // the same packed (x, y, z, 0) per atom
  const std::int32_t* off;     // row i starts at nb + off[i] and ends at nb + off[i + 1]
  const std::int32_t* nb;      // padded full lists (this thread's buffer)
  double *fx, *fy, *fz;
  double* energy;           // per atom (only when computing energy)
  std::int32_t last_end;    // end of the chunk's last row
  double rc2, s2, c48, c2;  // c48 = 48 eps, c2 = 2 eps (E per half pair = 2 eps sr6 (sr6 - 1))
};

template <bool kEnergy>
POM_INLINE void ljRowsImpl(const KernelArgs& a, std::size_t b, std::size_t e) {
  const V8 rc2 = a.rc2 - V8{}, s2 = a.s2 - V8{}, half = 0.5 - V8{}, one = 1.0 - V8{};
  const V8 zero = V8{};
  for (std::size_t i = b; i < e; ++i) {
    const V8 xi = a.x[i] - zero, yi = a.y[i] - zero, zi = a.z[i] - zero;
    V8 fx = zero, fy = zero, fz = zero, en = zero;
    const std::int32_t* q = a.nb + a.off[i];
    const std::int32_t* end = a.nb + (i + 1 < e ? a.off[i + 1] : a.last_end);
    for (; q < end; q += kLanes) {
      const V8 xj = {a.ex[q[0]], a.ex[q[1]], a.ex[q[2]], a.ex[q[3]],
                     a.ex[q[4]], a.ex[q[5]], a.ex[q[6]], a.ex[q[7]]};
      const V8 yj = {a.ey[q[0]], a.ey[q[1]], a.ey[q[2]], a.ey[q[3]],
                     a.ey[q[4]], a.ey[q[5]], a.ey[q[6]], a.ey[q[7]]};
      const V8 zj = {a.ez[q[0]], a.ez[q[1]], a.ez[q[2]], a.ez[q[3]],
                     a.ez[q[4]], a.ez[q[5]], a.ez[q[6]], a.ez[q[7]]};
      const V8 dx = xi - xj, dy = yi - yj, dz = zi - zj;
      const V8 r2 = dx * dx + dy * dy + dz * dz;
      const V8 r2inv = one / r2;
      const V8 sr2 = s2 * r2inv;
      const V8 sr6 = sr2 * sr2 * sr2;
      const auto inside = r2 < rc2;
      const V8 fr = inside ? sr6 * (sr6 - half) * r2inv : zero;
      fx += fr * dx;
      fy += fr * dy;
      fz += fr * dz;
      if (kEnergy) en += inside ? sr6 * (sr6 - one) : zero;
    }
    double sx = 0.0, sy = 0.0, sz = 0.0, se = 0.0;
    for (int l = 0; l < kLanes; ++l) {
      sx += fx[l];
      sy += fy[l];
      sz += fz[l];
      if (kEnergy) se += en[l];
    }
    a.fx[i] = a.c48 * sx;
    a.fy[i] = a.c48 * sy;
    a.fz[i] = a.c48 * sz;
    if (kEnergy) a.energy[i] = a.c2 * se;
  }
}

POM_CLONES void ljRowsGeneric(const KernelArgs& a, std::size_t b, std::size_t e, bool energy) {
  if (energy) {
    ljRowsImpl<true>(a, b, e);
  } else {
    ljRowsImpl<false>(a, b, e);
  }
}

#if defined(__GNUC__) && defined(__x86_64__)
#define POM_HAVE_AVX512_KERNEL 1
// The same loop with AVX-512 intrinsics. The neighbours' coordinates come from the packed
// (x, y, z, 0) copy of the extended atoms: one 32-byte load per neighbour and an 8x4 -> 4x8
// transpose, cheaper than 24 scalar loads or three hardware gathers.
template <bool kEnergy>
__attribute__((target("avx512f,avx512vl"))) inline __attribute__((always_inline)) void
ljRowsAvx512Impl(const KernelArgs& a, std::size_t b, std::size_t e) {
  const __m512d rc2 = _mm512_set1_pd(a.rc2), s2 = _mm512_set1_pd(a.s2);
  const __m512d half = _mm512_set1_pd(0.5), one = _mm512_set1_pd(1.0), two = _mm512_set1_pd(2.0);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const double* p = a.exyz;
  for (std::size_t i = b; i < e; ++i) {
    const __m512d xi = _mm512_set1_pd(a.x[i]), yi = _mm512_set1_pd(a.y[i]),
                  zi = _mm512_set1_pd(a.z[i]);
    __m512d fx = _mm512_setzero_pd(), fy = _mm512_setzero_pd(), fz = _mm512_setzero_pd();
    __m512d en = _mm512_setzero_pd();
    const std::int32_t* q = a.nb + a.off[i];
    const std::int32_t* end = a.nb + (i + 1 < e ? a.off[i + 1] : a.last_end);
    for (; q < end; q += kLanes) {
      const __m512d a0 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[0])),
                                            _mm256_loadu_pd(p + 4 * q[4]), 1);
      const __m512d a1 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[1])),
                                            _mm256_loadu_pd(p + 4 * q[5]), 1);
      const __m512d a2 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[2])),
                                            _mm256_loadu_pd(p + 4 * q[6]), 1);
      const __m512d a3 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[3])),
                                            _mm256_loadu_pd(p + 4 * q[7]), 1);
      const __m512d t0 = _mm512_unpacklo_pd(a0, a1);  // x0 x1 z0 z1 | x4 x5 z4 z5
      const __m512d t1 = _mm512_unpackhi_pd(a0, a1);  // y0 y1 w0 w1 | y4 y5 w4 w5
      const __m512d t2 = _mm512_unpacklo_pd(a2, a3);
      const __m512d t3 = _mm512_unpackhi_pd(a2, a3);
      const __m512d xj = _mm512_permutex2var_pd(t0, lo, t2);
      const __m512d zj = _mm512_permutex2var_pd(t0, hi, t2);
      const __m512d yj = _mm512_permutex2var_pd(t1, lo, t3);
      const __m512d dx = _mm512_sub_pd(xi, xj);
      const __m512d dy = _mm512_sub_pd(yi, yj);
      const __m512d dz = _mm512_sub_pd(zi, zj);
      const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
      const __mmask8 inside = _mm512_cmp_pd_mask(r2, rc2, _CMP_LT_OQ);
      // 1 / r^2 by a 14-bit reciprocal estimate and two Newton steps (relative error ~1e-16),
      // far cheaper than a 512-bit division, which would bound the loop.
      __m512d r2inv = _mm512_rcp14_pd(r2);
      r2inv = _mm512_mul_pd(r2inv, _mm512_fnmadd_pd(r2, r2inv, two));
      r2inv = _mm512_mul_pd(r2inv, _mm512_fnmadd_pd(r2, r2inv, two));
      const __m512d sr2 = _mm512_mul_pd(s2, r2inv);
      const __m512d sr6 = _mm512_mul_pd(_mm512_mul_pd(sr2, sr2), sr2);
      const __m512d fr =
          _mm512_maskz_mul_pd(inside, _mm512_mul_pd(sr6, _mm512_sub_pd(sr6, half)), r2inv);
      fx = _mm512_fmadd_pd(fr, dx, fx);
      fy = _mm512_fmadd_pd(fr, dy, fy);
      fz = _mm512_fmadd_pd(fr, dz, fz);
      if (kEnergy) {
        en = _mm512_mask_add_pd(en, inside, en, _mm512_mul_pd(sr6, _mm512_sub_pd(sr6, one)));
      }
    }
    alignas(64) double lx[8], ly[8], lz[8], le[8];
    _mm512_store_pd(lx, fx);
    _mm512_store_pd(ly, fy);
    _mm512_store_pd(lz, fz);
    double sx = 0.0, sy = 0.0, sz = 0.0, se = 0.0;
    for (int l = 0; l < kLanes; ++l) {
      sx += lx[l];
      sy += ly[l];
      sz += lz[l];
    }
    a.fx[i] = a.c48 * sx;
    a.fy[i] = a.c48 * sy;
    a.fz[i] = a.c48 * sz;
    if (kEnergy) {
      _mm512_store_pd(le, en);
      for (int l = 0; l < kLanes; ++l) se += le[l];
      a.energy[i] = a.c2 * se;
    }
  }
}

__attribute__((target("avx512f,avx512vl"))) void ljRowsAvx512(const KernelArgs& a, std::size_t b,
                                                              std::size_t e, bool energy) {
  if (energy) {
    ljRowsAvx512Impl<true>(a, b, e);
  } else {
    ljRowsAvx512Impl<false>(a, b, e);
  }
}
#endif

using LjRowsFn = void (*)(const KernelArgs&, std::size_t, std::size_t, bool);

LjRowsFn pickLjRows() {
#ifdef POM_HAVE_AVX512_KERNEL
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl")) {
    return &ljRowsAvx512;
  }
#endif
  return &ljRowsGeneric;
}

void ljRows(const KernelArgs& a, std::size_t b, std::size_t e, bool energy, bool portable) {
  static const LjRowsFn fn = pickLjRows();
  (portable ? &ljRowsGeneric : fn)(a, b, e, energy);
}

// One row of the full list: the candidates of the ranges [k0[r], k1[r]) of the extended arrays
// within rl2 of (xi, yi, zi), except `self`, appended to out in order (branch-free compaction).
// Returns their count. out must have room for the sum of range lengths + 8.
std::size_t listRowScalar(const double* ex, const double* ey, const double* ez,
                          const std::int32_t* k0, const std::int32_t* k1, int ranges,
                          std::int32_t self, double xi, double yi, double zi, double rl2,
                          std::int32_t* out) {
  std::size_t count = 0;
  for (int r = 0; r < ranges; ++r) {
    for (std::int32_t k = k0[r]; k < k1[r]; ++k) {
      const double dx = xi - ex[k], dy = yi - ey[k], dz = zi - ez[k];
      const double r2 = dx * dx + dy * dy + dz * dz;
      out[count] = k;
      count += static_cast<std::size_t>((r2 < rl2) & (k != self));
    }
  }
  return count;
}

#if defined(__GNUC__) && defined(__x86_64__)
#define POM_HAVE_AVX512_LIST 1
// The same with AVX-512: 8 candidates per iteration, compress-store of the accepted indices.
__attribute__((target("avx512f,avx512vl,popcnt"))) std::size_t listRowAvx512(
    const double* ex, const double* ey, const double* ez, const std::int32_t* k0,
    const std::int32_t* k1, int ranges, std::int32_t self, double xi, double yi, double zi,
    double rl2, std::int32_t* out) {
  const __m512d X = _mm512_set1_pd(xi), Y = _mm512_set1_pd(yi), Z = _mm512_set1_pd(zi);
  const __m512d R = _mm512_set1_pd(rl2);
  const __m256i self_v = _mm256_set1_epi32(self);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  std::size_t count = 0;
  for (int r = 0; r < ranges; ++r) {
    const std::int32_t end = k1[r];
    for (std::int32_t k = k0[r]; k < end; k += 8) {
      const int left = end - k;
      const __mmask8 valid =
          left >= 8 ? static_cast<__mmask8>(0xff) : static_cast<__mmask8>((1u << left) - 1u);
      const __m512d dx = _mm512_sub_pd(X, _mm512_maskz_loadu_pd(valid, ex + k));
      const __m512d dy = _mm512_sub_pd(Y, _mm512_maskz_loadu_pd(valid, ey + k));
      const __m512d dz = _mm512_sub_pd(Z, _mm512_maskz_loadu_pd(valid, ez + k));
      const __m512d r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                       _mm512_mul_pd(dz, dz));
      const __m256i idx = _mm256_add_epi32(_mm256_set1_epi32(k), lane);
      __mmask8 m = _mm512_mask_cmp_pd_mask(valid, r2, R, _CMP_LT_OQ);
      m &= _mm256_cmpneq_epi32_mask(idx, self_v);
      // Compress in a register, then a plain store (compress-to-memory is microcoded on some
      // CPUs); out has room for 8 more entries.
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + count),
                          _mm256_maskz_compress_epi32(m, idx));
      count += static_cast<std::size_t>(__builtin_popcount(m));
    }
  }
  return count;
}
#endif

using ListRowFn = std::size_t (*)(const double*, const double*, const double*, const std::int32_t*,
                                  const std::int32_t*, int, std::int32_t, double, double, double,
                                  double, std::int32_t*);

ListRowFn pickListRow() {
#ifdef POM_HAVE_AVX512_LIST
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl")) {
    return &listRowAvx512;
  }
#endif
  return &listRowScalar;
}

double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

void FastLjOptions::validate() const {
  auto positive = [](double v, const char* name) {
    if (!std::isfinite(v) || v <= 0.0) {
      throw InvalidArgument(std::string("bench.") + name + " must be finite and > 0, got " +
                            std::to_string(v));
    }
  };
  positive(epsilon, "epsilon");
  positive(sigma, "sigma");
  positive(cutoff, "cutoff");
  positive(mass, "mass");
  positive(dt, "dt");
  if (!std::isfinite(skin) || skin < 0.0)
    throw InvalidArgument("bench.skin must be finite and >= 0");
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(box[k]) || box[k] < 2.0 * (cutoff + skin)) {
      std::ostringstream s;
      s << "bench.box: edge " << k << " (" << box[k]
        << ") must be >= 2 (cutoff + skin) = " << 2.0 * (cutoff + skin);
      throw InvalidArgument(s.str());
    }
  }
  if (threads < 1 || threads > 256) throw InvalidArgument("bench.threads must be in [1, 256]");
}

const char* FastLjSystem::kernelName() {
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    !defined(__SANITIZE_ADDRESS__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("x86-64-v4")) return "x86-64-v4 (AVX-512)";
  if (__builtin_cpu_supports("x86-64-v3")) return "x86-64-v3 (AVX2+FMA)";
#endif
  return "baseline";
}

const char* FastLjSystem::kernels() const {
  return (o_.portable_kernels || pickLjRows() == &ljRowsGeneric) ? "portable" : "avx512";
}

FastLjSystem::FastLjSystem(const FastLjOptions& options, const std::vector<Vec3>& positions,
                           const std::vector<Vec3>& velocities)
    : o_(options) {
  o_.validate();
  if (positions.size() < 2 || velocities.size() != positions.size()) {
    throw InvalidArgument("FastLjSystem: need >= 2 atoms and one velocity per atom");
  }
  if (positions.size() > 100000000u) throw LimitExceeded("FastLjSystem: more than 1e8 atoms");
  n_ = positions.size();
  pool_ = std::make_unique<ThreadPool>(o_.threads);
  auto alloc = [this](std::vector<double>& v) { v.assign(n_, 0.0); };
  for (auto* v : {&x_, &y_, &z_, &vx_, &vy_, &vz_, &fx_, &fy_, &fz_, &x0_, &y0_, &z0_}) alloc(*v);
  alloc(atom_energy_);
  id_.resize(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    if (!positions[i].allFinite() || !velocities[i].allFinite()) {
      throw InvalidArgument("FastLjSystem: atom " + std::to_string(i) + " is not finite");
    }
    x_[i] = positions[i].x();
    y_[i] = positions[i].y();
    z_[i] = positions[i].z();
    vx_[i] = velocities[i].x();
    vy_[i] = velocities[i].y();
    vz_[i] = velocities[i].z();
    id_[i] = static_cast<std::int32_t>(i);
  }
  thread_disp_.assign(o_.threads, 0.0);
  rebuild();
  pe_ = computeForces(true);
}

FastLjSystem::~FastLjSystem() = default;

void FastLjSystem::rebuild() {
  const double rl = o_.cutoff + o_.skin;
  const double rl2 = rl * rl;
  const double L[3] = {o_.box.x(), o_.box.y(), o_.box.z()};
  int nb[3], m[3];
  double inv[3];
  for (int k = 0; k < 3; ++k) {
    nb[k] = std::max(1, static_cast<int>(std::floor(L[k] / (0.5 * rl))));
    inv[k] = nb[k] / L[k];  // cell edge L / nb >= rl / 2: images within rl fit in 2 ghost layers
    m[k] = nb[k] + 4;
  }
  const std::size_t ncell = static_cast<std::size_t>(m[0]) * m[1] * m[2];
  auto cellOf = [&](double px, double py, double pz) {
    const double p[3] = {px, py, pz};
    int c[3];
    for (int k = 0; k < 3; ++k) {
      c[k] = static_cast<int>(std::floor(p[k] * inv[k])) + 2;
      c[k] = std::min(m[k] - 1, std::max(0, c[k]));
    }
    return static_cast<std::int32_t>((static_cast<std::size_t>(c[2]) * m[1] + c[1]) * m[0] + c[0]);
  };
  Scratch& w = scratch_;

  // 1. Wrap owned atoms into [0, L) and sort them by cell (counting sort, stable).
  w.cell.resize(n_);
  w.start.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < n_; ++i) {
    double* p[3] = {&x_[i], &y_[i], &z_[i]};
    for (int k = 0; k < 3; ++k) {
      *p[k] -= L[k] * std::floor(*p[k] / L[k]);
      if (*p[k] >= L[k]) *p[k] = 0.0;  // rounding of tiny negatives
    }
    w.cell[i] = cellOf(x_[i], y_[i], z_[i]);
    ++w.start[w.cell[i] + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) w.start[c + 1] += w.start[c];
  w.order.resize(n_);
  w.fill.assign(w.start.begin(), w.start.end() - 1);
  for (std::size_t i = 0; i < n_; ++i) w.order[w.fill[w.cell[i]]++] = static_cast<std::int32_t>(i);
  w.tmp.resize(n_);
  for (auto* v : {&x_, &y_, &z_, &vx_, &vy_, &vz_, &fx_, &fy_, &fz_}) {
    for (std::size_t i = 0; i < n_; ++i) w.tmp[i] = (*v)[w.order[i]];
    v->swap(w.tmp);
  }
  w.ids.resize(n_);
  for (std::size_t i = 0; i < n_; ++i) w.ids[i] = id_[w.order[i]];
  id_.swap(w.ids);

  // 2. Extended atoms: every owned atom plus its images within rl of the box, sorted by cell.
  w.esrc.clear();
  w.eshift.clear();
  w.ecell.clear();
  for (std::size_t i = 0; i < n_; ++i) {
    const double p[3] = {x_[i], y_[i], z_[i]};
    // Shifts along each axis whose image lies in [-rl, L + rl): 0, +1 when p < rl, -1 when
    // p >= L - rl.
    int shift[3][3], ns[3];
    for (int k = 0; k < 3; ++k) {
      ns[k] = 0;
      shift[k][ns[k]++] = 0;
      if (p[k] < rl) shift[k][ns[k]++] = 1;
      if (p[k] >= L[k] - rl) shift[k][ns[k]++] = -1;
    }
    for (int a = 0; a < ns[2]; ++a) {
      for (int b = 0; b < ns[1]; ++b) {
        for (int c = 0; c < ns[0]; ++c) {
          const int ix = shift[0][c], iy = shift[1][b], iz = shift[2][a];
          w.esrc.push_back(static_cast<std::int32_t>(i));
          w.eshift.push_back(static_cast<std::int8_t>((ix + 1) + 3 * (iy + 1) + 9 * (iz + 1)));
          w.ecell.push_back(cellOf(p[0] + ix * L[0], p[1] + iy * L[1], p[2] + iz * L[2]));
        }
      }
    }
  }
  const std::size_t next = w.esrc.size();
  w.estart.assign(ncell + 1, 0);
  for (std::size_t k = 0; k < next; ++k) ++w.estart[w.ecell[k] + 1];
  for (std::size_t c = 0; c < ncell; ++c) w.estart[c + 1] += w.estart[c];
  src_.resize(next);
  sx_.resize(next);
  sy_.resize(next);
  sz_.resize(next);
  w.self.assign(n_, -1);
  w.fill.assign(w.estart.begin(), w.estart.end() - 1);
  for (std::size_t k = 0; k < next; ++k) {
    const std::int32_t at = w.fill[w.ecell[k]]++;
    const int code = w.eshift[k];
    const int ix = code % 3 - 1, iy = (code / 3) % 3 - 1, iz = code / 9 - 1;
    src_[at] = w.esrc[k];
    sx_[at] = ix * L[0];
    sy_[at] = iy * L[1];
    sz_[at] = iz * L[2];
    if (code == 13) w.self[w.esrc[k]] = at;
  }
  ex_.resize(next + 1);
  ey_.resize(next + 1);
  ez_.resize(next + 1);
  exyz_.resize(4 * (next + 1));
  ex_[next] = ey_[next] = ez_[next] = kFar;
  exyz_[4 * next] = exyz_[4 * next + 1] = exyz_[4 * next + 2] = kFar;
  exyz_[4 * next + 3] = 0.0;
  updateGhosts(0, next);
  const std::int32_t dummy = static_cast<std::int32_t>(next);

  // 3. Full lists. Rows are split among threads exactly as in the force loop, and each thread
  // keeps its rows in its own buffer (offsets_ index into it): no concatenation, deterministic.
  const int threads = pool_->threads();
  static const ListRowFn best_list_row = pickListRow();
  const ListRowFn list_row = o_.portable_kernels ? &listRowScalar : best_list_row;
  lists_.resize(threads);
  row_end_.assign(threads, 0);
  offsets_.resize(n_ + 1);
  std::vector<std::size_t> raw(threads, 0);
  pool_->run([&](int t) {
    std::size_t b, e;
    ThreadPool::chunk(n_, threads, t, &b, &e);
    auto& list = lists_[t];  // kept between builds: no page faults, no zero-fill
    std::int32_t k0[25], k1[25];
    std::size_t at = 0;
    for (std::size_t i = b; i < e; ++i) {
      const std::size_t c = static_cast<std::size_t>(cellOf(x_[i], y_[i], z_[i]));
      // Owned atoms lie in the inner cells [2, nb + 1]; clamp against rounding at the faces.
      const int cx = std::min(m[0] - 3, std::max(2, static_cast<int>(c % m[0])));
      const int cy = std::min(m[1] - 3, std::max(2, static_cast<int>((c / m[0]) % m[1])));
      const int cz = std::min(
          m[2] - 3, std::max(2, static_cast<int>(c / (static_cast<std::size_t>(m[0]) * m[1]))));
      std::size_t candidates = 0;
      int r = 0;
      for (int dz = -2; dz <= 2; ++dz) {
        for (int dy = -2; dy <= 2; ++dy, ++r) {
          const std::size_t base = (static_cast<std::size_t>(cz + dz) * m[1] + (cy + dy)) * m[0];
          k0[r] = w.estart[base + cx - 2];
          k1[r] = w.estart[base + cx + 3];
          candidates += static_cast<std::size_t>(k1[r] - k0[r]);
        }
      }
      const std::size_t need = at + candidates + 2 * kLanes;
      if (list.size() < need) list.resize(need + need / 2 + 1024);
      offsets_[i] = static_cast<std::int32_t>(at);
      const std::size_t count = list_row(ex_.data(), ey_.data(), ez_.data(), k0, k1, 25, w.self[i],
                                         x_[i], y_[i], z_[i], rl2, list.data() + at);
      raw[t] += count;
      const std::size_t padded = (count + kLanes - 1) / kLanes * kLanes;
      for (std::size_t q = count; q < padded; ++q) list[at + q] = dummy;
      at += padded;
    }
    if (e > b && at > 2000000000u) throw LimitExceeded("FastLjSystem: neighbour list too large");
    row_end_[t] = static_cast<std::int32_t>(at);
  });
  raw_pairs_ = 0;
  for (std::size_t v : raw) raw_pairs_ += v;

  x0_ = x_;
  y0_ = y_;
  z0_ = z_;
  ++rebuilds_;
}

void FastLjSystem::updateGhosts(std::size_t begin, std::size_t end) {
  for (std::size_t k = begin; k < end; ++k) {
    const std::int32_t s = src_[k];
    const double px = x_[s] + sx_[k], py = y_[s] + sy_[k], pz = z_[s] + sz_[k];
    ex_[k] = px;
    ey_[k] = py;
    ez_[k] = pz;
    exyz_[4 * k] = px;
    exyz_[4 * k + 1] = py;
    exyz_[4 * k + 2] = pz;
    exyz_[4 * k + 3] = 0.0;
  }
}

double FastLjSystem::computeForces(bool energy) {
  KernelArgs a;
  a.x = x_.data();
  a.y = y_.data();
  a.z = z_.data();
  a.ex = ex_.data();
  a.ey = ey_.data();
  a.ez = ez_.data();
  a.exyz = exyz_.data();
  a.off = offsets_.data();
  a.fx = fx_.data();
  a.fy = fy_.data();
  a.fz = fz_.data();
  a.energy = atom_energy_.data();
  a.rc2 = o_.cutoff * o_.cutoff;
  a.s2 = o_.sigma * o_.sigma;
  a.c48 = 48.0 * o_.epsilon;
  a.c2 = 2.0 * o_.epsilon;
  const int threads = pool_->threads();
  pool_->run([&](int t) {
    std::size_t b, e;
    ThreadPool::chunk(n_, threads, t, &b, &e);
    KernelArgs mine = a;
    mine.nb = lists_[t].data();
    mine.last_end = row_end_[t];
    ljRows(mine, b, e, energy, o_.portable_kernels);
  });
  if (!energy) return 0.0;
  double pe = 0.0;
  for (double v : atom_energy_) pe += v;
  return pe;
}

bool FastLjSystem::needsRebuild() {
  const double lim2 = 0.25 * o_.skin * o_.skin;
  double worst = 0.0;
  for (double d : thread_disp_) worst = std::max(worst, d);
  return !(worst <= lim2);  // NaN -> rebuild (then caught by the finiteness check)
}

void FastLjSystem::run(int steps) {
  if (steps < 0) throw InvalidArgument("bench.steps must be >= 0");
  const double h = o_.dt, hm = 0.5 * o_.dt / o_.mass;
  const int threads = pool_->threads();
  for (int s = 0; s < steps; ++s) {
    // Half kick + drift, and the largest displacement since the last build.
    pool_->run([&](int t) {
      std::size_t b, e;
      ThreadPool::chunk(n_, threads, t, &b, &e);
      double worst = 0.0;
      for (std::size_t i = b; i < e; ++i) {
        vx_[i] += hm * fx_[i];
        vy_[i] += hm * fy_[i];
        vz_[i] += hm * fz_[i];
        x_[i] += h * vx_[i];
        y_[i] += h * vy_[i];
        z_[i] += h * vz_[i];
        const double dx = x_[i] - x0_[i], dy = y_[i] - y0_[i], dz = z_[i] - z0_[i];
        worst = std::max(worst, dx * dx + dy * dy + dz * dz);
      }
      thread_disp_[t] = worst;
    });
    if (needsRebuild()) {
      for (std::size_t i = 0; i < n_; ++i) {
        // Non-finite, or so far away that the wrap into the box loses all precision.
        const double far = 1e12 * (o_.box.x() + o_.box.y() + o_.box.z());
        if (!(std::fabs(x_[i]) + std::fabs(y_[i]) + std::fabs(z_[i]) < far)) {
          throw NumericalError("FastLjSystem: atom " + std::to_string(id_[i]) +
                               " has a non-finite or runaway position at step " +
                               std::to_string(steps_ + 1));
        }
      }
      const double c0 = threadCpuSeconds();
      rebuild();
      rebuild_cpu_ += threadCpuSeconds() - c0;
    } else {
      const std::size_t next = src_.size();
      pool_->run([&](int t) {
        std::size_t b, e;
        ThreadPool::chunk(next, threads, t, &b, &e);
        updateGhosts(b, e);
      });
    }
    const bool last = s + 1 == steps;
    const double c1 = threadCpuSeconds();
    const double pe = computeForces(last);
    force_cpu_ += threadCpuSeconds() - c1;
    for (int t = 0; t < threads; ++t) force_entries_ += static_cast<double>(row_end_[t]);
    pool_->run([&](int t) {
      std::size_t b, e;
      ThreadPool::chunk(n_, threads, t, &b, &e);
      for (std::size_t i = b; i < e; ++i) {
        vx_[i] += hm * fx_[i];
        vy_[i] += hm * fy_[i];
        vz_[i] += hm * fz_[i];
      }
    });
    if (last) pe_ = pe;
    ++steps_;
  }
  if (steps > 0 && !std::isfinite(pe_ + kineticEnergy())) {
    throw NumericalError("FastLjSystem: energy is not finite after step " + std::to_string(steps_));
  }
}

double FastLjSystem::kineticEnergy() const {
  double s = 0.0;
  for (std::size_t i = 0; i < n_; ++i) s += vx_[i] * vx_[i] + vy_[i] * vy_[i] + vz_[i] * vz_[i];
  return 0.5 * o_.mass * s;
}

double FastLjSystem::temperature() const {
  return 2.0 * kineticEnergy() / static_cast<double>(3 * n_ - 3);
}

Vec3 FastLjSystem::totalMomentum() const {
  Vec3 p = Vec3::Zero();
  for (std::size_t i = 0; i < n_; ++i) p += o_.mass * Vec3(vx_[i], vy_[i], vz_[i]);
  return p;
}

std::vector<Vec3> FastLjSystem::positions() const {
  std::vector<Vec3> out(n_);
  for (std::size_t i = 0; i < n_; ++i) out[id_[i]] = Vec3(x_[i], y_[i], z_[i]);
  return out;
}

std::vector<Vec3> FastLjSystem::velocities() const {
  std::vector<Vec3> out(n_);
  for (std::size_t i = 0; i < n_; ++i) out[id_[i]] = Vec3(vx_[i], vy_[i], vz_[i]);
  return out;
}

std::vector<Vec3> FastLjSystem::forces() const {
  std::vector<Vec3> out(n_);
  for (std::size_t i = 0; i < n_; ++i) out[id_[i]] = Vec3(fx_[i], fy_[i], fz_[i]);
  return out;
}

double FastLjSystem::neighborsPerAtom() const {
  return n_ ? static_cast<double>(raw_pairs_) / static_cast<double>(n_) : 0.0;
}

}  // namespace core
}  // namespace particle_organ_model
