// The one place where the learner's normalised actions meet the vehicle's physical mode-0
// set-points (QuadX-Waypoints and QuadX-Hover, ../shared/reference/quadx-and-ccge.md 3):
//   a[0..2] in [-1, 1]  <->  body rates p, q, r in [-pi, pi] rad/s   (rate = pi * a)
//   a[3]    in [-1, 1]  <->  thrust T in [0, 0.8]                    (T = 0.4 * (a + 1))
// to_setpoint() clips out-of-range values and maps non-finite ones to 0 (the neutral action
// is zero rates and T = 0.4); it reports how many components it had to change, so the task
// can count them.
#pragma once

#include <array>
#include <cmath>

#include "ccge/control/quadx_rate_controller.hpp"

namespace ccge::control {

inline constexpr int kQuadXActionSize = 4;
inline constexpr float kQuadXMaxRate = 3.14159265f;
inline constexpr float kQuadXMaxThrust = 0.8f;

using QuadXAction = std::array<float, kQuadXActionSize>;

struct SanitizedSetpoint {
  QuadXSetpoint setpoint;
  int clipped = 0;     // components outside [-1, 1]
  int non_finite = 0;  // NaN or infinite components (replaced by 0)
};

inline SanitizedSetpoint to_setpoint(const QuadXAction& a) noexcept {
  SanitizedSetpoint out;
  float c[kQuadXActionSize];
  for (int i = 0; i < kQuadXActionSize; ++i) {
    float v = a[i];
    if (!std::isfinite(v)) {
      ++out.non_finite;
      v = 0.0f;
    } else if (v > 1.0f || v < -1.0f) {
      ++out.clipped;
      v = v > 1.0f ? 1.0f : -1.0f;
    }
    c[i] = v;
  }
  for (int i = 0; i < 3; ++i) out.setpoint.body_rates[i] = kQuadXMaxRate * c[i];
  out.setpoint.thrust = 0.5f * kQuadXMaxThrust * (c[3] + 1.0f);
  return out;
}

// Inverse map, clipped to [-1, 1]: used by oracles that compute physical set-points.
inline QuadXAction to_normalized(const QuadXSetpoint& s) noexcept {
  QuadXAction a{};
  // NaN (from a non-finite observation) becomes the neutral 0, like to_setpoint() does.
  auto clip1 = [](float v) { return v > 1.0f ? 1.0f : (v < -1.0f ? -1.0f : (v == v ? v : 0.0f)); };
  for (int i = 0; i < 3; ++i) a[i] = clip1(s.body_rates[i] / kQuadXMaxRate);
  a[3] = clip1(2.0f * s.thrust / kQuadXMaxThrust - 1.0f);
  return a;
}

}  // namespace ccge::control
