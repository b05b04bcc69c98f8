// What the SITL images are built with: the tasks (QuadX-Hover and QuadX-Waypoints observing
// one target: one observation and action, each task's PID oracle at its agent rate, as `ccge
// train` flies it), the learner's sizes, and the types of the two onboard halves
// (ccge/rl/onboard.hpp).
//
// The sizes are the largest learner whose networks, optimizer state, workspaces, sampled
// batch and replay fit the 512 KB AXI SRAM of an STM32H743 with at least 2,000 transitions of
// replay (docs/firmware.md, "Learning on the target"): hidden 32, batch 32, and a compact replay of
// 2,064 slots (one per transition plus one per episode end). sitl.ld confines the learner side to a
// 512 KB region, so other sizes (CCGE_SITL_HIDDEN, CCGE_SITL_BATCH, CCGE_SITL_REPLAY_SLOTS) build
// only if they fit.
#pragma once

#include <cstddef>
#include <new>

#include "ccge/control/quadx_action.hpp"
#include "ccge/control/quadx_observation.hpp"
#include "ccge/control/quadx_oracle.hpp"
#include "ccge/link/sitl_protocol.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/onboard.hpp"

#ifndef CCGE_SITL_HIDDEN
#define CCGE_SITL_HIDDEN 32
#endif
#ifndef CCGE_SITL_BATCH
#define CCGE_SITL_BATCH 32
#endif
#ifndef CCGE_SITL_REPLAY_SLOTS
#define CCGE_SITL_REPLAY_SLOTS 2064
#endif

namespace ccge_fw::sitl_image {

inline constexpr int kObs = ccge::control::quadx_obs::size(1);  // 23: one target
inline constexpr int kAct = ccge::control::kQuadXActionSize;    // 4
inline constexpr int kHidden = CCGE_SITL_HIDDEN;
inline constexpr int kBatch = CCGE_SITL_BATCH;
inline constexpr int kCritics = 2;
inline constexpr int kReplaySlots = CCGE_SITL_REPLAY_SLOTS;
// Transitions waiting between the control side and the learner. Locked mode holds at most
// one; free mode needs room for the control steps of one update (~100 ms at 1 kHz would be
// 100; the SITL host sends a step per round trip, far fewer).
inline constexpr std::size_t kQueueCapacity = 16;

using Learner = ccge::rl::Learner<float, kObs, kAct, kHidden, kBatch, kCritics>;
using Oracle = ccge::control::QuadXPidOracle;
using Control = ccge::rl::OnboardControl<kObs, kAct, kHidden, kCritics, Oracle, kQueueCapacity>;
using Learning = ccge::rl::OnboardLearning<Learner, kReplaySlots, kQueueCapacity>;
using Queue = Control::Queue;
using ParamSnapshot = Control::ParamSnapshot;
static_assert(Control::Policy::kParams == Learner::kRolloutParams, "one parameter layout");

inline Oracle make_oracle(ccge::link::sitl::Task task = ccge::link::sitl::Task::Hover) {
  return ccge::link::sitl::task_oracle(task);
}

// Storage for an object constructed in main(), in the linker section its declaration names:
// the regions of sitl.ld are zeroed at start-up but get no initial image, so objects with
// non-zero member initialisers (the snapshot's slot indices) are constructed explicitly.
template <typename T>
struct Placed {
  alignas(T) unsigned char bytes[sizeof(T)];
  template <typename... Args>
  T& make(Args&&... args) {
    return *::new (static_cast<void*>(bytes)) T(static_cast<Args&&>(args)...);
  }
  T* get() { return std::launder(static_cast<T*>(static_cast<void*>(bytes))); }
  T& operator*() { return *get(); }
  T* operator->() { return get(); }
};

}  // namespace ccge_fw::sitl_image
