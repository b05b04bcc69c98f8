// The messages between a simulator on the host and a learning flight controller (software in
// the loop): what travels in the frames of ccge/link/frame.hpp. Both ends use this header,
// the firmware (platform/cortex-m/sitl) and the host's client (platform/host/src/sitl).
//
// A session, host -> target on the left, target -> host on the right:
//   Hello (sizes, mode, settings)             HelloAck (status, the target's sizes)
//   Step (observation, reward, flags)         Action (action, flags, counters)
//                                             LearnerDone (locked mode: the step's updates ran)
//   StatsRequest                              Stats
//   Finish (stop learning)                    Finished (the final parameters are in use)
//   PolicyRequest                             PolicyChunk x k (the actor, ccge::nn::save blob)
//   Bye                                       ByeAck (the exit code the target stops with)
// and from the target, whenever it refuses a message: Error (code, refused type, text).
//
// A Step carries the outcome of the previous action (reward, terminated, truncated) and the
// observation it led to, or the first observation of an episode (EpisodeStart). The target
// answers every Step with an Action; a Step that ends an episode (Terminated or Truncated)
// needs no action and is answered with NoAction. Evaluate steps are flown with the
// deterministic policy and never become transitions.
//
// Each message's fields are listed once (fields()), and encoding, decoding and the payload
// size are that list visited; all little-endian, no padding. Freestanding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "ccge/bytes.hpp"
#include "ccge/control/quadx_oracle.hpp"
#include "ccge/fields.hpp"
#include "ccge/link/frame.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"

namespace ccge::link::sitl {

inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kMaxPayload = 1024;
inline constexpr int kMaxObservation = 64;
inline constexpr int kMaxAction = 16;
inline constexpr std::size_t kMaxErrorText = 200;

enum class MessageType : std::uint8_t {
  Hello = 1,
  HelloAck = 2,
  Step = 3,
  Action = 4,
  LearnerDone = 5,
  StatsRequest = 6,
  Stats = 7,
  Finish = 8,
  Finished = 9,
  PolicyRequest = 10,
  PolicyChunk = 11,
  Bye = 12,
  ByeAck = 13,
  Error = 14,
};

constexpr const char* message_name(std::uint8_t type) noexcept {
  switch (static_cast<MessageType>(type)) {
    case MessageType::Hello: return "Hello";
    case MessageType::HelloAck: return "HelloAck";
    case MessageType::Step: return "Step";
    case MessageType::Action: return "Action";
    case MessageType::LearnerDone: return "LearnerDone";
    case MessageType::StatsRequest: return "StatsRequest";
    case MessageType::Stats: return "Stats";
    case MessageType::Finish: return "Finish";
    case MessageType::Finished: return "Finished";
    case MessageType::PolicyRequest: return "PolicyRequest";
    case MessageType::PolicyChunk: return "PolicyChunk";
    case MessageType::Bye: return "Bye";
    case MessageType::ByeAck: return "ByeAck";
    case MessageType::Error: return "Error";
  }
  return "unknown";
}

// How the learner runs beside control (docs/firmware.md, "Learning on the target").
enum class LearnerMode : std::uint8_t {
  Locked = 0,  // updates_per_step updates per training step; the host waits for LearnerDone
  Free = 1,    // updates back to back whenever the replay is ready; the host never waits
};

enum class Task : std::uint8_t { Hover = 0, Waypoints = 1 };

// A task's PID oracle, as `ccge train` flies it (platform/host/src/tasks.hpp): Hover at its
// 40 Hz with the stiffer height loop, Waypoints at its 30 Hz with the default cascade. The image
// and the host's in-process reference both build theirs here.
inline control::QuadXPidOracle task_oracle(Task task) noexcept {
  if (task == Task::Waypoints) return control::QuadXPidOracle(1.0f / 30.0f, {});
  return control::QuadXPidOracle(1.0f / 40.0f, control::QuadXOracleGains::hover());
}

// Step flags.
inline constexpr std::uint8_t kEpisodeStart = 1;  // first observation of an episode
inline constexpr std::uint8_t kTerminated = 2;    // the previous action ended the episode
inline constexpr std::uint8_t kTruncated = 4;     // the time limit ended it
inline constexpr std::uint8_t kEvaluate = 8;      // evaluation: deterministic, not learned from
inline constexpr std::uint8_t kStepFlagsMask = 15;

// Action flags.
inline constexpr std::uint8_t kOracleExecuted = 1;       // the CCGE decision chose the oracle
inline constexpr std::uint8_t kNoAction = 2;             // the step ended an episode
inline constexpr std::uint8_t kRejectedObservation = 4;  // non-finite: fallback action
inline constexpr std::uint8_t kRandomAction = 8;         // a warm-up step's uniform action

// Hello status (HelloAck).
enum class HelloStatus : std::uint8_t {
  Ok = 0,
  SizeMismatch = 1,    // observation, action, hidden, batch or critics differ from the image's
  ReplayTooSmall = 2,  // the host asks for more transitions than the image's slots hold
  BadLearnerConfig = 3,
  BadTrainingConfig = 4,
  BadMode = 5,
  TaskMismatch = 6,    // the image's oracle is for another task
  AlreadyRunning = 7,  // a session is under way (Bye first)
};

constexpr const char* hello_status_name(HelloStatus s) noexcept {
  switch (s) {
    case HelloStatus::Ok: return "ok";
    case HelloStatus::SizeMismatch: return "sizes differ from the firmware image's";
    case HelloStatus::ReplayTooSmall: return "the image's replay holds fewer transitions";
    case HelloStatus::BadLearnerConfig: return "invalid learner configuration";
    case HelloStatus::BadTrainingConfig: return "invalid training configuration";
    case HelloStatus::BadMode: return "unknown learner mode";
    case HelloStatus::TaskMismatch: return "the image's oracle is for another task";
    case HelloStatus::AlreadyRunning: return "a session is already running";
  }
  return "unknown status";
}

// Error codes (Error message).
enum class ErrorCode : std::uint8_t {
  NotConfigured = 1,   // a message that needs a session before Hello
  BadPayload = 2,      // a payload that does not decode for this session's sizes
  UnexpectedType = 3,  // a type the target never receives (e.g. an Action)
  Busy = 4,            // a request the target cannot serve now (e.g. a policy before Finish)
  RefusedFrame = 5,    // a frame with a valid header that the frame decoder refused
};

// ---------------------------------------------------------------------------------------
// Records: each message's fields are listed once, by for_each_field(message, f), which calls
// f(name, field) in wire order (the convention of the project's other records). Encoding,
// decoding and the payload size visit that list.

namespace detail {
struct SizeCounter {
  std::size_t bytes = 0;
  template <typename F>
  constexpr void operator()(const char*, const F&) noexcept {
    bytes += sizeof(F);
  }
};
}  // namespace detail

template <typename M>
constexpr std::size_t record_bytes() noexcept {
  detail::SizeCounter c;
  const M m{};
  for_each_field(m, c);
  return c.bytes;
}

template <typename M>
void write_record(ByteWriter& w, const M& m) noexcept {
  for_each_field(m, [&w](const char*, const auto& f) { w.put(f); });
}

template <typename M>
bool read_record(ByteReader& r, M& m) noexcept {
  bool ok = true;
  for_each_field(m, [&](const char*, auto& f) { ok = ok && r.get(f); });
  return ok;
}

// ---------------------------------------------------------------------------------------
// The messages.

// Hello: its head, then the learner's and the training loop's configurations as their own
// field lists write them (ccge/fields.hpp: LearnerConfig and TrainingConfig list each field
// once), so a setting added there travels without a change here. (TrainingConfig's env_seed
// is the host's: episodes are the simulator's.)
struct HelloHead {
  std::uint16_t observation_size = 0, action_size = 0, hidden = 0, batch = 0, critics = 0;
  std::uint32_t replay_capacity = 0;      // transitions the host needs held (0: whatever it has)
  std::uint8_t task = 0;                  // Task
  std::uint8_t mode = 0;                  // LearnerMode
  std::uint32_t host_timeout_ms = 10000;  // the target stops when no frame comes for this long
  std::uint64_t acting_seed = 0;          // the control side's sampling and warm-up stream
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, HelloHead>
constexpr void for_each_field(M& m, F&& f) {
  f("observation_size", m.observation_size);
  f("action_size", m.action_size);
  f("hidden", m.hidden);
  f("batch", m.batch);
  f("critics", m.critics);
  f("replay_capacity", m.replay_capacity);
  f("task", m.task);
  f("mode", m.mode);
  f("host_timeout_ms", m.host_timeout_ms);
  f("acting_seed", m.acting_seed);
}

struct Hello {
  HelloHead head;
  rl::LearnerConfig learner;
  rl::TrainingConfig training;
};

inline constexpr std::size_t kHelloBytes = record_bytes<HelloHead>() +
                                           fields_bytes<rl::LearnerConfig>() +
                                           fields_bytes<rl::TrainingConfig>();

struct HelloAck {
  std::uint8_t status = 0;  // HelloStatus
  std::uint8_t cpu = 0;     // 7: Cortex-M7, 4: Cortex-M4, 0: other
  std::uint16_t observation_size = 0, action_size = 0, hidden = 0, batch = 0, critics = 0;
  std::uint32_t replay_slots = 0;   // the compact replay's: a transition each, one per episode end
  std::uint32_t learner_bytes = 0;  // learner, replay, batch: in the learner region
  std::uint32_t learner_region_bytes = 0;  // the region's size (512 KB on an STM32H743)
  std::uint32_t policy_blob_bytes = 0;     // size of the actor blob PolicyRequest returns
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, HelloAck>
constexpr void for_each_field(M& m, F&& f) {
  f("status", m.status);
  f("cpu", m.cpu);
  f("observation_size", m.observation_size);
  f("action_size", m.action_size);
  f("hidden", m.hidden);
  f("batch", m.batch);
  f("critics", m.critics);
  f("replay_slots", m.replay_slots);
  f("learner_bytes", m.learner_bytes);
  f("learner_region_bytes", m.learner_region_bytes);
  f("policy_blob_bytes", m.policy_blob_bytes);
}

// Step and Action: a fixed head, then floats (observation / action).
struct StepHead {
  std::uint32_t step = 0;  // training steps: the host's step counter (consecutive within a run)
  std::uint8_t flags = 0;
  float reward = 0;  // of the previous action (0 at an episode start)
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, StepHead>
constexpr void for_each_field(M& m, F&& f) {
  f("step", m.step);
  f("flags", m.flags);
  f("reward", m.reward);
}

struct ActionHead {
  std::uint32_t step = 0;  // the Step's
  std::uint8_t flags = 0;
  std::uint32_t control_instructions = 0;  // this control step (emulated instructions; 0: none)
  std::uint32_t pickup_instructions = 0;   // ... and the parameter pick-up before it
  std::uint32_t transitions_sent = 0;      // handed to the learner so far
  std::uint32_t queue_drops = 0;           // transitions the full queue dropped so far
  std::uint32_t params_version = 0;        // learner updates in the parameters acted with
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, ActionHead>
constexpr void for_each_field(M& m, F&& f) {
  f("step", m.step);
  f("flags", m.flags);
  f("control_instructions", m.control_instructions);
  f("pickup_instructions", m.pickup_instructions);
  f("transitions_sent", m.transitions_sent);
  f("queue_drops", m.queue_drops);
  f("params_version", m.params_version);
}

struct LearnerDone {
  std::uint32_t transitions = 0;  // taken into the replay so far
  std::uint32_t updates = 0;
  std::uint32_t version = 0;  // of the newest publication
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, LearnerDone>
constexpr void for_each_field(M& m, F&& f) {
  f("transitions", m.transitions);
  f("updates", m.updates);
  f("version", m.version);
}

struct Finished {
  std::uint32_t transitions = 0;
  std::uint32_t updates = 0;
  std::uint32_t version = 0;  // of the parameters the control side now holds
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, Finished>
constexpr void for_each_field(M& m, F&& f) {
  f("transitions", m.transitions);
  f("updates", m.updates);
  f("version", m.version);
}

// Everything the target counts; Stats answers StatsRequest at any time. The learner side's
// counters are read while it runs (the onboard counts are single 32-bit words, never torn);
// the learner's losses are those of its last update; after Finish everything is at rest.
struct Stats {
  std::uint32_t steps = 0;           // Step messages acted on
  std::uint32_t training_steps = 0;  // ... of which training
  std::uint32_t eval_steps = 0;      // ... of which evaluation
  std::uint32_t transitions_sent = 0;
  std::uint32_t queue_drops = 0;
  std::uint32_t discontinuities = 0;  // training steps whose number did not follow the last
  std::uint32_t transitions_stored = 0;
  std::uint32_t rejected_transitions = 0;  // refused by the replay (non-finite)
  std::uint32_t replay_size = 0;
  std::uint32_t updates = 0;
  std::uint32_t publications = 0;
  std::uint32_t pickups = 0;
  std::uint32_t corrupt_pickups = 0;
  std::uint32_t decisions = 0;
  std::uint32_t oracle_decisions = 0;
  std::uint32_t rejected_observations = 0;
  std::uint32_t rejected_critic_steps = 0;
  std::uint32_t rejected_actor_steps = 0;
  std::uint32_t rejected_alpha_steps = 0;
  std::uint32_t heap_requests = 0;
  std::uint32_t frames_received = 0;
  std::uint32_t bad_frames = 0;  // sum of the next six
  std::uint32_t bad_header = 0, bad_version = 0, bad_type = 0, bad_length = 0, bad_crc = 0,
                bad_sequence = 0;
  std::uint32_t skipped_bytes = 0;
  std::uint32_t refused_messages = 0;  // frames that were valid but not acted on (Error sent)
  std::uint32_t frames_sent = 0;
  std::uint32_t control_instructions_last = 0;
  std::uint32_t control_instructions_max = 0;
  std::uint64_t control_instructions_total = 0;
  std::uint32_t pickup_instructions_max = 0;  // a pick-up that copied a new publication
  std::uint64_t pickup_instructions_total = 0;
  std::uint32_t update_instructions_last = 0;  // locked mode: nothing preempts an update
  std::uint32_t update_instructions_max = 0;
  std::uint64_t update_instructions_total = 0;
  std::uint32_t updates_measured = 0;
  std::uint64_t emulated_ns = 0;  // since the session started (the free-running timer)
  std::uint32_t stack_bytes_used = 0;
  std::uint32_t stack_bytes = 0;
  float critic_loss = 0, uncertainty_loss = 0, actor_loss = 0, alpha = 0, entropy = 0, mean_q = 0,
        mean_uncertainty = 0, supervised_fraction = 0;

  void set_link_counts(const DecoderCounts& c) noexcept {
    frames_received = c.frames;
    bad_frames = c.bad_frames();
    bad_header = c.header_check;
    bad_version = c.version;
    bad_type = c.type;
    bad_length = c.length;
    bad_crc = c.crc;
    bad_sequence = c.sequence;
    skipped_bytes = c.skipped_bytes;
  }
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, Stats>
constexpr void for_each_field(M& m, F&& f) {
  f("steps", m.steps);
  f("training_steps", m.training_steps);
  f("eval_steps", m.eval_steps);
  f("transitions_sent", m.transitions_sent);
  f("queue_drops", m.queue_drops);
  f("discontinuities", m.discontinuities);
  f("transitions_stored", m.transitions_stored);
  f("rejected_transitions", m.rejected_transitions);
  f("replay_size", m.replay_size);
  f("updates", m.updates);
  f("publications", m.publications);
  f("pickups", m.pickups);
  f("corrupt_pickups", m.corrupt_pickups);
  f("decisions", m.decisions);
  f("oracle_decisions", m.oracle_decisions);
  f("rejected_observations", m.rejected_observations);
  f("rejected_critic_steps", m.rejected_critic_steps);
  f("rejected_actor_steps", m.rejected_actor_steps);
  f("rejected_alpha_steps", m.rejected_alpha_steps);
  f("heap_requests", m.heap_requests);
  f("frames_received", m.frames_received);
  f("bad_frames", m.bad_frames);
  f("bad_header", m.bad_header);
  f("bad_version", m.bad_version);
  f("bad_type", m.bad_type);
  f("bad_length", m.bad_length);
  f("bad_crc", m.bad_crc);
  f("bad_sequence", m.bad_sequence);
  f("skipped_bytes", m.skipped_bytes);
  f("refused_messages", m.refused_messages);
  f("frames_sent", m.frames_sent);
  f("control_instructions_last", m.control_instructions_last);
  f("control_instructions_max", m.control_instructions_max);
  f("control_instructions_total", m.control_instructions_total);
  f("pickup_instructions_max", m.pickup_instructions_max);
  f("pickup_instructions_total", m.pickup_instructions_total);
  f("update_instructions_last", m.update_instructions_last);
  f("update_instructions_max", m.update_instructions_max);
  f("update_instructions_total", m.update_instructions_total);
  f("updates_measured", m.updates_measured);
  f("emulated_ns", m.emulated_ns);
  f("stack_bytes_used", m.stack_bytes_used);
  f("stack_bytes", m.stack_bytes);
  f("critic_loss", m.critic_loss);
  f("uncertainty_loss", m.uncertainty_loss);
  f("actor_loss", m.actor_loss);
  f("alpha", m.alpha);
  f("entropy", m.entropy);
  f("mean_q", m.mean_q);
  f("mean_uncertainty", m.mean_uncertainty);
  f("supervised_fraction", m.supervised_fraction);
}

struct PolicyChunkHead {
  std::uint32_t total_bytes = 0;
  std::uint32_t offset = 0;
  std::uint32_t blob_crc = 0;  // CRC-32 of the whole blob
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, PolicyChunkHead>
constexpr void for_each_field(M& m, F&& f) {
  f("total_bytes", m.total_bytes);
  f("offset", m.offset);
  f("blob_crc", m.blob_crc);
}

struct ByeAck {
  std::uint32_t heap_requests = 0;
  std::uint8_t exit_code = 0;
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, ByeAck>
constexpr void for_each_field(M& m, F&& f) {
  f("heap_requests", m.heap_requests);
  f("exit_code", m.exit_code);
}

struct ErrorHead {
  std::uint8_t code = 0;          // ErrorCode
  std::uint8_t refused_type = 0;  // the message type it refused
};

template <typename M, typename F>
requires std::is_same_v<std::remove_const_t<M>, ErrorHead>
constexpr void for_each_field(M& m, F&& f) {
  f("code", m.code);
  f("refused_type", m.refused_type);
}

inline constexpr std::size_t kStepHeadBytes = record_bytes<StepHead>();
inline constexpr std::size_t kActionHeadBytes = record_bytes<ActionHead>();
inline constexpr std::size_t kChunkHeadBytes = record_bytes<PolicyChunkHead>();
inline constexpr std::size_t kMaxChunkData = kMaxPayload - kChunkHeadBytes;

constexpr std::size_t step_payload_bytes(int observation_size) noexcept {
  return kStepHeadBytes + 4 * static_cast<std::size_t>(observation_size);
}
constexpr std::size_t action_payload_bytes(int action_size) noexcept {
  return kActionHeadBytes + 4 * static_cast<std::size_t>(action_size);
}

// The frame decoder's view of the protocol.
struct Protocol {
  static constexpr std::uint8_t kVersion = sitl::kVersion;
  static constexpr std::size_t kMaxPayload = sitl::kMaxPayload;

  static constexpr LengthRange exactly(std::size_t n) noexcept {
    return {static_cast<std::uint16_t>(n), static_cast<std::uint16_t>(n)};
  }
  static constexpr LengthRange payload_length(std::uint8_t type) noexcept {
    switch (static_cast<MessageType>(type)) {
      case MessageType::Hello: return exactly(kHelloBytes);
      case MessageType::HelloAck: return exactly(record_bytes<HelloAck>());
      case MessageType::Step:
        return {static_cast<std::uint16_t>(step_payload_bytes(1)),
                static_cast<std::uint16_t>(step_payload_bytes(kMaxObservation))};
      case MessageType::Action:
        return {static_cast<std::uint16_t>(action_payload_bytes(1)),
                static_cast<std::uint16_t>(action_payload_bytes(kMaxAction))};
      case MessageType::LearnerDone: return exactly(record_bytes<LearnerDone>());
      case MessageType::Stats: return exactly(record_bytes<Stats>());
      case MessageType::Finished: return exactly(record_bytes<Finished>());
      case MessageType::PolicyChunk:
        return {static_cast<std::uint16_t>(kChunkHeadBytes + 1),
                static_cast<std::uint16_t>(kMaxPayload)};
      case MessageType::ByeAck: return exactly(record_bytes<ByeAck>());
      case MessageType::Error:
        return {static_cast<std::uint16_t>(record_bytes<ErrorHead>()),
                static_cast<std::uint16_t>(record_bytes<ErrorHead>() + kMaxErrorText)};
      case MessageType::StatsRequest:
      case MessageType::Finish:
      case MessageType::PolicyRequest:
      case MessageType::Bye: return exactly(0);
    }
    return {};
  }
  static constexpr bool starts_session(std::uint8_t type) noexcept {
    return type == static_cast<std::uint8_t>(MessageType::Hello) ||
           type == static_cast<std::uint8_t>(MessageType::HelloAck);
  }
};

static_assert(record_bytes<Stats>() <= kMaxPayload, "Stats must fit one frame");
static_assert(step_payload_bytes(kMaxObservation) <= kMaxPayload, "Step must fit one frame");

using Decoder = FrameDecoder<Protocol>;

// The text of an Error for a refused frame (no printf on the target): "refused a Hello frame
// (seq 3, version 1, length 116): payload length outside the type's range [120, 120]".
inline std::size_t describe_refusal(const RefusedFrame& r, char* out,
                                    std::size_t capacity) noexcept {
  std::size_t n = 0;
  auto put = [&](const char* t) {
    while (*t != '\0' && n + 1 < capacity) out[n++] = *t++;
  };
  auto put_u = [&](std::uint32_t v) {
    char d[11];
    int k = 0;
    do d[k++] = static_cast<char>('0' + v % 10u);
    while ((v /= 10u) != 0u);
    while (k > 0 && n + 1 < capacity) out[n++] = d[--k];
  };
  put("refused a ");
  put(message_name(r.type));
  put(" frame (type ");
  put_u(r.type);
  put(", seq ");
  put_u(r.sequence);
  put(", version ");
  put_u(r.version);
  put(", length ");
  put_u(r.length);
  put("): ");
  put(refusal_name(r.reason));
  if (r.reason == Refusal::Length) {
    const LengthRange range = Protocol::payload_length(r.type);
    put(" [");
    put_u(range.min);
    put(", ");
    put_u(range.max);
    put("]");
  }
  if (r.reason == Refusal::Version) {
    put(" (this end speaks ");
    put_u(kVersion);
    put(")");
  }
  if (capacity > 0) out[n] = '\0';
  return n;
}
inline constexpr std::size_t kMaxFrame = frame_size(kMaxPayload);

// ---------------------------------------------------------------------------------------
// Encoding into a frame buffer (out must hold kMaxFrame bytes, or the message's frame).
// Each returns the frame's size, 0 if it does not fit.

template <typename M>
std::size_t encode_message(FrameSender& sender, MessageType type, const M& m, std::uint8_t* out,
                           std::size_t capacity) noexcept {
  if (capacity < kHeaderBytes) return 0;
  ByteWriter w(out + kHeaderBytes, capacity - kHeaderBytes);
  write_record(w, m);
  if (w.overflow()) return 0;
  return sender.seal(out, capacity, static_cast<std::uint8_t>(type), w.size());
}

inline std::size_t encode_hello(FrameSender& sender, const Hello& h, std::uint8_t* out,
                                std::size_t capacity) noexcept {
  if (capacity < kHeaderBytes) return 0;
  ByteWriter w(out + kHeaderBytes, capacity - kHeaderBytes);
  write_record(w, h.head);
  put_fields(w, h.learner);
  put_fields(w, h.training);
  if (w.overflow()) return 0;
  return sender.seal(out, capacity, static_cast<std::uint8_t>(MessageType::Hello), w.size());
}

inline std::size_t encode_empty(FrameSender& sender, MessageType type, std::uint8_t* out,
                                std::size_t capacity) noexcept {
  return sender.seal(out, capacity, static_cast<std::uint8_t>(type), 0);
}

// A fixed head followed by n floats (Step: observation; Action: action).
template <typename Head>
std::size_t encode_with_floats(FrameSender& sender, MessageType type, const Head& head,
                               const float* values, int n, std::uint8_t* out,
                               std::size_t capacity) noexcept {
  if (capacity < kHeaderBytes || n < 0) return 0;
  ByteWriter w(out + kHeaderBytes, capacity - kHeaderBytes);
  write_record(w, head);
  w.put_bytes(values, sizeof(float) * static_cast<std::size_t>(n));
  if (w.overflow()) return 0;
  return sender.seal(out, capacity, static_cast<std::uint8_t>(type), w.size());
}

inline std::size_t encode_policy_chunk(FrameSender& sender, const PolicyChunkHead& head,
                                       const std::uint8_t* data, std::size_t n, std::uint8_t* out,
                                       std::size_t capacity) noexcept {
  if (capacity < kHeaderBytes || n > kMaxChunkData) return 0;
  ByteWriter w(out + kHeaderBytes, capacity - kHeaderBytes);
  write_record(w, head);
  w.put_bytes(data, n);
  if (w.overflow()) return 0;
  return sender.seal(out, capacity, static_cast<std::uint8_t>(MessageType::PolicyChunk), w.size());
}

inline std::size_t encode_error(FrameSender& sender, ErrorCode code, std::uint8_t refused_type,
                                const char* text, std::uint8_t* out,
                                std::size_t capacity) noexcept {
  if (capacity < kHeaderBytes) return 0;
  ByteWriter w(out + kHeaderBytes, capacity - kHeaderBytes);
  ErrorHead head{static_cast<std::uint8_t>(code), refused_type};
  write_record(w, head);
  std::size_t len = 0;
  while (text != nullptr && text[len] != '\0' && len < kMaxErrorText) ++len;
  w.put_bytes(text, len);
  if (w.overflow()) return 0;
  return sender.seal(out, capacity, static_cast<std::uint8_t>(MessageType::Error), w.size());
}

// ---------------------------------------------------------------------------------------
// Decoding an accepted frame's payload. False when the payload does not have exactly the
// expected size (the message must then not be acted on).

template <typename M>
bool decode_message(const FrameView& f, M& m) noexcept {
  if (f.length != record_bytes<M>()) return false;
  ByteReader r(f.payload, f.length);
  return read_record(r, m) && r.remaining() == 0;
}

// False also for a flag or choice byte out of range (the configurations' own check); the
// values' ranges are left to LearnerConfig::error() and TrainingConfig::error().
inline bool decode_hello(const FrameView& f, Hello& h) noexcept {
  if (f.length != kHelloBytes) return false;
  ByteReader r(f.payload, f.length);
  return read_record(r, h.head) && get_fields(r, h.learner) && get_fields(r, h.training) &&
         r.remaining() == 0;
}

// Head and exactly n floats.
template <typename Head>
bool decode_with_floats(const FrameView& f, Head& head, float* values, int n) noexcept {
  if (n < 0 || f.length != record_bytes<Head>() + 4 * static_cast<std::size_t>(n)) return false;
  ByteReader r(f.payload, f.length);
  if (!read_record(r, head)) return false;
  return r.get_bytes(values, sizeof(float) * static_cast<std::size_t>(n)) && r.remaining() == 0;
}

// The chunk's head and a pointer into the frame for its data.
inline bool decode_policy_chunk(const FrameView& f, PolicyChunkHead& head,
                                const std::uint8_t*& data, std::size_t& n) noexcept {
  if (f.length < kChunkHeadBytes) return false;
  ByteReader r(f.payload, f.length);
  if (!read_record(r, head)) return false;
  data = f.payload + kChunkHeadBytes;
  n = f.length - kChunkHeadBytes;
  return true;
}

// The error's head and its text (not NUL-terminated: text_length bytes).
inline bool decode_error(const FrameView& f, ErrorHead& head, const char*& text,
                         std::size_t& text_length) noexcept {
  if (f.length < record_bytes<ErrorHead>()) return false;
  ByteReader r(f.payload, f.length);
  if (!read_record(r, head)) return false;
  text = reinterpret_cast<const char*>(f.payload + record_bytes<ErrorHead>());
  text_length = f.length - record_bytes<ErrorHead>();
  return true;
}

}  // namespace ccge::link::sitl
