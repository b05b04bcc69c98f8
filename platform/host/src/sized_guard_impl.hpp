// The one implementation of SizedGuard (sized_guard.hpp) for a task and hidden width. Included
// only by the generated translation units (sized_instance.cpp.in).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ccge/rl/guard.hpp"
#include "ccge/rl/guard_file.hpp"
#include "sized_guard.hpp"
#include "tasks.hpp"

namespace ccge::host::train {

template <typename Task, int Hidden>
class SizedGuardImpl final : public SizedGuard {
 public:
  using Env = typename Task::Env;
  using Guard =
      rl::Guard<float, Env::kObservationSize, Env::kActionSize, Hidden, 2, typename Task::Oracle>;

  SizedGuardImpl() : guard_(std::make_unique<Guard>(*Task::make_oracle(true))) {}

  rl::GuardFileError load(const std::vector<std::uint8_t>& blob) {
    const rl::GuardFileError e = rl::load_guard_file(guard_->policy(), blob.data(), blob.size(),
                                                     &info_, guard_task_tag(Task::kId));
    if (e == rl::GuardFileError::Ok) guard_->configure(rl::guard_settings(info_));
    return e;
  }

  int hidden() const override { return Hidden; }
  const rl::GuardFileInfo& info() const override { return info_; }
  const char* configure(const rl::GuardSettings& settings) override {
    return guard_->configure(settings);
  }
  void reset() override { guard_->reset(); }
  GuardStepReport step(const float* observation, float* action) override {
    const auto s = guard_->step(observation);
    for (int i = 0; i < Env::kActionSize; ++i) action[i] = s.action[static_cast<std::size_t>(i)];
    return {s.pilot, s.reason, s.evaluated, s.k};
  }
  void act_policy(const float* observation, float* action) override {
    const auto a = guard_->policy().act_deterministic(observation);
    for (int i = 0; i < Env::kActionSize; ++i) action[i] = a[static_cast<std::size_t>(i)];
  }
  const rl::GuardCounts& counts() const override { return guard_->counts(); }
  void reset_counts() override { guard_->reset_counts(); }

 private:
  std::unique_ptr<Guard> guard_;
  rl::GuardFileInfo info_{};
};

// The guard at this width, or null with the file error (ShapeMismatch: another width).
template <typename Task, int Hidden>
std::unique_ptr<SizedGuard> make_sized_guard_for(const std::vector<std::uint8_t>& blob,
                                                 rl::GuardFileError& error) {
  if constexpr (!Task::kHasOracle) {
    error = rl::GuardFileError::ShapeMismatch;
    return nullptr;
  } else {
    auto g = std::make_unique<SizedGuardImpl<Task, Hidden>>();
    error = g->load(blob);
    if (error != rl::GuardFileError::Ok) return nullptr;
    return g;
  }
}

}  // namespace ccge::host::train
