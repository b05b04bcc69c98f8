// The QuadX vehicle's own mode-0 controller (PyFlyt QuadX flight mode 0): body-rate set-points
// and collective thrust in, motor PWM out. Runs at the vehicle control rate (120 Hz).
//   torque command = ang_vel PID(setpoint rates - measured body rates)   (limit 1)
//   pwm_i = clip(mixer_i . [roll, pitch, yaw, thrust], 0.05, 1)
// Mixer rows (m0..m3) over [roll, pitch, yaw, T]:
//   m0 (+x,-y) [-1,-1,-1, 1]   m1 (-x,+y) [ 1, 1,-1, 1]
//   m2 (+x,+y) [ 1,-1, 1, 1]   m3 (-x,-y) [-1, 1, 1, 1]
#pragma once

#include <array>

#include "ccge/control/pid.hpp"

namespace ccge::control {

struct QuadXSetpoint {
  std::array<float, 3> body_rates{};  // p, q, r in rad/s
  float thrust = 0.0f;                // collective thrust command in [0, 1]
};

class QuadXRateController {
 public:
  static constexpr float kDt = 1.0f / 120.0f;
  static constexpr float kMinPwm = 0.05f;
  static constexpr float kMaxPwm = 1.0f;
  static constexpr PidGains<3> kRateGains = PidGains<3>::with_limit(
      {0.04f, 0.04f, 0.08f}, {5e-7f, 5e-7f, 2.7e-4f}, {1e-4f, 1e-4f, 0.0f}, 1.0f);
  static constexpr float kMixer[4][4] = {
      {-1.0f, -1.0f, -1.0f, 1.0f},
      {1.0f, 1.0f, -1.0f, 1.0f},
      {1.0f, -1.0f, 1.0f, 1.0f},
      {-1.0f, 1.0f, 1.0f, 1.0f},
  };

  QuadXRateController() noexcept : rate_pid_(kRateGains) {}

  void reset() noexcept { rate_pid_.reset(); }

  // Motor PWM in [0.05, 1] for motors m0..m3.
  std::array<float, 4> step(const QuadXSetpoint& setpoint,
                            const std::array<float, 3>& body_rates) noexcept {
    std::array<float, 3> error{};
    for (int i = 0; i < 3; ++i) error[i] = setpoint.body_rates[i] - body_rates[i];
    const std::array<float, 3> torque = rate_pid_.step(error, kDt);
    const float command[4] = {torque[0], torque[1], torque[2], setpoint.thrust};
    std::array<float, 4> pwm{};
    for (int m = 0; m < 4; ++m) {
      float s = 0.0f;
      for (int j = 0; j < 4; ++j) s += kMixer[m][j] * command[j];
      pwm[m] = s < kMinPwm ? kMinPwm : (s > kMaxPwm ? kMaxPwm : s);
    }
    return pwm;
  }

 private:
  Pid<3> rate_pid_;
};

}  // namespace ccge::control
