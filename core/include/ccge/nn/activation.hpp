// Element-wise activations and their derivatives.
//
// Derivatives are expressed through the activation's output a = f(z), so the backward pass
// needs only the stored outputs:
//   identity 1,  ReLU 1[a > 0],  tanh 1 - a^2,  softplus sigmoid(z) = 1 - exp(-a).
#pragma once

#include <cstdint>

#include "ccge/eigen.hpp"

namespace ccge::nn {

enum class Activation : std::uint8_t { Identity = 0, ReLU = 1, Tanh = 2, Softplus = 3 };

inline constexpr Activation Identity = Activation::Identity;
inline constexpr Activation ReLU = Activation::ReLU;
inline constexpr Activation Tanh = Activation::Tanh;
inline constexpr Activation Softplus = Activation::Softplus;

constexpr const char* to_string(Activation a) noexcept {
  switch (a) {
    case Activation::Identity: return "identity";
    case Activation::ReLU: return "relu";
    case Activation::Tanh: return "tanh";
    case Activation::Softplus: return "softplus";
  }
  return "?";
}

// z <- f(z), in place, on any Eigen dense expression that supports .array().
template <Activation Act, typename Derived>
inline void activate_in_place(Eigen::MatrixBase<Derived>& z) noexcept {
  using T = typename Derived::Scalar;
  if constexpr (Act == Activation::ReLU) {
    z = z.cwiseMax(T(0));
  } else if constexpr (Act == Activation::Tanh) {
    z = z.array().tanh().matrix();
  } else if constexpr (Act == Activation::Softplus) {
    // log(1 + e^z) = max(z, 0) + log1p(e^{-|z|}): no overflow for large |z|.
    z = (z.array().max(T(0)) + (-z.array().abs()).exp().log1p()).matrix();
  }
}

// d <- d * f'(z), in place, with f'(z) computed from the output a = f(z).
template <Activation Act, typename DerivedD, typename DerivedA>
inline void multiply_by_derivative(Eigen::MatrixBase<DerivedD>& d,
                                   const Eigen::MatrixBase<DerivedA>& a) noexcept {
  using T = typename DerivedD::Scalar;
  if constexpr (Act == Activation::ReLU) {
    d = (a.array() > T(0)).select(d, T(0));
  } else if constexpr (Act == Activation::Tanh) {
    d = (d.array() * (T(1) - a.array().square())).matrix();
  } else if constexpr (Act == Activation::Softplus) {
    d = (d.array() * (T(1) - (-a.array()).exp())).matrix();
  }
}

}  // namespace ccge::nn
