// QuadX-Waypoints and QuadX-Hover: observation layout, reward and termination rules on scripted
// flights, determinism, bad input, configuration validation, and the PID oracles flying them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

namespace o = ccge::control::quadx_obs;
using ccge::control::QuadXAction;
using ccge::sim::QuadXHover;
using ccge::sim::QuadXHoverConfig;
using ccge::sim::QuadXWaypoints;
using ccge::sim::QuadXWaypointsConfig;
using Target = std::array<double, 3>;

static_assert(QuadXWaypoints<2>::kObservationSize == 26);
static_assert(QuadXWaypoints<1>::kObservationSize == 23);
static_assert(QuadXWaypoints<>::kActionSize == 4);
static_assert(QuadXHover::kObservationSize == 23);

// Normalised thrust action for a physical collective thrust T in [0, 0.8].
float thrust_action(double thrust) { return static_cast<float>(2.0 * thrust / 0.8 - 1.0); }

template <typename Obs>
bool all_finite(const Obs& obs) {
  for (float v : obs)
    if (!std::isfinite(v)) return false;
  return true;
}

TEST(QuadXWaypoints, ResetObservationLayout) {
  QuadXWaypoints<2> task;
  const auto obs = task.reset(3);
  EXPECT_EQ(obs[o::kPosition + 0], 0.0f);
  EXPECT_EQ(obs[o::kPosition + 2], 1.0f);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(obs[o::kPreviousAction + i], 0.0f);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(obs[o::kThrottles + i], 0.0f);
  // Level at the start: body-frame deltas are world deltas.
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 3; ++i)
      EXPECT_FLOAT_EQ(obs[o::kTargets + 3 * k + i],
                      static_cast<float>(task.target(k)[i] - (i == 2 ? 1.0 : 0.0)));
  // Target sampling: 1 <= |t| <= 4.5, z >= 0.1.
  for (int seed = 0; seed < 50; ++seed) {
    task.reset(static_cast<std::uint64_t>(seed));
    for (int k = 0; k < task.config().num_targets; ++k) {
      const Target& t = task.target(k);
      const double d = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
      EXPECT_GE(t[2], 0.1);
      EXPECT_LE(d, 4.5 + 1e-6);
      if (t[2] > 0.1) {
        EXPECT_GE(d, 1.0 - 1e-6);
      }
    }
  }
  EXPECT_EQ(task.max_steps(), 300);
  EXPECT_EQ(task.substeps_per_agent_step(), 4);
}

TEST(QuadXWaypoints, BodyFrameDeltasAndZeroPadding) {
  QuadXWaypointsConfig c;
  c.num_targets = 1;
  c.start.euler = {0.0, 0.0, 1.5707963267948966};  // yawed 90 degrees left
  QuadXWaypoints<2> task(c);
  task.reset(1);
  const Target t[1] = {{2.0, 0.0, 1.0}};
  task.set_targets_for_testing(t, 1);
  const auto obs = task.observation();
  // World +x is body -y after a +90 degree yaw.
  EXPECT_NEAR(obs[o::kTargets + 0], 0.0f, 1e-6f);
  EXPECT_NEAR(obs[o::kTargets + 1], -2.0f, 1e-6f);
  EXPECT_NEAR(obs[o::kTargets + 2], 0.0f, 1e-6f);
  EXPECT_EQ(obs[o::kTargets + 3], 0.0f);  // padding: only one target
  EXPECT_EQ(obs[o::kTargets + 4], 0.0f);
  EXPECT_EQ(obs[o::kTargets + 5], 0.0f);
  EXPECT_NEAR(obs[o::kEuler + 2], 1.5707963f, 1e-6f);
}

TEST(QuadXWaypoints, ReachingTargetsRewardsAndTruncatesWhenAllReached) {
  QuadXWaypointsConfig c;
  c.num_targets = 2;
  QuadXWaypoints<2> task(c);
  task.reset(1);
  const Target t[2] = {{0.0, 0.0, 1.1}, {0.0, 0.0, 1.15}};  // both within 0.2 m of the start
  task.set_targets_for_testing(t, 2);
  const QuadXAction hover = {0.0f, 0.0f, 0.0f, thrust_action(0.364)};
  auto r = task.step(hover);
  EXPECT_EQ(r.reward, 100.0f);
  EXPECT_EQ(r.info.targets_reached, 2);  // both in the first agent step (substeps 1 and 2)
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(r.observation[o::kTargets], 0.0f);  // nothing left to observe
  // Past the end nothing moves and the flags stay.
  const auto again = task.step(hover);
  EXPECT_TRUE(again.truncated);
  EXPECT_EQ(again.reward, 0.0f);
  EXPECT_EQ(std::memcmp(again.observation.data(), r.observation.data(), sizeof r.observation), 0);
}

TEST(QuadXWaypoints, OneTargetPerStepWhenSpacedApart) {
  QuadXWaypointsConfig c;
  c.num_targets = 3;
  QuadXWaypoints<2> task(c);
  task.reset(1);
  const Target t[3] = {{0.0, 0.0, 1.1}, {0.0, 0.0, 3.0}, {2.0, 2.0, 2.0}};
  task.set_targets_for_testing(t, 3);
  const auto r = task.step({0.0f, 0.0f, 0.0f, thrust_action(0.364)});
  EXPECT_EQ(r.reward, 100.0f);
  EXPECT_EQ(r.info.targets_reached, 1);
  EXPECT_FALSE(r.truncated);
  EXPECT_FALSE(r.terminated);
  // The next targets moved up in the observation.
  EXPECT_NEAR(r.observation[o::kTargets + 2], 3.0f - r.observation[o::kPosition + 2], 1e-3f);
  EXPECT_NEAR(r.observation[o::kTargets + 3], 2.0f, 0.05f);
}

TEST(QuadXWaypoints, SparseRewardIsMinusOneTenthAndTimeLimitTruncates) {
  QuadXWaypointsConfig c;
  c.max_duration = 1.0;  // 30 agent steps
  QuadXWaypoints<2> task(c);
  task.reset(2);
  const Target t[1] = {{3.0, 3.0, 1.0}};
  task.set_targets_for_testing(t, 1);
  const QuadXAction hover = {0.0f, 0.0f, 0.0f, thrust_action(0.364)};
  for (int i = 0; i < 30; ++i) {
    const auto r = task.step(hover);
    EXPECT_EQ(r.reward, -0.1f) << "step " << i;
    EXPECT_FALSE(r.terminated) << "step " << i;
    EXPECT_EQ(r.truncated, i == 29) << "step " << i;
    EXPECT_EQ(r.info.targets_reached, 0);
  }
  EXPECT_EQ(task.step_count(), 30);
}

TEST(QuadXWaypoints, DenseRewardAddsProgressAndInverseDistance) {
  QuadXWaypointsConfig c;
  c.sparse_reward = false;
  QuadXWaypoints<2> task(c);
  task.reset(2);
  const Target t[1] = {{0.0, 0.0, 3.0}};  // straight up, 2 m away
  task.set_targets_for_testing(t, 1);
  // Climbing: each of the 4 substeps adds 0.1 / d (~0.05) plus 3 x the progress.
  const auto r = task.step({0.0f, 0.0f, 0.0f, 1.0f});
  const double d = 3.0 - static_cast<double>(r.observation[o::kPosition + 2]);
  EXPECT_GT(r.reward, -0.1f + 4.0f * 0.1f / 2.0f * 0.99f);
  EXPECT_LT(r.reward, -0.1 + 4.0 * 0.1 / d + 3.0 * (2.0 - d) + 1e-4);
}

TEST(QuadXWaypoints, LeavingTheDomeTerminatesWithPenalty) {
  QuadXWaypointsConfig c;
  c.flight_dome = 1.5;
  QuadXWaypoints<2> task(c);
  task.reset(4);
  const Target t[1] = {{1.0, 0.0, 0.5}};
  task.set_targets_for_testing(t, 1);
  const QuadXAction climb = {0.0f, 0.0f, 0.0f, 1.0f};  // full thrust (0.8) straight up
  ccge::sim::StepResult<26> r;
  int steps = 0;
  do {
    r = task.step(climb);
    ++steps;
  } while (!r.terminated && !r.truncated && steps < 300);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_TRUE(r.info.out_of_dome);
  EXPECT_FALSE(r.info.crashed);
  EXPECT_EQ(r.reward, -100.0f);
  EXPECT_GT(r.observation[o::kPosition + 2], 1.5f);
  EXPECT_LT(steps, 30);
}

TEST(QuadXWaypoints, CrashTerminatesWithPenalty) {
  QuadXWaypoints<2> task;
  task.reset(5);
  const Target t[1] = {{3.0, 0.0, 3.0}};
  task.set_targets_for_testing(t, 1);
  const QuadXAction off = {0.0f, 0.0f, 0.0f, -1.0f};  // zero thrust: falls 1 m
  ccge::sim::StepResult<26> r;
  int steps = 0;
  do {
    r = task.step(off);
    ++steps;
  } while (!r.terminated && !r.truncated && steps < 300);
  EXPECT_TRUE(r.terminated);
  EXPECT_TRUE(r.info.crashed);
  EXPECT_FALSE(r.info.out_of_dome);
  EXPECT_EQ(r.reward, -100.0f);
  // Free fall from 1 m (box bottom at 0.99 m) takes ~0.45 s: ~14 agent steps.
  EXPECT_GE(steps, 12);
  EXPECT_LE(steps, 16);
}

template <typename Task>
std::vector<float> rollout(Task& task, std::uint64_t seed, int steps) {
  std::vector<float> trace;
  ccge::Rng actions(seed * 7 + 1);
  const auto obs = task.reset(seed);
  trace.insert(trace.end(), obs.begin(), obs.end());
  for (int i = 0; i < steps; ++i) {
    QuadXAction a;
    for (float& v : a) v = actions.uniform(-0.3f, 0.3f);
    a[3] = actions.uniform(-0.2f, 0.1f);
    const auto r = task.step(a);
    trace.insert(trace.end(), r.observation.begin(), r.observation.end());
    trace.push_back(r.reward);
    trace.push_back(r.terminated ? 1.0f : 0.0f);
    trace.push_back(r.truncated ? 1.0f : 0.0f);
    if (r.terminated || r.truncated) break;
  }
  return trace;
}

TEST(QuadXWaypoints, DeterministicFromSeed) {
  QuadXWaypointsConfig c;
  c.randomization.position = 0.1;
  c.randomization.euler = 0.05;
  c.randomization.mass_fraction = 0.05;
  c.randomization.wind_force = 0.005;
  c.vehicle.motor_noise = 0.02;
  QuadXWaypoints<2> a(c), b(c);
  const std::vector<float> ta = rollout(a, 42, 300);
  const std::vector<float> tb = rollout(b, 42, 300);
  ASSERT_EQ(ta.size(), tb.size());
  EXPECT_EQ(std::memcmp(ta.data(), tb.data(), ta.size() * sizeof(float)), 0);
  // The same object again (reset must restore everything), and a different seed differs.
  const std::vector<float> tc = rollout(a, 42, 300);
  ASSERT_EQ(ta.size(), tc.size());
  EXPECT_EQ(std::memcmp(ta.data(), tc.data(), ta.size() * sizeof(float)), 0);
  const std::vector<float> td = rollout(a, 43, 300);
  EXPECT_TRUE(td.size() != ta.size() ||
              std::memcmp(ta.data(), td.data(), ta.size() * sizeof(float)) != 0);
}

TEST(QuadXWaypoints, BadActionsAreCountedSanitisedAndNeverReachTheSimulator) {
  QuadXWaypoints<2> task;
  task.reset(6);
  const float nan = std::nanf("");
  auto r = task.step({nan, nan, INFINITY, -INFINITY});
  EXPECT_EQ(r.info.non_finite_actions, 4);
  EXPECT_EQ(r.info.clipped_actions, 0);
  EXPECT_TRUE(all_finite(r.observation));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(r.observation[o::kPreviousAction + i], 0.0f);
  r = task.step({1e30f, -1e30f, 2.0f, 0.5f});
  EXPECT_EQ(r.info.clipped_actions, 3);
  EXPECT_EQ(r.info.non_finite_actions, 0);
  EXPECT_TRUE(all_finite(r.observation));
  EXPECT_FLOAT_EQ(r.observation[o::kPreviousAction + 0], 1.0f);
  EXPECT_FLOAT_EQ(r.observation[o::kPreviousAction + 1], -1.0f);
  EXPECT_FLOAT_EQ(r.observation[o::kPreviousAction + 2], 1.0f);
  EXPECT_FLOAT_EQ(r.observation[o::kPreviousAction + 3], 0.5f);
  // Many steps of garbage: the state stays finite until the episode ends.
  ccge::Rng rng(9);
  for (int i = 0; i < 300 && !r.terminated && !r.truncated; ++i) {
    r = task.step({rng.uniform(-1e6f, 1e6f), nan, rng.uniform(-5.0f, 5.0f), 1e38f});
    EXPECT_TRUE(all_finite(r.observation));
    EXPECT_FALSE(r.info.diverged);
  }
}

TEST(QuadXWaypoints, DivergenceEndsTheEpisodeAndDoesNotPoisonTheNext) {
  QuadXWaypoints<2> task;
  const auto first = task.reset(8);
  task.vehicle_for_testing().inject_linear_velocity_for_testing({0.0, std::nan(""), 0.0});
  const auto r = task.step({0.0f, 0.0f, 0.0f, 0.0f});
  EXPECT_TRUE(r.info.diverged);
  EXPECT_TRUE(r.terminated);
  EXPECT_TRUE(all_finite(r.observation));
  EXPECT_TRUE(std::isfinite(r.reward));
  EXPECT_FALSE(task.vehicle().diverged());  // already put back at the start
  const auto again = task.reset(8);
  EXPECT_EQ(std::memcmp(first.data(), again.data(), sizeof first), 0);
  const auto next = task.step({0.0f, 0.0f, 0.0f, 0.0f});
  EXPECT_FALSE(next.info.diverged);
  EXPECT_FALSE(next.terminated);
}

TEST(QuadXWaypoints, InvalidConfigurationsAreRefusedWithAMessage) {
  auto message = [](const QuadXWaypointsConfig& c) {
    const char* m = ccge::sim::validate(c);
    return std::string(m ? m : "");
  };
  EXPECT_EQ(message(QuadXWaypointsConfig{}), "");
  QuadXWaypointsConfig c;
  c.num_targets = 0;
  EXPECT_NE(message(c).find("num_targets"), std::string::npos);
  EXPECT_THROW(QuadXWaypoints<2>{c}, std::invalid_argument);
  c = {};
  c.agent_hz = 7;
  EXPECT_NE(message(c).find("agent_hz"), std::string::npos);
  EXPECT_THROW(QuadXWaypoints<2>{c}, std::invalid_argument);
  c = {};
  c.start.position[0] = std::nan("");
  EXPECT_NE(message(c).find("NaN"), std::string::npos);
  EXPECT_THROW(QuadXWaypoints<2>{c}, std::invalid_argument);
  c = {};
  c.start.position = {0.0, 0.0, 6.0};  // outside the 5 m dome
  EXPECT_NE(message(c).find("dome"), std::string::npos);
  c = {};
  c.reach_distance = -1.0;
  EXPECT_NE(message(c).find("reach_distance"), std::string::npos);
  c = {};
  c.vehicle.mass = 0.0;
  EXPECT_NE(message(c).find("mass"), std::string::npos);
  c = {};
  c.randomization.position = 2.0;  // could start underground
  EXPECT_NE(message(c).find("ground"), std::string::npos);
  QuadXHoverConfig h;
  EXPECT_EQ(ccge::sim::validate(h), nullptr);
  h.hover_point[2] = INFINITY;
  EXPECT_NE(ccge::sim::validate(h), nullptr);
  EXPECT_THROW(QuadXHover{h}, std::invalid_argument);
}

TEST(QuadXWaypoints, PidOracleFliesTheTask) {
  QuadXWaypoints<2> task;
  ccge::control::QuadXPidOracle oracle(1.0f / 30.0f);
  const int episodes = 50;
  int total = 0, crashes = 0, out = 0, completes = 0;
  for (int seed = 0; seed < episodes; ++seed) {
    auto obs = task.reset(static_cast<std::uint64_t>(seed));
    oracle.reset();
    ccge::sim::StepResult<26> r;
    do {
      r = task.step(oracle.step(obs.data()));
      obs = r.observation;
    } while (!r.terminated && !r.truncated);
    total += r.info.targets_reached;
    crashes += r.info.crashed;
    out += r.info.out_of_dome;
    completes += r.info.targets_reached == task.config().num_targets;
  }
  const double mean = static_cast<double>(total) / episodes;
  std::printf(
      "PID oracle over %d seeds: mean targets %.2f of 5, %d crashed, %d left the dome, "
      "%d completed\n",
      episodes, mean, crashes, out, completes);
  EXPECT_GE(mean, 2.0);
  EXPECT_LE(mean, 4.5);
}

TEST(QuadXHover, RewardAndLayout) {
  QuadXHover task;
  const auto obs = task.reset(1);
  EXPECT_EQ(task.max_steps(), 400);
  EXPECT_EQ(task.substeps_per_agent_step(), 3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(obs[o::kTargets + i], 0.0f);  // at the hover point
  // At the hover point, level, still: each of the 3 substeps adds ~1.
  const auto r = task.step({0.0f, 0.0f, 0.0f, thrust_action(0.364)});
  EXPECT_NEAR(r.reward, -0.1f + 3.0f, 0.05f);
  EXPECT_FALSE(r.terminated);
}

// Worst distance from the hover point after `skip` agent steps, over 10 seeds; every episode
// must run its full 10 s.
double hover_worst_error(const ccge::control::QuadXOracleGains& gains, int skip) {
  QuadXHoverConfig c;
  c.randomization.position = 0.02;
  c.randomization.euler = 0.05;
  QuadXHover task(c);
  ccge::control::QuadXPidOracle oracle(1.0f / 40.0f, gains);
  double worst = 0.0;
  for (int seed = 0; seed < 10; ++seed) {
    auto obs = task.reset(static_cast<std::uint64_t>(seed));
    oracle.reset();
    ccge::sim::StepResult<23> r;
    int steps = 0;
    do {
      r = task.step(oracle.step(obs.data()));
      obs = r.observation;
      if (++steps > skip) {
        const double e = std::sqrt(obs[o::kTargets] * obs[o::kTargets] +
                                   obs[o::kTargets + 1] * obs[o::kTargets + 1] +
                                   obs[o::kTargets + 2] * obs[o::kTargets + 2]);
        worst = std::fmax(worst, e);
      }
    } while (!r.terminated && !r.truncated);
    EXPECT_FALSE(r.terminated) << "seed " << seed;
    EXPECT_EQ(steps, 400) << "seed " << seed;
  }
  return worst;
}

// The waypoint oracle's height loop (Kp 0.3, Ki 0.5, no feed-forward) needs its integral to
// build up the hover thrust: the vehicle sags ~33 cm in the first second, then converges.
// A hover oracle with a stiffer height loop (Kp 1, Ki 4; everything else as published) holds
// the point from the start.
TEST(QuadXHover, PidOracleWithStifferHeightLoopHoldsTheHoverPoint) {
  const double worst = hover_worst_error(ccge::control::QuadXOracleGains::hover(), 0);
  std::printf("hover oracle (height Kp 1, Ki 4): worst distance over 10 s: %.4f m\n", worst);
  EXPECT_LT(worst, 0.10);
}

TEST(QuadXHover, PublishedOracleGainsSagThenConverge) {
  const double all = hover_worst_error({}, 0);
  const double settled = hover_worst_error({}, 160);  // after 4 s
  std::printf("hover oracle (published gains): worst %.4f m over 10 s, %.4f m after 4 s\n", all,
              settled);
  EXPECT_LT(settled, 0.10);
}

TEST(QuadXHover, DeterministicFromSeed) {
  QuadXHoverConfig c;
  c.randomization.position = 0.1;
  c.vehicle.motor_noise = 0.02;
  QuadXHover a(c), b(c);
  const std::vector<float> ta = rollout(a, 3, 400);
  const std::vector<float> tb = rollout(b, 3, 400);
  ASSERT_EQ(ta.size(), tb.size());
  EXPECT_EQ(std::memcmp(ta.data(), tb.data(), ta.size() * sizeof(float)), 0);
}

}  // namespace
