#include "particle_organ_model/core/engine/lennard_jones.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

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

bool isInteger(double v) { return v == std::floor(v) && std::fabs(v) < 64.0; }

[[noreturn]] void bad(const std::string& where, const char* field, double v, const char* want) {
  std::ostringstream s;
  s << where << "." << field << " must be " << want << ", got " << v;
  throw InvalidArgument(s.str());
}

// ---------------------------------------------------------------------------------------------
// The vector pair loop: 8 entries of a row at a time (AVX-512), the same pairs as the per-pair
// loop (the same two cutoff tests on the same r^2 and r0), 1 / r from a reciprocal square root
// estimate refined by Newton steps, each row summed per lane then over the lanes in order. Every
// sum has an order fixed by the list alone: the results do not depend on the thread count; they
// differ from the per-pair loop's by rounding (relative ~1e-15). Used when every law has integer
// exponents and no pair filter is set.

using LawConst = LjLawConstants;

struct SegmentArgs {
  const double* pxyzr;       // (x, y, z, radius) per particle
  const std::int32_t* zone;  // per particle
  const Index* nb;           // the list
  const LawConst* laws;      // zones * zones laws, then the default law
  int zones;
  bool uniform;  // every pair has laws[0]
  int mode;      // 0 truncate, 1 shift_energy, 2 shift_force
  bool periodic;
  double len[3], inv_len[3];
  Vec3* force;
};

#if defined(__GNUC__) && defined(__x86_64__)
#define POM_HAVE_AVX512_LJ 1
// GCC writes most AVX-512 intrinsics as plain vector arithmetic, which -ffp-contract=fast (the
// GNU dialect's default) may fuse into multiply-adds differently in each inlined copy: off, so
// the fused operations are exactly the written ones and every copy rounds the same way.
#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")
#define POM_AVX512 __attribute__((target("avx512f,avx512vl,avx512dq")))

// s^e for e >= 1 by squaring (no multiplication by 1, no squaring after the last bit).
POM_AVX512 inline __m512d ipowV(__m512d s, int e) {
  for (; !(e & 1); e >>= 1) s = _mm512_mul_pd(s, s);
  __m512d r = s;
  for (e >>= 1; e > 0; e >>= 1) {
    s = _mm512_mul_pd(s, s);
    if (e & 1) r = _mm512_mul_pd(r, s);
  }
  return r;
}

// Row i's entries [kb, ke), 8 at a time. With kAccumulate, f_ij = (F/r) d and the energies are
// summed per lane (lane l takes the entries kb + l, kb + l + 8, ...) and the lanes then in order,
// into fi[0..2] and *energy; with kScatter, -f_ij goes onto every partner j < last in list order
// (compacted in blocks, then applied on scalars). 1 / r comes
// from the 14-bit estimate and two Newton steps (relative error ~1e-16), like the benchmark's
// kernel.
template <bool kAccumulate, bool kScatter>
POM_AVX512 inline __attribute__((always_inline)) void ljSegment(const SegmentArgs& a, Index i,
                                                                Index kb, Index ke, Index last,
                                                                double* fi, double* energy) {
  const double* p = a.pxyzr;
  const __m512d xi = _mm512_set1_pd(p[4 * i]), yi = _mm512_set1_pd(p[4 * i + 1]),
                zi = _mm512_set1_pd(p[4 * i + 2]), ri = _mm512_set1_pd(p[4 * i + 3]);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d zero = _mm512_setzero_pd();
  const __m512d half = _mm512_set1_pd(0.5), three_halves = _mm512_set1_pd(1.5),
                two = _mm512_set1_pd(2.0);
  const std::int32_t zone_i = a.zone[i];
  const bool zi_in = zone_i < a.zones;
  const int dflt = a.zones * a.zones;
  __m512d afx = zero, afy = zero, afz = zero, aen = zero;
  constexpr int kBlock = 256;
  alignas(64) double bx[kBlock + 8], by[kBlock + 8], bz[kBlock + 8];
  alignas(64) Index bj[kBlock + 8];
  alignas(32) std::int32_t law_of[8];
  alignas(32) Index tail[8];
  int count = 0;
  // The compacted -f_ij of the block onto their partners j < last, in list order.
  auto flush = [&]() {
    for (int e = 0; e < count; ++e) {
      if (bj[e] >= last) continue;
      Vec3& fj = a.force[bj[e]];
      fj.x() -= bx[e];
      fj.y() -= by[e];
      fj.z() -= bz[e];
    }
    count = 0;
  };
  for (Index k = kb; k < ke; k += 8) {
    const Index left = ke - k;
    const Index* q = a.nb + k;
    __mmask8 valid = 0xff;
    if (left < 8) {
      // The missing lanes of the last group point at i itself (masked out below).
      valid = static_cast<__mmask8>((1u << left) - 1u);
      _mm256_store_si256(reinterpret_cast<__m256i*>(tail),
                         _mm256_mask_loadu_epi32(_mm256_set1_epi32(i), valid, q));
      q = tail;
    }
    const __m512d a0 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[0])),
                                          _mm256_loadu_pd(p + 4 * q[4]), 1);
    const __m512d a1 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[1])),
                                          _mm256_loadu_pd(p + 4 * q[5]), 1);
    const __m512d a2 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[2])),
                                          _mm256_loadu_pd(p + 4 * q[6]), 1);
    const __m512d a3 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p + 4 * q[3])),
                                          _mm256_loadu_pd(p + 4 * q[7]), 1);
    const __m512d t0 = _mm512_unpacklo_pd(a0, a1);  // x0 x1 z0 z1 | x4 x5 z4 z5
    const __m512d t1 = _mm512_unpackhi_pd(a0, a1);  // y0 y1 r0 r1 | y4 y5 r4 r5
    const __m512d t2 = _mm512_unpacklo_pd(a2, a3);
    const __m512d t3 = _mm512_unpackhi_pd(a2, a3);
    const __m512d xj = _mm512_permutex2var_pd(t0, lo, t2);
    const __m512d zj = _mm512_permutex2var_pd(t0, hi, t2);
    const __m512d yj = _mm512_permutex2var_pd(t1, lo, t3);
    const __m512d rj = _mm512_permutex2var_pd(t1, hi, t3);
    // d = p_i - p_j, the minimum image when periodic.
    __m512d dx = _mm512_sub_pd(xi, xj), dy = _mm512_sub_pd(yi, yj), dz = _mm512_sub_pd(zi, zj);
    if (a.periodic) {
      constexpr int kNearest = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
      auto image = [&](__m512d v, int c) {
        const __m512d w =
            _mm512_roundscale_pd(_mm512_mul_pd(v, _mm512_set1_pd(a.inv_len[c])), kNearest);
        return _mm512_fnmadd_pd(_mm512_set1_pd(a.len[c]), w, v);
      };
      dx = image(dx, 0);
      dy = image(dy, 1);
      dz = image(dz, 2);
    }
    const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
    // 1 / r: y <- y (3/2 - r^2 y^2 / 2), twice; computed for the first law with a pair within
    // its cutoff (most groups of a repulsion-only law have none).
    __m512d rinv = zero, r2inv = zero;
    bool have_rinv = false;
    auto needRinv = [&]() {
      if (have_rinv) return;
      const __m512d hr2 = _mm512_mul_pd(half, r2);
      rinv = _mm512_rsqrt14_pd(r2);
      rinv = _mm512_mul_pd(rinv, _mm512_fnmadd_pd(hr2, _mm512_mul_pd(rinv, rinv), three_halves));
      rinv = _mm512_mul_pd(rinv, _mm512_fnmadd_pd(hr2, _mm512_mul_pd(rinv, rinv), three_halves));
      r2inv = _mm512_mul_pd(rinv, rinv);
      have_rinv = true;
    };
    __m512d fo = zero, en = zero;
    __mmask8 listed = 0;
    // One law on the lanes m: E = eps g and F/r = eps (h - h_c) / (r0 r) with the cutoff mode,
    // written as e_n s^m - e_m s^n (+ shifts) and e_mn (s^m - s^n) / r^2 (- e_hc / (r0 r)).
    auto law = [&](const LawConst& L, __mmask8 m) {
      __m512d r0, inv_r0;
      if (L.r0fix > 0.0) {
        r0 = _mm512_set1_pd(L.r0fix);
        inv_r0 = _mm512_set1_pd(1.0 / L.r0fix);
      } else {
        r0 = _mm512_mul_pd(_mm512_set1_pd(L.r0scale), _mm512_add_pd(ri, rj));
        inv_r0 = _mm512_rcp14_pd(r0);  // y <- y (2 - r0 y), twice
        inv_r0 = _mm512_mul_pd(inv_r0, _mm512_fnmadd_pd(r0, inv_r0, two));
        inv_r0 = _mm512_mul_pd(inv_r0, _mm512_fnmadd_pd(r0, inv_r0, two));
      }
      // The per-pair loop's two tests: r^2 < (cf r0)^2 (compute) and r^2 < cf^2 r0^2 (the law).
      __mmask8 inside;
      if (L.r0fix > 0.0) {
        inside = _mm512_mask_cmp_pd_mask(m, r2, _mm512_set1_pd(L.rc2_list), _CMP_LT_OQ);
        inside = _mm512_mask_cmp_pd_mask(inside, r2, _mm512_set1_pd(L.rc2_law), _CMP_LT_OQ);
      } else {
        const __m512d rc = _mm512_mul_pd(_mm512_set1_pd(L.cf), r0);
        inside = _mm512_mask_cmp_pd_mask(m, r2, _mm512_mul_pd(rc, rc), _CMP_LT_OQ);
        inside = _mm512_mask_cmp_pd_mask(
            inside, r2, _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(L.cf2), r0), r0), _CMP_LT_OQ);
      }
      if (!inside) return;
      needRinv();
      const __m512d s = _mm512_mul_pd(r0, rinv);
      const __m512d sn = ipowV(s, L.ni);
      const __m512d sm = L.mi == 2 * L.ni ? _mm512_mul_pd(sn, sn) : ipowV(s, L.mi);
      __m512d e =
          _mm512_fmsub_pd(_mm512_set1_pd(L.e_n), sm, _mm512_mul_pd(_mm512_set1_pd(L.e_m), sn));
      __m512d f =
          _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(L.e_mn), _mm512_sub_pd(sm, sn)), r2inv);
      if (a.mode == 1) {
        e = _mm512_sub_pd(e, _mm512_set1_pd(L.e_gc));
      } else if (a.mode == 2) {
        const __m512d x = _mm512_mul_pd(_mm512_mul_pd(r2, rinv), inv_r0);  // r / r0
        e = _mm512_add_pd(e, _mm512_fmsub_pd(_mm512_sub_pd(x, _mm512_set1_pd(L.cf)),
                                             _mm512_set1_pd(L.e_hc), _mm512_set1_pd(L.e_gc)));
        f = _mm512_fnmadd_pd(_mm512_mul_pd(_mm512_set1_pd(L.e_hc), inv_r0), rinv, f);
      }
      en = _mm512_mask_mov_pd(en, inside, e);
      fo = _mm512_mask_mov_pd(fo, inside, f);
      listed = static_cast<__mmask8>(listed | inside);
    };
    if (a.uniform) {
      law(a.laws[0], valid);
    } else {
      for (int l = 0; l < 8; ++l) {
        const std::int32_t zj_l = a.zone[q[l]];
        law_of[l] = zi_in && zj_l < a.zones ? zone_i * a.zones + zj_l : dflt;
      }
      const __m256i lv = _mm256_load_si256(reinterpret_cast<const __m256i*>(law_of));
      for (__mmask8 todo = valid; todo;) {
        const int law_index = law_of[__builtin_ctz(todo)];
        const __mmask8 m = todo & _mm256_cmpeq_epi32_mask(lv, _mm256_set1_epi32(law_index));
        todo = static_cast<__mmask8>(todo & ~m);
        law(a.laws[law_index], m);
      }
    }
    if (!listed) continue;
    const __m512d gx = _mm512_mul_pd(fo, dx), gy = _mm512_mul_pd(fo, dy),
                  gz = _mm512_mul_pd(fo, dz);
    if (kAccumulate) {
      afx = _mm512_add_pd(afx, gx);
      afy = _mm512_add_pd(afy, gy);
      afz = _mm512_add_pd(afz, gz);
      aen = _mm512_add_pd(aen, en);
    }
    if (kScatter) {
      // Compress in registers, then plain stores (the buffers have room for 8 more).
      const __m256i idx = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q));
      _mm512_storeu_pd(bx + count, _mm512_maskz_compress_pd(listed, gx));
      _mm512_storeu_pd(by + count, _mm512_maskz_compress_pd(listed, gy));
      _mm512_storeu_pd(bz + count, _mm512_maskz_compress_pd(listed, gz));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(bj + count),
                          _mm256_maskz_compress_epi32(listed, idx));
      count += __builtin_popcount(listed);
      if (count > kBlock - 8) flush();
    }
  }
  if (kScatter) flush();
  if (kAccumulate) {
    alignas(64) double lx[8], ly[8], lz[8], le[8];
    _mm512_store_pd(lx, afx);
    _mm512_store_pd(ly, afy);
    _mm512_store_pd(lz, afz);
    _mm512_store_pd(le, aen);
    double sx = 0.0, sy = 0.0, sz = 0.0, se = 0.0;
    for (int l = 0; l < 8; ++l) {
      sx += lx[l];
      sy += ly[l];
      sz += lz[l];
      se += le[l];
    }
    fi[0] += sx;
    fi[1] += sy;
    fi[2] += sz;
    *energy += se;
  }
}

// The owned rows [b, e) of a half list: each row's sum onto f_i and into row_energy[i], -f_ij
// onto the partners j < last.
POM_AVX512 void ljOwnedRowsAvx512(const SegmentArgs& a, const Index* off, Index b, Index e,
                                  Index last, double* row_energy) {
  for (Index i = b; i < e; ++i) {
    double fi[3] = {0.0, 0.0, 0.0}, energy = 0.0;
    if (off[i] < off[i + 1]) {
      ljSegment<true, true>(a, i, off[i], off[i + 1], last, fi, &energy);
      double* f = a.force[i].data();
      f[0] += fi[0];
      f[1] += fi[1];
      f[2] += fi[2];
    }
    row_energy[i] = energy;
  }
}

// Entries [kb, ke) of row i, whose partners are all below last: -f_ij onto each partner only.
POM_AVX512 void ljPartnersAvx512(const SegmentArgs& a, Index i, Index kb, Index ke, Index last) {
  double unused[3] = {0.0, 0.0, 0.0}, unused_energy = 0.0;
  ljSegment<false, true>(a, i, kb, ke, last, unused, &unused_energy);
}

// Rows [b, e) of a full list: each row's sum onto f_i and into row_energy[i].
POM_AVX512 void ljFullRowsAvx512(const SegmentArgs& a, const Index* off, Index b, Index e,
                                 double* row_energy) {
  for (Index i = b; i < e; ++i) {
    double fi[3] = {0.0, 0.0, 0.0}, energy = 0.0;
    ljSegment<true, false>(a, i, off[i], off[i + 1], 0, fi, &energy);
    double* f = a.force[i].data();
    f[0] += fi[0];
    f[1] += fi[1];
    f[2] += fi[2];
    row_energy[i] = energy;
  }
}
#pragma GCC pop_options
#endif

bool haveAvx512Lj() {
#ifdef POM_HAVE_AVX512_LJ
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512dq");
#else
  return false;
#endif
}

}  // namespace

LjCutoffMode ljCutoffModeFromName(const std::string& name) {
  if (name == "truncate") return LjCutoffMode::kTruncate;
  if (name == "shift_energy") return LjCutoffMode::kShiftEnergy;
  if (name == "shift_force") return LjCutoffMode::kShiftForce;
  throw InvalidArgument("unknown LJ cutoff mode '" + name +
                        "' (expected truncate, shift_energy or shift_force)");
}

const char* ljCutoffModeName(LjCutoffMode mode) {
  switch (mode) {
    case LjCutoffMode::kTruncate:
      return "truncate";
    case LjCutoffMode::kShiftEnergy:
      return "shift_energy";
    case LjCutoffMode::kShiftForce:
      return "shift_force";
  }
  return "?";
}

void LjPairParams::validate(const std::string& where) const {
  if (!std::isfinite(n) || n <= 0.0) bad(where, "n", n, "finite and > 0");
  if (!std::isfinite(m) || m <= n) bad(where, "m", m, "finite and > n");
  if (!std::isfinite(epsilon) || epsilon <= 0.0) bad(where, "epsilon", epsilon, "finite and > 0");
  if (!std::isfinite(r0) || r0 < 0.0) bad(where, "r0", r0, "finite and >= 0 (0 = R_i + R_j)");
  if (!std::isfinite(r0_scale) || r0_scale <= 0.0) {
    bad(where, "r0_scale", r0_scale, "finite and > 0");
  }
  if (!std::isfinite(cutoff_factor) || cutoff_factor <= 1.0) {
    bad(where, "cutoff_factor", cutoff_factor, "finite and > 1");
  }
}

// ---------------------------------------------------------------------------------------------
LjPairKernel::LjPairKernel(const LjPairParams& params, LjCutoffMode mode)
    : params_(params), mode_(mode) {
  params_.validate();
  m_int_ = isInteger(params_.m);
  n_int_ = isInteger(params_.n);
  mi_ = m_int_ ? static_cast<int>(params_.m) : 0;
  ni_ = n_int_ ? static_cast<int>(params_.n) : 0;
  inv_mn_ = 1.0 / (params_.m - params_.n);
  mn_mn_ = params_.m * params_.n * inv_mn_;
  const double m = params_.m, n = params_.n, x = params_.cutoff_factor;
  const double sm = powNeg(1.0 / x, m, m_int_), sn = powNeg(1.0 / x, n, n_int_);
  g_c_ = (n * sm - m * sn) / (m - n);
  h_c_ = m * n / (m - n) * (sm - sn) / x;
}

double LjPairKernel::powNeg(double s, double e, bool integer) const {
  return integer ? ipow(s, static_cast<int>(e)) : std::pow(s, e);
}

double LjPairKernel::energy(double r, double r0) const {
  double en, f;
  evaluate(r, r0, &en, &f);
  return en;
}

double LjPairKernel::force(double r, double r0) const {
  double en, f;
  evaluate(r, r0, &en, &f);
  return f * r;
}

double LjPairKernel::stiffness(double r, double r0) const {
  const double m = params_.m, n = params_.n, x = r / r0;
  const double s = 1.0 / x;
  const double g2 =
      m * n / (m - n) *
      ((m + 1.0) * powNeg(s, m + 2.0, m_int_) - (n + 1.0) * powNeg(s, n + 2.0, n_int_));
  return params_.epsilon * g2 / (r0 * r0);
}

// ---------------------------------------------------------------------------------------------
void LennardJonesOptions::validate() const {
  defaults.validate("lj.defaults");
  for (std::size_t k = 0; k < zone_pairs.size(); ++k) {
    const auto& zp = zone_pairs[k];
    std::ostringstream where;
    where << "lj.zone_pairs[" << k << "]";
    if (zp.zone_a < 0 || zp.zone_b < 0 || zp.zone_a > 4096 || zp.zone_b > 4096) {
      throw InvalidArgument(where.str() + ": zones must be in [0, 4096]");
    }
    zp.params.validate(where.str());
  }
}

LennardJones::LennardJones(const LennardJonesOptions& options)
    : options_(options), default_kernel_(options.defaults, options.cutoff_mode) {
  options_.validate();
  for (const auto& zp : options_.zone_pairs)
    zones_ = std::max({zones_, zp.zone_a + 1, zp.zone_b + 1});
  table_.assign(static_cast<std::size_t>(zones_) * zones_, default_kernel_);
  for (const auto& zp : options_.zone_pairs) {
    const LjPairKernel k(zp.params, options_.cutoff_mode);
    table_[static_cast<std::size_t>(zp.zone_a) * zones_ + zp.zone_b] = k;
    table_[static_cast<std::size_t>(zp.zone_b) * zones_ + zp.zone_a] = k;
  }
  // The vector loop: integer exponents everywhere, no filter, a CPU with AVX-512.
  static const bool avx512 = haveAvx512Lj();
  bool integer = default_kernel_.m_int_ && default_kernel_.n_int_;
  const LjPairParams& d = default_kernel_.params_;
  auto same = [&d](const LjPairParams& q) {
    return q.m == d.m && q.n == d.n && q.epsilon == d.epsilon && q.r0 == d.r0 &&
           q.r0_scale == d.r0_scale && q.cutoff_factor == d.cutoff_factor;
  };
  uniform_ = true;
  laws_.clear();
  auto constants = [](const LjPairKernel& k) {
    const LjPairParams& q = k.params_;
    LjLawConstants c;
    c.r0fix = q.r0;
    c.r0scale = q.r0_scale;
    c.cf = q.cutoff_factor;
    c.cf2 = q.cutoff_factor * q.cutoff_factor;
    c.eps = q.epsilon;
    c.inv_mn = k.inv_mn_;
    c.mn_mn = k.mn_mn_;
    c.m = q.m;
    c.n = q.n;
    c.g_c = k.g_c_;
    c.h_c = k.h_c_;
    c.mi = k.mi_;
    c.ni = k.ni_;
    c.e_n = q.epsilon * q.n * k.inv_mn_;
    c.e_m = q.epsilon * q.m * k.inv_mn_;
    c.e_mn = q.epsilon * k.mn_mn_;
    c.e_gc = q.epsilon * k.g_c_;
    c.e_hc = q.epsilon * k.h_c_;
    const double rc = q.cutoff_factor * q.r0;
    c.rc2_list = rc * rc;
    c.rc2_law = c.cf2 * q.r0 * q.r0;
    return c;
  };
  table_uniform_ = !table_.empty();
  for (const LjPairKernel& k : table_) {
    integer = integer && k.m_int_ && k.n_int_;
    uniform_ = uniform_ && same(k.params_);
    const LjPairParams& t = table_.front().params_;
    table_uniform_ = table_uniform_ && k.params_.m == t.m && k.params_.n == t.n &&
                     k.params_.epsilon == t.epsilon && k.params_.r0 == t.r0 &&
                     k.params_.r0_scale == t.r0_scale && k.params_.cutoff_factor == t.cutoff_factor;
    laws_.push_back(constants(k));
  }
  laws_.push_back(constants(default_kernel_));
  if (uniform_) laws_.assign(1, constants(default_kernel_));
  vector_ = avx512 && integer && !options_.filter && !options_.scalar_kernel;
}

void LennardJones::packParticles(const ParticleSet& ps, ThreadPool* pool) const {
  const std::size_t n = ps.size();
  packed_.resize(4 * n);
  parallelChunks(pool, n, 8192, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) {
      packed_[4 * i] = ps.position[i].x();
      packed_[4 * i + 1] = ps.position[i].y();
      packed_[4 * i + 2] = ps.position[i].z();
      packed_[4 * i + 3] = ps.radius[i];
    }
  });
}

double LennardJones::maxCutoff(const ParticleSet& ps) const {
  // Largest radius per zone (zones beyond the table share the default law).
  std::vector<double> rmax(static_cast<std::size_t>(zones_) + 1, 0.0);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int z = (ps.zone[i] >= 0 && ps.zone[i] < zones_) ? ps.zone[i] : zones_;
    rmax[z] = std::max(rmax[z], ps.radius[i]);
  }
  double best = 0.0;
  for (int a = 0; a <= zones_; ++a) {
    for (int b = a; b <= zones_; ++b) {
      if (rmax[a] <= 0.0 || rmax[b] <= 0.0) continue;
      const LjPairKernel& k = kernel(a == zones_ ? -1 : a, b == zones_ ? -1 : b);
      best = std::max(best, k.params().cutoff_factor * k.r0(rmax[a], rmax[b]));
    }
  }
  return best;
}

namespace {

// Throws for a negative zone; returns the largest zone (-1 for no particle).
std::int32_t checkZones(const ParticleSet& ps) {
  std::int32_t top = -1;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.zone[i] < 0) {
      throw InvalidArgument("LennardJones: particle " + std::to_string(i) + " has negative zone");
    }
    top = std::max(top, ps.zone[i]);
  }
  return top;
}

#ifdef POM_HAVE_AVX512_LJ
SegmentArgs makeArgs(const NeighborSearch& ns, ParticleSet& ps, const std::vector<double>& packed,
                     const std::vector<LjLawConstants>& laws, int zones, bool uniform,
                     LjCutoffMode mode) {
  SegmentArgs a;
  a.pxyzr = packed.data();
  a.zone = ps.zone.data();
  a.nb = nullptr;
  a.laws = laws.data();
  a.zones = zones;
  a.uniform = uniform;
  a.mode = mode == LjCutoffMode::kTruncate ? 0 : mode == LjCutoffMode::kShiftEnergy ? 1 : 2;
  a.periodic = ns.options().periodic;
  const Vec3 len = ns.options().box.size();
  for (int k = 0; k < 3; ++k) {
    a.len[k] = a.periodic ? len[k] : 0.0;
    a.inv_len[k] = a.periodic ? 1.0 / len[k] : 0.0;
  }
  a.force = ps.force.data();
  return a;
}
#endif

}  // namespace

double LennardJones::compute(ParticleSet& ps, const NeighborSearch& ns, ThreadPool* pool) const {
  const std::size_t n = ps.size();
  if (ns.size() != n) {
    throw InvalidArgument("LennardJones: neighbour list has " + std::to_string(ns.size()) +
                          " particles, the set has " + std::to_string(n) + " (call update())");
  }
  const std::int32_t top_zone = checkZones(ps);
#ifdef POM_HAVE_AVX512_LJ
  if (!vector_) return computeScalar(ps, ns, pool);
  packParticles(ps, pool);
  const int threads = pool ? pool->threads() : 1;
  const auto& off = ns.offsets();
  const Index* nb = ns.neighbors().data();
  // One law for every pair of this set: a uniform table (with the default law), or a table of
  // one law that covers every zone of the set (laws_[0] is its first entry).
  const bool one_law = uniform_ || (table_uniform_ && top_zone < zones_);
  SegmentArgs args = makeArgs(ns, ps, packed_, laws_, zones_, one_law, options_.cutoff_mode);
  args.nb = nb;
  particle_energy_.resize(n);
  // As computeScalar: thread t owns [lo, hi); first the earlier rows, each only for its entries
  // in [lo, hi) (a contiguous part of the ascending row), then its own rows in order.
  auto rows = [&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(n, threads, t, &lo, &hi);
    const Index first = static_cast<Index>(lo), last = static_cast<Index>(hi);
    for (std::size_t i = 0; i < lo; ++i) {
      const Index b = off[i], e = off[i + 1];
      if (b == e || nb[e - 1] < first) continue;
      const Index kb = static_cast<Index>(std::lower_bound(nb + b, nb + e, first) - nb);
      const Index ke = static_cast<Index>(std::lower_bound(nb + kb, nb + e, last) - nb);
      if (kb < ke) ljPartnersAvx512(args, static_cast<Index>(i), kb, ke, last);
    }
    ljOwnedRowsAvx512(args, off.data(), first, last, last, particle_energy_.data());
  };
  if (pool && threads > 1) {
    pool->run(rows);
  } else {
    rows(0);
  }
  double total = 0.0;
  for (std::size_t i = 0; i < n; ++i) total += particle_energy_[i];
  return total;
#else
  (void)top_zone;
  return computeScalar(ps, ns, pool);
#endif
}

double LennardJones::computeSymmetric(ParticleSet& ps, const NeighborSearch& ns,
                                      const SymmetricNeighbors& full, ThreadPool* pool) const {
  const std::size_t n = ps.size();
  if (ns.size() != n || full.size() != n) {
    throw InvalidArgument("LennardJones: neighbour lists have " + std::to_string(ns.size()) +
                          " and " + std::to_string(full.size()) + " particles, the set has " +
                          std::to_string(n) + " (call update())");
  }
  const std::int32_t top_zone = checkZones(ps);
#ifdef POM_HAVE_AVX512_LJ
  if (!vector_) return computeSymmetricScalar(ps, ns, full, pool);
  packParticles(ps, pool);
  const auto& off = full.offsets();
  // One law for every pair of this set: a uniform table (with the default law), or a table of
  // one law that covers every zone of the set (laws_[0] is its first entry).
  const bool one_law = uniform_ || (table_uniform_ && top_zone < zones_);
  SegmentArgs args = makeArgs(ns, ps, packed_, laws_, zones_, one_law, options_.cutoff_mode);
  args.nb = full.neighbors().data();
  particle_energy_.resize(n);
  parallelChunks(pool, n, 1024, [&](std::size_t b, std::size_t e, int) {
    ljFullRowsAvx512(args, off.data(), static_cast<Index>(b), static_cast<Index>(e),
                     particle_energy_.data());
  });
  double total = 0.0;
  for (std::size_t i = 0; i < n; ++i) total += particle_energy_[i];
  return 0.5 * total;
#else
  (void)top_zone;
  return computeSymmetricScalar(ps, ns, full, pool);
#endif
}

double LennardJones::computeScalar(ParticleSet& ps, const NeighborSearch& ns,
                                   ThreadPool* pool) const {
  const std::size_t n = ps.size();
  const int threads = pool ? pool->threads() : 1;
  const auto& off = ns.offsets();
  const auto& nb = ns.neighbors();
  const bool filtered = static_cast<bool>(options_.filter);
  particle_energy_.resize(n);
  // Thread t owns the particles [lo, hi) and walks the rows up to hi in ascending order: its own
  // rows whole, an earlier row only for its pairs that reach into [lo, hi) (a pair across two
  // ranges is evaluated by both threads, with the same bits). Each particle therefore receives
  // the serial loop's additions in the serial order (-f_ij from the earlier rows that list it,
  // then its own row's sum), for any thread count. Row energies are summed in row order.
  auto rows = [&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(n, threads, t, &lo, &hi);
    std::vector<Vec3>& f = ps.force;
    const Index first = static_cast<Index>(lo), last = static_cast<Index>(hi);
    for (std::size_t i = 0; i < hi; ++i) {
      const bool own_i = i >= lo;
      // Not owned and none of its (ascending) neighbours in [lo, hi): nothing to add here.
      if (!own_i && (off[i] == off[i + 1] || nb[off[i + 1] - 1] < first)) continue;
      const Vec3 pi = ps.position[i];
      const double ri = ps.radius[i];
      const std::int32_t zi = ps.zone[i];
      Vec3 fi = Vec3::Zero();
      double energy = 0.0;
      for (Index k = off[i]; k < off[i + 1]; ++k) {
        const Index j = nb[k];
        const bool own_j = j >= first && j < last;
        if (!own_i && !own_j) continue;
        const Vec3 d = -ns.displacement(pi, ps.position[j]);  // p_i - p_j
        const LjPairKernel& law = kernel(zi, ps.zone[j]);
        const double r0 = law.r0(ri, ps.radius[j]);
        const double rc = law.params().cutoff_factor * r0;
        const double r2 = d.squaredNorm();
        if (r2 >= rc * rc) continue;
        if (filtered && !options_.filter(ps, static_cast<Index>(i), j)) continue;
        double en, f_over_r;
        law.evaluateSquared(r2, r0, &en, &f_over_r);
        const Vec3 fij = f_over_r * d;
        fi += fij;
        if (own_j) f[j] -= fij;
        energy += en;
      }
      if (own_i) {
        f[i] += fi;
        particle_energy_[i] = energy;
      }
    }
  };
  if (pool && threads > 1) {
    pool->run(rows);
  } else {
    rows(0);
  }
  double total = 0.0;
  for (std::size_t i = 0; i < n; ++i) total += particle_energy_[i];
  return total;
}

double LennardJones::computeSymmetricScalar(ParticleSet& ps, const NeighborSearch& ns,
                                            const SymmetricNeighbors& full,
                                            ThreadPool* pool) const {
  const std::size_t n = ps.size();
  const auto& off = full.offsets();
  const auto& nb = full.neighbors();
  const bool filtered = static_cast<bool>(options_.filter);
  particle_energy_.resize(n);
  parallelChunks(pool, n, 1024, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) {
      const Vec3 pi = ps.position[i];
      const double ri = ps.radius[i];
      const std::int32_t zi = ps.zone[i];
      Vec3 fi = Vec3::Zero();
      double energy = 0.0;
      for (Index k = off[i]; k < off[i + 1]; ++k) {
        const Index j = nb[k];
        const Vec3 d = -ns.displacement(pi, ps.position[j]);  // p_i - p_j
        const LjPairKernel& law = kernel(zi, ps.zone[j]);
        const double r0 = law.r0(ri, ps.radius[j]);
        const double rc = law.params().cutoff_factor * r0;
        const double r2 = d.squaredNorm();
        if (r2 >= rc * rc) continue;
        const Index lo = std::min(static_cast<Index>(i), j),
                    hi = std::max(static_cast<Index>(i), j);
        if (filtered && !options_.filter(ps, lo, hi)) continue;
        double en, f_over_r;
        law.evaluateSquared(r2, r0, &en, &f_over_r);
        fi += f_over_r * d;
        energy += en;
      }
      ps.force[i] += fi;
      particle_energy_[i] = energy;
    }
  });
  double total = 0.0;
  for (std::size_t i = 0; i < n; ++i) total += particle_energy_[i];
  return 0.5 * total;
}

double LennardJones::computeBruteForce(ParticleSet& ps, bool periodic, const Aabb& box) const {
  const Vec3 len = periodic ? box.size() : Vec3::Zero();
  double energy = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    for (std::size_t j = i + 1; j < ps.size(); ++j) {
      Vec3 d = ps.position[i] - ps.position[j];
      if (periodic) {
        for (int k = 0; k < 3; ++k) d[k] -= len[k] * std::nearbyint(d[k] / len[k]);
      }
      if (options_.filter && !options_.filter(ps, static_cast<Index>(i), static_cast<Index>(j))) {
        continue;
      }
      const LjPairKernel& law = kernel(ps.zone[i], ps.zone[j]);
      const double r0 = law.r0(ps.radius[i], ps.radius[j]);
      double en, f_over_r;
      law.evaluate(d.norm(), r0, &en, &f_over_r);
      ps.force[i] += f_over_r * d;
      ps.force[j] -= f_over_r * d;
      energy += en;
    }
  }
  return energy;
}

void LennardJones::addStiffness(const ParticleSet& ps, const NeighborSearch& ns,
                                std::vector<double>* diag, std::vector<double>* offdiag) const {
  const std::size_t n = ps.size();
  diag->resize(n, 0.0);
  offdiag->resize(n, 0.0);
  const auto& off = ns.offsets();
  const auto& nb = ns.neighbors();
  for (std::size_t i = 0; i < std::min(n, ns.size()); ++i) {
    for (Index k = off[i]; k < off[i + 1]; ++k) {
      const Index j = nb[k];
      const LjPairKernel& law = kernel(ps.zone[i], ps.zone[j]);
      const double r0 = law.r0(ps.radius[i], ps.radius[j]);
      const double r = ns.displacement(ps.position[i], ps.position[j]).norm();
      if (r >= law.params().cutoff_factor * r0) continue;
      // Stiffness at equilibrium, or larger when compressed (the law stiffens for r < r0).
      const double kij = std::max(law.stiffness(r0, r0), r > 0.0 ? law.stiffness(r, r0) : 0.0);
      (*diag)[i] += kij;
      (*diag)[j] += kij;
      if (!ps.isFixed(j)) (*offdiag)[i] += kij;
      if (!ps.isFixed(i)) (*offdiag)[j] += kij;
    }
  }
}

}  // namespace core
}  // namespace particle_organ_model
