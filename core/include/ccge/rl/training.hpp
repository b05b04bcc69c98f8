// The training loop of Algorithm 1, one environment step at a time:
//   oracle action a_o = oracle(s)         (stepped every step, whichever policy acts)
//   decision          = learner.act(s, a_o)  (the policy's sample, or a_o when CCGE defers)
//   s', r             = env.step(a)
//   replay            <- (s, a, a_o, r, s', terminated, truncated)
//   updates           = updates_per_step learner updates on uniform batches, once the store
//                       holds learning_starts transitions
// Episodes are reset with seed = mix(env_seed, episode index), so a run is a pure function of
// its seeds. Env is any task with reset(seed) -> observation and step(action) -> result
// {observation, reward, terminated, truncated} (ccge_sim's tasks and Pendulum); Oracle follows
// ccge::control::Oracle (use NoOracle for plain SAC).
//
// The baselines that use the oracle otherwise than CCGE's decision are roll-ins of this loop
// (ScheduleConfig; the learner then trains as SAC, or with AWAC's actor loss):
//   JSRL-random (Uchendu et al. 2022)   episode e: the oracle acts its first h_e steps, then
//                                       the policy; h_e ~ U{0, ..., H}
//   AWAC (Nair et al. 2020)             the oracle acts the run's first N steps (the
//                                       demonstrations, stored as any transition); after the
//                                       N-th, P epochs of floor(P N / B) updates in all on the
//                                       store, then online learning as usual
// h_e = counter_draw(mix(env_seed ^ kJumpStartStream, 0), e) modulo H + 1 (replay.hpp): a
// function of the seeds and the episode index, like the episode's own seed, so no stream is
// drawn from (with or without a roll-in), the two halves below share none, and a checkpoint
// needs no state for it. Roll-in steps count in the acting policy's statistics as decisions
// that executed the oracle's action (Learner::count_roll_in_step).
//
// The loop owns the replay store and the sampled batch: it is large, so the caller keeps it in
// static storage or allocates it once at start-up. Nothing allocates in step().
#pragma once

#include <array>
#include <cstdint>

#include "ccge/bytes.hpp"
#include "ccge/fields.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/replay.hpp"
#include "ccge/rng.hpp"

namespace ccge::rl {

// The oracle of plain SAC: none (its "action" is never used).
template <int ActSize>
struct NoOracle {
  void reset() noexcept {}
  std::array<float, ActSize> step(const float*) noexcept { return {}; }
};

// Who acts besides the learner's own decision.
enum class RollIn : std::uint8_t {
  None,            // the learner acts (CCGE, SAC)
  JumpStart,       // JSRL-random: the oracle acts the first h_e ~ U{0..H} steps of episode e
  Demonstrations,  // AWAC: the oracle acts the first N steps; then the pre-training updates
};

struct TrainingConfig {
  int learning_starts = 1000;  // transitions stored before the first update (>= 1)
  int updates_per_step = 1;    // learner updates per environment step (>= 0)
  int random_steps = 0;        // first steps act uniformly at random (SAC warm-up)
  std::uint64_t env_seed = 1;  // episode e starts from reset(mix(env_seed, e))
  std::uint64_t sample_seed = 2;

  // The name of the first field outside its range, or null.
  constexpr const char* error() const noexcept;
};

// The fields of TrainingConfig (ccge/fields.hpp), in file order: only ever appended.
template <typename C, typename F>
requires std::is_same_v<std::remove_const_t<C>, TrainingConfig>
constexpr void for_each_field(C& c, F&& f) {
  using Int = FieldRef<C, int>;
  using U64 = FieldRef<C, std::uint64_t>;
  constexpr int kIntMax = 2147483647;
  f(Number<Int>{"learning_starts", "transitions stored before the first update", c.learning_starts,
                1, kIntMax});
  f(Number<Int>{"updates_per_step", "learner updates per environment step", c.updates_per_step, 0,
                1000});
  f(Number<Int>{"random_steps", "first steps act uniformly at random", c.random_steps, 0, kIntMax});
  f(Seed<U64>{"env_seed", "base of the training episodes' seeds", c.env_seed});
  f(Seed<U64>{"sample_seed", "seed of the replay sampling", c.sample_seed});
}

// Defined after the field list: clang instantiates the constexpr first_invalid_field at
// its first use, where the list must already be declared.
constexpr const char* TrainingConfig::error() const noexcept { return first_invalid_field(*this); }

// The loop's settings beyond TrainingConfig: the baselines' roll-ins and the replay store's
// policy. Its own field list, visited at the end of `ccge train`'s run settings (where
// TrainingConfig's list sits inside that list), so that each list only grows at its end.
struct ScheduleConfig {
  RollIn roll_in = RollIn::None;  // the algorithm's choice (not a field: `ccge train --algo`)
  ReplayPolicy replay = ReplayPolicy::Ring;
  int jsrl_horizon = 0;              // H; 0: the environment's step limit (Env::max_steps())
  int awac_demonstrations = 100000;  // N (the CCGE paper's appendix)
  int awac_pretrain_epochs = 10;     // P (the same)

  constexpr const char* error() const noexcept;
};

template <typename C, typename F>
requires std::is_same_v<std::remove_const_t<C>, ScheduleConfig>
constexpr void for_each_field(C& c, F&& f) {
  using Int = FieldRef<C, int>;
  constexpr int kIntMax = 2147483647;
  f(Choice<FieldRef<C, ReplayPolicy>>{
      "replay",
      "the replay store when full: ring (the newest transitions) or reservoir (a uniform sample "
      "of all so far: global distribution matching)",
      c.replay, kReplayPolicyNames, 2});
  f(Number<Int>{"jsrl_horizon",
                "jsrl: the oracle acts the first h ~ U{0..H} steps of each episode (0: the task's "
                "episode step limit)",
                c.jsrl_horizon, 0, kIntMax});
  f(Number<Int>{"awac_demonstrations", "awac: oracle transitions collected before learning",
                c.awac_demonstrations, 1, kIntMax});
  f(Number<Int>{"awac_pretrain_epochs",
                "awac: epochs of updates on the demonstrations (an epoch: demonstrations / batch "
                "updates)",
                c.awac_pretrain_epochs, 0, 100000});
}

// Defined after the field list: clang instantiates the constexpr first_invalid_field at
// its first use, where the list must already be declared.
constexpr const char* ScheduleConfig::error() const noexcept { return first_invalid_field(*this); }

// The base of the JSRL roll-in lengths' draws, and of the reservoir's (mixed with a seed).
inline constexpr std::uint64_t kJumpStartStream = 0x4A53524C2D52414EULL;
inline constexpr std::uint64_t kReservoirStream = 0x5245534552564F49ULL;

struct EpisodeSummary {
  double ret = 0.0;  // undiscounted return
  int length = 0;
  int targets_reached = 0;  // tasks with targets; else 0
  bool terminated = false;
  bool truncated = false;
  bool crashed = false;
  int oracle_steps = 0;  // steps that executed the oracle's action
};

constexpr std::uint64_t episode_seed(std::uint64_t base, std::uint64_t episode) noexcept {
  std::uint64_t z = base * 0x9E3779B97F4A7C15ULL + episode + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

template <typename Env, typename OracleT, typename LearnerT, int Capacity>
class TrainingLoop {
 public:
  static constexpr int kObs = LearnerT::kObs;
  static constexpr int kAct = LearnerT::kAct;
  static_assert(Env::kObservationSize == kObs, "the learner's observation size differs");
  static_assert(Env::kActionSize == kAct, "the learner's action size differs");
  using Learner = LearnerT;
  using Replay = typename LearnerT::template Replay<Capacity>;
  using Action = std::array<float, kAct>;

  TrainingLoop(Env& env, OracleT& oracle, LearnerT& learner, const TrainingConfig& config,
               const ScheduleConfig& schedule = {}) noexcept
      : env_(env),
        oracle_(oracle),
        learner_(learner),
        config_(config),
        schedule_(schedule),
        config_error_(config.error() != nullptr ? config.error() : schedule.error()),
        rng_(config.sample_seed) {
    if (schedule_.roll_in == RollIn::JumpStart && schedule_.jsrl_horizon == 0) {
      if constexpr (requires { env.max_steps(); })
        schedule_.jsrl_horizon = env.max_steps();
      else if (config_error_ == nullptr)
        config_error_ = "jsrl_horizon (this environment has no step limit: give it)";
    }
    demonstrations_done_ = schedule_.roll_in != RollIn::Demonstrations;
    apply_replay_policy();
  }

  bool ok() const noexcept { return config_error_ == nullptr && learner_.ok(); }
  const char* config_error() const noexcept {
    return config_error_ != nullptr ? config_error_ : learner_.config_error();
  }
  const ScheduleConfig& schedule() const noexcept { return schedule_; }
  // JSRL: the oracle's steps at the start of episode e, h_e in [0, H].
  std::uint64_t jump_start_steps(std::uint64_t episode) const noexcept {
    const std::uint64_t h = static_cast<std::uint64_t>(schedule_.jsrl_horizon);
    return counter_draw(episode_seed(config_.env_seed ^ kJumpStartStream, 0), episode) % (h + 1);
  }

  // One environment step (starting an episode first if none is running) and its updates.
  // Returns true when the step ended an episode (see last_episode()).
  bool step() noexcept {
    Transition t;
    const bool ended = act_and_step(learner_, rng_, t);
    learn(t);
    return ended;
  }

  // --- The two halves of step(), for runtimes that run them on different threads or cores
  // (ccge_host/two_core_training.hpp). step() is act_and_step(learner, own stream) followed by
  // learn(); elsewhere the halves touch disjoint state: act_and_step the task, the oracle, the
  // acting policy and the episode counters; learn the replay store, the sampling stream and
  // the learner.

  struct Transition {
    std::array<float, kObs> obs, next_obs;
    Action action, oracle_action;
    float reward;
    bool terminated, truncated;
    bool last_demonstration;  // AWAC: the N-th step; storing it starts the pre-training
  };

  // The control half: the oracle, policy.act (policy: this loop's learner or a copy of it that
  // acts elsewhere), the environment step and the episode's bookkeeping; the transition goes
  // to out. random_actions draws the warm-up steps' uniform actions.
  template <typename ActingPolicy>
  bool act_and_step(ActingPolicy& policy, Rng& random_actions, Transition& out) noexcept {
    if (!in_episode_) begin_episode();
    const std::array<float, kAct> oracle_action = oracle_.step(obs_.data());
    Action action;
    bool followed = false;
    if (rolling_in()) {
      action = oracle_action;
      followed = true;
      if constexpr (requires { policy.count_roll_in_step(); }) policy.count_roll_in_step();
    } else if (env_steps_ < static_cast<std::uint64_t>(config_.random_steps)) {
      for (float& a : action) a = random_actions.uniform(-1.0f, 1.0f);
    } else {
      const auto d = policy.act(obs_.data(), oracle_action.data());
      action = d.action;
      followed = d.followed_oracle;
    }
    const auto r = env_.step(action);
    out.obs = obs_;
    out.next_obs = r.observation;
    out.action = action;
    out.oracle_action = oracle_action;
    out.reward = r.reward;
    out.terminated = r.terminated;
    out.truncated = r.truncated;
    obs_ = r.observation;
    ++env_steps_;
    out.last_demonstration =
        schedule_.roll_in == RollIn::Demonstrations &&
        env_steps_ == static_cast<std::uint64_t>(schedule_.awac_demonstrations);
    episode_.ret += static_cast<double>(r.reward);
    ++episode_.length;
    episode_.oracle_steps += followed ? 1 : 0;
    if constexpr (requires { r.info.targets_reached; }) {
      episode_.targets_reached = r.info.targets_reached;
      episode_.crashed = r.info.crashed || r.info.out_of_dome;
    }
    if (r.terminated || r.truncated) {
      episode_.terminated = r.terminated;
      episode_.truncated = r.truncated;
      last_episode_ = episode_;
      in_episode_ = false;
      ++episodes_;
      return true;
    }
    return false;
  }

  // The learning half: stores the transition, then runs updates_per_step updates once the
  // store holds learning_starts transitions (and, AWAC, the demonstrations are complete).
  void learn(const Transition& t) noexcept {
    store(t);
    if (ready_to_update())
      for (int u = 0; u < config_.updates_per_step; ++u) update_once();
  }
  // Stores the transition; the last demonstration's is followed by AWAC's pre-training.
  void store(const Transition& t) noexcept {
    replay_.insert(t.obs, t.action, t.oracle_action, t.reward, t.next_obs, t.terminated,
                   t.truncated);
    if (t.last_demonstration) pretrain();
  }
  bool ready_to_update() const noexcept {
    return demonstrations_done_ && replay_.size() >= config_.learning_starts;
  }
  // AWAC's pre-training updates on the store (of demonstrations alone): P epochs of N / B.
  std::uint64_t pretraining_updates() const noexcept {
    return static_cast<std::uint64_t>(schedule_.awac_pretrain_epochs) *
           static_cast<std::uint64_t>(schedule_.awac_demonstrations) /
           static_cast<std::uint64_t>(LearnerT::kBatch);
  }
  // One learner update on a uniform batch from the store.
  void update_once() noexcept {
    replay_.sample(rng_, sample_);
    learner_.update(sample_);
  }

  std::uint64_t env_steps() const noexcept { return env_steps_; }
  std::uint64_t episodes() const noexcept { return episodes_; }
  bool in_episode() const noexcept { return in_episode_; }
  const EpisodeSummary& last_episode() const noexcept { return last_episode_; }
  const Replay& replay() const noexcept { return replay_; }
  const TrainingConfig& config() const noexcept { return config_; }

  // Checkpointing at an episode boundary (in_episode() false): counters, the sampling stream,
  // and optionally the replay store. Resuming with the store reproduces the run exactly.
  static constexpr std::size_t state_bytes(bool with_replay) noexcept {
    return 8 + 4 * 8 + sizeof(Rng::State) + 4 + (with_replay ? Replay::kStateBytes : 0);
  }
  static constexpr char kMagic[8] = {'C', 'C', 'G', 'E', '-', 'L', 'O', 'P'};

  std::size_t save(std::uint8_t* out, std::size_t capacity, bool with_replay) const noexcept {
    if (in_episode_ || capacity < state_bytes(with_replay)) return 0;
    ByteWriter w(out, capacity);
    w.put_bytes(kMagic, 8);
    w.put(env_steps_);
    w.put(episodes_);
    w.put(config_.env_seed);
    w.put(config_.sample_seed);
    w.put(rng_.state());
    w.put(static_cast<std::uint32_t>(with_replay));
    if (with_replay) replay_.save(w);
    return w.overflow() ? 0 : w.size();
  }
  // The caller checks the enclosing file's checksum first. Returns false on a malformed blob;
  // the loop is then left as it was, except for a replay store that failed to read, which is
  // left empty.
  bool load(const std::uint8_t* data, std::size_t size) noexcept {
    ByteReader r(data, size);
    char magic[8];
    std::uint64_t env_steps = 0, episodes = 0, env_seed = 0, sample_seed = 0;
    Rng::State rs{};
    std::uint32_t with_replay = 0;
    if (!r.get_bytes(magic, 8)) return false;
    for (int i = 0; i < 8; ++i)
      if (magic[i] != kMagic[i]) return false;
    if (!(r.get(env_steps) && r.get(episodes) && r.get(env_seed) && r.get(sample_seed) &&
          r.get(rs) && r.get(with_replay)) ||
        with_replay > 1 || !Rng::reachable(rs))
      return false;
    if (with_replay != 0) {
      if (r.remaining() != Replay::kStateBytes || !replay_.load(r)) return false;
    } else {
      if (r.remaining() != 0) return false;
      replay_.clear();
    }
    env_steps_ = env_steps;
    episodes_ = episodes;
    config_.env_seed = env_seed;
    config_.sample_seed = sample_seed;
    rng_.set_state(rs);
    in_episode_ = false;
    // Checkpoints are taken after a step's learning half: past the N-th step, the pre-training
    // has run.
    demonstrations_done_ = schedule_.roll_in != RollIn::Demonstrations ||
                           env_steps_ >= static_cast<std::uint64_t>(schedule_.awac_demonstrations);
    apply_replay_policy();
    return true;
  }

 private:
  void begin_episode() noexcept {
    obs_ = env_.reset(episode_seed(config_.env_seed, episodes_));
    oracle_.reset();
    episode_ = {};
    in_episode_ = true;
    roll_in_steps_ = schedule_.roll_in == RollIn::JumpStart ? jump_start_steps(episodes_) : 0;
  }

  // Whether the oracle acts this step (the roll-in of JSRL or AWAC).
  bool rolling_in() const noexcept {
    switch (schedule_.roll_in) {
      case RollIn::None: return false;
      case RollIn::JumpStart: return static_cast<std::uint64_t>(episode_.length) < roll_in_steps_;
      case RollIn::Demonstrations:
        return env_steps_ < static_cast<std::uint64_t>(schedule_.awac_demonstrations);
    }
    return false;
  }

  void pretrain() noexcept {
    const std::uint64_t n = pretraining_updates();
    if (replay_.size() > 0)
      for (std::uint64_t u = 0; u < n; ++u) update_once();
    demonstrations_done_ = true;
  }

  void apply_replay_policy() noexcept {
    replay_.set_policy(schedule_.replay, episode_seed(config_.sample_seed ^ kReservoirStream, 0));
  }

  Env& env_;
  OracleT& oracle_;
  LearnerT& learner_;
  TrainingConfig config_;
  ScheduleConfig schedule_;
  const char* config_error_;
  Rng rng_;
  Replay replay_;
  typename LearnerT::Sample sample_;
  std::array<float, kObs> obs_{};
  bool in_episode_ = false;
  std::uint64_t env_steps_ = 0;
  std::uint64_t episodes_ = 0;
  EpisodeSummary episode_{};
  EpisodeSummary last_episode_{};
  std::uint64_t roll_in_steps_ = 0;  // JSRL: h of the running episode
  bool demonstrations_done_ = true;  // AWAC: the pre-training has run (learning half's state)
};

}  // namespace ccge::rl
