#include "run_settings.hpp"

namespace ccge::host::train {

const char* task_name(TaskId task) noexcept {
  const auto i = static_cast<std::size_t>(task);
  return i < std::size(kTaskNames) ? kTaskNames[i] : "unknown";
}

bool parse_task(const std::string& name, TaskId& task) noexcept {
  for (std::size_t i = 0; i < std::size(kTaskNames); ++i)
    if (name == kTaskNames[i]) {
      task = static_cast<TaskId>(i);
      return true;
    }
  return false;
}

const char* algo_name(Algo algo) noexcept {
  const auto i = static_cast<std::size_t>(algo);
  return i < std::size(kAlgoNames) ? kAlgoNames[i] : "unknown";
}

const char* oracle_use_name(rl::OracleUse use) noexcept {
  const auto i = static_cast<std::size_t>(use);
  return i < std::size(rl::kOracleUseNames) ? rl::kOracleUseNames[i] : "unknown";
}

const char* uncertainty_name(rl::Uncertainty u) noexcept {
  const auto i = static_cast<std::size_t>(u);
  return i < std::size(rl::kUncertaintyNames) ? rl::kUncertaintyNames[i] : "unknown";
}

namespace {
// Whether evaluation a ranks above b (best_row's order).
bool ranks_above(const EvalRow& a, const EvalRow& b, bool targets_task) {
  if (targets_task)
    return a.mean_targets > b.mean_targets ||
           (a.mean_targets == b.mean_targets && a.mean_return > b.mean_return);
  return a.mean_return > b.mean_return;
}
}  // namespace

const EvalRow* best_row(const std::vector<EvalRow>& rows, bool targets_task,
                        std::int64_t from_step) {
  const EvalRow* best = nullptr;
  for (const EvalRow& r : rows)
    if (static_cast<std::int64_t>(r.step) >= from_step &&
        (best == nullptr || ranks_above(r, *best, targets_task)))
      best = &r;
  return best;
}

}  // namespace ccge::host::train
