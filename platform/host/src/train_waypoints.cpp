// `ccge train` / `ccge export` for the waypoints task (one translation unit per task).
#include "train_run.hpp"

namespace ccge::host::train {

int train_waypoints(Request& request) { return train_task<WaypointsTask>(request); }

int export_waypoints(const CheckpointView& checkpoint, const std::string& out, PolicyChoice which) {
  return export_task<WaypointsTask>(checkpoint, out, which);
}

}  // namespace ccge::host::train
