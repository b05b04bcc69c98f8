// `ccge train` / `ccge export` for the pendulum task (one translation unit per task).
#include "train_run.hpp"

namespace ccge::host::train {

int train_pendulum(Request& request) { return train_task<PendulumTask>(request); }

int export_pendulum(const CheckpointView& checkpoint, const std::string& out, PolicyChoice which) {
  return export_task<PendulumTask>(checkpoint, out, which);
}

}  // namespace ccge::host::train
