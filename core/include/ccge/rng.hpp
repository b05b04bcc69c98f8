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

namespace ccge {

namespace detail {

// Natural logarithm of a positive, finite, normal float, to within ~2 ulp, computed
// identically on every IEEE-754 target (only exactly rounded operations: +, *, /, fma).
// Non-positive, subnormal or non-finite input returns NaN/-inf as documented below; the
// RNG never passes such values.
inline float portable_log(float x) noexcept {
  if (!(x > 0.0f)) return x == 0.0f ? -INFINITY : NAN;
  if (!std::isfinite(x)) return x;
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  int exponent = static_cast<int>((bits >> 23) & 0xffu) - 127;
  if (exponent == -127) return NAN;  // subnormal: not needed here
  // Mantissa m in [1, 2); fold to [sqrt(1/2), sqrt(2)) so that f = m - 1 is small.
  bits = (bits & 0x007fffffu) | 0x3f800000u;
  float m;
  std::memcpy(&m, &bits, sizeof m);
  if (m > 1.41421356f) {
    m *= 0.5f;
    exponent += 1;
  }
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

  std::uint32_t next_u32() noexcept {
    std::uint32_t* s = state_.s;
    const std::uint32_t result = rotl(s[0] + s[3], 7) + s[0];
    const std::uint32_t t = s[1] << 9;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 11);
    return result;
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
  // Uniform in [-1, 1) from the top 24 bits as a signed integer: exact, no rounding.
  float signed_unit() noexcept {
    return static_cast<float>(static_cast<std::int32_t>(next_u32()) >> 8) * 0x1.0p-23f;
  }

  State state_{};
};

}  // namespace ccge
