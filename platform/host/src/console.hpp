// What `ccge train` shows while it runs: the progress line on stderr, redrawn in place when
// stderr is a terminal, otherwise one line per evaluation.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "run_settings.hpp"

namespace ccge::host::train {

// "return -152.3, targets 1.20, crash 0.30, guidance 0.45"
std::string eval_brief(const EvalRow& row, bool with_targets);
// "1:02:03", "4:05", or "--" when unknown.
std::string duration_text(double seconds);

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

}  // namespace ccge::host::train
