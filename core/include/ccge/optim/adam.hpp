// Adam and AdamW over a flat parameter vector of compile-time length, matching
// torch.optim.Adam / AdamW (including AMSGrad) update for update:
//   t += 1
//   Adam:  g += weight_decay * p               (L2 penalty, coupled)
//   AdamW: p *= 1 - lr * weight_decay           (decoupled weight decay)
//   m = b1 m + (1 - b1) g ;  v = b2 v + (1 - b2) g^2 ;  AMSGrad: v_max = max(v_max, v)
//   p -= lr / (1 - b1^t) * m / (sqrt(v or v_max) / sqrt(1 - b2^t) + eps)
//
// step() first checks the gradient: if any element is non-finite the step is skipped, the
// parameters and moments are left untouched and rejected_steps() counts it. Optional
// gradient-norm clipping (PyTorch clip_grad_norm_) happens in the same pass.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "ccge/bytes.hpp"
#include "ccge/eigen.hpp"
#include "ccge/optim/vector_ops.hpp"

namespace ccge::optim {

enum class WeightDecay : std::uint8_t { Coupled, Decoupled };  // Adam, AdamW

struct AdamConfig {
  float lr = 1e-3f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  float weight_decay = 0.0f;
  WeightDecay decay = WeightDecay::Decoupled;
  float max_grad_norm = 0.0f;  // <= 0: no clipping

  static constexpr AdamConfig adam(float lr_, float weight_decay_ = 0.0f) noexcept {
    AdamConfig c;
    c.lr = lr_;
    c.weight_decay = weight_decay_;
    c.decay = WeightDecay::Coupled;
    return c;
  }
  // PyTorch's AdamW default weight decay is 0.01.
  static constexpr AdamConfig adamw(float lr_, float weight_decay_ = 0.01f) noexcept {
    AdamConfig c;
    c.lr = lr_;
    c.weight_decay = weight_decay_;
    c.decay = WeightDecay::Decoupled;
    return c;
  }

  // Start-up validation: false for values no optimizer should run with.
  constexpr bool valid() const noexcept {
    return lr > 0.0f && lr < 1e3f && beta1 >= 0.0f && beta1 < 1.0f && beta2 >= 0.0f &&
           beta2 < 1.0f && eps > 0.0f && weight_decay >= 0.0f && max_grad_norm >= 0.0f;
  }
};

enum class StepStatus : std::uint8_t { Applied, RejectedNonFinite, InvalidConfig };

template <typename T, int N, bool AmsGrad = false>
class Adam {
  static_assert(N > 0, "optimizer needs at least one parameter");

 public:
  static constexpr int kSize = N;
  static constexpr bool kAmsGrad = AmsGrad;

  explicit Adam(const AdamConfig& config = {}) noexcept : config_(config) {}

  const AdamConfig& config() const noexcept { return config_; }
  void set_config(const AdamConfig& config) noexcept { config_ = config; }
  void set_lr(float lr) noexcept { config_.lr = lr; }

  std::uint32_t steps() const noexcept { return t_; }
  std::uint32_t rejected_steps() const noexcept { return rejected_; }
  T last_grad_norm() const noexcept { return last_grad_norm_; }

  // Zero the moments and the step counter (the configuration stays).
  void reset() noexcept {
    FlatMap<T, N>(m_).setZero();
    FlatMap<T, N>(v_).setZero();
    if constexpr (AmsGrad) FlatMap<T, N>(v_max_).setZero();
    t_ = 0;
    beta1_pow_ = T(1);
    beta2_pow_ = T(1);
  }

  // One update of params from grads (grads may be scaled in place by clipping).
  StepStatus step(T* params, T* grads) noexcept {
    if (!config_.valid()) return StepStatus::InvalidConfig;
    // A non-finite norm means a non-finite element (or an overflow): clipping leaves such a
    // gradient alone and the step is refused before anything is written.
    const T norm = clip_grad_norm<N>(grads, static_cast<T>(config_.max_grad_norm));
    last_grad_norm_ = norm;
    if (!std::isfinite(norm)) {
      ++rejected_;
      return StepStatus::RejectedNonFinite;
    }

    ++t_;
    beta1_pow_ *= static_cast<T>(config_.beta1);
    beta2_pow_ *= static_cast<T>(config_.beta2);
    const T lr = static_cast<T>(config_.lr);
    const T b1 = static_cast<T>(config_.beta1);
    const T b2 = static_cast<T>(config_.beta2);
    const T eps = static_cast<T>(config_.eps);
    const T wd = static_cast<T>(config_.weight_decay);
    const bool coupled = config_.decay == WeightDecay::Coupled;
    const T l2 = coupled ? wd : T(0);                 // Adam: g += wd * p
    const T decay = coupled ? T(1) : T(1) - lr * wd;  // AdamW: p *= 1 - lr * wd
    const T step_size = lr / (T(1) - beta1_pow_);
    const T inv_sqrt_bc2 = T(1) / std::sqrt(T(1) - beta2_pow_);

    // One pass in chunks of 16 elements (a cache line of floats) instead of one pass per
    // statement: the update is memory-bound, and Eigen's vectorised sqrt and division stay.
    const Coefficients k{b1, b2, eps, l2, decay, step_size, inv_sqrt_bc2};
    int i = 0;
#if defined(__AVX512F__)
    // Written out in intrinsics: the Eigen chunk below is not always inlined, and a call
    // per 16 elements made the step three times slower (docs/benchmarks.md).
    if constexpr (std::is_same_v<T, float>) i = update_avx512(params, grads, k);
#endif
    for (; i + kChunk <= N; i += kChunk) update_chunk<kChunk>(i, params, grads, k);
    for (; i < N; ++i) update_chunk<1>(i, params, grads, k);
    return StepStatus::Applied;
  }

  // Moments, for inspection.
  const T* first_moment() const noexcept { return m_; }
  const T* second_moment() const noexcept { return v_; }

  // Checkpointing: the whole state except the configuration (the owner stores that).
  static constexpr std::size_t kStateBytes =
      3 * sizeof(std::uint32_t) + 3 * sizeof(T) + sizeof(T) * (2 * N + (AmsGrad ? N : 1));
  void save(ByteWriter& w) const noexcept {
    w.put(t_);
    w.put(rejected_);
    w.put(std::uint32_t{AmsGrad});
    w.put(beta1_pow_);
    w.put(beta2_pow_);
    w.put(last_grad_norm_);
    w.put_bytes(m_, sizeof(m_));
    w.put_bytes(v_, sizeof(v_));
    w.put_bytes(v_max_, sizeof(v_max_));
  }
  // Reads what save() wrote. The caller validates the enclosing blob (length, checksum) first;
  // on a short or mismatched read this returns false and the state must be considered lost.
  bool load(ByteReader& r) noexcept {
    std::uint32_t ams = 0;
    const bool ok = r.get(t_) && r.get(rejected_) && r.get(ams) && ams == std::uint32_t{AmsGrad} &&
                    r.get(beta1_pow_) && r.get(beta2_pow_) && r.get(last_grad_norm_) &&
                    r.get_bytes(m_, sizeof(m_)) && r.get_bytes(v_, sizeof(v_)) &&
                    r.get_bytes(v_max_, sizeof(v_max_));
    return ok;
  }
  // Whether load() takes the kStateBytes at `state` (written by the same AMSGrad variant):
  // for a caller that validates a whole blob before it loads anything.
  static bool loadable(const std::uint8_t* state) noexcept {
    std::uint32_t ams = 0;
    std::memcpy(&ams, state + 2 * sizeof(std::uint32_t), sizeof ams);
    return ams == std::uint32_t{AmsGrad};
  }

 private:
  static constexpr int kMaxSize = AmsGrad ? N : 1;
  static constexpr int kChunk = 16;

  struct Coefficients {
    T b1, b2, eps, l2, decay, step_size, inv_sqrt_bc2;
  };

  template <int C>
  void update_chunk(int i, T* params, const T* grads, const Coefficients& k) noexcept {
    using Chunk = Eigen::Map<Eigen::Array<T, C, 1>>;
    using ConstChunk = Eigen::Map<const Eigen::Array<T, C, 1>>;
    Chunk p(params + i), m(m_ + i), v(v_ + i);
    const Eigen::Array<T, C, 1> g = ConstChunk(grads + i) + k.l2 * p;
    m = k.b1 * m + (T(1) - k.b1) * g;
    v = k.b2 * v + (T(1) - k.b2) * g.square();
    if constexpr (AmsGrad) {
      Chunk v_max(v_max_ + i);
      v_max = v_max.max(v);
      p = k.decay * p - k.step_size * m / (v_max.sqrt() * k.inv_sqrt_bc2 + k.eps);
    } else {
      p = k.decay * p - k.step_size * m / (v.sqrt() * k.inv_sqrt_bc2 + k.eps);
    }
  }

#if defined(__AVX512F__)
  // The same arithmetic as update_chunk, 16 lanes at a time; returns how far it got.
  int update_avx512(float* params, const float* grads, const Coefficients& k) noexcept {
    const __m512 b1 = _mm512_set1_ps(k.b1), one_minus_b1 = _mm512_set1_ps(1.0f - k.b1);
    const __m512 b2 = _mm512_set1_ps(k.b2), one_minus_b2 = _mm512_set1_ps(1.0f - k.b2);
    const __m512 eps = _mm512_set1_ps(k.eps), l2 = _mm512_set1_ps(k.l2);
    const __m512 decay = _mm512_set1_ps(k.decay), step_size = _mm512_set1_ps(k.step_size);
    const __m512 inv_sqrt_bc2 = _mm512_set1_ps(k.inv_sqrt_bc2);
    int i = 0;
    for (; i + 16 <= N; i += 16) {
      __m512 p = _mm512_loadu_ps(params + i);
      const __m512 g = _mm512_add_ps(_mm512_loadu_ps(grads + i), _mm512_mul_ps(l2, p));
      const __m512 m =
          _mm512_add_ps(_mm512_mul_ps(b1, _mm512_loadu_ps(m_ + i)), _mm512_mul_ps(one_minus_b1, g));
      const __m512 v = _mm512_add_ps(_mm512_mul_ps(b2, _mm512_loadu_ps(v_ + i)),
                                     _mm512_mul_ps(one_minus_b2, _mm512_mul_ps(g, g)));
      _mm512_storeu_ps(m_ + i, m);
      _mm512_storeu_ps(v_ + i, v);
      __m512 second = v;
      if constexpr (AmsGrad) {
        second = _mm512_max_ps(_mm512_loadu_ps(v_max_ + i), v);
        _mm512_storeu_ps(v_max_ + i, second);
      }
      const __m512 denom = _mm512_add_ps(_mm512_mul_ps(_mm512_sqrt_ps(second), inv_sqrt_bc2), eps);
      p = _mm512_sub_ps(_mm512_mul_ps(decay, p), _mm512_div_ps(_mm512_mul_ps(step_size, m), denom));
      _mm512_storeu_ps(params + i, p);
    }
    return i;
  }
#endif

  AdamConfig config_;
  std::uint32_t t_ = 0;
  std::uint32_t rejected_ = 0;
  T beta1_pow_ = T(1);
  T beta2_pow_ = T(1);
  T last_grad_norm_ = T(0);
  alignas(64) T m_[N] = {};
  alignas(64) T v_[N] = {};
  alignas(64) T v_max_[kMaxSize] = {};
};

// An optimizer sized for a network (or any type with Scalar and kParams).
template <typename Net, bool AmsGrad = false>
using AdamFor = Adam<typename Net::Scalar, Net::kParams, AmsGrad>;

}  // namespace ccge::optim
