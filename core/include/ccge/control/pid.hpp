// A vector PID controller (N independent channels), float, allocation-free, as the cascaded
// controllers of PyFlyt's QuadX use it (docs/sim.md; ../shared/reference/quadx-and-ccge.md 2):
//   I   = clip(I + Ki * e * dt, +-integral_limit)
//   D   = Kd * (e - e_prev) / dt            (derivative on the error; e_prev starts at 0)
//   out = clip(Kp * e + I + D, +-output_limit)
#pragma once

#include <array>

namespace ccge::control {

template <int N>
struct PidGains {
  std::array<float, N> kp{};
  std::array<float, N> ki{};
  std::array<float, N> kd{};
  std::array<float, N> integral_limit{};
  std::array<float, N> output_limit{};

  // Gains with one limit for both the integral and the output, as in the reference tables.
  static constexpr PidGains with_limit(std::array<float, N> kp_, std::array<float, N> ki_,
                                       std::array<float, N> kd_, float limit) noexcept {
    PidGains g;
    g.kp = kp_;
    g.ki = ki_;
    g.kd = kd_;
    for (int i = 0; i < N; ++i) {
      g.integral_limit[i] = limit;
      g.output_limit[i] = limit;
    }
    return g;
  }

  constexpr bool valid() const noexcept {
    for (int i = 0; i < N; ++i)
      if (!(kp[i] >= 0.0f && ki[i] >= 0.0f && kd[i] >= 0.0f && integral_limit[i] >= 0.0f &&
            output_limit[i] >= 0.0f))
        return false;
    return true;
  }
};

template <int N>
class Pid {
 public:
  using Vector = std::array<float, N>;

  constexpr explicit Pid(const PidGains<N>& gains = {}) noexcept : gains_(gains) {}

  void reset() noexcept {
    integral_.fill(0.0f);
    previous_error_.fill(0.0f);
  }

  const PidGains<N>& gains() const noexcept { return gains_; }
  const Vector& integral() const noexcept { return integral_; }

  // One step with error e = setpoint - measurement over dt > 0 seconds.
  Vector step(const Vector& error, float dt) noexcept {
    Vector out{};
    for (int i = 0; i < N; ++i) {
      integral_[i] = clip(integral_[i] + gains_.ki[i] * error[i] * dt, gains_.integral_limit[i]);
      const float derivative = gains_.kd[i] * (error[i] - previous_error_[i]) / dt;
      previous_error_[i] = error[i];
      out[i] = clip(gains_.kp[i] * error[i] + integral_[i] + derivative, gains_.output_limit[i]);
    }
    return out;
  }

 private:
  static constexpr float clip(float x, float limit) noexcept {
    return x > limit ? limit : (x < -limit ? -limit : x);
  }

  PidGains<N> gains_;
  Vector integral_{};
  Vector previous_error_{};
};

}  // namespace ccge::control
