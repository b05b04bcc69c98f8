// What `ccge train` shows and writes besides the checkpoint: the progress line on stderr,
// eval.csv, episodes.csv and summary.json (the non-template part of the training session).
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "ccge/rl/learner.hpp"
#include "checkpoint.hpp"

namespace ccge::host::train {

// Header and rows of eval.csv.
std::string eval_csv(const std::vector<EvalRow>& rows);

// "return -152.3, targets 1.20, crash 0.30, guidance 0.45"
std::string eval_brief(const EvalRow& row, bool with_targets);

// episodes.csv: the header line.
inline constexpr const char* kEpisodesHeader =
    "step,return,length,targets,oracle_steps,terminated\n";

// Keeps the header and the first `rows` rows of a CSV file (atomically rewritten). A missing
// file is created with `header`; fewer rows than asked is reported in `warning`. Returns an
// empty string or the I/O error.
std::string truncate_csv(const std::string& path, const char* header, std::uint64_t rows,
                         std::string& warning);

// The progress line on stderr: redrawn in place (carriage return) when stderr is a terminal;
// otherwise one line per evaluation.
class Progress {
 public:
  Progress(std::int64_t total_steps, bool with_targets);
  // Cheap; redraws at most every 0.2 s and only on a terminal. The rate shown is a moving
  // average over the recent redraws (the session's average until there are two).
  void tick(std::int64_t step, double session_steps_per_second);
  void evaluation(const EvalRow& row, std::int64_t total_steps);
  void finish();  // ends the line on a terminal
  bool tty() const { return tty_; }

 private:
  void draw(std::int64_t step, double steps_per_second);
  std::int64_t total_;
  bool with_targets_;
  bool tty_;
  bool drawn_ = false;
  std::string last_eval_;
  std::chrono::steady_clock::time_point last_draw_{};
  std::int64_t last_step_ = -1;
  double rate_ = 0.0;
};

// How the session ran (summary.json "runtime"): the mode and, for two-core, what crossed
// between the threads.
struct RuntimeReport {
  std::string mode = "single-core";
  std::string learner_work;  // two-core: locked, free
  int max_lead = 0, publish_every = 0;
  double control_rate_hz = 0.0;
  std::uint64_t deadline_misses = 0;
  std::string control_thread, learner_thread;
  std::uint64_t pickups = 0, corrupt_pickups = 0, queue_drops = 0, lead_waits = 0;
  std::uint64_t learner_updates = 0, publications = 0;
  double mean_age_updates = 0, max_age_updates = 0, mean_age_us = 0, max_age_us = 0;
  double mean_lag_steps = 0, max_lag_steps = 0;
  double steps_per_second = 0, updates_per_second = 0;  // this session, training time
};

struct SummaryInfo {
  const RunSettings* settings = nullptr;
  const rl::LearnerConfig* learner = nullptr;
  float target_entropy = 0.0f;  // the value in use
  int observation_size = 0;     // the task's, as compiled (Waypoints: 20 + 3 observed targets)
  const std::vector<EvalRow>* rows = nullptr;
  bool targets_task = false;
  bool finished = false;  // false while training (summary.json is refreshed at evaluations)
  bool interrupted = false;
  std::int64_t steps_done = 0;
  std::int64_t resumed_from = -1;  // step of the checkpoint this session started from
  std::int64_t checkpoint_step = -1;
  double wall_time_s = 0;   // all sessions
  double train_time_s = 0;  // all sessions, training steps only
  double session_steps_per_second = 0;
  std::uint32_t sessions = 1;
  std::string dir, eval_csv, episodes_csv, checkpoint, policy_bin, policy_hpp, plot_command;
  // The best evaluation's policy (best_policy.bin/.hpp): its step (-1: none yet) and the step
  // from which evaluations were considered (0, or where a run resumed from a checkpoint that
  // predates best-policy tracking).
  std::int64_t best_policy_step = -1, best_tracked_from_step = 0;
  std::string best_policy_bin, best_policy_hpp;
  const RuntimeReport* runtime = nullptr;
};
std::string summary_json(const SummaryInfo& info);

// The row that ranks best among the rows at or after from_step: most targets (then the highest
// return) on target tasks, else the highest return; the first of equals.
const EvalRow* best_row(const std::vector<EvalRow>& rows, bool targets_task,
                        std::int64_t from_step = 0);

}  // namespace ccge::host::train
