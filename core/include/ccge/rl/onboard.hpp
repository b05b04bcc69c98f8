// Training on a controller whose environment is outside it (a simulator over a link, or the
// vehicle itself): the two halves of TrainingLoop (training.hpp) without the environment.
//
//   OnboardControl<Obs, Act, Hidden, Critics, Oracle, QueueCapacity>     the control side
//   OnboardLearning<Learner, Slots, QueueCapacity>                        the learner side
//
// The control side is told, each step, the outcome of its previous action (reward, terminated,
// truncated) and the observation it led to, or the first observation of an episode; it answers
// with the next action. Per training step, in TrainingLoop::act_and_step's order:
//   pick up the newest parameters from the snapshot (never waits)
//   complete the previous transition (s, a, a_o, r, s', terminated, truncated) and hand it to
//   the learner through the SPSC queue (a full queue drops it, counted)
//   unless the episode ended: a_o = oracle(s') (reset at an episode start), then the warm-up's
//   uniform action for the first random_steps actions, else the CCGE decision
//   (RolloutPolicy::act: the policy's sample, or a_o when the decision defers)
// Evaluation steps fly the deterministic policy (tanh of the mean) and touch neither the
// oracle, nor the transition being formed, nor the warm-up count: a training episode can be
// interrupted by evaluation episodes and go on after them, as in `ccge train`.
//
// The learner side takes transitions out of the queue into a CompactReplay and runs updates
// on uniform batches once learning_starts transitions are held, publishing the rollout
// parameters (actor, critics, uncertainty offsets) after each update, version = update count.
//
// The halves touch disjoint state (the queue and the snapshot are wait-free single-producer
// single-consumer: ccge/runtime), so the control side can run in an interrupt and the learner
// in the main loop of one core, or on two cores. Run in lockstep (one step, then its
// transition and its updates_per_step updates, then the next step) the pair computes exactly
// what TrainingLoop computes when its control half acts with a RolloutPolicy seeded like this
// one (acting stream acting_seed, warm-up stream acting_seed ^ kWarmUpStreamMix, as
// ccge_host's two-core runtime does) and copies the learner's parameters into it after every
// step: tests/test_onboard.cpp checks it bit for bit.
//
// Freestanding; nothing allocates. Both objects are large (the control side holds a rollout
// copy of the networks, the learner side the learner and the replay): static storage.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "ccge/rl/compact_replay.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/rollout_policy.hpp"
#include "ccge/rl/training.hpp"
#include "ccge/rng.hpp"
#include "ccge/runtime/snapshot.hpp"
#include "ccge/runtime/spsc_queue.hpp"

namespace ccge::rl {

// The warm-up stream's seed is the acting seed mixed with this (ccge_host's two-core runtime).
inline constexpr std::uint64_t kWarmUpStreamMix = 0xA5A5A5A5A5A5A5A5ULL;

// What crosses from the control side to the learner side.
template <int ObsSize, int ActSize>
struct OnboardTransition {
  std::array<float, ObsSize> observation, next_observation;
  std::array<float, ActSize> action, oracle_action;
  float reward;
  std::uint32_t step;  // the step number of observation (next_observation is step + 1's)
  bool terminated, truncated;
};

// One step as the control side is told it.
struct OnboardStep {
  std::uint32_t step = 0;  // training: consecutive within a run; evaluation: anything
  bool episode_start = false;
  bool terminated = false;  // the previous action ended the episode
  bool truncated = false;
  bool evaluate = false;
  float reward = 0.0f;  // of the previous action
  const float* observation = nullptr;
};

template <int ActSize>
struct OnboardAction {
  std::array<float, ActSize> action{};
  bool acted = false;            // false: the step ended an episode, no action is needed
  bool followed_oracle = false;  // the CCGE decision executed the oracle's action
  bool random = false;           // a warm-up step's uniform action
  bool rejected_observation = false;
  bool transition_sent = false;     // a transition was handed to the learner
  bool transition_dropped = false;  // ... or dropped because the queue was full
};

struct OnboardControlCounts {
  std::uint64_t steps = 0, training_steps = 0, eval_steps = 0;
  std::uint64_t actions = 0;  // training actions (the warm-up counts these)
  std::uint64_t transitions_sent = 0, transitions_dropped = 0;
  std::uint64_t discontinuities = 0;  // training steps that did not follow the previous one
  std::uint64_t pickups = 0, corrupt_pickups = 0;
  std::uint64_t params_version = 0;  // learner updates in the parameters acted with
};

template <int ObsSize, int ActSize, int Hidden, int Critics, typename OracleT,
          std::size_t QueueCapacity>
class OnboardControl {
 public:
  using Policy = RolloutPolicy<float, ObsSize, ActSize, Hidden, Critics>;
  using Transition = OnboardTransition<ObsSize, ActSize>;
  using Queue = runtime::SpscQueue<Transition, QueueCapacity>;
  using ParamSnapshot = runtime::Snapshot<Policy::kParams>;
  using Action = OnboardAction<ActSize>;
  static constexpr int kObs = ObsSize;
  static constexpr int kAct = ActSize;

  OnboardControl(OracleT& oracle, Queue& queue, ParamSnapshot& snapshot) noexcept
      : oracle_(oracle), queue_(queue), snapshot_(snapshot) {}
  OnboardControl(const OnboardControl&) = delete;
  OnboardControl& operator=(const OnboardControl&) = delete;

  // Before the first step (and only while no step runs): the learner's settings, its
  // initial rollout parameters (Learner::export_rollout_parameters) and the acting seed.
  void reset(const LearnerConfig& learner, const TrainingConfig& training,
             std::uint64_t acting_seed, const float* initial_parameters) noexcept {
    policy_.configure({learner.uncertainty, learner.lambda, learner.q_epsilon},
                      uses_guidance(learner.oracle));
    policy_.rng().seed(acting_seed);
    random_actions_.seed(acting_seed ^ kWarmUpStreamMix);
    policy_.import_parameters(initial_parameters);
    random_steps_ =
        training.random_steps < 0 ? 0 : static_cast<std::uint64_t>(training.random_steps);
    counts_ = {};
    have_pending_ = false;
    oracle_.reset();
  }

  Action step(const OnboardStep& s) noexcept {
    ++counts_.steps;
    pick_up();
    Action out;
    if (s.evaluate) {
      ++counts_.eval_steps;
      if (s.terminated || s.truncated) return out;
      const auto a = policy_.act_deterministic(s.observation);
      out.action = a;
      out.acted = true;
      out.rejected_observation = !optim::all_finite<ObsSize>(s.observation);
      return out;
    }
    ++counts_.training_steps;
    if (s.episode_start) {
      have_pending_ = false;
      oracle_.reset();
    } else if (have_pending_ && s.step == pending_step_ + 1) {
      send(s, out);
    } else {
      ++counts_.discontinuities;
      have_pending_ = false;
    }
    if (s.terminated || s.truncated) {
      have_pending_ = false;
      return out;
    }
    const std::array<float, ActSize> oracle_action = oracle_.step(s.observation);
    if (counts_.actions < random_steps_) {
      for (float& a : out.action) a = random_actions_.uniform(-1.0f, 1.0f);
      out.random = true;
    } else {
      const auto d = policy_.act(s.observation, oracle_action.data());
      out.action = d.action;
      out.followed_oracle = d.followed_oracle;
      out.rejected_observation = !optim::all_finite<ObsSize>(s.observation);
    }
    out.acted = true;
    ++counts_.actions;
    for (int i = 0; i < ObsSize; ++i)
      pending_.observation[static_cast<std::size_t>(i)] = s.observation[i];
    pending_.action = out.action;
    pending_.oracle_action = oracle_action;
    pending_step_ = s.step;
    have_pending_ = true;
    return out;
  }

  // Takes the newest publication into the acting policy, if one is waiting (step() does it).
  runtime::PollResult pick_up() noexcept {
    const runtime::PollResult p =
        snapshot_.poll([this](const float* data, std::size_t) { policy_.import_parameters(data); });
    if (p.status == runtime::PollStatus::Updated) ++counts_.pickups;
    if (p.status == runtime::PollStatus::Corrupt) ++counts_.corrupt_pickups;
    counts_.params_version = p.version;
    return p;
  }

  const OnboardControlCounts& counts() const noexcept { return counts_; }
  const RolloutCounts& policy_counts() const noexcept { return policy_.counts(); }
  Policy& policy() noexcept { return policy_; }
  const Policy& policy() const noexcept { return policy_; }
  Queue& queue() noexcept { return queue_; }

 private:
  // The transition (s, a, a_o) of the last training action, completed by the next training
  // step.
  struct Pending {
    std::array<float, ObsSize> observation{};
    std::array<float, ActSize> action{}, oracle_action{};
  };

  void send(const OnboardStep& s, Action& out) noexcept {
    Transition t;
    t.observation = pending_.observation;
    for (int i = 0; i < ObsSize; ++i)
      t.next_observation[static_cast<std::size_t>(i)] = s.observation[i];
    t.action = pending_.action;
    t.oracle_action = pending_.oracle_action;
    t.reward = s.reward;
    t.step = pending_step_;
    t.terminated = s.terminated;
    t.truncated = s.truncated;
    if (queue_.try_push(t)) {
      ++counts_.transitions_sent;
      out.transition_sent = true;
    } else {
      ++counts_.transitions_dropped;
      out.transition_dropped = true;
    }
  }

  OracleT& oracle_;
  Queue& queue_;
  ParamSnapshot& snapshot_;
  Policy policy_;
  Rng random_actions_;
  std::uint64_t random_steps_ = 0;
  Pending pending_;
  bool have_pending_ = false;
  std::uint32_t pending_step_ = 0;
  OnboardControlCounts counts_{};
};

struct OnboardLearningCounts {
  std::uint32_t transitions = 0;  // taken out of the queue
  std::uint32_t updates = 0;
  std::uint32_t publications = 0;
  std::uint32_t version = 0;  // of the newest publication
};

template <typename LearnerT, int Slots, std::size_t QueueCapacity>
class OnboardLearning {
 public:
  static constexpr int kObs = LearnerT::kObs;
  static constexpr int kAct = LearnerT::kAct;
  using Replay = CompactReplay<float, kObs, kAct, Slots>;
  using Transition = OnboardTransition<kObs, kAct>;
  using Queue = runtime::SpscQueue<Transition, QueueCapacity>;
  using ParamSnapshot = runtime::Snapshot<LearnerT::kRolloutParams>;

  OnboardLearning(Queue& queue, ParamSnapshot& snapshot) noexcept
      : queue_(queue), snapshot_(snapshot) {}
  OnboardLearning(const OnboardLearning&) = delete;
  OnboardLearning& operator=(const OnboardLearning&) = delete;

  // A fresh learner from learner.seed, an empty replay, the sampling stream from
  // training.sample_seed. Validate both configurations first (error()).
  void reset(const LearnerConfig& learner, const TrainingConfig& training) noexcept {
    learner_.reset(learner);
    training_ = training;
    replay_.clear();
    rng_.seed(training.sample_seed);
    counts_updates_.store(0, std::memory_order_relaxed);
    counts_transitions_.store(0, std::memory_order_relaxed);
    counts_publications_.store(0, std::memory_order_relaxed);
  }

  // Takes one transition out of the queue into the replay. False when the queue is empty.
  bool take_one() noexcept {
    return take_one([](const Transition&) {});
  }
  // Takes everything waiting; returns how many.
  std::size_t drain() noexcept {
    return drain([](const Transition&) {});
  }
  // The same, calling inspect(transition) before each is stored (to check or log it).
  template <typename Inspect>
  bool take_one(Inspect&& inspect) noexcept {
    return queue_.consume(
               [&](const Transition& t) {
                 inspect(t);
                 store(t);
               },
               1) == 1;
  }
  template <typename Inspect>
  std::size_t drain(Inspect&& inspect) noexcept {
    return queue_.consume([&](const Transition& t) {
      inspect(t);
      store(t);
    });
  }
  bool ready() const noexcept { return replay_.size() >= training_.learning_starts; }

  // One update on a uniform batch, then its publication. Call when ready().
  void update_once() noexcept {
    replay_.sample(rng_, sample_);
    learner_.update(sample_);
    const std::uint32_t u = counts_updates_.load(std::memory_order_relaxed) + 1;
    counts_updates_.store(u, std::memory_order_relaxed);
    publish();
  }

  // Lockstep: one transition, then its updates_per_step updates once ready. Returns whether
  // a transition was there.
  bool run_locked() noexcept {
    if (!take_one()) return false;
    if (ready())
      for (int u = 0; u < training_.updates_per_step; ++u) update_once();
    return true;
  }

  // The learner's current rollout parameters, published (version: the update count, so only
  // after an update: the reader refuses a version that does not increase).
  void publish() noexcept {
    const std::uint32_t v = counts_updates_.load(std::memory_order_relaxed);
    snapshot_.publish(v, 0, [this](float* dst) { learner_.export_rollout_parameters(dst); });
    counts_publications_.store(counts_publications_.load(std::memory_order_relaxed) + 1,
                               std::memory_order_relaxed);
  }

  // Counters as one-word atomics: readable from the control side (an interrupt, another core)
  // while the learner runs, never torn.
  OnboardLearningCounts counts() const noexcept {
    OnboardLearningCounts c;
    c.transitions = counts_transitions_.load(std::memory_order_relaxed);
    c.updates = counts_updates_.load(std::memory_order_relaxed);
    c.publications = counts_publications_.load(std::memory_order_relaxed);
    c.version = c.updates;
    return c;
  }

  LearnerT& learner() noexcept { return learner_; }
  const LearnerT& learner() const noexcept { return learner_; }
  const Replay& replay() const noexcept { return replay_; }
  const TrainingConfig& training() const noexcept { return training_; }

 private:
  void store(const Transition& t) noexcept {
    replay_.insert(t.observation, t.action, t.oracle_action, t.reward, t.next_observation,
                   t.terminated, t.truncated);
    counts_transitions_.store(counts_transitions_.load(std::memory_order_relaxed) + 1,
                              std::memory_order_relaxed);
  }

  Queue& queue_;
  ParamSnapshot& snapshot_;
  LearnerT learner_;
  Replay replay_;
  typename LearnerT::Sample sample_;
  Rng rng_;
  TrainingConfig training_{};
  std::atomic<std::uint32_t> counts_updates_{0};
  std::atomic<std::uint32_t> counts_transitions_{0};
  std::atomic<std::uint32_t> counts_publications_{0};
};

}  // namespace ccge::rl
