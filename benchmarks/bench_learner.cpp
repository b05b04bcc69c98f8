// The learner (ccge/rl/learner.hpp) as a whole: one SAC / CCGE update, the rollout decision,
// the replay store, and SAC on Pendulum end to end. FLOP rates are set against the
// single-core fp32 peak measured in the same run, as in bench_mlp.cpp (counters `gflops`,
// `pct_peak`, `peak_gflops`, `floor_us` = time at peak).
//
// FLOP model (../shared/reference/performance.md), obs 20, act 4, two hidden layers of H:
//   A = one actor forward over the batch  = 2 B (20 H + H H + H 8)   (outputs mean, log std)
//   C = one critic forward over the batch = 2 B (24 H + H H + H 2)   (outputs Q, uncertainty)
//   SAC update  = 4A + 12C  (critic step with targets, actor step through frozen critics)
//   CCGE update = 4A + 14C  (the actor step also evaluates both critics at the oracle actions)
// Element-wise work (the squashed Gaussian, losses, AdamW, Polyak) is timed, not counted.
//
// The `LearnerPart/...` benchmarks split the update into its pieces (critic gradients, the
// critic step with AdamW and Polyak, actor gradients, the actor + alpha step, the noise draws,
// single network passes and one AdamW step) to show where the time goes.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>
#include <type_traits>

#include "calibrated_main.hpp"
#include "ccge/optim/adam.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/replay.hpp"
#include "ccge/rl/training.hpp"
#include "ccge/rng.hpp"
#include "ccge_host/fork_join_thread.hpp"
#include "ccge_sim/pendulum.hpp"
#include "peak_flops.hpp"

namespace {

using ccge::bench::machine_peak;
using ccge::rl::OracleUse;

constexpr int kObs = 20;
constexpr int kAct = 4;

// As in bench_mlp.cpp the peak is measured again after the benchmarks; the reference is the
// largest figure measured so far in this process (the start-up calibration included). Noise
// (another job on the core, the hypervisor) only ever lowers a calibration, so this is the
// conservative choice. Google Benchmark calls a benchmark several times while it sizes the
// iteration count and a calibration costs ~0.6 s, so it is repeated only when the last one is
// more than half a second old.
double reference_peak() {
  using Clock = std::chrono::steady_clock;
  static double best = machine_peak().gflops;
  static Clock::time_point last = Clock::now();
  if (Clock::now() - last > std::chrono::milliseconds(500)) {
    best = std::max(best, ccge::bench::measure_peak_flops(0.1).gflops);
    last = Clock::now();
  }
  return best;
}

void set_flop_counters(benchmark::State& state, double flop_per_iteration) {
  const double peak = reference_peak();
  state.counters["gflops"] =
      benchmark::Counter(flop_per_iteration * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["pct_peak"] = benchmark::Counter(flop_per_iteration * 1e-9 / peak * 100.0,
                                                  benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_gflops"] = peak;
  state.counters["floor_us"] = flop_per_iteration / (peak * 1e9) * 1e6;
}

// The FLOP model above.
constexpr double actor_forward_flop(int hidden, int batch, int obs = kObs, int act = kAct) {
  return 2.0 * batch * (obs * hidden + hidden * hidden + hidden * 2 * act);
}
constexpr double critic_forward_flop(int hidden, int batch, int obs = kObs, int act = kAct) {
  return 2.0 * batch * ((obs + act) * hidden + hidden * hidden + hidden * 2);
}
constexpr double update_flop(int hidden, int batch, OracleUse mode, int obs = kObs,
                             int act = kAct) {
  const double a = actor_forward_flop(hidden, batch, obs, act);
  const double c = critic_forward_flop(hidden, batch, obs, act);
  return 4.0 * a + (mode == OracleUse::Off ? 12.0 : 14.0) * c;
}
static_assert(update_flop(256, 256, OracleUse::Off) > 590e6 &&
                  update_flop(256, 256, OracleUse::Off) < 593e6,
              "performance.md: 591 MFLOP at 256x2, batch 256");
static_assert(update_flop(64, 64, OracleUse::Off) > 11.7e6 &&
                  update_flop(64, 64, OracleUse::Off) < 11.9e6,
              "performance.md: 11.8 MFLOP at 64x2, batch 64");

template <int Hidden, int Batch>
using Learner = ccge::rl::Learner<float, kObs, kAct, Hidden, Batch>;

ccge::rl::LearnerConfig learner_config(OracleUse mode) {
  ccge::rl::LearnerConfig c;
  c.oracle = mode;
  c.uncertainty = ccge::rl::Uncertainty::Explicit;
  c.seed = 7;
  return c;
}

// A sampled batch of random transitions: N(0, 1) observations, actions in (-1, 1), rewards
// around -0.1, about 5% terminated.
template <typename SampleT>
void fill_sample(SampleT& s, ccge::Rng& rng) {
  auto fill = [&rng](auto& m, auto draw) {
    for (int i = 0; i < m.size(); ++i) m.data()[i] = draw();
  };
  fill(s.observation, [&] { return rng.normal(); });
  fill(s.next_observation, [&] { return rng.normal(); });
  fill(s.action, [&] { return rng.uniform(-0.99f, 0.99f); });
  fill(s.oracle_action, [&] { return rng.uniform(-0.99f, 0.99f); });
  fill(s.reward, [&] { return -0.1f + 0.02f * rng.normal(); });
  fill(s.terminated, [&] { return rng.uniform() < 0.05f ? 1.0f : 0.0f; });
  s.truncated.setZero();
  for (std::size_t j = 0; j < s.index.size(); ++j) s.index[j] = static_cast<std::int32_t>(j);
}

// Counters that show the measured steps did the full work (a rejected step skips AdamW).
template <typename L>
void set_step_counters(benchmark::State& state, const L& learner) {
  const auto& st = learner.stats();
  state.counters["rejected_steps"] = static_cast<double>(
      st.rejected_critic_steps + st.rejected_actor_steps + st.rejected_alpha_steps);
  state.counters["supervised"] = st.supervised_fraction;
}

// ---------------------------------------------------------------------------------------------
// 1. One full update.

// Threads 2: the critics' work shared with the fork-join helper (--update-threads), timed in
// wall time (the helper's CPU time is not the benchmark thread's).
template <int Hidden, int Batch, OracleUse Mode, int Threads = 1>
void BM_LearnerUpdate(benchmark::State& state) {
  using L = Learner<Hidden, Batch>;
  auto learner = std::make_unique<L>(learner_config(Mode));
  auto sample = std::make_unique<typename L::Sample>();
  ccge::Rng rng(3);
  fill_sample(*sample, rng);
  std::unique_ptr<ccge::host::ForkJoinThread> helper;
  if constexpr (Threads == 2) {
    helper = std::make_unique<ccge::host::ForkJoinThread>();
    learner->set_fork_join(helper.get());
  }
  for (auto _ : state) {
    learner->update(*sample);
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, update_flop(Hidden, Batch, Mode));
  set_step_counters(state, *learner);
}

// `ccge train`'s Waypoints sizes on one thread and on two, in wall time, in the same run.
BENCHMARK(BM_LearnerUpdate<128, 256, OracleUse::Both, 1>)
    ->Name("LearnerUpdateWall/CCGE/H128/Batch256/Threads1")
    ->UseRealTime();
BENCHMARK(BM_LearnerUpdate<128, 256, OracleUse::Both, 2>)
    ->Name("LearnerUpdateWall/CCGE/H128/Batch256/Threads2")
    ->UseRealTime();

BENCHMARK(BM_LearnerUpdate<64, 64, OracleUse::Off>)->Name("LearnerUpdate/SAC/H64/Batch64");
BENCHMARK(BM_LearnerUpdate<64, 256, OracleUse::Off>)->Name("LearnerUpdate/SAC/H64/Batch256");
BENCHMARK(BM_LearnerUpdate<256, 64, OracleUse::Off>)->Name("LearnerUpdate/SAC/H256/Batch64");
BENCHMARK(BM_LearnerUpdate<256, 256, OracleUse::Off>)->Name("LearnerUpdate/SAC/H256/Batch256");
BENCHMARK(BM_LearnerUpdate<64, 64, OracleUse::Both>)->Name("LearnerUpdate/CCGE/H64/Batch64");
BENCHMARK(BM_LearnerUpdate<64, 256, OracleUse::Both>)->Name("LearnerUpdate/CCGE/H64/Batch256");
BENCHMARK(BM_LearnerUpdate<256, 64, OracleUse::Both>)->Name("LearnerUpdate/CCGE/H256/Batch64");
BENCHMARK(BM_LearnerUpdate<256, 256, OracleUse::Both>)->Name("LearnerUpdate/CCGE/H256/Batch256");

// ---------------------------------------------------------------------------------------------
// Where the update's time goes (SAC mode).

enum class Part { CriticGradients, CriticStep, ActorGradients, ActorStep };

template <int Hidden, int Batch, Part P>
void BM_LearnerPart(benchmark::State& state) {
  using L = Learner<Hidden, Batch>;
  auto learner = std::make_unique<L>(learner_config(OracleUse::Off));
  auto sample = std::make_unique<typename L::Sample>();
  ccge::Rng rng(3);
  fill_sample(*sample, rng);
  // Some updates first, so that the moments and alpha are those of a running learner.
  for (int i = 0; i < 50; ++i) learner->update(*sample);
  for (auto _ : state) {
    if constexpr (P == Part::CriticGradients) {
      benchmark::DoNotOptimize(learner->critic_gradients(*sample));
    } else if constexpr (P == Part::CriticStep) {
      benchmark::DoNotOptimize(learner->update_critics(*sample));
    } else if constexpr (P == Part::ActorGradients) {
      benchmark::DoNotOptimize(learner->actor_gradients(*sample));
    } else {
      benchmark::DoNotOptimize(learner->update_actor_and_alpha(*sample));
    }
    benchmark::ClobberMemory();
  }
  const double a = actor_forward_flop(Hidden, Batch), c = critic_forward_flop(Hidden, Batch);
  // Critic step: next actions (A), targets (2C), critics forward (2C) and full backward (4C).
  // Actor step: actor forward (A), critics forward (2C) and input gradient only (2C), actor
  // backward (2A).
  const bool critic = P == Part::CriticGradients || P == Part::CriticStep;
  set_flop_counters(state, critic ? a + 8.0 * c : 3.0 * a + 4.0 * c);
  set_step_counters(state, *learner);
}

// The update's normal draws (two batches of act x batch), as the learner makes them
// (Rng::fill_normal), and one normal() call at a time for comparison: the same bits.
template <int Batch, bool Fill>
void BM_NoiseDraws(benchmark::State& state) {
  ccge::Rng rng(5);
  std::array<float, Batch * kAct> noise{};
  for (auto _ : state) {
    for (int k = 0; k < 2; ++k) {
      if constexpr (Fill) {
        rng.fill_normal(noise.data(), Batch * kAct);
      } else {
        for (float& x : noise) x = rng.normal();
      }
      benchmark::DoNotOptimize(noise.data());
      benchmark::ClobberMemory();
    }
  }
}

// Single passes of the learner's networks, and one AMSGrad-AdamW step on a critic.
// CriticInputGradient: every input's gradient; CriticActionGradient: the last kAct inputs'
// only (backward_input_tail, what the actor step does), against it in the same run.
enum class Pass {
  CriticForward,
  CriticBackward,
  CriticInputGradient,
  CriticActionGradient,
  ActorForward,
  ActorBackward
};

template <int Hidden, int Batch, Pass P>
void BM_NetworkPass(benchmark::State& state) {
  using L = Learner<Hidden, Batch>;
  constexpr bool kCritic = P != Pass::ActorForward && P != Pass::ActorBackward;
  using Net = std::conditional_t<kCritic, typename L::Critic, typename L::Actor>;
  struct Setup {
    Net net;
    typename Net::Gradient grad;
    typename Net::template Workspace<Batch> ws;
    typename Net::template OutputBatch<Batch> d_out;
  };
  auto s = std::make_unique<Setup>();
  ccge::Rng rng(6);
  s->net.init(rng);
  for (int i = 0; i < s->ws.input().size(); ++i) s->ws.input().data()[i] = rng.normal();
  for (int i = 0; i < s->d_out.size(); ++i) s->d_out.data()[i] = 1e-3f * rng.normal();
  s->net.forward(s->ws);
  for (auto _ : state) {
    if constexpr (P == Pass::CriticForward || P == Pass::ActorForward) {
      s->net.forward(s->ws);
    } else if constexpr (P == Pass::CriticInputGradient) {
      s->net.backward(s->ws, s->d_out, nullptr, {.input_gradient = true});
    } else if constexpr (P == Pass::CriticActionGradient) {
      s->net.template backward_input_tail<kAct>(s->ws, s->d_out);
    } else {
      s->net.backward(s->ws, s->d_out, &s->grad);
    }
    benchmark::ClobberMemory();
  }
  const double fwd =
      kCritic ? critic_forward_flop(Hidden, Batch) : actor_forward_flop(Hidden, Batch);
  // Counted as done: the input gradient alone is one forward's worth (the action gradient:
  // with the first layer's kAct rows only); the parameter backward is dW of every layer (one
  // forward) plus dX of every layer but the first.
  const double first_layer = 2.0 * Batch * Net::kInputs * Hidden;
  const bool params = P == Pass::CriticBackward || P == Pass::ActorBackward;
  const double action_rows = 2.0 * Batch * kAct * Hidden;
  set_flop_counters(
      state, params ? 2.0 * fwd - first_layer
                    : (P == Pass::CriticActionGradient ? fwd - first_layer + action_rows : fwd));
}

template <int Hidden>
void BM_CriticAdamW(benchmark::State& state) {
  using Critic = typename Learner<Hidden, 1>::Critic;
  using Opt = typename Learner<Hidden, 1>::CriticOptimizer;
  struct Setup {
    Critic net;
    typename Critic::Gradient grad;
    Opt opt;
  };
  auto s = std::make_unique<Setup>();
  ccge::Rng rng(8);
  s->net.init(rng);
  s->opt.set_config(ccge::optim::AdamConfig::adamw(4e-4f, 0.01f));
  for (int i = 0; i < Critic::kParams; ++i) s->grad.data()[i] = 1e-3f * rng.normal();
  for (auto _ : state) {
    s->opt.step(s->net.data(), s->grad.data());
    benchmark::ClobberMemory();
  }
  state.counters["params"] = Critic::kParams;
}

#define CCGE_LEARNER_PARTS(H, B)                                                                  \
  BENCHMARK(BM_LearnerPart<H, B, Part::CriticGradients>)                                          \
      ->Name("LearnerPart/H" #H "/Batch" #B "/CriticGradients");                                  \
  BENCHMARK(BM_LearnerPart<H, B, Part::CriticStep>)                                               \
      ->Name("LearnerPart/H" #H "/Batch" #B "/CriticStep");                                       \
  BENCHMARK(BM_LearnerPart<H, B, Part::ActorGradients>)                                           \
      ->Name("LearnerPart/H" #H "/Batch" #B "/ActorGradients");                                   \
  BENCHMARK(BM_LearnerPart<H, B, Part::ActorStep>)                                                \
      ->Name("LearnerPart/H" #H "/Batch" #B "/ActorAlphaStep");                                   \
  BENCHMARK(BM_NetworkPass<H, B, Pass::CriticForward>)                                            \
      ->Name("LearnerPart/H" #H "/Batch" #B "/CriticForward");                                    \
  BENCHMARK(BM_NetworkPass<H, B, Pass::CriticBackward>)                                           \
      ->Name("LearnerPart/H" #H "/Batch" #B "/CriticBackwardParams");                             \
  BENCHMARK(BM_NetworkPass<H, B, Pass::CriticInputGradient>)                                      \
      ->Name("LearnerPart/H" #H "/Batch" #B "/CriticBackwardInput");                              \
  BENCHMARK(BM_NetworkPass<H, B, Pass::CriticActionGradient>)                                     \
      ->Name("LearnerPart/H" #H "/Batch" #B "/CriticBackwardAction");                             \
  BENCHMARK(BM_NetworkPass<H, B, Pass::ActorForward>)                                             \
      ->Name("LearnerPart/H" #H "/Batch" #B "/ActorForward");                                     \
  BENCHMARK(BM_NetworkPass<H, B, Pass::ActorBackward>)                                            \
      ->Name("LearnerPart/H" #H "/Batch" #B "/ActorBackwardParams");                              \
  BENCHMARK(BM_NoiseDraws<B, true>)->Name("LearnerPart/H" #H "/Batch" #B "/NoiseDraws");          \
  BENCHMARK(BM_NoiseDraws<B, false>)->Name("LearnerPart/H" #H "/Batch" #B "/NoiseDrawsOneByOne"); \
  BENCHMARK(BM_CriticAdamW<H>)->Name("LearnerPart/H" #H "/Batch" #B "/CriticAdamW")

CCGE_LEARNER_PARTS(64, 64);
CCGE_LEARNER_PARTS(256, 256);

// The update of the Pendulum run below (obs 3, act 1, 64x2, batch 100), alone.
void BM_PendulumUpdate(benchmark::State& state) {
  using L = ccge::rl::Learner<float, 3, 1, 64, 100>;
  auto learner = std::make_unique<L>(learner_config(OracleUse::Off));
  auto sample = std::make_unique<L::Sample>();
  ccge::Rng rng(3);
  fill_sample(*sample, rng);
  for (auto _ : state) {
    learner->update(*sample);
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, update_flop(64, 100, OracleUse::Off, 3, 1));
  set_step_counters(state, *learner);
}
BENCHMARK(BM_PendulumUpdate)->Name("LearnerUpdate/SAC/Pendulum-3-1/H64/Batch100");

// Pieces of act(): a critic forward at batch 1 and 2 (decide_one runs each critic on the pair
// (s, a), (s, a_o) as one batch of 2), and decide_one itself.
template <int Hidden, int Batch>
void BM_CriticSmallBatch(benchmark::State& state) {
  using Critic = typename Learner<Hidden, 64>::Critic;
  struct Setup {
    Critic net;
    typename Critic::template Workspace<Batch> ws;
  };
  auto s = std::make_unique<Setup>();
  ccge::Rng rng(12);
  s->net.init(rng);
  for (int i = 0; i < s->ws.input().size(); ++i) s->ws.input().data()[i] = rng.normal();
  for (auto _ : state) {
    s->net.forward(s->ws);
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, critic_forward_flop(Hidden, Batch));
}

template <int Hidden>
void BM_DecideOne(benchmark::State& state) {
  using L = Learner<Hidden, 64>;
  auto learner = std::make_unique<L>(learner_config(OracleUse::Both));
  ccge::Rng rng(13);
  std::array<float, kObs> obs{};
  std::array<float, kAct> policy{}, oracle{};
  for (float& x : obs) x = rng.normal();
  for (float& x : policy) x = rng.uniform(-0.9f, 0.9f);
  for (float& x : oracle) x = rng.uniform(-0.9f, 0.9f);
  for (auto _ : state) {
    auto g = learner->decide_one(obs.data(), policy.data(), oracle.data());
    benchmark::DoNotOptimize(g);
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, 2.0 * critic_forward_flop(Hidden, 2));
}

BENCHMARK(BM_CriticSmallBatch<64, 1>)->Name("ActPart/H64/CriticForwardBatch1");
BENCHMARK(BM_CriticSmallBatch<64, 2>)->Name("ActPart/H64/CriticForwardBatch2");
BENCHMARK(BM_DecideOne<64>)->Name("ActPart/H64/DecideOne");
BENCHMARK(BM_CriticSmallBatch<256, 1>)->Name("ActPart/H256/CriticForwardBatch1");
BENCHMARK(BM_CriticSmallBatch<256, 2>)->Name("ActPart/H256/CriticForwardBatch2");
BENCHMARK(BM_DecideOne<256>)->Name("ActPart/H256/DecideOne");

// ---------------------------------------------------------------------------------------------
// 2. The rollout decision.

template <int Hidden, OracleUse Mode, bool Deterministic>
void BM_Act(benchmark::State& state) {
  using L = Learner<Hidden, 64>;
  auto learner = std::make_unique<L>(learner_config(Mode));
  ccge::Rng rng(9);
  std::array<float, kObs> obs{};
  std::array<float, kAct> oracle{};
  for (float& x : obs) x = rng.normal();
  for (float& x : oracle) x = rng.uniform(-0.9f, 0.9f);
  for (auto _ : state) {
    if constexpr (Deterministic) {
      auto a = learner->act_deterministic(obs.data());
      benchmark::DoNotOptimize(a);
    } else {
      auto d = learner->act(obs.data(), oracle.data());
      benchmark::DoNotOptimize(d);
    }
    // The next observation depends on nothing measured: vary it cheaply.
    obs[0] += 1e-6f;
    benchmark::ClobberMemory();
  }
  if constexpr (!Deterministic) {
    const auto& st = learner->stats();
    state.counters["oracle_fraction"] =
        static_cast<double>(st.oracle_decisions) /
        static_cast<double>(std::max<std::uint64_t>(1, st.decisions));
  }
  // act(): actor batch-1 forward, plus (CCGE) both critics on the pair (s, a), (s, a_o).
  const double flop =
      actor_forward_flop(Hidden, 1) +
      (Mode == OracleUse::Both && !Deterministic ? 2.0 * critic_forward_flop(Hidden, 2) : 0.0);
  set_flop_counters(state, flop);
}

BENCHMARK(BM_Act<64, OracleUse::Both, false>)->Name("LearnerAct/CCGE/H64");
BENCHMARK(BM_Act<64, OracleUse::Off, false>)->Name("LearnerAct/SAC/H64");
BENCHMARK(BM_Act<64, OracleUse::Both, true>)->Name("LearnerActDeterministic/H64");
BENCHMARK(BM_Act<256, OracleUse::Both, false>)->Name("LearnerAct/CCGE/H256");
BENCHMARK(BM_Act<256, OracleUse::Off, false>)->Name("LearnerAct/SAC/H256");
BENCHMARK(BM_Act<256, OracleUse::Both, true>)->Name("LearnerActDeterministic/H256");

// ---------------------------------------------------------------------------------------------
// 3. The replay store (the QuadX sizes: 26 observations, 4 actions, 300 k transitions, 74 MB).

using Replay = ccge::rl::ReplayBuffer<float, 26, 4, 300000>;

struct Transition {
  Replay::Observation obs{}, next_obs{};
  Replay::Action action{}, oracle{};
};

Transition random_transition(ccge::Rng& rng) {
  Transition t;
  for (float& x : t.obs) x = rng.normal();
  for (float& x : t.next_obs) x = rng.normal();
  for (float& x : t.action) x = rng.uniform(-1.0f, 1.0f);
  for (float& x : t.oracle) x = rng.uniform(-1.0f, 1.0f);
  return t;
}

void BM_ReplayInsert(benchmark::State& state) {
  auto replay = std::make_unique<Replay>();
  ccge::Rng rng(10);
  Transition t = random_transition(rng);
  std::uint32_t k = 0;
  for (auto _ : state) {
    t.obs[0] = static_cast<float>(k & 1023u);
    const bool ok =
        replay->insert(t.obs, t.action, t.oracle, -0.1f, t.next_obs, (k & 255u) == 0, false);
    benchmark::DoNotOptimize(ok);
    ++k;
  }
  state.counters["stored"] = replay->size();
}

template <int Batch>
void BM_ReplaySample(benchmark::State& state) {
  auto replay = std::make_unique<Replay>();
  auto sample = std::make_unique<Replay::Sample<Batch>>();
  ccge::Rng rng(11);
  for (int i = 0; i < Replay::kCapacity; ++i) {
    const Transition t = random_transition(rng);
    replay->insert(t.obs, t.action, t.oracle, -0.1f, t.next_obs, (i & 255) == 0, false);
  }
  for (auto _ : state) {
    replay->sample(rng, *sample);
    benchmark::ClobberMemory();
  }
  state.counters["stored"] = replay->size();
  state.counters["transitions_per_s"] =
      benchmark::Counter(Batch, benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_ReplayInsert)->Name("Replay/Insert/26-4-300k");
BENCHMARK(BM_ReplaySample<64>)->Name("Replay/Sample/26-4-300k/Batch64");
BENCHMARK(BM_ReplaySample<256>)->Name("Replay/Sample/26-4-300k/Batch256");

// ---------------------------------------------------------------------------------------------
// 4. End to end: SAC on Pendulum-v1, 10 k environment steps, batch 100, 64x2 networks, updates
// from 1 000 stored transitions on (9 001 updates). Manual time: one run per iteration, from
// the first step to the last, in thread CPU time (as every other figure here; on a quiet
// machine it equals the wall time, reported as wall_s). Building the learner and the loop is
// not timed.

void BM_PendulumSac10k(benchmark::State& state) {
  using L = ccge::rl::Learner<float, 3, 1, 64, 100>;
  using Loop = ccge::rl::TrainingLoop<ccge::sim::Pendulum, ccge::rl::NoOracle<1>, L, 10000>;
  constexpr int kSteps = 10000;
  double last_return = 0.0, updates = 0.0, rejected = 0.0, wall = 0.0;
  for (auto _ : state) {
    ccge::sim::Pendulum env;
    ccge::rl::NoOracle<1> oracle;
    // The Pendulum settings of `ccge train` and tests/test_learning.cpp.
    ccge::rl::LearnerConfig lc;
    lc.oracle = OracleUse::Off;
    lc.actor_lr = lc.critic_lr = 1e-3f;
    lc.alpha_lr = 3e-4f;
    lc.tau = 0.005f;
    auto learner = std::make_unique<L>(lc);
    ccge::rl::TrainingConfig tc;
    tc.learning_starts = 1000;
    auto loop = std::make_unique<Loop>(env, oracle, *learner, tc);
    const auto w0 = std::chrono::steady_clock::now();
    const double t0 = ccge::bench::thread_cpu_seconds();
    for (int i = 0; i < kSteps; ++i) loop->step();
    const double t1 = ccge::bench::thread_cpu_seconds();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    state.SetIterationTime(t1 - t0);
    last_return = loop->last_episode().ret;
    updates = static_cast<double>(learner->stats().updates);
    rejected = static_cast<double>(learner->stats().rejected_critic_steps +
                                   learner->stats().rejected_actor_steps);
  }
  const double peak = reference_peak();
  state.counters["peak_gflops"] = peak;
  state.counters["updates"] = updates;
  state.counters["wall_s"] = benchmark::Counter(wall, benchmark::Counter::kAvgIterations);
  state.counters["rejected_steps"] = rejected;
  state.counters["last_return"] = last_return;  // a sanity figure, not a learning benchmark
  // The peer's 2.2 s on a 116 GFLOP/s Zen 4 core, scaled to this run's peak.
  state.counters["peer_s_at_this_peak"] = 2.2 * 116.0 / peak;
}

BENCHMARK(BM_PendulumSac10k)
    ->Name("EndToEnd/PendulumSAC/10kSteps/H64/Batch100")
    ->UseManualTime()
    ->Unit(benchmark::kSecond)
    ->Iterations(3);

}  // namespace

int main(int argc, char** argv) { return ccge::bench::run_calibrated_benchmarks(argc, argv); }
