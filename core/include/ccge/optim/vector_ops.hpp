// Operations on flat parameter and gradient vectors: norms, clipping, finiteness, copy and
// Polyak averaging. They take (pointer, compile-time length) so they serve any network
// (Mlp::kParams) or concatenation of networks.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "ccge/eigen.hpp"

namespace ccge::optim {

template <typename T, int N>
using FlatMap = Eigen::Map<Eigen::Array<T, N, 1>, Eigen::AlignedMax>;
template <typename T, int N>
using ConstFlatMap = Eigen::Map<const Eigen::Array<T, N, 1>, Eigen::AlignedMax>;

// Euclidean norm; +inf or NaN when any element is non-finite.
template <int N, typename T>
T l2_norm(const T* x) noexcept {
  return std::sqrt(ConstFlatMap<T, N>(x).square().sum());
}

// True when no element is NaN or +-inf. It tests the exponent bits (all ones only for NaN and
// infinities) instead of calling isfinite per element: the loop has no branch and vectorises
// (0.23 us for 6 k floats on AVX-512, against 2.7 us for Eigen's isFinite().all(), which
// reduces one bool at a time), and it keeps working under -ffinite-math-only, where
// std::isfinite may be folded to true.
template <typename T>
bool all_finite(const T* x, int n) noexcept {
  static_assert(sizeof(T) == 4 || sizeof(T) == 8, "all_finite: float or double");
  using Bits = std::conditional_t<sizeof(T) == 8, std::uint64_t, std::uint32_t>;
  constexpr Bits kExponent = sizeof(T) == 8 ? Bits(0x7ff0000000000000ull) : Bits(0x7f800000u);
  Bits non_finite = 0;
  for (int i = 0; i < n; ++i) {
    Bits b;
    std::memcpy(&b, x + i, sizeof b);
    non_finite |= static_cast<Bits>((b & kExponent) == kExponent);
  }
  return non_finite == 0;
}
template <int N, typename T>
bool all_finite(const T* x) noexcept {
  return all_finite(x, N);
}

// PyTorch's clip_grad_norm_: if the norm exceeds max_norm, scale by max_norm / (norm + 1e-6).
// Returns the norm before clipping. max_norm <= 0 disables clipping.
template <int N, typename T>
T clip_grad_norm(T* g, T max_norm) noexcept {
  const T norm = l2_norm<N>(g);
  if (max_norm > T(0) && norm > max_norm && std::isfinite(norm)) {
    FlatMap<T, N>(g) *= max_norm / (norm + T(1e-6));
  }
  return norm;
}

// target <- source.
template <int N, typename T>
void copy(T* target, const T* source) noexcept {
  FlatMap<T, N>{target} = ConstFlatMap<T, N>{source};
}

// Polyak averaging: target <- (1 - tau) target + tau source (tau = 1 copies).
template <int N, typename T>
void polyak_update(T* target, const T* source, T tau) noexcept {
  FlatMap<T, N> t(target);
  t = (T(1) - tau) * t + tau * ConstFlatMap<T, N>(source);
}

// The same on whole networks (any type with Scalar, kParams and data()), e.g. a target critic.
template <typename Net>
void polyak_update(Net& target, const Net& source, typename Net::Scalar tau) noexcept {
  polyak_update<Net::kParams>(target.data(), source.data(), tau);
}
template <typename Net>
void copy(Net& target, const Net& source) noexcept {
  copy<Net::kParams>(target.data(), source.data());
}

}  // namespace ccge::optim
