// The tasks `ccge train`, `ccge eval` and `ccge sitl` know: environment type, configuration,
// oracle, episode length. Compile-time types: only the sized code (sized_run_impl.hpp) and
// the evaluation of a policy include this.
#pragma once

#include <array>
#include <memory>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_sim/pendulum.hpp"
#include "ccge_sim/quadx_tasks.hpp"
#include "run_settings.hpp"

// How many of the next targets the Waypoints learner observes: a compile-time size of every
// network, so a build option rather than a flag. Its one definition (default 1) is the CMake
// cache variable CCGE_WAYPOINTS_OBSERVED_TARGETS in platform/host/CMakeLists.txt; why 1:
// docs/results.md.
#ifndef CCGE_WAYPOINTS_OBSERVED_TARGETS
#error "CCGE_WAYPOINTS_OBSERVED_TARGETS is set by platform/host/CMakeLists.txt"
#endif

namespace ccge::host::train {

inline constexpr int kWaypointsObservedTargets = CCGE_WAYPOINTS_OBSERVED_TARGETS;

// The PID oracle of a QuadX task, or (plain SAC) nothing: zeros, like rl::NoOracle, so both
// algorithms share one training-loop type per task.
class QuadXTaskOracle {
 public:
  QuadXTaskOracle(float dt, const control::QuadXOracleGains& gains, bool enabled) noexcept
      : pid_(dt, gains), enabled_(enabled) {}
  void reset() noexcept { pid_.reset(); }
  control::QuadXAction step(const float* obs) noexcept {
    return enabled_ ? pid_.step(obs) : control::QuadXAction{};
  }

 private:
  control::QuadXPidOracle pid_;
  bool enabled_;
};

struct WaypointsTask {
  static constexpr TaskId kId = TaskId::Waypoints;
  static constexpr bool kHasOracle = true;
  using Env = sim::QuadXWaypoints<kWaypointsObservedTargets>;
  using Oracle = QuadXTaskOracle;
  // The sparse reward unless asked (`ccge train --dense-reward`: training episodes only).
  static sim::QuadXWaypointsConfig config(bool dense_reward = false) {
    sim::QuadXWaypointsConfig c;
    c.sparse_reward = !dense_reward;
    return c;
  }
  static const char* validate() { return sim::validate(config()); }
  static std::unique_ptr<Env> make_env(bool dense_reward = false) {
    return std::make_unique<Env>(config(dense_reward));
  }
  static std::unique_ptr<Oracle> make_oracle(bool enabled) {
    return std::make_unique<Oracle>(1.0f / 30.0f, control::QuadXOracleGains{}, enabled);
  }
  static int max_episode_steps(const Env& env) { return env.max_steps(); }
};

struct HoverTask {
  static constexpr TaskId kId = TaskId::Hover;
  static constexpr bool kHasOracle = true;
  using Env = sim::QuadXHover;
  using Oracle = QuadXTaskOracle;
  static sim::QuadXHoverConfig config() { return {}; }
  static const char* validate() { return sim::validate(config()); }
  static std::unique_ptr<Env> make_env() { return std::make_unique<Env>(config()); }
  static std::unique_ptr<Oracle> make_oracle(bool enabled) {
    return std::make_unique<Oracle>(1.0f / 40.0f, control::QuadXOracleGains::hover(), enabled);
  }
  static int max_episode_steps(const Env& env) { return env.max_steps(); }
};

struct PendulumTask {
  static constexpr TaskId kId = TaskId::Pendulum;
  static constexpr bool kHasOracle = false;
  using Env = sim::Pendulum;
  using Oracle = rl::NoOracle<1>;
  static sim::PendulumConfig config() { return {}; }
  static const char* validate() { return config().error(); }
  static std::unique_ptr<Env> make_env() { return std::make_unique<Env>(config()); }
  static std::unique_ptr<Oracle> make_oracle(bool) { return std::make_unique<Oracle>(); }
  static int max_episode_steps(const Env& env) { return env.config().max_steps; }
};

}  // namespace ccge::host::train
