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
// Run state (version 4): version u32; the run's settings as u32 field count + RunSettings'
// fields in for_each_field order (run_settings.hpp; a state written before a field existed
// holds fewer, and the rest keep their defaults); where the run is (next evaluation and
// checkpoint step i64, episodes logged u64, train and wall time f64, sessions u32); the
// evaluation rows as u32 rows, u32 columns, then each row's values in EvalRow's field order;
// then the best evaluation's policy: the step evaluations were considered from i64, its step
// i64 (-1: none), u32 length + ccge::nn::save() bytes of the actor (best_policy.bin); then the
// bootstrapped oracle (--bootstrap-oracle): the step of the evaluation it was adopted at i64
// (-1: the task's oracle), u32 length + the actor's ccge::nn::save() bytes. A run without
// --bootstrap-oracle is written as version 3 (the same without that record). Versions 1 and 2
// (still read) stored the first 15 settings fields and 28 columns without counts; version 1
// has no best policy (best_tracked_from_step then comes back as -1, and the session tracks the
// best from the checkpoint's step on).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ccge/rl/learner.hpp"
#include "run_settings.hpp"

namespace ccge::host::train {

inline constexpr char kCheckpointMagic[8] = {'C', 'C', 'G', 'E', '-', 'C', 'K', 'P'};
inline constexpr std::uint32_t kCheckpointVersion = 1;
inline constexpr std::uint32_t kRunStateVersion = 4;
inline constexpr std::size_t kDescriptorBytes = 4 + 6 * 4 + 4 + 2 * 8;
// The largest checkpoint this ccge could write (a 256-wide learner with a full 500k store and
// a long run's evaluations): files larger than this are refused before they are read.
inline constexpr std::uint64_t kMaxCheckpointBytes = std::uint64_t{4} << 30;

struct Descriptor {
  TaskId task = TaskId::Waypoints;
  Algo algo = Algo::Ccge;
  rl::OracleUse oracle_use = rl::OracleUse::Both;
  rl::Uncertainty uncertainty = rl::Uncertainty::Explicit;
  std::uint32_t obs = 0, act = 0, hidden = 0, batch = 0, critics = 0, replay_capacity = 0;
  bool with_replay = true;
  std::uint64_t env_steps = 0, episodes = 0;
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
// touches nothing else. Returns an empty string, or what is wrong. The sizes are not checked
// against what this ccge was built for (the caller says which it supports).
std::string parse_checkpoint(const std::vector<std::uint8_t>& file, CheckpointView& view);

}  // namespace ccge::host::train
