// The guard's file (guard.bin): what a Guard needs from training, as one validated blob.
//
// Layout (little-endian; u32 unless said):
//   "CCGE-GRD" (8 bytes), format version, scalar size in bytes, observation size, action
//   size, hidden width, critics, task tag, uncertainty estimate (0 explicit, 1 implicit, 2
//   implicit-paper), training lambda (f32), training q_epsilon (f32), number of parameters P,
//   CRC-32 of the payload, CRC-32 of all preceding header bytes  (60 bytes); payload: P scalars:
//   the actor's parameters, then each critic's, in PyTorch's order (per layer the weight matrix
//   row-major, out x in, then the bias; no padding: nn/serialize.hpp's order), then the critics'
//   uncertainty offsets.
//
// The task tag is the caller's name for the task the guard was trained on (the host tool's
// list; 0 when it has none; kAnyGuardTask is reserved, no file stores it): two tasks may have the
// same shapes (QuadX-Hover and Waypoints observing one target are both 23 wide), so the shape alone
// cannot tell them apart. The training lambda and q_epsilon are informational: the deploy-time
// settings default to them (guard_settings()), and a guard may fly with others. The uncertainty
// estimate is not a choice at deployment: the critics' U heads were trained for one of them.
//
// load_guard_file() checks everything before it writes anything: magic, version, shapes,
// the fields' ranges, the length, both checksums, the task (when asked) and every
// parameter's finiteness; on any error the policy is untouched and the GuardFileError says
// what was wrong. check_guard_file() is the same validation writing nothing (and the entry
// point for fuzzing: bytes and a size, nothing else).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ccge/bytes.hpp"
#include "ccge/crc32.hpp"
#include "ccge/nn/serialize.hpp"
#include "ccge/rl/guard.hpp"
#include "ccge/rl/guidance.hpp"

namespace ccge::rl {

inline constexpr char kGuardMagic[8] = {'C', 'C', 'G', 'E', '-', 'G', 'R', 'D'};
inline constexpr std::uint32_t kGuardFormatVersion = 1;
inline constexpr std::size_t kGuardHeaderBytes = sizeof(kGuardMagic) + 4 * 13;
inline constexpr std::uint32_t kAnyGuardTask = 0xFFFFFFFFu;  // load: do not check the task

enum class GuardFileError : std::uint8_t {
  Ok = 0,
  Truncated,           // shorter than its own header says
  BadMagic,            // not a ccge guard
  UnsupportedVersion,  // written by another format version
  CorruptHeader,       // header checksum mismatch
  ScalarMismatch,      // float file into a double guard or the reverse
  ShapeMismatch,       // observation, action, hidden, critics or parameter count differ
  InvalidField,        // task tag reserved, uncertainty estimate unknown, training lambda or
                       // q_epsilon out of range
  TaskMismatch,        // trained on another task than the one asked for
  LengthMismatch,      // bytes after the payload
  CorruptPayload,      // payload checksum mismatch
  NonFiniteParameter,  // a NaN or infinity among the parameters or offsets
};

constexpr const char* describe(GuardFileError e) noexcept {
  switch (e) {
    case GuardFileError::Ok: return "ok";
    case GuardFileError::Truncated: return "truncated: fewer bytes than the header declares";
    case GuardFileError::BadMagic: return "not a ccge guard (bad magic)";
    case GuardFileError::UnsupportedVersion: return "unsupported guard format version";
    case GuardFileError::CorruptHeader: return "corrupt header (checksum mismatch)";
    case GuardFileError::ScalarMismatch: return "scalar type differs (float vs double)";
    case GuardFileError::ShapeMismatch:
      return "guard shape differs (observation, action, hidden, critics or parameter count)";
    case GuardFileError::InvalidField:
      return "invalid header field (uncertainty estimate, training lambda or q_epsilon)";
    case GuardFileError::TaskMismatch: return "guard was trained on another task";
    case GuardFileError::LengthMismatch: return "length differs from the declared payload";
    case GuardFileError::CorruptPayload: return "corrupt parameters (checksum mismatch)";
    case GuardFileError::NonFiniteParameter: return "non-finite parameter value";
  }
  return "unknown error";
}

// The header's fields that are not shapes.
struct GuardFileInfo {
  std::uint32_t task = 0;  // the caller's task tag
  Uncertainty uncertainty = Uncertainty::Explicit;
  float training_lambda = 0.1f;
  float training_q_epsilon = 1e-3f;
};

// Deploy settings from a file's header: its uncertainty estimate, and its training lambda and
// q_epsilon as the defaults (change lambda and hold_steps for deployment).
inline GuardSettings guard_settings(const GuardFileInfo& info, int hold_steps = 0) noexcept {
  GuardSettings s;
  s.uncertainty = info.uncertainty;
  s.lambda = info.training_lambda;
  s.q_epsilon = info.training_q_epsilon;
  s.hold_steps = hold_steps;
  return s;
}

// The parameters' count in the file (logical: without Mlp's alignment padding).
template <typename Policy>
constexpr std::size_t guard_file_parameters() noexcept {
  return static_cast<std::size_t>(Policy::Actor::kLogicalParams) +
         static_cast<std::size_t>(Policy::kCritics) *
             static_cast<std::size_t>(Policy::Critic::kLogicalParams) +
         static_cast<std::size_t>(Policy::kCritics);
}

template <typename Policy>
constexpr std::size_t guard_file_size() noexcept {
  return kGuardHeaderBytes +
         sizeof(typename Policy::Actor::Scalar) * guard_file_parameters<Policy>();
}

namespace detail {

template <typename Policy>
constexpr std::uint32_t guard_shape_word(int i) noexcept {
  const std::uint32_t words[5] = {
      static_cast<std::uint32_t>(sizeof(typename Policy::Actor::Scalar)),
      static_cast<std::uint32_t>(Policy::kObs), static_cast<std::uint32_t>(Policy::kAct),
      static_cast<std::uint32_t>(Policy::kHidden), static_cast<std::uint32_t>(Policy::kCritics)};
  return words[i];
}

// The ranges load accepts (InvalidField otherwise).
constexpr bool guard_info_valid(const GuardFileInfo& i) noexcept {
  return i.task != kAnyGuardTask && static_cast<std::uint32_t>(i.uncertainty) <= 2 &&
         (i.training_lambda >= 0.0f && i.training_lambda < 1e6f) &&
         (i.training_q_epsilon > 0.0f && i.training_q_epsilon < 1e6f);
}

// Every parameter of the file, in the file's order.
template <typename Policy, typename F>
void for_each_guard_parameter(Policy& policy, F&& f) noexcept {
  nn::detail::for_each_parameter(policy.actor(), f);
  for (int c = 0; c < Policy::kCritics; ++c) nn::detail::for_each_parameter(policy.critic(c), f);
}

}  // namespace detail

// Writes the file; returns its size, or 0 when capacity is too small or a field is out of
// range (nothing meaningful is left in out then). `policy` is a RolloutPolicy (guard.policy()).
template <typename Policy>
std::size_t save_guard_file(const Policy& policy, const GuardFileInfo& info, std::uint8_t* out,
                            std::size_t capacity) noexcept {
  using T = typename Policy::Actor::Scalar;
  if (capacity < guard_file_size<Policy>()) return 0;
  if (!detail::guard_info_valid(info)) return 0;

  ByteWriter payload(out + kGuardHeaderBytes, capacity - kGuardHeaderBytes);
  detail::for_each_guard_parameter(policy, [&](const T& value) { payload.put(value); });
  for (int c = 0; c < Policy::kCritics; ++c) payload.put(policy.offset(c));
  const std::uint32_t payload_crc = crc32(out + kGuardHeaderBytes, payload.size());

  ByteWriter header(out, kGuardHeaderBytes);
  header.put(kGuardMagic);
  header.put(kGuardFormatVersion);
  for (int i = 0; i < 5; ++i) header.put(detail::guard_shape_word<Policy>(i));
  header.put(info.task);
  header.put(static_cast<std::uint32_t>(info.uncertainty));
  header.put(info.training_lambda);
  header.put(info.training_q_epsilon);
  header.put(static_cast<std::uint32_t>(guard_file_parameters<Policy>()));
  header.put(payload_crc);
  header.put(crc32(out, header.size()));
  if (header.overflow() || payload.overflow()) return 0;
  return header.size() + payload.size();
}

// Validates a file for a Policy of this shape without writing anything; fills info when
// given and the file is valid. expected_task: kAnyGuardTask, or the task tag it must have.
template <typename Policy>
GuardFileError check_guard_file(const std::uint8_t* in, std::size_t size,
                                GuardFileInfo* info = nullptr,
                                std::uint32_t expected_task = kAnyGuardTask) noexcept {
  using T = typename Policy::Actor::Scalar;
  if (in == nullptr) return GuardFileError::Truncated;
  ByteReader r(in, size);
  char magic[8];
  std::uint32_t version = 0;
  if (!r.get(magic)) return GuardFileError::Truncated;
  for (int i = 0; i < 8; ++i)
    if (magic[i] != kGuardMagic[i]) return GuardFileError::BadMagic;
  if (!r.get(version)) return GuardFileError::Truncated;
  if (version != kGuardFormatVersion) return GuardFileError::UnsupportedVersion;
  if (size < kGuardHeaderBytes) return GuardFileError::Truncated;
  std::uint32_t stored_header_crc = 0;
  std::memcpy(&stored_header_crc, in + kGuardHeaderBytes - 4, 4);
  if (crc32(in, kGuardHeaderBytes - 4) != stored_header_crc) return GuardFileError::CorruptHeader;

  // The header is intact: compare it with this policy.
  std::uint32_t shape[5] = {};
  for (auto& w : shape) r.get(w);
  if (shape[0] != detail::guard_shape_word<Policy>(0)) return GuardFileError::ScalarMismatch;
  for (int i = 1; i < 5; ++i)
    if (shape[i] != detail::guard_shape_word<Policy>(i)) return GuardFileError::ShapeMismatch;
  GuardFileInfo read;
  std::uint32_t uncertainty = 0, params = 0, payload_crc = 0;
  r.get(read.task);
  r.get(uncertainty);
  r.get(read.training_lambda);
  r.get(read.training_q_epsilon);
  r.get(params);
  r.get(payload_crc);
  if (uncertainty > 2) return GuardFileError::InvalidField;
  read.uncertainty = static_cast<Uncertainty>(uncertainty);
  if (!detail::guard_info_valid(read)) return GuardFileError::InvalidField;
  if (params != guard_file_parameters<Policy>()) return GuardFileError::ShapeMismatch;
  if (expected_task != kAnyGuardTask && read.task != expected_task)
    return GuardFileError::TaskMismatch;

  const std::size_t payload_size = sizeof(T) * static_cast<std::size_t>(params);
  if (size < kGuardHeaderBytes + payload_size) return GuardFileError::Truncated;
  if (size != kGuardHeaderBytes + payload_size) return GuardFileError::LengthMismatch;
  const std::uint8_t* payload = in + kGuardHeaderBytes;
  if (crc32(payload, payload_size) != payload_crc) return GuardFileError::CorruptPayload;
  for (std::size_t i = 0; i < params; ++i) {
    T value;
    std::memcpy(&value, payload + i * sizeof(T), sizeof(T));
    if (!std::isfinite(value)) return GuardFileError::NonFiniteParameter;
  }
  if (info != nullptr) *info = read;
  return GuardFileError::Ok;
}

// check_guard_file(), then the parameters into policy (guard.policy()). On any error the
// policy is untouched.
template <typename Policy>
GuardFileError load_guard_file(Policy& policy, const std::uint8_t* in, std::size_t size,
                               GuardFileInfo* info = nullptr,
                               std::uint32_t expected_task = kAnyGuardTask) noexcept {
  using T = typename Policy::Actor::Scalar;
  GuardFileInfo read;
  const GuardFileError e = check_guard_file<Policy>(in, size, &read, expected_task);
  if (e != GuardFileError::Ok) return e;
  ByteReader p(in + kGuardHeaderBytes, size - kGuardHeaderBytes);
  detail::for_each_guard_parameter(policy, [&](T& value) { p.get(value); });
  for (int c = 0; c < Policy::kCritics; ++c) {
    T b = T(0);
    p.get(b);
    policy.set_offset(c, b);
  }
  if (info != nullptr) *info = read;
  return GuardFileError::Ok;
}

}  // namespace ccge::rl
