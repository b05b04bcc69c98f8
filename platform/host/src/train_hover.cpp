// `ccge train` / `ccge export` for the hover task (one translation unit per task).
#include "train_run.hpp"

namespace ccge::host::train {

int train_hover(Request& request) { return train_task<HoverTask>(request); }

int export_hover(const CheckpointView& checkpoint, const std::string& out, PolicyChoice which) {
  return export_task<HoverTask>(checkpoint, out, which);
}

}  // namespace ccge::host::train
