// Between the `ccge train` front end (train.cpp: options, validation, checkpoint parsing) and
// the per-task training code (train_<task>.cpp, one translation unit per task so that the
// learner instantiations compile in parallel).
#pragma once

#include <csignal>
#include <string>

#include "ccge/rl/learner.hpp"
#include "checkpoint.hpp"

namespace ccge::host::train {

struct Request {
  RunSettings settings;         // validated; on resume, the checkpoint's (new total steps)
  rl::LearnerConfig learner{};  // validated; fresh runs only (resume: inside the state)
  RunState state;               // resume: the checkpoint's run state
  std::string out;              // the run directory
  const CheckpointView* resume = nullptr;  // validated container, or null for a fresh run
};

// Set on SIGINT (train.cpp): the run stops at the next episode boundary, writes its
// checkpoint and exports what it has.
extern volatile std::sig_atomic_t g_stop_requested;

// Each returns the process exit code and reports its own errors on stderr.
int train_waypoints(Request& request);
int train_hover(Request& request);
int train_pendulum(Request& request);

// Writes DIR/policy.bin and DIR/policy.hpp from a validated checkpoint.
int export_waypoints(const CheckpointView& checkpoint, const std::string& out);
int export_hover(const CheckpointView& checkpoint, const std::string& out);
int export_pendulum(const CheckpointView& checkpoint, const std::string& out);

}  // namespace ccge::host::train
