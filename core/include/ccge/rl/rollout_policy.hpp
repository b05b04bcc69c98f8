// What acting needs from a CCGE learner, and nothing of learning: the actor, the critics with
// their uncertainty offsets, and the decision between the policy's action and the oracle's.
//
//   CriticNet<T, Obs, Act, Hidden>       Obs+Act-Hidden-Hidden-2, ReLU: Q and the raw U head
//   critic_decision<Obs, Act>(critics, offsets, ws, s, a_pi, a_o, settings)
//                                        one batch-2 pass per critic over (s, a_pi), (s, a_o),
//                                        U_i = softplus(raw_i + b_i), then guidance_decision()
//   sample_action<Act>(actor, ws, head, rng, s, a)
//                                        a ~ pi(.|s): tanh(mean + sigma eps), eps ~ N(0, 1)
//   RolloutPolicy<T, Obs, Act, Hidden, Critics>
//                                        the networks and their batch-1/2 workspaces; act() is
//                                        the learner's training decision, act_deterministic()
//                                        tanh(mean)
//
// Learner::act() and Learner::decide_one() run these same functions on the learner's own
// networks, so a RolloutPolicy filled from Learner::export_rollout_parameters(), with the
// learner's decision settings and random stream, acts bit for bit as the learner would. It is
// what a control loop that runs apart from the learner holds (the firmware's control
// interrupt) and what the deployed guard is built on (guard.hpp). Freestanding, no
// allocation; the caller owns the object (tens to hundreds of KB).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "ccge/eigen.hpp"
#include "ccge/nn/kernels/cortex_m.hpp"
#include "ccge/nn/mlp.hpp"
#include "ccge/optim/vector_ops.hpp"
#include "ccge/rl/guidance.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge/rl/squashed_gaussian.hpp"
#include "ccge/rng.hpp"

namespace ccge::rl {

template <typename T, int ObsSize, int ActSize, int Hidden>
using CriticNet = nn::Mlp<T, ObsSize + ActSize, Hidden, Hidden, 2, nn::ReLU>;

// softplus(x) = log(1 + e^x), stable for large |x|.
template <typename T>
T softplus(T x) noexcept {
  return (x > T(0) ? x : T(0)) + std::log1p(std::exp(-std::fabs(x)));
}

// The decision's run-time settings: the learner's (LearnerConfig), or the guard's at deploy.
template <typename T>
struct DecisionSettings {
  Uncertainty uncertainty = Uncertainty::Explicit;
  T lambda = T(0.1);
  T q_epsilon = T(1e-3);
};

// Every critic's value and uncertainty of the two actions, as critic_decision() saw them.
template <typename T, int Critics>
struct CriticReadings {
  T q_policy[Critics], u_policy[Critics], q_oracle[Critics], u_oracle[Critics];
};

#if CCGE_NN_CORTEX_M_KERNELS
namespace detail {

// Whether critic_decision takes the Cortex-M path for this critic: float, Obs+Act-H-H-2 with
// ReLU hidden layers and an identity output, H a multiple of 8.
template <typename Critic>
constexpr bool paired_critic_path() noexcept {
  if (!std::is_same_v<typename Critic::Scalar, float> || Critic::kLayers != 3) return false;
  if (Critic::kHiddenActivation != nn::Activation::ReLU) return false;
  if (Critic::kOutputActivation != nn::Activation::Identity) return false;
  return Critic::width(1) == Critic::width(2) && Critic::width(1) % 8 == 0 &&
         Critic::width(1) < 1024 && Critic::width(3) == 2;
}
template <typename Critic>
inline constexpr bool kPairedCriticPath = paired_critic_path<Critic>();

// critic_decision on Cortex-M. The two columns share the observation, so each critic's first
// layer takes it once (a one-column pass over the observation's columns of the weights, z =
// b + W_s s) and only the action's columns run twice (z + W_a a_pi, z + W_a a_o); the layers
// after run both columns in one pass of the two-column kernel, which loads each weight once.
// Between the layers the columns stay in the kernels' paired layout (kernels/cortex_m.hpp),
// with the ReLU as a separate pass over the bits. At 23-128-128 this is 74 496
// multiply-accumulates for two critics instead of 80 384 (docs/firmware.md has the
// instruction counts). The results differ from the host's path in summation order (and the
// ReLU maps -0 to +0). The workspace is scratch here: its input holds the actions in the
// paired layout, activation 0 the first hidden layer, activation 1 first z and then the
// second hidden layer, both paired; output() holds the last critic's outputs, as on the host.
template <int ObsSize, int ActSize, typename Critic, int Critics>
GuidanceDecision<float> paired_critic_decision(const Critic (&critics)[Critics],
                                               const float (&offsets)[Critics],
                                               typename Critic::template Workspace<2>& ws,
                                               const float* observation, const float* policy_action,
                                               const float* oracle_action,
                                               const DecisionSettings<float>& settings,
                                               CriticReadings<float, Critics>* readings) noexcept {
  namespace cm = nn::kernels::cortex_m;
  constexpr int kHidden = Critic::width(1);
  float* actions = ws.input().data();
  for (int g = 0; g < ActSize; g += 4) {
    const int n = ActSize - g < 4 ? ActSize - g : 4;
    for (int i = 0; i < n; ++i) {
      actions[2 * g + i] = policy_action[g + i];
      actions[2 * g + n + i] = oracle_action[g + i];
    }
  }
  float* h1 = ws.template activation<0>().data();
  float* h2 = ws.template activation<1>().data();
  float* out = ws.template activation<2>().data();
  CriticReadings<float, Critics> local;
  CriticReadings<float, Critics>& r = readings != nullptr ? *readings : local;
  for (int c = 0; c < Critics; ++c) {
    const Critic& q = critics[c];
    const float* w1 = q.template weight<0>().data();
    cm::column_pass<kHidden, ObsSize>(w1, q.template bias<0>().data(), observation, h2);
    cm::paired_matvec_bias<kHidden, ActSize>(w1 + ObsSize * kHidden, h2, actions, h1);
    cm::relu_in_place<2 * kHidden>(h1);
    cm::paired_matvec_bias<kHidden, kHidden>(q.template weight<1>().data(),
                                             q.template bias<1>().data(), h1, h2);
    cm::relu_in_place<2 * kHidden>(h2);
    cm::paired_head2<kHidden>(q.template weight<2>().data(), q.template bias<2>().data(), h2, out);
    r.q_policy[c] = out[0];
    r.u_policy[c] = softplus(out[1] + offsets[c]);
    r.q_oracle[c] = out[2];
    r.u_oracle[c] = softplus(out[3] + offsets[c]);
  }
  return guidance_decision<float>(settings.uncertainty, r.q_oracle, r.u_oracle, r.q_policy,
                                  r.u_policy, Critics, settings.lambda, settings.q_epsilon);
}

}  // namespace detail
#endif

// The CCGE decision for one state and a pair of actions. Column 0 of the batch-2 workspace is
// (s, a_pi), column 1 (s, a_o): one pass per critic, which the paired matrix-vector kernel
// (kernels::matvec2_bias) runs loading each weight once. Fills readings when given. On
// Cortex-M the critics of the learner's shape take detail::paired_critic_decision instead.
template <int ObsSize, int ActSize, typename Critic, int Critics, typename T>
GuidanceDecision<T> critic_decision(const Critic (&critics)[Critics], const T (&offsets)[Critics],
                                    typename Critic::template Workspace<2>& ws,
                                    const T* observation, const T* policy_action,
                                    const T* oracle_action, const DecisionSettings<T>& settings,
                                    CriticReadings<T, Critics>* readings = nullptr) noexcept {
  static_assert(Critic::kInputs == ObsSize + ActSize, "the critic takes (s, a)");
#if CCGE_NN_CORTEX_M_KERNELS
  if constexpr (detail::kPairedCriticPath<Critic> && std::is_same_v<T, float>) {
    return detail::paired_critic_decision<ObsSize, ActSize>(
        critics, offsets, ws, observation, policy_action, oracle_action, settings, readings);
  }
#endif
  auto in = ws.input();
  for (int i = 0; i < ObsSize; ++i) in(i, 0) = in(i, 1) = observation[i];
  for (int i = 0; i < ActSize; ++i) {
    in(ObsSize + i, 0) = policy_action[i];
    in(ObsSize + i, 1) = oracle_action[i];
  }
  CriticReadings<T, Critics> local;
  CriticReadings<T, Critics>& r = readings != nullptr ? *readings : local;
  for (int c = 0; c < Critics; ++c) {
    critics[c].forward(ws);
    const auto out = ws.output();
    r.q_policy[c] = out(0, 0);
    r.u_policy[c] = softplus(out(1, 0) + offsets[c]);
    r.q_oracle[c] = out(0, 1);
    r.u_oracle[c] = softplus(out(1, 1) + offsets[c]);
  }
  return guidance_decision<T>(settings.uncertainty, r.q_oracle, r.u_oracle, r.q_policy, r.u_policy,
                              Critics, settings.lambda, settings.q_epsilon);
}

// a ~ pi(.|s) for one observation (the caller has checked it is finite): the actor's mean and
// log-std, eps ~ N(0, 1) drawn from rng (ActSize draws), a = tanh(mean + sigma eps).
template <int ActSize, typename Actor, typename T>
void sample_action(const Actor& actor, typename Actor::template Workspace<1>& ws,
                   SquashedGaussian<T, ActSize, 1>& head, Rng& rng, const T* observation,
                   T* action) noexcept {
  static_assert(Actor::kOutputs == 2 * ActSize, "the policy outputs mean and log-std");
  auto in = ws.input();
  for (int i = 0; i < Actor::kInputs; ++i) in(i, 0) = observation[i];
  actor.forward(ws);
  const auto out = ws.output();
  Eigen::Matrix<T, ActSize, 1> eps;
  for (int i = 0; i < ActSize; ++i) eps(i) = static_cast<T>(rng.normal());
  head.forward(out.template topRows<ActSize>(), out.template bottomRows<ActSize>(), eps);
  for (int i = 0; i < ActSize; ++i) action[i] = head.action(i, 0);
}

template <typename T, int Act>
struct Decision {
  std::array<T, Act> action{};         // what to execute
  std::array<T, Act> policy_action{};  // the policy's own action
  bool followed_oracle = false;
  T k = T(0);
  T improvement = T(0);
};

// The counters of acting (the learner keeps the same ones in LearnerStats).
struct RolloutCounts {
  std::uint64_t decisions = 0;              // act() calls with a finite observation
  std::uint64_t oracle_decisions = 0;       // ... of which executed the oracle's action
  std::uint64_t rejected_observations = 0;  // act() / act_deterministic() with a non-finite one
};

template <typename T, int ObsSize, int ActSize, int Hidden, int Critics = 2>
class RolloutPolicy {
  static_assert(Critics >= 1 && Critics <= 16, "between 1 and 16 critics");

 public:
  static constexpr int kObs = ObsSize;
  static constexpr int kAct = ActSize;
  static constexpr int kHidden = Hidden;
  static constexpr int kCritics = Critics;
  using Actor = PolicyNet<T, ObsSize, ActSize, Hidden>;
  using Critic = CriticNet<T, ObsSize, ActSize, Hidden>;
  using Action = std::array<T, ActSize>;

  // The flat parameter array of Learner::export_rollout_parameters(): the actor's parameters,
  // each critic's, then the critics' uncertainty offsets.
  static constexpr std::size_t kParams =
      static_cast<std::size_t>(Actor::kParams) +
      static_cast<std::size_t>(Critics) * static_cast<std::size_t>(Critic::kParams) +
      static_cast<std::size_t>(Critics);

  // guidance: whether act() may execute the oracle's action (the learner's OracleUse).
  void configure(const DecisionSettings<T>& settings, bool guidance) noexcept {
    settings_ = settings;
    guidance_ = guidance;
  }
  const DecisionSettings<T>& settings() const noexcept { return settings_; }
  bool guidance() const noexcept { return guidance_; }
  Rng& rng() noexcept { return rng_; }
  const RolloutCounts& counts() const noexcept { return counts_; }

  void import_parameters(const T* in) noexcept {
    for (int i = 0; i < Actor::kParams; ++i) actor_.data()[i] = *in++;
    for (int c = 0; c < Critics; ++c)
      for (int i = 0; i < Critic::kParams; ++i) critics_[c].data()[i] = *in++;
    for (int c = 0; c < Critics; ++c) offsets_[c] = *in++;
  }
  void export_parameters(T* out) const noexcept {
    for (int i = 0; i < Actor::kParams; ++i) *out++ = actor_.data()[i];
    for (int c = 0; c < Critics; ++c)
      for (int i = 0; i < Critic::kParams; ++i) *out++ = critics_[c].data()[i];
    for (int c = 0; c < Critics; ++c) *out++ = offsets_[c];
  }

  Actor& actor() noexcept { return actor_; }
  const Actor& actor() const noexcept { return actor_; }
  Critic& critic(int i) noexcept { return critics_[i]; }
  const Critic& critic(int i) const noexcept { return critics_[i]; }
  T offset(int i) const noexcept { return offsets_[i]; }
  void set_offset(int i, T b) noexcept { offsets_[i] = b; }

  // The learner's training decision (Learner::act): a ~ pi(.|s) and, with guidance, the
  // oracle's action instead when the decision says so. oracle_action may be null. A non-finite
  // observation is counted and answered with the oracle's action (or zeros).
  Decision<T, ActSize> act(const T* observation, const T* oracle_action) noexcept {
    Decision<T, ActSize> d;
    if (!optim::all_finite<ObsSize>(observation)) {
      ++counts_.rejected_observations;
      const bool usable = oracle_action != nullptr && optim::all_finite<ActSize>(oracle_action);
      for (int i = 0; i < ActSize; ++i) d.action[i] = usable ? oracle_action[i] : T(0);
      d.followed_oracle = usable;
      return d;
    }
    ++counts_.decisions;
    sample_action<ActSize>(actor_, act_ws_, act_head_, rng_, observation, d.policy_action.data());
    d.action = d.policy_action;
    if (guidance_ && oracle_action != nullptr && optim::all_finite<ActSize>(oracle_action)) {
      const GuidanceDecision<T> g = decide(observation, d.policy_action.data(), oracle_action);
      d.k = g.k;
      d.improvement = g.improvement;
      if (g.follow_oracle) {
        d.followed_oracle = true;
        ++counts_.oracle_decisions;
        for (int i = 0; i < ActSize; ++i) d.action[i] = oracle_action[i];
      }
    }
    return d;
  }

  // tanh(mean): zeros for a non-finite observation (counted).
  Action act_deterministic(const T* observation) noexcept {
    Action a;
    if (!deterministic_action<ActSize>(actor_, act_ws_, observation, a.data()))
      ++counts_.rejected_observations;
    return a;
  }

  GuidanceDecision<T> decide(const T* observation, const T* policy_action, const T* oracle_action,
                             CriticReadings<T, Critics>* readings = nullptr) noexcept {
    return critic_decision<ObsSize, ActSize>(critics_, offsets_, decision_ws_, observation,
                                             policy_action, oracle_action, settings_, readings);
  }

 private:
  Actor actor_;
  Critic critics_[Critics];
  T offsets_[Critics] = {};
  typename Actor::template Workspace<1> act_ws_;
  typename Critic::template Workspace<2> decision_ws_;
  SquashedGaussian<T, ActSize, 1> act_head_;
  Rng rng_;
  DecisionSettings<T> settings_{};
  bool guidance_ = true;
  RolloutCounts counts_{};
};

}  // namespace ccge::rl
