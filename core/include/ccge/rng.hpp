// A small deterministic random number generator: xoshiro128++ (32-bit state words, so it is
// cheap on Cortex-M), seeded through splitmix64.
//
// Reproducibility: uniform draws are integer-derived and bit-identical on every target.
// Normal draws use the Marsaglia polar method with portable_log(), whose every
// multiply-add is an explicit std::fma, so the compiler cannot contract or reorder them
// differently per target: the same seed gives the same bits on x86-64 and Cortex-M.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace ccge {

namespace detail {

// Natural logarithm of a positive, finite, normal float, to within ~2 ulp, computed
// identically on every IEEE-754 target (only exactly rounded operations: +, *, /, fma).
// Without a branch (the fold below is a select), so that a loop over several values
// vectorises; any other input gives an unspecified value (portable_log checks it).
inline float portable_log_normal(float x) noexcept {
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  int exponent = static_cast<int>((bits >> 23) & 0xffu) - 127;
  // Mantissa m in [1, 2); fold to [sqrt(1/2), sqrt(2)) so that f = m - 1 is small.
  bits = (bits & 0x007fffffu) | 0x3f800000u;
  float m;
  std::memcpy(&m, &bits, sizeof m);
  const bool fold = m > 1.41421356f;
  m = fold ? m * 0.5f : m;
  exponent += fold ? 1 : 0;
  const float f = m - 1.0f;  // exact (Sterbenz)
  // log(m) = 2 atanh(s), s = f / (2 + f): odd series in s.
  const float s = f / (2.0f + f);
  const float s2 = s * s;
  float p = std::fma(s2, 0.11111111f, 0.14285715f);  // 1/9, 1/7
  p = std::fma(p, s2, 0.2f);
  p = std::fma(p, s2, 0.33333334f);
  const float two_s = 2.0f * s;
  const float log_m = std::fma(two_s * s2, p, two_s);
  // exponent * ln2 split in a high part with trailing zero bits (exact product) and a low part.
  const float e = static_cast<float>(exponent);
  return std::fma(e, 0.693145752f, std::fma(e, 1.42860677e-06f, log_m));
}

// portable_log_normal with the other inputs handled: NaN for negative, subnormal or NaN
// input, -inf for zero, +inf for +inf. The RNG never passes such values.
inline float portable_log(float x) noexcept {
  if (!(x > 0.0f)) return x == 0.0f ? -INFINITY : NAN;
  if (!std::isfinite(x)) return x;
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  if (((bits >> 23) & 0xffu) == 0) return NAN;  // subnormal: not needed here
  return portable_log_normal(x);
}

#if defined(__AVX512F__)
// The first `lanes` (0 to 16) of 16.
inline __mmask16 first_lanes(int lanes) noexcept {
  return lanes >= 16 ? static_cast<__mmask16>(0xFFFF)
                     : static_cast<__mmask16>((1u << static_cast<unsigned>(lanes)) - 1u);
}

// portable_log_normal on 16 lanes: the same operations in the same order, so the same bits.
inline __m512 portable_log16(__m512 x) noexcept {
  const __m512i bits = _mm512_castps_si512(x);
  __m512i exponent =
      _mm512_sub_epi32(_mm512_and_si512(_mm512_srli_epi32(bits, 23), _mm512_set1_epi32(0xff)),
                       _mm512_set1_epi32(127));
  __m512 m = _mm512_castsi512_ps(_mm512_or_si512(
      _mm512_and_si512(bits, _mm512_set1_epi32(0x007fffff)), _mm512_set1_epi32(0x3f800000)));
  const __mmask16 fold = _mm512_cmp_ps_mask(m, _mm512_set1_ps(1.41421356f), _CMP_GT_OQ);
  m = _mm512_mask_mul_ps(m, fold, m, _mm512_set1_ps(0.5f));
  exponent = _mm512_mask_add_epi32(exponent, fold, exponent, _mm512_set1_epi32(1));
  const __m512 f = _mm512_sub_ps(m, _mm512_set1_ps(1.0f));
  const __m512 s = _mm512_div_ps(f, _mm512_add_ps(_mm512_set1_ps(2.0f), f));
  const __m512 s2 = _mm512_mul_ps(s, s);
  __m512 p = _mm512_fmadd_ps(s2, _mm512_set1_ps(0.11111111f), _mm512_set1_ps(0.14285715f));
  p = _mm512_fmadd_ps(p, s2, _mm512_set1_ps(0.2f));
  p = _mm512_fmadd_ps(p, s2, _mm512_set1_ps(0.33333334f));
  const __m512 two_s = _mm512_mul_ps(_mm512_set1_ps(2.0f), s);
  const __m512 log_m = _mm512_fmadd_ps(_mm512_mul_ps(two_s, s2), p, two_s);
  const __m512 e = _mm512_cvtepi32_ps(exponent);
  return _mm512_fmadd_ps(e, _mm512_set1_ps(0.693145752f),
                         _mm512_fmadd_ps(e, _mm512_set1_ps(1.42860677e-06f), log_m));
}
#endif

}  // namespace detail

class Rng {
 public:
  // Everything needed to continue a stream exactly (checkpointing).
  struct State {
    std::uint32_t s[4];
    float spare_normal;
    std::uint32_t has_spare;
  };

  explicit Rng(std::uint64_t seed_value = 0x5eedULL) noexcept { seed(seed_value); }

  void seed(std::uint64_t seed_value) noexcept {
    std::uint64_t z = seed_value;
    for (int i = 0; i < 4; i += 2) {
      const std::uint64_t r = splitmix64(z);
      state_.s[i] = static_cast<std::uint32_t>(r);
      state_.s[i + 1] = static_cast<std::uint32_t>(r >> 32);
    }
    if ((state_.s[0] | state_.s[1] | state_.s[2] | state_.s[3]) == 0) state_.s[0] = 1;
    state_.spare_normal = 0.0f;
    state_.has_spare = 0;
  }

  const State& state() const noexcept { return state_; }
  void set_state(const State& s) noexcept { state_ = s; }
  // Whether seed() and draws reach a state: xoshiro's words not all zero (from there every
  // draw is 0, and normal() and below() never return), the spare flag 0 or 1, the spare
  // finite. Loaders refuse the others.
  static bool reachable(const State& s) noexcept {
    return (s.s[0] | s.s[1] | s.s[2] | s.s[3]) != 0 && s.has_spare <= 1 &&
           std::isfinite(s.spare_normal);
  }

  std::uint32_t next_u32() noexcept {
    return xoshiro_step(state_.s[0], state_.s[1], state_.s[2], state_.s[3]);
  }

  // Uniform in [0, 1): the top 24 bits, exactly representable.
  float uniform() noexcept { return static_cast<float>(next_u32() >> 8) * 0x1.0p-24f; }

  // Uniform in [lo, hi).
  float uniform(float lo, float hi) noexcept { return lo + (hi - lo) * uniform(); }

  // Uniform integer in [0, n), unbiased (Lemire's multiply-and-reject). n must be > 0.
  std::uint32_t below(std::uint32_t n) noexcept {
    std::uint64_t product = static_cast<std::uint64_t>(next_u32()) * n;
    auto low = static_cast<std::uint32_t>(product);
    if (low < n) {
      const std::uint32_t threshold = (0u - n) % n;
      while (low < threshold) {
        product = static_cast<std::uint64_t>(next_u32()) * n;
        low = static_cast<std::uint32_t>(product);
      }
    }
    return static_cast<std::uint32_t>(product >> 32);
  }

  // Standard normal draw (Marsaglia polar method; the second value of each pair is kept).
  float normal() noexcept {
    if (state_.has_spare) {
      state_.has_spare = 0;
      return state_.spare_normal;
    }
    for (;;) {
      const float u = signed_unit();
      const float v = signed_unit();
      const float s = std::fma(u, u, v * v);
      if (s >= 1.0f || s == 0.0f) continue;
      const float scale = std::sqrt(-2.0f * detail::portable_log(s) / s);
      state_.spare_normal = v * scale;
      state_.has_spare = 1;
      return u * scale;
    }
  }

  float normal(float mean, float stddev) noexcept { return std::fma(stddev, normal(), mean); }

  // out[0..n) = n successive normal() draws, the same bits, and the generator is left in the
  // same state as n calls would leave it (spare included). With AVX-512 it is faster for a
  // batch: candidate pairs are drawn kFillLanes at a time and their acceptance and scale
  // computed in one vector, the same exactly rounded operations as normal() lane by lane,
  // so the divisions, square roots and logarithms of 16 candidates overlap instead of forming
  // one chain (docs/benchmarks.md). Elsewhere it is n calls of normal().
  void fill_normal(float* out, int n) noexcept {
#if defined(__AVX512F__)
    int filled = 0;
    if (n > 0 && state_.has_spare) {
      state_.has_spare = 0;
      out[filled++] = state_.spare_normal;
    }
    alignas(64) std::uint32_t raw_u[kFillLanes], raw_v[kFillLanes];
    std::uint32_t after[kFillLanes][4];  // the state after each lane's pair
    // Output order: u0 v0 u1 v1 ... of the accepted lanes (pairs 0-7, then 8-15).
    const __m512i interleave_lo =
        _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
    const __m512i interleave_hi =
        _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
    while (filled < n) {
      // The generator in locals (through state_ every step would chain stores and loads).
      std::uint32_t s0 = state_.s[0], s1 = state_.s[1], s2 = state_.s[2], s3 = state_.s[3];
      for (int l = 0; l < kFillLanes; ++l) {
        raw_u[l] = xoshiro_step(s0, s1, s2, s3);
        raw_v[l] = xoshiro_step(s0, s1, s2, s3);
        after[l][0] = s0;
        after[l][1] = s1;
        after[l][2] = s2;
        after[l][3] = s3;
      }
      // signed_unit() of each draw: exact conversions, as in to_signed_unit().
      const __m512 unit = _mm512_set1_ps(0x1.0p-23f);
      const __m512 u =
          _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_srai_epi32(_mm512_load_si512(raw_u), 8)), unit);
      const __m512 v =
          _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_srai_epi32(_mm512_load_si512(raw_v), 8)), unit);
      const __m512 s = _mm512_fmadd_ps(u, u, _mm512_mul_ps(v, v));
      const __mmask16 accept = _mm512_cmp_ps_mask(s, _mm512_set1_ps(1.0f), _CMP_LT_OQ) &
                               _mm512_cmp_ps_mask(s, _mm512_setzero_ps(), _CMP_NEQ_UQ);
      // Rejected lanes compute values that are never used.
      const __m512 scale = _mm512_sqrt_ps(
          _mm512_div_ps(_mm512_mul_ps(_mm512_set1_ps(-2.0f), detail::portable_log16(s)), s));
      const __m512 x = _mm512_maskz_compress_ps(accept, _mm512_mul_ps(u, scale));
      const __m512 y = _mm512_maskz_compress_ps(accept, _mm512_mul_ps(v, scale));
      const __m512 lo = _mm512_permutex2var_ps(x, interleave_lo, y);
      const __m512 hi = _mm512_permutex2var_ps(x, interleave_hi, y);
      const int pairs = __builtin_popcount(accept);
      const int need = n - filled;
      int last = kFillLanes - 1;  // the last lane consumed
      int take = 2 * pairs;
      if (take >= need) {
        // The batch ends in this chunk: consume lanes up to the (need+1)/2-th accepted one
        // (normal() would not draw the candidates after it); an odd need leaves that pair's
        // second value as the spare.
        take = need;
        const int used_pairs = (need + 1) / 2;
        unsigned bits = accept;
        for (int p = 1; p < used_pairs; ++p) bits &= bits - 1;
        last = __builtin_ctz(bits);
        if (need % 2 != 0) {
          alignas(64) float ys[kFillLanes];
          _mm512_store_ps(ys, y);
          state_.spare_normal = ys[used_pairs - 1];
          state_.has_spare = 1;
        }
      }
      _mm512_mask_storeu_ps(out + filled, detail::first_lanes(take), lo);
      if (take > 16) _mm512_mask_storeu_ps(out + filled + 16, detail::first_lanes(take - 16), hi);
      filled += take;
      std::memcpy(state_.s, after[last], sizeof state_.s);
    }
#else
    for (int i = 0; i < n; ++i) out[i] = normal();
#endif
  }

 private:
  static constexpr std::uint32_t rotl(std::uint32_t x, int k) noexcept {
    return (x << k) | (x >> (32 - k));
  }
  static constexpr std::uint64_t splitmix64(std::uint64_t& x) noexcept {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // One xoshiro128++ step on the state words s0..s3: returns the output, advances the state.
  static std::uint32_t xoshiro_step(std::uint32_t& s0, std::uint32_t& s1, std::uint32_t& s2,
                                    std::uint32_t& s3) noexcept {
    const std::uint32_t result = rotl(s0 + s3, 7) + s0;
    const std::uint32_t t = s1 << 9;
    s2 ^= s0;
    s3 ^= s1;
    s1 ^= s2;
    s0 ^= s3;
    s2 ^= t;
    s3 = rotl(s3, 11);
    return result;
  }
  // Uniform in [-1, 1) from the top 24 bits as a signed integer: exact, no rounding.
  static float to_signed_unit(std::uint32_t bits) noexcept {
    return static_cast<float>(static_cast<std::int32_t>(bits) >> 8) * 0x1.0p-23f;
  }
  float signed_unit() noexcept { return to_signed_unit(next_u32()); }

  static constexpr int kFillLanes = 16;

  State state_{};
};

}  // namespace ccge
