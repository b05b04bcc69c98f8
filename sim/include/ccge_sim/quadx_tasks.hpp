// QuadX-Waypoints and QuadX-Hover (../shared/reference/quadx-and-ccge.md 3, PyFlyt's
// quadx_waypoints_env / quadx_hover_env), with the Gymnasium-like interface of task.hpp:
//   Observation reset(std::uint64_t seed);
//   Result step(const Action& normalised_action);
// Actions are normalised [-1, 1] and reach the vehicle only through control::to_setpoint();
// clipped and non-finite components are counted in StepInfo. The observation's previous action
// is the sanitised normalised action. Rewards follow PyFlyt: each agent step starts at -0.1, the
// dense terms are added per controller substep, a reached target sets the step's reward to +100,
// a crash or leaving the dome sets it to -100 and terminates (a crash takes precedence over a
// target reached in the same substep). Time limit and all targets reached truncate.
// A non-finite simulator state ends the episode (terminated, info.diverged) and the vehicle is
// put back at the start so nothing non-finite reaches the learner or the next episode.
// Configurations are validated: validate(config) returns nullptr or a message, and the task
// constructors throw std::invalid_argument with that message.
// Both configurations carry a QuadXShift (quadx.hpp), off by default: the vehicle applies its
// wind, gusts, mass, inertia and weak motor; the task adds the initial-state spread to the
// start before the vehicle's reset and the sensor noise to every observation it returns
// (reset() and step(); observation() stays noise-free: the true state). The spread and noise
// streams are seeded from the episode's seed apart from its own stream (Rng(seed ^ a
// constant per stream)), so the targets and every other draw stay those of the unshifted
// episode, and a shifted episode is a function of its seed as well.
#pragma once

#include <array>
#include <cstdint>

#include "ccge/control/quadx_action.hpp"
#include "ccge/control/quadx_observation.hpp"
#include "ccge_sim/quadx.hpp"
#include "ccge_sim/task.hpp"

namespace ccge::sim {

struct QuadXWaypointsConfig {
  int num_targets = 5;          // the paper's CCGE runs (PyFlyt's default is 4)
  double reach_distance = 0.2;  // m
  double flight_dome = 5.0;     // m, radius around the origin
  int agent_hz = 30;            // must divide 120
  double max_duration = 10.0;   // s
  bool sparse_reward = true;
  QuadXStartState start{};  // (0, 0, 1) at rest
  QuadXRandomization randomization{};
  QuadXParams vehicle{};
  QuadXShift shift{};  // off by default
};

struct QuadXHoverConfig {
  double flight_dome = 3.0;
  int agent_hz = 40;
  double max_duration = 10.0;
  std::array<double, 3> hover_point{0.0, 0.0, 1.0};
  QuadXStartState start{};
  QuadXRandomization randomization{};
  QuadXParams vehicle{};
  QuadXShift shift{};  // off by default
};

inline constexpr int kQuadXMaxTargets = 16;

const char* validate(const QuadXWaypointsConfig& config);
const char* validate(const QuadXHoverConfig& config);

namespace detail {

// Shared by both tasks: the vehicle, the agent-step bookkeeping and the attitude observation.
class QuadXTaskBase {
 public:
  const QuadX& vehicle() const { return vehicle_; }
  QuadX& vehicle_for_testing() { return vehicle_; }
  int step_count() const { return step_count_; }
  int max_steps() const { return max_steps_; }
  int substeps_per_agent_step() const { return substeps_; }
  bool episode_over() const { return episode_over_; }

 protected:
  QuadXTaskBase(const QuadXParams& vehicle, int agent_hz, double max_duration);
  // Resets the vehicle (throws nothing: the start was validated with the config): the start
  // plus the shift's spread, the randomisation from rng, the shift's vehicle part; seeds the
  // sensor noise stream.
  void reset_vehicle(const QuadXStartState& start, const QuadXRandomization& r,
                     const QuadXShift& shift, std::uint64_t seed, Rng& rng);
  // The shift's sensor noise on a returned observation with `targets` target deltas.
  void add_sensor_noise(float* obs, int targets);
  // Sanitises the action into set-point and previous action, counting bad components.
  control::QuadXSetpoint begin_step(const control::QuadXAction& action, StepInfo& info);
  // obs[0..20): the attitude part of quadx_observation.hpp.
  void write_attitude(float* obs) const;
  // Body-frame delta R^T (target - position).
  void write_delta(const std::array<double, 3>& target, float* out) const;
  // Stepping after the episode ended: nothing moves, the final flags and info are repeated
  // (with this step's action counts). Returns true if that is the case.
  bool repeat_final_step(StepInfo& info, float& reward, bool& terminated, bool& truncated) const;
  // A non-finite vehicle state: put the vehicle back at the start, flag it; true if so.
  bool contain_divergence(StepInfo& info);
  // Ground contact or outside the dome (flags set in info); true if either.
  bool crashed_or_left_dome(StepInfo& info, double dome) const;
  // Counts the step, applies the time limit and remembers the final state of an episode.
  void end_step(const StepInfo& info, bool terminated, bool& truncated);

  QuadX vehicle_;
  QuadXStartState start_{};
  QuadXShift shift_{};
  Rng sensor_noise_rng_;
  control::QuadXAction previous_action_{};
  int substeps_;
  int max_steps_;
  int step_count_ = 0;
  bool episode_over_ = false;
  StepInfo last_info_{};  // the final step of an episode, repeated when stepped past its end
  bool last_terminated_ = false;
  bool last_truncated_ = false;
};

class WaypointsEngine : public QuadXTaskBase {
 public:
  explicit WaypointsEngine(const QuadXWaypointsConfig& config);
  void reset(std::uint64_t seed, float* obs, int observed_targets);
  void step(const control::QuadXAction& action, float* obs, int observed_targets, float& reward,
            bool& terminated, bool& truncated, StepInfo& info);
  void write_observation(float* obs, int observed_targets) const;

  const QuadXWaypointsConfig& config() const { return config_; }
  const std::array<double, 3>& target(int i) const { return targets_[i]; }
  int targets_reached() const { return reached_; }
  // Tests: replace the sampled targets of the current episode (count <= num_targets).
  void set_targets_for_testing(const std::array<double, 3>* targets, int count);

 private:
  double distance_to_active() const;
  // How many of the observed target slots hold a target (the rest are zero padding).
  int remaining_observed(int observed_targets) const;

  QuadXWaypointsConfig config_;
  std::array<std::array<double, 3>, kQuadXMaxTargets> targets_{};
  int num_targets_ = 0;
  int reached_ = 0;
  double distance_ = 0.0;
};

class HoverEngine : public QuadXTaskBase {
 public:
  explicit HoverEngine(const QuadXHoverConfig& config);
  void reset(std::uint64_t seed, float* obs);
  void step(const control::QuadXAction& action, float* obs, float& reward, bool& terminated,
            bool& truncated, StepInfo& info);
  void write_observation(float* obs) const;
  const QuadXHoverConfig& config() const { return config_; }

 private:
  QuadXHoverConfig config_;
};

}  // namespace detail

// QuadX-Waypoints observing the next `ObservedTargets` targets (zero-padded).
template <int ObservedTargets = 2>
class QuadXWaypoints : public detail::WaypointsEngine {
 public:
  static_assert(ObservedTargets >= 1 && ObservedTargets <= kQuadXMaxTargets);
  static constexpr int kObservedTargets = ObservedTargets;
  static constexpr int kObservationSize = control::quadx_obs::size(ObservedTargets);
  static constexpr int kActionSize = control::kQuadXActionSize;
  using Observation = std::array<float, kObservationSize>;
  using Action = control::QuadXAction;
  using Result = StepResult<kObservationSize>;

  explicit QuadXWaypoints(const QuadXWaypointsConfig& config = {}) : WaypointsEngine(config) {}

  Observation reset(std::uint64_t seed) {
    Observation obs{};
    WaypointsEngine::reset(seed, obs.data(), ObservedTargets);
    return obs;
  }

  Result step(const Action& action) {
    Result r;
    WaypointsEngine::step(action, r.observation.data(), ObservedTargets, r.reward, r.terminated,
                          r.truncated, r.info);
    return r;
  }

  Observation observation() const {
    Observation obs{};
    write_observation(obs.data(), ObservedTargets);
    return obs;
  }
};

// QuadX-Hover: observes the hover point as its one target delta.
class QuadXHover : public detail::HoverEngine {
 public:
  static constexpr int kObservationSize = control::quadx_obs::size(1);
  static constexpr int kActionSize = control::kQuadXActionSize;
  using Observation = std::array<float, kObservationSize>;
  using Action = control::QuadXAction;
  using Result = StepResult<kObservationSize>;

  explicit QuadXHover(const QuadXHoverConfig& config = {}) : HoverEngine(config) {}

  Observation reset(std::uint64_t seed) {
    Observation obs{};
    HoverEngine::reset(seed, obs.data());
    return obs;
  }

  Result step(const Action& action) {
    Result r;
    HoverEngine::step(action, r.observation.data(), r.reward, r.terminated, r.truncated, r.info);
    return r;
  }

  Observation observation() const {
    Observation obs{};
    write_observation(obs.data());
    return obs;
  }
};

}  // namespace ccge::sim
