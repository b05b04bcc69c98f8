// Gymnasium's Pendulum-v1 (classic_control/pendulum.py) with its TimeLimit(200) wrapper, in
// float, header-only, allocation-free, no exceptions. A small task for testing the learner
// without the quad simulator. Dynamics and reward as Gymnasium computes them (theta = 0 upright):
//   u        = clip(max_torque * a, +-max_torque)      (a: the normalised action in [-1, 1])
//   cost     = angle_normalize(th)^2 + 0.1 thdot^2 + 0.001 u^2     (the OLD th, thdot)
//   newthdot = clip(thdot + (3 g / (2 l) sin(th) + 3 / (m l^2) u) dt, +-max_speed)   (OLD th)
//   newth    = th + newthdot dt                        (theta itself is not wrapped)
//   reward   = -cost; terminated is never set; truncated once max_steps steps have run.
// angle_normalize(x) = ((x + pi) mod 2 pi) - pi with Python's floored modulo.
// Observation (cos th, sin th, thdot). Reset: th ~ U[-pi, pi], thdot ~ U[-1, 1] from a
// ccge::Rng seeded with the reset seed (theta drawn first). Before the first reset the state is
// (0, 0), upright at rest. Stepping on after truncation keeps truncated set (the step count
// saturates at max_steps): the caller resets.
// The continuous dynamics conserve E = 0.5 thdot^2 + (3 g / (2 l)) cos th at zero torque; the
// update above is semi-implicit (symplectic) Euler, so E oscillates by O(dt) without drift.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "ccge/rng.hpp"
#include "ccge_sim/task.hpp"

namespace ccge::sim {

// Pendulum parameters, Gymnasium's values by default.
struct PendulumConfig {
  float g = 10.0f;                  // gravity (m/s^2), >= 0
  float m = 1.0f;                   // mass (kg), > 0
  float l = 1.0f;                   // length (m), > 0
  float dt = 0.05f;                 // step (s), > 0
  float max_speed = 8.0f;           // |thdot| clip (rad/s), > 0
  float max_torque = 2.0f;          // |u| limit; the action a in [-1, 1] maps to u = max_torque * a
  int max_steps = 200;              // TimeLimit: truncated on the max_steps-th step, >= 1
  float reset_theta = 3.14159265f;  // th ~ U[-reset_theta, reset_theta], >= 0
  float reset_theta_dot = 1.0f;     // thdot ~ U[-reset_theta_dot, reset_theta_dot], >= 0

  // nullptr when valid, else a static string naming the first offending field.
  constexpr const char* error() const noexcept {
    if (!(finite(g) && g >= 0.0f)) return "g must be finite and >= 0";
    if (!(finite(m) && m > 0.0f)) return "m must be finite and > 0";
    if (!(finite(l) && l > 0.0f)) return "l must be finite and > 0";
    if (!(finite(dt) && dt > 0.0f)) return "dt must be finite and > 0";
    if (!(finite(max_speed) && max_speed > 0.0f)) return "max_speed must be finite and > 0";
    if (!(finite(max_torque) && max_torque >= 0.0f)) return "max_torque must be finite and >= 0";
    if (!(max_steps >= 1)) return "max_steps must be >= 1";
    if (!(finite(reset_theta) && reset_theta >= 0.0f)) return "reset_theta must be finite and >= 0";
    if (!(finite(reset_theta_dot) && reset_theta_dot >= 0.0f))
      return "reset_theta_dot must be finite and >= 0";
    if (!finite(3.0f * g / (2.0f * l))) return "3 g / (2 l) overflows";
    if (!finite(3.0f / (m * l * l))) return "3 / (m l^2) overflows";
    return nullptr;
  }
  constexpr bool valid() const noexcept { return error() == nullptr; }

 private:
  static constexpr bool finite(float x) noexcept {
    return x >= -std::numeric_limits<float>::max() && x <= std::numeric_limits<float>::max();
  }
};

class Pendulum {
 public:
  static constexpr int kObservationSize = 3;
  static constexpr int kActionSize = 1;
  static constexpr float kPi = 3.14159265f;
  using Observation = std::array<float, kObservationSize>;
  using Action = std::array<float, kActionSize>;

  using Config = PendulumConfig;

  // An invalid config is refused: ok() is false, config_error() names the field, and the
  // pendulum runs with the default Config instead (so it stays safe to step).
  explicit Pendulum(const Config& config = {}) noexcept
      : config_error_(config.error()), config_(config_error_ ? Config{} : config) {}

  bool ok() const noexcept { return config_error_ == nullptr; }
  const char* config_error() const noexcept { return config_error_; }
  const Config& config() const noexcept { return config_; }

  Observation reset(std::uint64_t seed) noexcept {
    Rng rng(seed);
    const float theta = rng.uniform(-config_.reset_theta, config_.reset_theta);
    const float theta_dot = rng.uniform(-config_.reset_theta_dot, config_.reset_theta_dot);
    return reset_to(theta, theta_dot);
  }

  // Starts an episode from a given state (non-finite components are replaced by 0).
  Observation reset_to(float theta, float theta_dot) noexcept {
    theta_ = std::isfinite(theta) ? theta : 0.0f;
    theta_dot_ = std::isfinite(theta_dot) ? theta_dot : 0.0f;
    steps_ = 0;
    last_torque_ = 0.0f;
    return observation();
  }

  StepResult<kObservationSize> step(const Action& normalised_action) noexcept {
    StepResult<kObservationSize> r;
    float a = normalised_action[0];
    if (!std::isfinite(a)) {
      ++r.info.non_finite_actions;
      a = 0.0f;
    } else if (a > 1.0f || a < -1.0f) {
      ++r.info.clipped_actions;
      a = a > 1.0f ? 1.0f : -1.0f;
    }
    const Config& c = config_;
    const float u = clip(c.max_torque * a, c.max_torque);
    const float th = theta_;
    const float thdot = theta_dot_;
    const float an = angle_normalize(th);
    const float cost = an * an + 0.1f * (thdot * thdot) + 0.001f * (u * u);
    float newthdot =
        thdot + (3.0f * c.g / (2.0f * c.l) * std::sin(th) + 3.0f / (c.m * c.l * c.l) * u) * c.dt;
    newthdot = clip(newthdot, c.max_speed);
    theta_ = th + newthdot * c.dt;
    theta_dot_ = newthdot;
    last_torque_ = u;
    if (steps_ < c.max_steps) ++steps_;
    r.observation = observation();
    r.reward = -cost;
    r.terminated = false;
    r.truncated = steps_ >= c.max_steps;
    return r;
  }

  Observation observation() const noexcept {
    return {std::cos(theta_), std::sin(theta_), theta_dot_};
  }

  float theta() const noexcept { return theta_; }
  float theta_dot() const noexcept { return theta_dot_; }
  float last_torque() const noexcept { return last_torque_; }  // u of the last step
  int elapsed_steps() const noexcept { return steps_; }        // saturates at max_steps

  // ((x + pi) mod 2 pi) - pi, floored modulo as in Python: the result is in [-pi, pi].
  static float angle_normalize(float x) noexcept {
    constexpr float kTwoPi = 2.0f * kPi;
    float r = std::fmod(x + kPi, kTwoPi);
    if (r < 0.0f) r += kTwoPi;
    return r - kPi;
  }

 private:
  static constexpr float clip(float x, float limit) noexcept {
    return x > limit ? limit : (x < -limit ? -limit : x);
  }

  const char* config_error_;
  Config config_;
  float theta_ = 0.0f;
  float theta_dot_ = 0.0f;
  float last_torque_ = 0.0f;
  int steps_ = 0;
};

}  // namespace ccge::sim
