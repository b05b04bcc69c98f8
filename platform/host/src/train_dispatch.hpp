// Between the `ccge train` front end (train.cpp: options, validation, checkpoint parsing) and
// the per-task training code (train_<task>.cpp, one translation unit per task so that the
// learner instantiations compile in parallel).
#pragma once

#include <csignal>
#include <cstdint>
#include <string>

#include "ccge/rl/learner.hpp"
#include "checkpoint.hpp"

namespace ccge::host::train {

// How the session runs (not part of the run: a resume may choose differently).
enum class RuntimeMode : std::uint8_t {
  SingleCore,  // one thread: each control step followed by its updates (exactly reproducible)
  TwoCore,     // control loop on one core, learner on another (ccge_host/two_core_training.hpp)
};
struct RuntimeSettings {
  RuntimeMode mode = RuntimeMode::SingleCore;
  bool free_learner = false;     // two-core: the learner updates continuously (no lock-step ratio)
  int max_lead = 8;              // two-core, locked: steps the control side may be ahead
  int publish_every = 1;         // two-core: learner updates between parameter publications
  double control_rate_hz = 0.0;  // > 0: the control loop is paced at this rate (real time)
  int rt_priority = 0;           // > 0: SCHED_FIFO priority asked for the control thread
  int control_core = -1;         // core of the control thread (-1: not pinned)
  int learner_core = -1;         // two-core: core of the learner thread (-1: not pinned)
};

struct Request {
  RunSettings settings;         // validated; on resume, the checkpoint's (new total steps)
  rl::LearnerConfig learner{};  // validated; fresh runs only (resume: inside the state)
  RunState state;               // resume: the checkpoint's run state
  std::string out;              // the run directory
  const CheckpointView* resume = nullptr;  // validated container, or null for a fresh run
  RuntimeSettings runtime{};
};

// Set on SIGINT (train.cpp): the run stops at the next episode boundary, writes its
// checkpoint and exports what it has.
extern volatile std::sig_atomic_t g_stop_requested;

// Each returns the process exit code and reports its own errors on stderr.
int train_waypoints(Request& request);
int train_hover(Request& request);
int train_pendulum(Request& request);

// Which of a checkpoint's policies `ccge export` writes: the learner's last (DIR/policy.bin
// and policy.hpp) or the run's best evaluation's (DIR/best_policy.bin and best_policy.hpp).
enum class PolicyChoice : std::uint8_t { Last, Best };

// Writes the chosen policy's files from a validated checkpoint.
int export_waypoints(const CheckpointView& checkpoint, const std::string& out, PolicyChoice which);
int export_hover(const CheckpointView& checkpoint, const std::string& out, PolicyChoice which);
int export_pendulum(const CheckpointView& checkpoint, const std::string& out, PolicyChoice which);

}  // namespace ccge::host::train
