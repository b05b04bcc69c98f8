// The settings of a `ccge train` run besides the learner's own (rl::LearnerConfig), listed once
// by for_each_field (ccge/fields.hpp): the command line, its validation messages, the
// checkpoint's run state and summary.json all follow from these lists. What a run has done so
// far (RunState, EvalRow) lives here too, with its own field list for eval.csv and checkpoints.
#pragma once

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "ccge/fields.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"

namespace ccge::host::train {

enum class TaskId : std::uint8_t { Waypoints = 0, Hover = 1, Pendulum = 2 };
inline constexpr const char* kTaskNames[] = {"waypoints", "hover", "pendulum"};
// ccge: CCGE (oracle-guided, LearnerConfig::oracle says how); sac: SAC-v2, no oracle; jsrl:
// JSRL-random (the oracle's roll-in, SAC's learning); awac: AWAC (the oracle's demonstrations,
// the advantage-weighted actor loss). The baselines share SAC's networks, critic step, replay
// and evaluation (docs/algorithm.md).
enum class Algo : std::uint8_t { Ccge = 0, Sac = 1, Jsrl = 2, Awac = 3 };
inline constexpr const char* kAlgoNames[] = {"ccge", "sac", "jsrl", "awac"};
constexpr bool algo_uses_oracle(Algo a) noexcept { return a != Algo::Sac; }
constexpr rl::RollIn roll_in_of(Algo a) noexcept {
  return a == Algo::Jsrl   ? rl::RollIn::JumpStart
         : a == Algo::Awac ? rl::RollIn::Demonstrations
                           : rl::RollIn::None;
}

const char* task_name(TaskId task) noexcept;
bool parse_task(const std::string& name, TaskId& task) noexcept;
const char* algo_name(Algo algo) noexcept;
const char* oracle_use_name(rl::OracleUse use) noexcept;   // off, both, guidance, supervision
const char* uncertainty_name(rl::Uncertainty u) noexcept;  // explicit, implicit

// What the user chose (or the checkpoint holds) besides the learner's own configuration.
struct RunSettings {
  TaskId task = TaskId::Waypoints;
  Algo algo = Algo::Ccge;
  std::int32_t hidden = 128, batch = 256;  // compile-time sizes of the learner (sizes.hpp)
  std::uint64_t seed = 1;
  std::int64_t total_steps = 100000;
  std::int64_t eval_every = 10000;
  std::int32_t eval_episodes = 10;
  std::int64_t checkpoint_every = 50000;  // 0: only the final checkpoint
  bool replay_in_checkpoint = true;
  rl::TrainingConfig training{};
  std::int32_t final_episodes = 100;  // the final policy against the oracle at the end (0: no)
  rl::ScheduleConfig schedule{};  // the replay policy and the baselines' settings (roll_in: algo)
  bool bootstrap_oracle = false;  // the learner's policy becomes the oracle when it beats it
  bool dense_reward = false;      // Waypoints trains on the dense reward (evaluation stays sparse)
};

// The fields of RunSettings in checkpoint order (then TrainingConfig's): only ever appended.
template <typename S, typename F>
requires std::is_same_v<std::remove_const_t<S>, RunSettings>
constexpr void for_each_field(S& s, F&& f) {
  using I32 = FieldRef<S, std::int32_t>;
  using I64 = FieldRef<S, std::int64_t>;
  constexpr std::int64_t kMaxSteps = 1000000000000;
  f(Choice<FieldRef<S, TaskId>>{"task", "the task to learn", s.task, kTaskNames, 3});
  f(Choice<FieldRef<S, Algo>>{"algo",
                              "ccge (oracle-guided), sac (no oracle), jsrl (JSRL-random: the "
                              "oracle's roll-in) or awac (the oracle's demonstrations)",
                              s.algo, kAlgoNames, 4});
  f(Number<I32>{"hidden", "hidden width of the actor and the critics", s.hidden, 1, 4096});
  f(Number<I32>{"batch", "batch size of an update", s.batch, 1, 65536});
  f(Seed<FieldRef<S, std::uint64_t>>{
      "seed", "seed of the learner, the episodes and the replay sampling", s.seed});
  f(Number<I64>{"steps", "environment steps in total (on --resume: the new total)", s.total_steps,
                1, kMaxSteps});
  f(Number<I64>{"eval_every", "evaluate every K environment steps", s.eval_every, 1, kMaxSteps});
  f(Number<I32>{"eval_episodes", "deterministic episodes per evaluation", s.eval_episodes, 1,
                100000});
  f(Number<I64>{"checkpoint_every",
                "checkpoint at the first episode end after every C steps (0: only at the end)",
                s.checkpoint_every, 0, kMaxSteps});
  f(Flag<FieldRef<S, bool>>{"replay_in_checkpoint",
                            "checkpoints hold the replay store (a resume is then exact)",
                            s.replay_in_checkpoint});
  for_each_field(s.training, f);
  f(Number<I32>{"final_episodes",
                "at the end, the final policy (and the best, on other episodes) against the "
                "task's oracle on this many evaluation episodes (0: none)",
                s.final_episodes, 0, 100000});
  for_each_field(s.schedule, f);
  f(Flag<FieldRef<S, bool>>{"bootstrap_oracle",
                            "the oracle becomes the learner's deterministic policy (frozen) "
                            "whenever an evaluation of it beats the oracle's on the same episodes",
                            s.bootstrap_oracle});
  f(Flag<FieldRef<S, bool>>{"dense_reward",
                            "waypoints: train on the dense reward (progress and proximity terms); "
                            "evaluations stay on the sparse one and count targets",
                            s.dense_reward});
}

// Per-task defaults: the values a task uses for a field unless the flag is given. The field's
// own default (the struct's) applies where a task has no entry. Waypoints: the configuration
// docs/results.md measures best; Pendulum: the values SAC solves it with.
struct TaskDefault {
  TaskId task;
  const char* field;
  double value;
};
inline constexpr TaskDefault kTaskDefaults[] = {
    {TaskId::Waypoints, "hidden", 128},    {TaskId::Waypoints, "batch", 256},
    {TaskId::Waypoints, "lambda", 0.03},   {TaskId::Hover, "hidden", 64},
    {TaskId::Hover, "batch", 64},          {TaskId::Pendulum, "hidden", 64},
    {TaskId::Pendulum, "batch", 64},       {TaskId::Pendulum, "actor_lr", 1e-3},
    {TaskId::Pendulum, "critic_lr", 1e-3}, {TaskId::Pendulum, "alpha_lr", 3e-4},
    {TaskId::Pendulum, "tau", 0.005},
};

// One evaluation. Counters are cumulative (the learner's statistics at that step); ratios
// are over the interval since the previous evaluation.
struct EvalRow {
  std::uint64_t step = 0;
  std::uint64_t episodes = 0;  // training episodes completed
  double mean_return = 0, mean_targets = 0, crash_rate = 0, mean_length = 0;
  double guidance_ratio = 0, supervised_fraction = 0;
  double alpha = 0, entropy = 0, mean_q = 0, mean_uncertainty = 0;
  double critic_loss = 0, uncertainty_loss = 0, actor_loss = 0;
  std::uint64_t updates = 0, decisions = 0, oracle_decisions = 0;
  std::uint64_t supervised_samples = 0, actor_samples = 0;
  std::uint64_t rejected_critic_steps = 0, rejected_actor_steps = 0, rejected_alpha_steps = 0;
  std::uint64_t rejected_observations = 0, rejected_transitions = 0;
  double steps_per_second = 0;  // training steps per second over the interval (no evaluation)
  double train_time_s = 0;      // cumulative time in training steps
  double wall_time_s = 0;       // cumulative wall time of the run (all sessions)
};

// The columns of eval.csv, in file and checkpoint order (a checkpoint stores rows as these
// values; a new column goes at the end and needs a new run-state version).
template <typename Row, typename F>
requires std::is_same_v<std::remove_const_t<Row>, EvalRow>
constexpr void for_each_field(Row& r, F&& f) {
  f("step", r.step);
  f("episodes", r.episodes);
  f("mean_return", r.mean_return);
  f("mean_targets", r.mean_targets);
  f("crash_rate", r.crash_rate);
  f("mean_length", r.mean_length);
  f("guidance_ratio", r.guidance_ratio);
  f("supervised_fraction", r.supervised_fraction);
  f("alpha", r.alpha);
  f("entropy", r.entropy);
  f("mean_q", r.mean_q);
  f("mean_uncertainty", r.mean_uncertainty);
  f("critic_loss", r.critic_loss);
  f("uncertainty_loss", r.uncertainty_loss);
  f("actor_loss", r.actor_loss);
  f("updates", r.updates);
  f("decisions", r.decisions);
  f("oracle_decisions", r.oracle_decisions);
  f("supervised_samples", r.supervised_samples);
  f("actor_samples", r.actor_samples);
  f("rejected_critic_steps", r.rejected_critic_steps);
  f("rejected_actor_steps", r.rejected_actor_steps);
  f("rejected_alpha_steps", r.rejected_alpha_steps);
  f("rejected_observations", r.rejected_observations);
  f("rejected_transitions", r.rejected_transitions);
  f("steps_per_second", r.steps_per_second);
  f("train_time_s", r.train_time_s);
  f("wall_time_s", r.wall_time_s);
}

// Where a run is: the schedule, the time so far, every evaluation, the best policy.
struct RunState {
  std::int64_t next_eval_step = 0;
  std::int64_t next_checkpoint_step = 0;
  std::uint64_t episodes_logged = 0;  // rows of episodes.csv (= training episodes completed)
  double train_time_s = 0;
  double wall_time_s = 0;
  std::uint32_t sessions = 1;  // 1 + number of resumes
  std::vector<EvalRow> rows;
  // The best evaluation's actor (the bytes of best_policy.bin), among the rows at or after
  // best_tracked_from_step; best_step -1 and no bytes while there is none.
  std::int64_t best_tracked_from_step = 0;
  std::int64_t best_step = -1;
  std::vector<std::uint8_t> best_policy;
  // --bootstrap-oracle: the actor the loop's oracle is (the bytes of a policy.bin), adopted at
  // the evaluation of oracle_step (its row is the oracle's level); -1 and no bytes while the
  // task's own oracle acts.
  std::int64_t oracle_step = -1;
  std::vector<std::uint8_t> oracle_policy;
};

// The row that ranks best among the rows at or after from_step: most targets (then the highest
// return) on target tasks, else the highest return; the first of equals.
const EvalRow* best_row(const std::vector<EvalRow>& rows, bool targets_task,
                        std::int64_t from_step = 0);

}  // namespace ccge::host::train
