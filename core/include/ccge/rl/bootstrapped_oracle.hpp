// An oracle that can be replaced by a frozen copy of the learner's deterministic policy: the
// CCGE paper's "bootstrapped oracle" (section 5.3: the oracle's weights are set to the
// learning policy's whenever the learning policy's evaluation surpasses the oracle's).
//
//   BootstrappedOracle<Base, Policy>   step(s): Base's action until adopt(), afterwards
//                                      policy.act(s), the frozen actor's tanh(mean)
//
// The base oracle is reset and stepped at every step either way, so its own state (a PID's
// integrators) is what it would have been had it acted throughout, and a run that never adopts
// a policy is the base oracle's run bit for bit. Which policy to adopt, and when, is the
// caller's (`ccge train --bootstrap-oracle`: an evaluation of the learner that ranks above the
// current oracle's on the same evaluation episodes); the caller writes the adopted weights into
// policy's network, then calls adopt(). Both objects are the caller's (the policy is the size
// of an actor network). Freestanding, no allocation.
#pragma once

#include <cstddef>

namespace ccge::rl {

template <typename Base, typename Policy>
class BootstrappedOracle {
 public:
  BootstrappedOracle(Base& base, Policy& policy) noexcept : base_(base), policy_(policy) {}

  void reset() noexcept { base_.reset(); }

  auto step(const float* observation) noexcept {
    auto action = base_.step(observation);
    if (adopted_) {
      const auto frozen = policy_.act(observation);
      for (std::size_t i = 0; i < action.size(); ++i) action[i] = frozen[i];
    }
    return action;
  }

  // From now on the policy's network (as the caller set it) acts as the oracle.
  void adopt() noexcept { adopted_ = true; }
  bool adopted() const noexcept { return adopted_; }
  Policy& policy() noexcept { return policy_; }
  Base& base() noexcept { return base_; }

 private:
  Base& base_;
  Policy& policy_;
  bool adopted_ = false;
};

}  // namespace ccge::rl
