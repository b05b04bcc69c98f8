// The deployed guard (ccge/rl/guard.hpp): hand-worked decisions on networks whose weights are
// set by hand, the hold's exact step sequences, non-finite values at every place, the extreme
// settings, agreement with Learner::decide_one, and no allocation while it flies.
#include "ccge/rl/guard.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge_sim/quadx_tasks.hpp"
#include "counting_allocator.hpp"

namespace {

using ccge::Rng;
using ccge::rl::GuardReason;
using ccge::rl::GuardSettings;
using ccge::rl::Pilot;
using ccge::rl::Uncertainty;
namespace nf = ccge::rl::guard_non_finite;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// An oracle that returns what the test says and counts its calls.
struct ScriptedOracle {
  float action = 0.0f;
  int steps = 0;
  int resets = 0;
  void reset() noexcept { ++resets; }
  std::array<float, 1> step(const float*) noexcept {
    ++steps;
    return {action};
  }
};

// Observation (s0, s1), one action, hidden width 1, two critics: small enough to work by hand.
using TinyGuard = ccge::rl::Guard<float, 2, 1, 1, 2, ScriptedOracle>;

// The actor: h1 = relu(s0 + 5), h2 = h1, mean = h2 - 5 = s0 (for s0 > -5), log-std 0; so the
// policy's action is tanh(s0).
void set_tanh_s0_actor(TinyGuard::Policy::Actor& actor) {
  std::fill(actor.data(), actor.data() + TinyGuard::Policy::Actor::kParams, 0.0f);
  actor.weight<0>()(0, 0) = 1.0f;
  actor.bias<0>()(0) = 5.0f;
  actor.weight<1>()(0, 0) = 1.0f;
  actor.weight<2>()(0, 0) = 1.0f;
  actor.bias<2>()(0) = -5.0f;
}

// A critic linear in the action: h1 = relu(a + 2) = a + 2 (a in [-1, 1]), h2 = h1,
// Q = wq (a + 2) + bq, raw U = wu (a + 2) + bu.
void set_linear_critic(TinyGuard::Policy::Critic& critic, float wq, float bq, float wu, float bu) {
  std::fill(critic.data(), critic.data() + TinyGuard::Policy::Critic::kParams, 0.0f);
  critic.weight<0>()(0, 2) = 1.0f;
  critic.bias<0>()(0) = 2.0f;
  critic.weight<1>()(0, 0) = 1.0f;
  critic.weight<2>()(0, 0) = wq;
  critic.weight<2>()(1, 0) = wu;
  critic.bias<2>()(0) = bq;
  critic.bias<2>()(1) = bu;
}

std::unique_ptr<TinyGuard> tiny_guard(const GuardSettings& settings) {
  auto g = std::make_unique<TinyGuard>(ScriptedOracle{}, settings);
  set_tanh_s0_actor(g->policy().actor());
  // Critic 0: Q = a + 2, U = softplus(0 + 0) = ln 2. Critic 1: Q = 2a + 3, U = softplus(b1)
  // with b1 = ln(e - 1), so U = 1.
  set_linear_critic(g->policy().critic(0), 1.0f, 0.0f, 0.0f, 0.0f);
  set_linear_critic(g->policy().critic(1), 2.0f, -1.0f, 0.0f, 0.0f);
  g->policy().set_offset(0, 0.0f);
  g->policy().set_offset(1, static_cast<float>(std::log(std::exp(1.0) - 1.0)));
  return g;
}

TEST(Guard, HandWorkedExplicitDecision) {
  // s0 = 0.5: a_pi = tanh(0.5) = 0.46211716; the oracle says a_o = 0.8.
  //   Q0(a_pi) = 2.46211716, Q1(a_pi) = 3.92423431, mean 3.19317574
  //   Q0(a_o)  = 2.8,        Q1(a_o)  = 4.6,        mean 3.7
  //   U0 = ln 2 = 0.69314718, U1 = 1 (both actions)
  //   improvement = (3.7 + max U) - (3.19317574 + min U) = 4.7 - 3.88632292 = 0.81367708
  //   k = 0.81367708 / 3.19317574 = 0.25481743
  const double a_pi = std::tanh(0.5), q_p = (a_pi + 2.0 + 2.0 * a_pi + 3.0) / 2.0;
  const double improvement = (3.7 + 1.0) - (q_p + std::log(2.0));
  const double k = improvement / q_p;
  EXPECT_NEAR(k, 0.25481743, 1e-7);  // the hand-worked figure above
  const float s[2] = {0.5f, -7.0f};
  for (const float lambda : {0.25f, 0.26f}) {
    GuardSettings settings;
    settings.lambda = lambda;
    auto g = tiny_guard(settings);
    g->oracle().action = 0.8f;
    const auto step = g->step(s);
    EXPECT_NEAR(step.policy_action[0], a_pi, 1e-6);
    EXPECT_EQ(step.oracle_action[0], 0.8f);
    EXPECT_TRUE(step.evaluated);
    EXPECT_EQ(step.non_finite, 0);
    EXPECT_NEAR(step.readings.q_policy[0], a_pi + 2.0, 1e-6);
    EXPECT_NEAR(step.readings.q_policy[1], 2.0 * a_pi + 3.0, 1e-6);
    EXPECT_NEAR(step.readings.q_oracle[0], 2.8, 1e-6);
    EXPECT_NEAR(step.readings.q_oracle[1], 4.6, 1e-6);
    EXPECT_NEAR(step.readings.u_policy[0], std::log(2.0), 1e-6);
    EXPECT_NEAR(step.readings.u_oracle[1], 1.0, 1e-6);
    EXPECT_NEAR(step.improvement, improvement, 1e-5);
    EXPECT_NEAR(step.k, k, 1e-5);
    const bool oracle = lambda <= 0.25f;  // k = 0.2548
    EXPECT_EQ(step.decision_for_oracle, oracle);
    EXPECT_EQ(step.pilot, oracle ? Pilot::Oracle : Pilot::Policy) << "lambda " << lambda;
    EXPECT_EQ(step.reason, GuardReason::Decision);
    EXPECT_EQ(step.action[0], oracle ? 0.8f : step.policy_action[0]);
    EXPECT_EQ(g->counts().handovers, oracle ? 1u : 0u);
  }
}

TEST(Guard, HandWorkedImplicitDecision) {
  // The same state: improvement = max Q(a_o) - min Q(a_pi) = 4.6 - 2.46211716 = 2.13788284,
  // k = 2.13788284 / 3.19317574 = 0.66951619.
  const double a_pi = std::tanh(0.5), q_p = (a_pi + 2.0 + 2.0 * a_pi + 3.0) / 2.0;
  const double improvement = 4.6 - (a_pi + 2.0), k = improvement / q_p;
  EXPECT_NEAR(k, 0.66951619, 1e-7);
  const float s[2] = {0.5f, 0.0f};
  for (const float lambda : {0.66f, 0.68f}) {
    GuardSettings settings;
    settings.uncertainty = Uncertainty::Implicit;
    settings.lambda = lambda;
    auto g = tiny_guard(settings);
    g->oracle().action = 0.8f;
    const auto step = g->step(s);
    EXPECT_NEAR(step.improvement, improvement, 1e-5);
    EXPECT_NEAR(step.k, k, 1e-5);
    EXPECT_EQ(step.pilot, lambda < 0.67f ? Pilot::Oracle : Pilot::Policy) << "lambda " << lambda;
  }
}

TEST(Guard, NoImprovementNeverHandsOverEvenAtLambdaZero) {
  GuardSettings settings;
  settings.lambda = 0.0f;
  auto g = tiny_guard(settings);
  g->policy().set_offset(1, 0.0f);  // equal U: improvement = mean Q(a_o) - mean Q(a_pi)
  const float s[2] = {0.0f, 0.0f};  // a_pi = 0
  g->oracle().action = 0.0f;        // the same action: improvement 0
  auto step = g->step(s);
  EXPECT_EQ(step.improvement, 0.0f);
  EXPECT_EQ(step.pilot, Pilot::Policy);
  g->oracle().action = -0.5f;  // worse: improvement -0.75, k < 0
  step = g->step(s);
  EXPECT_NEAR(step.improvement, -0.75, 1e-6);
  EXPECT_EQ(step.pilot, Pilot::Policy);
  g->oracle().action = 0.25f;  // better: improvement 0.375 > 0, k >= 0
  step = g->step(s);
  EXPECT_NEAR(step.improvement, 0.375, 1e-6);
  EXPECT_EQ(step.pilot, Pilot::Oracle);
}

TEST(Guard, QEpsilonBoundsTheDenominator) {
  GuardSettings settings;
  settings.q_epsilon = 0.5f;
  settings.lambda = 1.0f;
  auto g = tiny_guard(settings);
  // Both critics Q = (a + 2) - 2 = a: at a_pi = 0 the mean Q is 0, so k = improvement / 0.5.
  set_linear_critic(g->policy().critic(0), 1.0f, -2.0f, 0.0f, 0.0f);
  set_linear_critic(g->policy().critic(1), 1.0f, -2.0f, 0.0f, 0.0f);
  g->policy().set_offset(1, 0.0f);
  g->oracle().action = 0.3f;
  const float s[2] = {0.0f, 0.0f};
  const auto step = g->step(s);
  EXPECT_NEAR(step.improvement, 0.3, 1e-6);
  EXPECT_NEAR(step.k, 0.6, 1e-6);        // 0.3 / 0.5, not 0.3 / 0
  EXPECT_EQ(step.pilot, Pilot::Policy);  // 0.6 < lambda 1
}

// Decisions scripted through the observation: equal U, both critics increasing in the action,
// the oracle at 0: s0 = -1 gives a_pi = -0.76 (the oracle is better: decision "O"), s0 = +1
// gives a_pi = 0.76 (the policy is better: "P"). lambda 0.
struct Flight {
  std::string pilots;   // O / P per step
  std::string reasons;  // D(ecision) / H(old) / N(on-finite) per step
};
Flight fly(TinyGuard& g, const std::string& decisions) {
  Flight f;
  for (char d : decisions) {
    const float s[2] = {d == 'O' ? -1.0f : (d == 'P' ? 1.0f : kNaN), 0.0f};
    const auto step = g.step(s);
    f.pilots += step.pilot == Pilot::Oracle ? 'O' : 'P';
    f.reasons += step.reason == GuardReason::Decision    ? 'D'
                 : step.reason == GuardReason::Hold      ? 'H'
                 : step.reason == GuardReason::NonFinite ? 'N'
                                                         : '?';
  }
  return f;
}
std::unique_ptr<TinyGuard> scripted_guard(int hold) {
  GuardSettings settings;
  settings.lambda = 0.0f;
  settings.hold_steps = hold;
  auto g = tiny_guard(settings);
  g->policy().set_offset(1, 0.0f);
  return g;
}

TEST(Guard, HoldKeepsTheOracleForExactlyHoldStepsAfterTakingOver) {
  const std::string decisions = "OPPPOPOPPPP";
  {  // No hold: the pilot is the decision.
    auto g = scripted_guard(0);
    const Flight f = fly(*g, decisions);
    EXPECT_EQ(f.pilots, decisions);
    EXPECT_EQ(f.reasons, "DDDDDDDDDDD");
    EXPECT_EQ(g->counts().handovers, 3u);
    EXPECT_EQ(g->counts().returns, 3u);
    EXPECT_EQ(g->counts().hold_steps, 0u);
  }
  {  // Hold 2: t0 takes over (2 more steps: t1, t2 held), t3 returns; t4 takes over, t5 held,
     // t6 the decision's own (it does not extend the hold), t7 returns.
    auto g = scripted_guard(2);
    const Flight f = fly(*g, decisions);
    EXPECT_EQ(f.pilots, "OOOPOOOPPPP");
    EXPECT_EQ(f.reasons, "DHHDDHDDDDD");
    EXPECT_EQ(g->counts().handovers, 2u);
    EXPECT_EQ(g->counts().returns, 2u);
    EXPECT_EQ(g->counts().hold_steps, 3u);
    EXPECT_EQ(g->counts().oracle_steps, 6u);
    EXPECT_EQ(g->counts().steps, 11u);
  }
  {  // Hold 1 on alternating decisions: the hold runs from the take-over (t0: t1 held), so
     // the decision for the oracle at t2 keeps it only for t2, and t3 returns; t4 takes over
     // again (t5 held).
    auto g = scripted_guard(1);
    const Flight f = fly(*g, "OPOPOPPP");
    EXPECT_EQ(f.pilots, "OOOPOOPP");
    EXPECT_EQ(f.reasons, "DHDDDHDD");
    EXPECT_EQ(g->counts().handovers, 2u);
    EXPECT_EQ(g->counts().returns, 2u);
  }
  {  // A long hold outlasts the decisions; a non-finite step inside it counts down the same.
    auto g = scripted_guard(4);
    const Flight f = fly(*g, "OPNPPPP");
    EXPECT_EQ(f.pilots, "OOOOOPP");
    EXPECT_EQ(f.reasons, "DHNHHDD");
  }
  {  // reset() at an episode start ends a hold: the policy flies the new episode's first step.
    auto g = scripted_guard(5);
    EXPECT_EQ(fly(*g, "OP").pilots, "OO");
    EXPECT_EQ(g->hold_left(), 4);
    g->reset();
    EXPECT_EQ(g->hold_left(), 0);
    EXPECT_EQ(g->pilot(), Pilot::Policy);
    EXPECT_EQ(fly(*g, "PO").pilots, "PO");
    EXPECT_EQ(g->counts().handovers, 2u);  // counters survive reset()
    EXPECT_EQ(g->counts().returns, 0u);    // reset() is not a return
  }
}

TEST(Guard, OracleIsSteppedEveryStepAndResetAtEpisodeStart) {
  auto g = scripted_guard(0);
  fly(*g, "PPPOOPN");
  EXPECT_EQ(g->oracle().steps, 7);  // whoever flew, and with a non-finite observation too
  EXPECT_EQ(g->oracle().resets, 0);
  g->reset();
  EXPECT_EQ(g->oracle().resets, 1);
}

TEST(Guard, NonFiniteAnywhereLetsTheOracleFlyAndIsCounted) {
  const float good[2] = {1.0f, 0.0f};  // the policy is better here
  auto expect_fallback = [](const TinyGuard::Step& s, std::uint8_t bit, float action) {
    EXPECT_EQ(s.pilot, Pilot::Oracle);
    EXPECT_EQ(s.reason, GuardReason::NonFinite);
    EXPECT_EQ(s.non_finite & bit, bit);
    EXPECT_EQ(s.action[0], action);
  };
  {  // The observation (NaN, then infinity): no policy or critic pass.
    auto g = scripted_guard(0);
    g->oracle().action = 0.1f;
    EXPECT_EQ(g->step(good).pilot, Pilot::Policy);
    for (const float bad : {kNaN, kInf, -kInf}) {
      const float s[2] = {0.0f, bad};
      const auto step = g->step(s);
      expect_fallback(step, nf::kObservation, 0.1f);
      EXPECT_EQ(step.non_finite, nf::kObservation);
      EXPECT_FALSE(step.evaluated);
      EXPECT_EQ(step.policy_action[0], 0.0f);
    }
    EXPECT_EQ(g->step(good).pilot, Pilot::Policy);
    EXPECT_EQ(g->counts().non_finite_steps, 3u);
    EXPECT_EQ(g->counts().handovers, 1u);
    EXPECT_EQ(g->counts().returns, 1u);
  }
  {  // The policy's action (a NaN in the actor).
    auto g = scripted_guard(0);
    g->policy().actor().bias<2>()(0) = kNaN;
    const auto step = g->step(good);
    expect_fallback(step, nf::kPolicyAction, 0.0f);
    EXPECT_FALSE(step.evaluated);
    EXPECT_EQ(g->counts().non_finite_steps, 1u);
  }
  {  // The oracle's action: zeros fly, counted twice over (a non-finite step, of the oracle).
    auto g = scripted_guard(0);
    for (const float bad : {kNaN, kInf}) {
      g->oracle().action = bad;
      const auto step = g->step(good);
      expect_fallback(step, nf::kOracleAction, 0.0f);
      EXPECT_FALSE(step.evaluated);
    }
    EXPECT_EQ(g->counts().non_finite_steps, 2u);
    EXPECT_EQ(g->counts().non_finite_oracle, 2u);
  }
  {  // A critic's Q, then a critic's U.
    for (int head = 0; head < 2; ++head) {
      auto g = scripted_guard(0);
      g->oracle().action = 0.2f;
      g->policy().critic(1).bias<2>()(head) = kNaN;
      const auto step = g->step(good);
      expect_fallback(step, nf::kCriticOutput, 0.2f);
      EXPECT_TRUE(step.evaluated);
      EXPECT_TRUE(std::isnan(head == 0 ? step.readings.q_policy[1] : step.readings.u_policy[1]));
    }
  }
  {  // The decision: finite Q of 3e38 in both critics make the mean overflow (inf - inf).
    auto g = scripted_guard(0);
    g->oracle().action = 0.2f;
    set_linear_critic(g->policy().critic(0), 1.0f, 3e38f, 0.0f, 0.0f);
    set_linear_critic(g->policy().critic(1), 1.0f, 3e38f, 0.0f, 0.0f);
    const auto step = g->step(good);
    expect_fallback(step, nf::kDecision, 0.2f);
    EXPECT_EQ(step.non_finite, nf::kDecision);  // every reading itself is finite
    EXPECT_TRUE(std::isfinite(step.readings.q_policy[0]));
  }
}

TEST(Guard, InvalidSettingsAreRefusedByNameAndTheOracleFlies) {
  const std::pair<GuardSettings, const char*> bad[] = {
      {GuardSettings{-0.1f, 1e-3f, Uncertainty::Explicit, 0}, "lambda"},
      {GuardSettings{kNaN, 1e-3f, Uncertainty::Explicit, 0}, "lambda"},
      {GuardSettings{0.1f, 0.0f, Uncertainty::Explicit, 0}, "q_epsilon"},
      {GuardSettings{0.1f, kNaN, Uncertainty::Explicit, 0}, "q_epsilon"},
      {GuardSettings{0.1f, 1e-3f, static_cast<Uncertainty>(3), 0}, "uncertainty"},
      {GuardSettings{0.1f, 1e-3f, Uncertainty::Explicit, -1}, "hold_steps"},
  };
  for (const auto& [settings, field] : bad) {
    ASSERT_NE(settings.error(), nullptr) << field;
    EXPECT_EQ(std::string(settings.error()), field);
    auto g = tiny_guard(settings);
    EXPECT_EQ(g->settings_error(), settings.error());
    g->oracle().action = 0.3f;
    const float s[2] = {1.0f, 0.0f};
    const auto step = g->step(s);
    EXPECT_EQ(step.pilot, Pilot::Oracle);
    EXPECT_EQ(step.reason, GuardReason::InvalidSettings);
    EXPECT_EQ(step.action[0], 0.3f);
    EXPECT_FALSE(step.evaluated);
    EXPECT_EQ(g->configure(GuardSettings{}), nullptr);  // valid settings: the guard decides
    EXPECT_EQ(g->step(s).reason, GuardReason::Decision);
  }
  EXPECT_EQ(GuardSettings{}.error(), nullptr);
  EXPECT_EQ((GuardSettings{kInf, 1e-3f, Uncertainty::Implicit, 1000}).error(), nullptr);
}

// ---------------------------------------------------------------------------------------------
// Learner-sized networks with the QuadX PID oracle.

constexpr int kObs = ccge::control::quadx_obs::size(1);  // 23
constexpr int kAct = 4;
constexpr int kHidden = 32;
using QuadXGuard = ccge::rl::Guard<float, kObs, kAct, kHidden, 2, ccge::control::QuadXPidOracle>;
using GuardLearner = ccge::rl::Learner<float, kObs, kAct, kHidden, 16, 2>;

// A plausible QuadX observation: rates, attitude, velocity, position, previous action,
// throttles and the target delta in their usual ranges.
std::array<float, kObs> random_observation(Rng& rng) {
  namespace o = ccge::control::quadx_obs;
  std::array<float, kObs> s{};
  for (int i = 0; i < 3; ++i) {
    s[o::kAngularVelocity + i] = rng.uniform(-2.0f, 2.0f);
    s[o::kEuler + i] = rng.uniform(-0.5f, 0.5f);
    s[o::kLinearVelocity + i] = rng.uniform(-1.5f, 1.5f);
    s[o::kPosition + i] = rng.uniform(-3.0f, 3.0f);
    s[o::kTargets + i] = rng.uniform(-3.0f, 3.0f);
  }
  for (int i = 0; i < 4; ++i) {
    s[o::kPreviousAction + i] = rng.uniform(-1.0f, 1.0f);
    s[o::kThrottles + i] = rng.uniform(0.2f, 0.6f);
  }
  return s;
}

std::unique_ptr<QuadXGuard> learner_guard(const GuardLearner& learner,
                                          const GuardSettings& settings) {
  auto g = std::make_unique<QuadXGuard>(ccge::control::QuadXPidOracle(1.0f / 30.0f), settings);
  std::vector<float> flat(GuardLearner::kRolloutParams);
  learner.export_rollout_parameters(flat.data());
  g->policy().import_parameters(flat.data());
  return g;
}

ccge::rl::LearnerConfig learner_config(Uncertainty u, float lambda) {
  ccge::rl::LearnerConfig c;
  c.uncertainty = u;
  c.lambda = lambda;
  c.uncertainty_offset_scale = 2.0f;  // U comparable with Q, so that k varies across states
  c.seed = 11;
  return c;
}

TEST(Guard, DecidesExactlyAsLearnerDecideOne) {
  for (const Uncertainty u : {Uncertainty::Explicit, Uncertainty::Implicit}) {
    // The k of this learner's states, to put lambda at their median (both pilots occur).
    auto probe = std::make_unique<GuardLearner>(learner_config(u, 0.1f));
    GuardSettings settings;
    settings.uncertainty = u;
    auto g0 = learner_guard(*probe, settings);
    std::vector<float> ks;
    Rng rng(5);
    for (int i = 0; i < 200; ++i) ks.push_back(g0->step(random_observation(rng).data()).k);
    // lambda >= 0: the median of the positive k (improvement > 0 wherever k > 0).
    ks.erase(std::remove_if(ks.begin(), ks.end(), [](float k) { return !(k > 0.0f); }), ks.end());
    ASSERT_GT(ks.size(), 40u);
    std::sort(ks.begin(), ks.end());
    const float lambda = ks[ks.size() / 2];

    auto learner = std::make_unique<GuardLearner>(learner_config(u, lambda));
    settings.lambda = lambda;
    auto g = learner_guard(*learner, settings);
    rng.seed(5);
    int oracle = 0;
    for (int i = 0; i < 200; ++i) {
      const auto s = random_observation(rng);
      const auto step = g->step(s.data());
      const auto a = learner->act_deterministic(s.data());
      const auto d =
          learner->decide_one(s.data(), step.policy_action.data(), step.oracle_action.data());
      for (int j = 0; j < kAct; ++j) EXPECT_EQ(a[j], step.policy_action[j]);
      EXPECT_EQ(d.k, step.k) << i;  // the same code on the same parameters: bit for bit
      EXPECT_EQ(d.improvement, step.improvement) << i;
      EXPECT_EQ(d.follow_oracle, step.decision_for_oracle) << i;
      EXPECT_EQ(step.pilot == Pilot::Oracle, d.follow_oracle) << i;  // no hold
      oracle += d.follow_oracle ? 1 : 0;
    }
    EXPECT_GE(oracle, 20);  // both pilots occur
    EXPECT_LE(oracle, 180);
  }
}

TEST(Guard, HugeLambdaNeverHandsOver) {
  auto learner = std::make_unique<GuardLearner>(learner_config(Uncertainty::Explicit, 0.1f));
  for (const float lambda : {0.0f, 1e30f, kInf}) {
    GuardSettings settings;
    settings.lambda = lambda;
    settings.hold_steps = 3;
    auto g = learner_guard(*learner, settings);
    Rng rng(8);
    for (int i = 0; i < 300; ++i) g->step(random_observation(rng).data());
    EXPECT_EQ(g->counts().non_finite_steps, 0u);
    if (lambda == 0.0f) {
      EXPECT_GT(g->counts().handovers, 0u);  // the same states do hand over at lambda 0
    } else {
      EXPECT_EQ(g->counts().handovers, 0u) << lambda;
      EXPECT_EQ(g->counts().oracle_steps, 0u) << lambda;
    }
  }
}

TEST(Guard, CriticsRiggedForTheOracleAlwaysHandOver) {
  // Both critics Q = 5 (a + 2), U equal: the oracle's a_o = 1 beats any tanh(s0) < 1, with
  // k = 5 (1 - a_pi) / (5 (a_pi + 2)) >= 0.012 for s0 in [-2, 2].
  GuardSettings settings;
  settings.lambda = 0.01f;
  auto g = tiny_guard(settings);
  set_linear_critic(g->policy().critic(0), 5.0f, 0.0f, 0.0f, 0.0f);
  set_linear_critic(g->policy().critic(1), 5.0f, 0.0f, 0.0f, 0.0f);
  g->policy().set_offset(1, 0.0f);
  g->oracle().action = 1.0f;
  Rng rng(3);
  for (int i = 0; i < 500; ++i) {
    const float s[2] = {rng.uniform(-2.0f, 2.0f), rng.uniform(-1.0f, 1.0f)};
    const auto step = g->step(s);
    EXPECT_EQ(step.pilot, Pilot::Oracle);
    EXPECT_EQ(step.reason, GuardReason::Decision);
    EXPECT_GE(step.k, 0.012f);
  }
  EXPECT_EQ(g->counts().oracle_steps, 500u);
  EXPECT_EQ(g->counts().handovers, 1u);
}

TEST(Guard, FliesAShiftedTaskWithoutAllocating) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  auto learner = std::make_unique<GuardLearner>(learner_config(Uncertainty::Explicit, 0.1f));
  GuardSettings settings;
  settings.lambda = 5.0f;
  settings.hold_steps = 4;
  auto g = learner_guard(*learner, settings);
  ccge::sim::QuadXWaypointsConfig c;
  c.shift.wind_speed = 2.0;
  c.shift.gust_std = 0.5;
  c.shift.noise_position = 0.02;
  c.shift.weak_motor_thrust_scale = 0.9;
  auto task = std::make_unique<ccge::sim::QuadXWaypoints<1> >(c);
  // Three episodes; flown once outside the count (ODE sizes its contact buffers on the first
  // contact), then again counting.
  auto fly_episodes = [&] {
    int n = 0;
    for (std::uint64_t episode = 1; episode <= 3; ++episode) {
      auto obs = task->reset(episode);
      g->reset();
      for (int i = 0; i < 300; ++i) {
        const auto s = g->step(obs.data());
        const auto r = task->step(s.action);
        ++n;
        obs = r.observation;
        if (r.terminated || r.truncated) break;
      }
    }
    return n;
  };
  fly_episodes();
  g->reset_counts();
  long allocations = 0;
  int steps = 0;
  {
    ccge::test::CountAllocations counter;
    steps = fly_episodes();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(steps, 30);
  EXPECT_EQ(g->counts().steps, static_cast<std::uint64_t>(steps));
#endif
}

}  // namespace
