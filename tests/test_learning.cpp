// Learning, end to end (ctest label "learning"): SAC solves Pendulum within 20k steps; CCGE
// with the hover oracle beats SAC on QuadX-Hover at the same small budget; a run checkpointed
// at an episode boundary and resumed equals the uninterrupted run bit for bit.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_host/fp_env.hpp"
#include "ccge_host/two_core_training.hpp"
#include "ccge_sim/pendulum.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

using ccge::rl::LearnerConfig;
using ccge::rl::OracleUse;
using ccge::rl::TrainingConfig;

// Mean return of `episodes` deterministic episodes (tanh(mean)), fixed seeds.
template <typename Env, typename L>
double evaluate(L& learner, int episodes) {
  Env env;
  double total = 0.0;
  for (int e = 0; e < episodes; ++e) {
    auto obs = env.reset(ccge::rl::episode_seed(1000003, static_cast<std::uint64_t>(e)));
    for (;;) {
      const auto r = env.step(learner.act_deterministic(obs.data()));
      total += static_cast<double>(r.reward);
      obs = r.observation;
      if (r.terminated || r.truncated) break;
    }
  }
  return total / episodes;
}

// ---------------------------------------------------------------------------------------------
// SAC on Pendulum: mean evaluation return above -200 within 20k steps, for at least 4 of 5
// seeds. 64x64 networks, batch 64; the Pendulum defaults of `ccge train` (lr 1e-3, alpha lr
// 3e-4, tau 0.005; the reference's QuadX values learn it too, more slowly).

using PendulumLearner = ccge::rl::Learner<float, 3, 1, 64, 64>;
using PendulumLoop =
    ccge::rl::TrainingLoop<ccge::sim::Pendulum, ccge::rl::NoOracle<1>, PendulumLearner, 20000>;

LearnerConfig pendulum_config(std::uint64_t seed) {
  LearnerConfig c;
  c.oracle = OracleUse::Off;
  c.actor_lr = c.critic_lr = 1e-3f;
  c.alpha_lr = 3e-4f;
  c.tau = 0.005f;
  c.seed = seed;
  return c;
}

TrainingConfig pendulum_training(std::uint64_t seed) {
  TrainingConfig t;
  t.learning_starts = 1000;
  t.env_seed = seed;
  t.sample_seed = seed + 1000;
  return t;
}

// Best evaluation (every 2000 steps) of SAC on Pendulum over 20k steps: single-threaded, or
// with the two-core runtime (control loop here, learner on another thread, locked to the same
// update schedule with the default lead of 8 steps; evaluations while the learner is at rest).
double pendulum_best(std::uint64_t seed, bool two_core) {
  ccge::sim::Pendulum env;
  ccge::rl::NoOracle<1> oracle;
  auto learner = std::make_unique<PendulumLearner>(pendulum_config(seed));
  auto loop = std::make_unique<PendulumLoop>(env, oracle, *learner, pendulum_training(seed));
  using TwoCore = ccge::host::TwoCoreTraining<PendulumLoop>;
  std::unique_ptr<PendulumLearner> policy;
  std::unique_ptr<TwoCore> runtime;
  if (two_core) {
    ccge::host::TwoCoreOptions o;
    o.learner_core = -1;  // not pinned: ctest runs other tests alongside
    policy = std::make_unique<PendulumLearner>(*learner);
    runtime = std::make_unique<TwoCore>(*loop, *learner, *policy, o);
    runtime->start();
  }
  double best = -1e9;
  for (int step = 1; step <= 20000; ++step) {
    if (two_core)
      runtime->step();
    else
      loop->step();
    if (step % 2000 == 0) {
      if (two_core) runtime->pause();
      best = std::max(best, evaluate<ccge::sim::Pendulum>(*learner, 10));
      if (two_core) runtime->resume();
    }
  }
  if (two_core) {
    runtime->stop();
    EXPECT_EQ(runtime->stats().queue_drops, 0u);
    EXPECT_EQ(learner->stats().updates, 19001u);  // the single-threaded schedule's count
  }
  return best;
}

TEST(Learning, SacSolvesPendulumWithin20kSteps) {
  ccge::host::enable_flush_to_zero();
  int solved = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const double best = pendulum_best(seed, false);
    std::printf("seed %d: best evaluation return %.1f\n", static_cast<int>(seed), best);
    solved += best > -200.0 ? 1 : 0;
  }
  EXPECT_GE(solved, 4);
}

// Two-core training reaches the return of single-threaded training: the same
// criterion (4 of 5 seeds above -200), and a mean best return within 10 of it.
TEST(Learning, TwoCorePendulumReachesTheSingleThreadedReturn) {
  ccge::host::enable_flush_to_zero();
  int solved = 0;
  double single_sum = 0.0, two_sum = 0.0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const double single = pendulum_best(seed, false);
    const double two = pendulum_best(seed, true);
    std::printf("seed %d: best evaluation return single-threaded %.1f, two-core %.1f\n",
                static_cast<int>(seed), single, two);
    solved += two > -200.0 ? 1 : 0;
    single_sum += single;
    two_sum += two;
  }
  std::printf("mean best: single-threaded %.1f, two-core %.1f\n", single_sum / 5, two_sum / 5);
  EXPECT_GE(solved, 4);
  EXPECT_NEAR(two_sum / 5, single_sum / 5, 10.0);
}

// ---------------------------------------------------------------------------------------------
// CCGE with the hover oracle against SAC on QuadX-Hover at a budget of 12k steps (300 s of
// flight), 5 seeds each. A single evaluation of an RL policy this early is noisy (one seed's
// return can swing by 800 between neighbouring evaluations), so the figure compared is the
// mean evaluation return over the budget: evaluations at 6k, 9k and 12k steps, 5 episodes each.

using Hover = ccge::sim::QuadXHover;
using HoverLearner = ccge::rl::Learner<float, Hover::kObservationSize, 4, 64, 64>;
using HoverLoop = ccge::rl::TrainingLoop<Hover, ccge::control::QuadXPidOracle, HoverLearner, 20000>;

double train_hover(OracleUse use, std::uint64_t seed) {
  Hover env;
  ccge::control::QuadXPidOracle oracle(1.0f / 40.0f, ccge::control::QuadXOracleGains::hover());
  LearnerConfig c;
  c.oracle = use;
  c.seed = seed;
  auto learner = std::make_unique<HoverLearner>(c);
  TrainingConfig t;
  t.env_seed = seed;
  t.sample_seed = seed + 1000;
  auto loop = std::make_unique<HoverLoop>(env, oracle, *learner, t);
  double total = 0.0;
  int evaluations = 0;
  for (int step = 1; step <= 12000; ++step) {
    loop->step();
    if (step % 3000 == 0 && step >= 6000) {
      total += evaluate<Hover>(*learner, 5);
      ++evaluations;
    }
  }
  return total / evaluations;
}

TEST(Learning, CcgeBeatsSacOnHoverAtASmallBudget) {
  ccge::host::enable_flush_to_zero();
  double ccge_total = 0.0, sac_total = 0.0;
  constexpr int kSeeds = 5;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    const double with_oracle = train_hover(OracleUse::Both, seed);
    const double sac = train_hover(OracleUse::Off, seed);
    std::printf("seed %d: mean evaluation return CCGE %.1f, SAC %.1f\n", static_cast<int>(seed),
                with_oracle, sac);
    ccge_total += with_oracle;
    sac_total += sac;
  }
  std::printf("mean over seeds: CCGE %.1f, SAC %.1f\n", ccge_total / kSeeds, sac_total / kSeeds);
  EXPECT_GT(ccge_total, sac_total);
}

// ---------------------------------------------------------------------------------------------
// Checkpoint and resume at an episode boundary: the same as never stopping.

template <typename L>
std::vector<std::uint8_t> learner_state(const L& l) {
  std::vector<std::uint8_t> out(L::kStateBytes);
  l.save(out.data(), out.size());
  return out;
}

TEST(Learning, ResumeFromCheckpointEqualsUninterruptedRun) {
  constexpr int kFirst = 2000, kTotal = 3600;  // Pendulum episodes are 200 steps
  ccge::sim::Pendulum env_a, env_b;
  ccge::rl::NoOracle<1> oracle;
  auto a = std::make_unique<PendulumLearner>(pendulum_config(3));
  auto loop_a = std::make_unique<PendulumLoop>(env_a, oracle, *a, pendulum_training(3));
  for (int i = 0; i < kFirst; ++i) loop_a->step();
  ASSERT_FALSE(loop_a->in_episode());
  std::vector<std::uint8_t> learner_blob(PendulumLearner::kStateBytes);
  std::vector<std::uint8_t> loop_blob(PendulumLoop::state_bytes(true));
  ASSERT_EQ(a->save(learner_blob.data(), learner_blob.size()), learner_blob.size());
  ASSERT_EQ(loop_a->save(loop_blob.data(), loop_blob.size(), true), loop_blob.size());
  for (int i = kFirst; i < kTotal; ++i) loop_a->step();

  // A fresh process: other seeds in the constructors, then the checkpoint.
  auto b = std::make_unique<PendulumLearner>(pendulum_config(99));
  auto loop_b = std::make_unique<PendulumLoop>(env_b, oracle, *b, pendulum_training(99));
  ASSERT_EQ(b->load(learner_blob.data(), learner_blob.size()), PendulumLearner::LoadError::Ok);
  ASSERT_TRUE(loop_b->load(loop_blob.data(), loop_blob.size()));
  EXPECT_EQ(loop_b->env_steps(), static_cast<std::uint64_t>(kFirst));
  for (int i = kFirst; i < kTotal; ++i) loop_b->step();

  EXPECT_EQ(learner_state(*a), learner_state(*b));
  EXPECT_EQ(loop_a->episodes(), loop_b->episodes());
  EXPECT_GT(a->stats().critic_steps, 2000u);

  // Without the replay store the resumed run starts from an empty store: it differs.
  auto c = std::make_unique<PendulumLearner>(pendulum_config(99));
  auto loop_c = std::make_unique<PendulumLoop>(env_b, oracle, *c, pendulum_training(99));
  std::vector<std::uint8_t> no_replay(PendulumLoop::state_bytes(false));
  auto a2 = std::make_unique<PendulumLearner>(pendulum_config(3));
  auto loop_a2 = std::make_unique<PendulumLoop>(env_a, oracle, *a2, pendulum_training(3));
  for (int i = 0; i < kFirst; ++i) loop_a2->step();
  ASSERT_EQ(loop_a2->save(no_replay.data(), no_replay.size(), false), no_replay.size());
  ASSERT_TRUE(loop_c->load(no_replay.data(), no_replay.size()));
  EXPECT_EQ(loop_c->replay().size(), 0);
}

}  // namespace
