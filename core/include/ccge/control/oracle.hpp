// The oracle interface of CCGE: whatever policy guides the learner (a PID cascade, a scripted
// controller, a pre-trained network). An oracle is reset at every episode start and stepped
// once per agent step with the observation, whichever policy acted, and returns an action in
// the learner's normalised [-1, 1] space:
//   o.reset();
//   std::array<float, A> a = o.step(observation_pointer);
// `Oracle<O, A>` checks this at compile time; `CallableOracle` turns any callable
// `std::array<float, A>(const float*)` (a lambda, a function, a policy network wrapper) into
// one, with a no-op reset.
#pragma once

#include <array>
#include <concepts>
#include <utility>

namespace ccge::control {

template <typename O, int ActionSize>
concept Oracle = requires(O& oracle, const float* observation) {
  oracle.reset();
  { oracle.step(observation) } -> std::convertible_to<std::array<float, ActionSize>>;
};

template <int ActionSize, typename F>
class CallableOracle {
 public:
  explicit CallableOracle(F f) noexcept(noexcept(F(std::move(f)))) : f_(std::move(f)) {}
  void reset() noexcept {}
  std::array<float, ActionSize> step(const float* observation) { return f_(observation); }

 private:
  F f_;
};

// make_oracle<4>([](const float* obs) { ... return std::array<float, 4>{...}; })
template <int ActionSize, typename F>
CallableOracle<ActionSize, F> make_oracle(F f) {
  return CallableOracle<ActionSize, F>(std::move(f));
}

}  // namespace ccge::control
