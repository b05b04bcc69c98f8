// The PID oracle the paper's CCGE runs used on QuadX-Waypoints
// (../shared/reference/quadx-and-ccge.md 4), stepped at the agent rate:
//   velocity set-point  = the next target's body-frame delta (x, y)
//   angle command       = velocity PID (Kp 1, Ki 1, Kd 1, limit 1) on set-point - body velocity,
//                         remapped to (roll, pitch) = (-out_y, out_x)
//   body rates (p, q)   = angle P (Kp 3, limit 0.4 pi) on angle command - (roll, pitch); r = 0
//   thrust              = height PID (Kp 0.3, Ki 0.5, limit 0.8) on delta_z - body v_z,
//                         clipped to [0, 0.8]
// The same structure holds a hover point for QuadX-Hover (its delta is observed like a target).
// reset() at every episode start; step() every agent step whichever policy acted, so the PID
// state follows the flight. The result is in the learner's normalised action space.
// An observation with a non-finite value among those the cascade reads (the target delta, the
// body velocity, roll and pitch) is not fed to the loops: step() repeats its last action (the
// neutral command before the first) and counts it, so one bad sensor reading cannot leave NaN
// in the integrators for the rest of the episode.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "ccge/control/oracle.hpp"
#include "ccge/control/pid.hpp"
#include "ccge/control/quadx_action.hpp"
#include "ccge/control/quadx_observation.hpp"

namespace ccge::control {

struct QuadXOracleGains {
  PidGains<2> velocity = PidGains<2>::with_limit({1.0f, 1.0f}, {1.0f, 1.0f}, {1.0f, 1.0f}, 1.0f);
  float angle_kp = 3.0f;
  float angle_limit = 0.4f * 3.14159265f;
  PidGains<1> height = PidGains<1>::with_limit({0.3f}, {0.5f}, {0.0f}, 0.8f);

  // The hover oracle for QuadX-Hover (stepped at 40 Hz): the same cascade with a stiffer height
  // loop (Kp 1, Ki 4). With the waypoint gains, which have no thrust feed-forward, the vehicle
  // sags ~33 cm while the integral builds up the hover thrust; these hold it within ~7 cm
  // (tests/test_quadx_tasks.cpp).
  static QuadXOracleGains hover() noexcept {
    QuadXOracleGains g;
    g.height = PidGains<1>::with_limit({1.0f}, {4.0f}, {0.0f}, 0.8f);
    return g;
  }
};

class QuadXPidOracle {
 public:
  explicit QuadXPidOracle(float dt, const QuadXOracleGains& gains = {}) noexcept
      : dt_(dt), gains_(gains), velocity_(gains.velocity), height_(gains.height) {}

  void reset() noexcept {
    velocity_.reset();
    height_.reset();
    last_ = to_normalized(QuadXSetpoint{});
  }

  // obs: a QuadX observation (quadx_observation.hpp) whose first target is the goal.
  QuadXAction step(const float* obs) noexcept {
    namespace o = quadx_obs;
    const float* delta = obs + o::kTargets;
    const float* v = obs + o::kLinearVelocity;
    const float read[] = {delta[0], delta[1], delta[2],           v[0],
                          v[1],     v[2],     obs[o::kEuler + 0], obs[o::kEuler + 1]};
    for (float x : read)
      if (!std::isfinite(x)) {
        ++rejected_observations_;
        return last_;
      }
    const std::array<float, 2> vel_out = velocity_.step({delta[0] - v[0], delta[1] - v[1]}, dt_);
    const float roll_cmd = -vel_out[1];
    const float pitch_cmd = vel_out[0];
    QuadXSetpoint sp;
    sp.body_rates[0] = clip(gains_.angle_kp * (roll_cmd - obs[o::kEuler + 0]), gains_.angle_limit);
    sp.body_rates[1] = clip(gains_.angle_kp * (pitch_cmd - obs[o::kEuler + 1]), gains_.angle_limit);
    sp.body_rates[2] = 0.0f;
    const float thrust = height_.step({delta[2] - v[2]}, dt_)[0];
    sp.thrust = thrust < 0.0f ? 0.0f : (thrust > kQuadXMaxThrust ? kQuadXMaxThrust : thrust);
    last_ = to_normalized(sp);
    return last_;
  }

  // Observations not fed to the loops (a non-finite value the cascade reads), since
  // construction.
  std::uint64_t rejected_observations() const noexcept { return rejected_observations_; }

 private:
  static float clip(float x, float limit) noexcept {
    return x > limit ? limit : (x < -limit ? -limit : x);
  }

  float dt_;
  QuadXOracleGains gains_;
  Pid<2> velocity_;
  Pid<1> height_;
  QuadXAction last_ = to_normalized(QuadXSetpoint{});
  std::uint64_t rejected_observations_ = 0;
};

static_assert(Oracle<QuadXPidOracle, kQuadXActionSize>);

}  // namespace ccge::control
