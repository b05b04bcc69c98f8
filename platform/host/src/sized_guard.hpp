// A saved guard (guard.bin: the actor, the critics with their uncertainty offsets, and the
// training's decision settings; ccge/rl/guard_file.hpp) with the task's PID oracle, behind a
// small interface so that `ccge eval` flies it in plain code. One template implements it
// (sized_guard_impl.hpp), instantiated beside SizedRun for each (task, hidden) built.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ccge/rl/guard.hpp"
#include "ccge/rl/guard_file.hpp"
#include "run_settings.hpp"

namespace ccge::host::train {

// What one guarded step did.
struct GuardStepReport {
  rl::Pilot pilot = rl::Pilot::Policy;
  rl::GuardReason reason = rl::GuardReason::Decision;
  bool evaluated = false;  // the critics ran
  float k = 0.0f;
};

class SizedGuard {
 public:
  virtual ~SizedGuard() = default;
  virtual int hidden() const = 0;
  virtual const rl::GuardFileInfo& info() const = 0;
  // Deploy settings: null when taken, else the invalid field's name.
  virtual const char* configure(const rl::GuardSettings& settings) = 0;
  virtual void reset() = 0;  // before an episode: the oracle, the hold
  virtual GuardStepReport step(const float* observation, float* action) = 0;
  // The actor alone (tanh of its mean), as policy.bin flies it.
  virtual void act_policy(const float* observation, float* action) = 0;
  virtual const rl::GuardCounts& counts() const = 0;
  virtual void reset_counts() = 0;
};

// The task tag a guard file of this task carries (guard files of two tasks with one shape,
// Waypoints observing one target and Hover, are told apart by it).
constexpr std::uint32_t guard_task_tag(TaskId task) noexcept {
  return static_cast<std::uint32_t>(task);
}

// The guard in `blob` for `task` at any hidden width this ccge was built with, or null with
// `error` saying why (a corrupt file, another task, no supported width, a task without oracle).
std::unique_ptr<SizedGuard> make_sized_guard(TaskId task, const std::vector<std::uint8_t>& blob,
                                             std::string& error);

}  // namespace ccge::host::train
