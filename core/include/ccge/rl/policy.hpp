// The deployed policy: the learner's actor network and its deterministic action.
//
//   PolicyNet<T, Obs, Act, Hidden>           Obs-Hidden-Hidden-2 Act, ReLU (mean and log-std)
//   deterministic_action<Act>(net, ws, obs)  tanh(mean), what evaluation and firmware execute
//   DeterministicPolicy<T, Obs, Act, Hidden> a network with its batch-1 workspace
//
// Learner::Actor is PolicyNet, and Learner::act_deterministic() is deterministic_action(), so
// a policy loaded from policy.bin (ccge::nn::load) or policy.hpp acts exactly as it did in
// training's evaluations. Freestanding: no allocation; the caller owns the objects.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "ccge/nn/mlp.hpp"
#include "ccge/optim/vector_ops.hpp"

namespace ccge::rl {

template <typename T, int ObsSize, int ActSize, int Hidden>
using PolicyNet = nn::Mlp<T, ObsSize, Hidden, Hidden, 2 * ActSize, nn::ReLU>;

// tanh of the network's first ActSize outputs (the mean) for one observation, written to
// action. Returns false, and writes zeros, when the observation is not finite.
template <int ActSize, typename Net>
bool deterministic_action(const Net& net, typename Net::template Workspace<1>& ws,
                          const typename Net::Scalar* observation,
                          typename Net::Scalar* action) noexcept {
  static_assert(Net::kOutputs == 2 * ActSize, "the policy outputs mean and log-std");
  if (!optim::all_finite<Net::kInputs>(observation)) {
    for (int i = 0; i < ActSize; ++i) action[i] = typename Net::Scalar(0);
    return false;
  }
  auto in = ws.input();
  for (int i = 0; i < Net::kInputs; ++i) in(i, 0) = observation[i];
  net.forward(ws);
  const auto out = ws.output();
  for (int i = 0; i < ActSize; ++i) action[i] = std::tanh(out(i, 0));
  return true;
}

template <typename T, int ObsSize, int ActSize, int Hidden>
class DeterministicPolicy {
 public:
  using Net = PolicyNet<T, ObsSize, ActSize, Hidden>;
  using Action = std::array<T, ActSize>;
  static constexpr int kObs = ObsSize;
  static constexpr int kAct = ActSize;
  static constexpr int kHidden = Hidden;

  Net& net() noexcept { return net_; }
  const Net& net() const noexcept { return net_; }

  // tanh(mean); zeros for a non-finite observation (counted in rejected_observations()).
  Action act(const T* observation) noexcept {
    Action a;
    if (!deterministic_action<ActSize>(net_, ws_, observation, a.data())) ++rejected_;
    return a;
  }
  std::uint64_t rejected_observations() const noexcept { return rejected_; }

 private:
  Net net_;
  typename Net::template Workspace<1> ws_;
  std::uint64_t rejected_ = 0;
};

}  // namespace ccge::rl
