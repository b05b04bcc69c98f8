// `ccge train`'s checkpoint file (DIR/checkpoint.bin) and the host's run state inside it.
//
// Layout (little-endian):
//   "CCGE-CKP"                       8 bytes
//   format version                   u32 (kCheckpointVersion)
//   descriptor length                u32 (kDescriptorBytes)
//   descriptor                       task u8, algo u8, oracle use u8, uncertainty u8,
//                                    obs, act, hidden, batch, critics, replay capacity u32,
//                                    replay stored u32, env steps u64, episodes u64
//   learner state                    u64 length + Learner::save() bytes
//   training-loop state              u64 length + TrainingLoop::save() bytes
//   run state                        u64 length + encode_run() bytes (below)
//   CRC-32 of everything before      u32
//
// Run state: run format version u32, the run's settings (task, algo, sizes, seed, total steps,
// evaluation and checkpoint schedule, the training-loop configuration), then where the run is
// (next evaluation and checkpoint step, episodes logged, time so far) and every evaluation row
// so far, so that eval.csv can be rewritten exactly; then (version 2) the best evaluation's
// policy: the step evaluations were considered from i64, its step i64 (-1: none), and
// u32 length + ccge::nn::save() bytes of the actor at that evaluation (best_policy.bin).
// Version 1 (no best policy) is still read: best_tracked_from_step comes back as -1 and the
// session tracks the best from the checkpoint's step on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ccge/rl/training.hpp"

namespace ccge::host::train {

enum class TaskId : std::uint8_t { Waypoints = 0, Hover = 1, Pendulum = 2 };
const char* task_name(TaskId task) noexcept;
bool parse_task(const std::string& name, TaskId& task) noexcept;

enum class Algo : std::uint8_t { Ccge = 0, Sac = 1 };
const char* algo_name(Algo algo) noexcept;
const char* oracle_use_name(rl::OracleUse use) noexcept;   // off, both, guidance, supervision
const char* uncertainty_name(rl::Uncertainty u) noexcept;  // explicit, implicit

inline constexpr char kCheckpointMagic[8] = {'C', 'C', 'G', 'E', '-', 'C', 'K', 'P'};
inline constexpr std::uint32_t kCheckpointVersion = 1;
inline constexpr std::uint32_t kRunStateVersion = 2;
inline constexpr std::size_t kDescriptorBytes = 4 + 6 * 4 + 4 + 2 * 8;

struct Descriptor {
  TaskId task = TaskId::Waypoints;
  Algo algo = Algo::Ccge;
  rl::OracleUse oracle_use = rl::OracleUse::Both;
  rl::Uncertainty uncertainty = rl::Uncertainty::Explicit;
  std::uint32_t obs = 0, act = 0, hidden = 0, batch = 0, critics = 0, replay_capacity = 0;
  bool with_replay = true;
  std::uint64_t env_steps = 0, episodes = 0;
};

// What the user chose (or the checkpoint holds) besides the learner's own configuration.
struct RunSettings {
  TaskId task = TaskId::Waypoints;
  Algo algo = Algo::Ccge;
  std::int32_t hidden = 64, batch = 64;
  std::uint64_t seed = 1;
  std::int64_t total_steps = 100000;
  std::int64_t eval_every = 10000;
  std::int32_t eval_episodes = 10;
  std::int64_t checkpoint_every = 50000;  // 0: only the final checkpoint
  bool replay_in_checkpoint = true;
  rl::TrainingConfig training{};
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

// The fields in file and CSV order (one list for the checkpoint and eval.csv).
template <typename Row, typename F>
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
};

std::vector<std::uint8_t> encode_run(const RunSettings& settings, const RunState& state);
// Returns an empty string, or what is wrong (nothing else is then meaningful).
std::string decode_run(const std::uint8_t* data, std::size_t size, RunSettings& settings,
                       RunState& state);

// Offsets of the pieces of a checkpoint with blobs of the given sizes.
struct CheckpointLayout {
  std::size_t learner_offset = 0, loop_offset = 0, run_offset = 0, crc_offset = 0, total = 0;
};
CheckpointLayout checkpoint_layout(std::size_t learner_bytes, std::size_t loop_bytes,
                                   std::size_t run_bytes) noexcept;
// Writes magic, version, descriptor and the three length prefixes into out (layout.total
// bytes); the caller writes the blobs at the layout's offsets, then seals.
void write_checkpoint_frame(std::uint8_t* out, const CheckpointLayout& layout,
                            const Descriptor& d) noexcept;
// Writes the CRC-32 of out[0, crc_offset) at crc_offset.
void seal_checkpoint(std::uint8_t* out, const CheckpointLayout& layout) noexcept;

// A validated checkpoint: pointers into the file's bytes.
struct CheckpointView {
  Descriptor descriptor;
  const std::uint8_t* learner = nullptr;
  std::size_t learner_size = 0;
  const std::uint8_t* loop = nullptr;
  std::size_t loop_size = 0;
  RunSettings settings;
  RunState state;
};
// Checks magic, version, descriptor, lengths, CRC and the run state (in that order) and
// touches nothing else. Returns an empty string, or what is wrong.
std::string parse_checkpoint(const std::vector<std::uint8_t>& file, CheckpointView& view);

}  // namespace ccge::host::train
