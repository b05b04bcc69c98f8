// A training run: `ccge train`'s session from the run directory to the exit code.
//
//   start      take the run directory (a fresh run refuses one that holds a run unless asked
//              to move it aside), or restore a checkpoint; remove temporary files that killed
//              runs left; place the control thread, pace it, start the runtime
//   the loop   step; log each episode; evaluate every eval_every steps (eval.csv, the best
//              policy, summary.json); checkpoint at the first episode end after every
//              checkpoint_every steps; a stop signal or a failed write ends the run at the
//              next episode end with a final checkpoint
//   the end    the final checkpoint and evaluation, policy.bin/.hpp, the final policy against
//              the task's oracle on the same evaluation episodes, summary.json, the exit code
//
// The sized part (learner, loop, environments, runtime) is a SizedRun; everything here is
// plain code.
#pragma once

#include <string>

#include "checkpoint.hpp"
#include "run_settings.hpp"
#include "sized_run.hpp"

namespace ccge::host::train {

struct TrainRequest {
  RunSettings settings;         // validated; on resume the checkpoint's, with the new total
  rl::LearnerConfig learner{};  // validated; fresh runs only (resume: inside the state)
  RunState state;               // resume: the checkpoint's run state
  std::string out;              // the run directory
  const CheckpointView* resume = nullptr;  // validated container, or null for a fresh run
  RuntimeSettings runtime{};
  bool overwrite = false;  // a fresh run may move a run already in `out` aside
};

// Exit codes: 0 done, 130 interrupted by a signal (checkpoint written), 1 a file could not be
// written or read (the run directory says what it kept), 2 a configuration problem.
int run_training(TrainRequest& request);

}  // namespace ccge::host::train
