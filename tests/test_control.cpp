// Tests of core/include/ccge/control: the PID, the QuadX mode-0 rate controller and mixer, the
// normalised action <-> set-point map, and the PID oracle. Every expected value is worked out
// by hand from the formulas in the header comments and ../shared/reference/quadx-and-ccge.md
// (sections 2 and 4); the arithmetic is written next to each check.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>

#include "ccge/control/oracle.hpp"
#include "ccge/control/pid.hpp"
#include "ccge/control/quadx_action.hpp"
#include "ccge/control/quadx_observation.hpp"
#include "ccge/control/quadx_oracle.hpp"
#include "ccge/control/quadx_rate_controller.hpp"

namespace {

using namespace ccge::control;

constexpr double kPiD = 3.14159265358979323846;
constexpr double kTol = 1e-6;

// ---------------------------------------------------------------------------------------------
// Pid
// ---------------------------------------------------------------------------------------------

// Kp 0.5, Ki 0.5, Kd 0.1, integral limit 0.3, output limit 2, dt 0.1.
PidGains<1> test_gains() {
  PidGains<1> g;
  g.kp = {0.5f};
  g.ki = {0.5f};
  g.kd = {0.1f};
  g.integral_limit = {0.3f};
  g.output_limit = {2.0f};
  return g;
}

TEST(Pid, HandWorkedSteps) {
  Pid<1> pid(test_gains());
  // e = 1:    I = 0.5*1*0.1 = 0.05;  D = 0.1*(1-0)/0.1 = 1 (e_prev = 0);  out = 0.5+0.05+1
  EXPECT_NEAR(pid.step({1.0f}, 0.1f)[0], 1.55, kTol);
  EXPECT_NEAR(pid.integral()[0], 0.05, kTol);
  // e = 1:    I = 0.10;  D = 0;  out = 0.5 + 0.1
  EXPECT_NEAR(pid.step({1.0f}, 0.1f)[0], 0.6, kTol);
  // e = -0.5: I = 0.1 - 0.025 = 0.075;  D = 0.1*(-1.5)/0.1 = -1.5;  out = -0.25+0.075-1.5
  EXPECT_NEAR(pid.step({-0.5f}, 0.1f)[0], -1.675, kTol);
  // e = -0.5: I = 0.05;  D = 0;  out = -0.25 + 0.05
  EXPECT_NEAR(pid.step({-0.5f}, 0.1f)[0], -0.2, kTol);
}

TEST(Pid, IntegralIsClampedWithoutWindup) {
  Pid<1> pid(test_gains());
  // e = 2 each step: I = 0.1, 0.2, 0.3, then clamped at 0.3 (0.4 without the clamp).
  pid.step({2.0f}, 0.1f);
  pid.step({2.0f}, 0.1f);
  pid.step({2.0f}, 0.1f);
  for (int i = 0; i < 20; ++i) {
    const float out = pid.step({2.0f}, 0.1f)[0];
    EXPECT_NEAR(pid.integral()[0], 0.3, kTol);
    EXPECT_NEAR(out, 1.0 + 0.3, kTol);  // P = 1, D = 0
  }
  // Reversal: I = 0.3 - 0.1 = 0.2 (no wound-up excess to unwind first);
  // D = 0.1*(-2-2)/0.1 = -4; out = -1 + 0.2 - 4 = -4.8 -> output clamp -2.
  EXPECT_NEAR(pid.step({-2.0f}, 0.1f)[0], -2.0, kTol);
  EXPECT_NEAR(pid.integral()[0], 0.2, kTol);
  for (int i = 0; i < 30; ++i) pid.step({-2.0f}, 0.1f);
  EXPECT_NEAR(pid.integral()[0], -0.3, kTol);
}

TEST(Pid, OutputIsClamped) {
  Pid<1> pid(test_gains());
  // e = 10: P = 5, I = 0.5 -> 0.3, D = 10: 15.3 -> 2.
  EXPECT_NEAR(pid.step({10.0f}, 0.1f)[0], 2.0, kTol);
  Pid<1> neg(test_gains());
  EXPECT_NEAR(neg.step({-10.0f}, 0.1f)[0], -2.0, kTol);
}

TEST(Pid, DerivativeOnErrorStartsFromZero) {
  PidGains<1> g;
  g.kd = {0.2f};
  g.integral_limit = {10.0f};
  g.output_limit = {10.0f};
  Pid<1> pid(g);
  // D = 0.2 * (0.3 - 0) / 0.05 = 1.2 (the derivative kick of e_prev = 0).
  EXPECT_NEAR(pid.step({0.3f}, 0.05f)[0], 1.2, kTol);
  EXPECT_NEAR(pid.step({0.3f}, 0.05f)[0], 0.0, kTol);
  EXPECT_NEAR(pid.step({0.2f}, 0.05f)[0], 0.2 * -0.1 / 0.05, kTol);  // -0.4
}

TEST(Pid, ResetClearsIntegralAndPreviousError) {
  Pid<1> pid(test_gains());
  for (int i = 0; i < 5; ++i) pid.step({0.7f}, 0.1f);
  EXPECT_GT(pid.integral()[0], 0.1f);
  pid.reset();
  EXPECT_EQ(pid.integral()[0], 0.0f);
  // Behaves like a fresh controller (the derivative sees e_prev = 0 again).
  EXPECT_NEAR(pid.step({1.0f}, 0.1f)[0], 1.55, kTol);
}

TEST(Pid, ChannelsAreIndependentWithSeparateLimits) {
  PidGains<2> g;
  g.kp = {1.0f, 0.0f};
  g.ki = {0.0f, 1.0f};
  g.kd = {0.0f, 0.0f};
  g.integral_limit = {10.0f, 1.0f};
  g.output_limit = {10.0f, 0.2f};
  Pid<2> pid(g);
  // ch0: P only, 0.5.  ch1: I = 1*2*0.5 = 1 (at its limit 1), output clamped to 0.2.
  const auto out = pid.step({0.5f, 2.0f}, 0.5f);
  EXPECT_NEAR(out[0], 0.5, kTol);
  EXPECT_NEAR(out[1], 0.2, kTol);
  EXPECT_NEAR(pid.integral()[0], 0.0, kTol);
  EXPECT_NEAR(pid.integral()[1], 1.0, kTol);
}

TEST(Pid, GainsWithLimitAndValidity) {
  constexpr auto g = PidGains<2>::with_limit({1.0f, 2.0f}, {3.0f, 4.0f}, {5.0f, 6.0f}, 0.7f);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(g.integral_limit[i], 0.7f);
    EXPECT_EQ(g.output_limit[i], 0.7f);
  }
  EXPECT_EQ(g.kp[1], 2.0f);
  EXPECT_EQ(g.ki[0], 3.0f);
  EXPECT_EQ(g.kd[1], 6.0f);
  static_assert(g.valid());
  EXPECT_TRUE(PidGains<3>{}.valid());
  auto bad = g;
  bad.kd[1] = -1.0f;
  EXPECT_FALSE(bad.valid());
  bad = g;
  bad.output_limit[0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(bad.valid());
  bad = g;
  bad.ki[0] = -1e-9f;
  EXPECT_FALSE(bad.valid());
  bad = g;
  bad.kp[1] = -2.0f;
  EXPECT_FALSE(bad.valid());
  bad = g;
  bad.integral_limit[1] = -0.1f;
  EXPECT_FALSE(bad.valid());
}

// ---------------------------------------------------------------------------------------------
// QuadXRateController: ang_vel PID Kp [.04,.04,.08], Ki [5e-7,5e-7,2.7e-4], Kd [1e-4,1e-4,0],
// limit 1, dt = 1/120; mixer m0 [-1,-1,-1,1], m1 [1,1,-1,1], m2 [1,-1,1,1], m3 [-1,1,1,1].
// ---------------------------------------------------------------------------------------------

// Roll/pitch torque for a unit rate error at the first step: P 0.04 + I 5e-7/120 + D 1e-4*120.
constexpr double kUnitRollTorque = 0.04 + 5e-7 / 120.0 + 1e-4 * 120.0;  // 0.052000004
// Yaw: P 0.08 + I 2.7e-4/120, no D.
constexpr double kUnitYawTorque = 0.08 + 2.7e-4 / 120.0;  // 0.08000225

QuadXSetpoint setpoint(float p, float q, float r, float thrust) {
  QuadXSetpoint s;
  s.body_rates = {p, q, r};
  s.thrust = thrust;
  return s;
}

void expect_pwm(const std::array<float, 4>& pwm, double m0, double m1, double m2, double m3) {
  EXPECT_NEAR(pwm[0], m0, kTol);
  EXPECT_NEAR(pwm[1], m1, kTol);
  EXPECT_NEAR(pwm[2], m2, kTol);
  EXPECT_NEAR(pwm[3], m3, kTol);
}

TEST(QuadXRateController, ZeroRatesGiveThrustOnEveryMotor) {
  QuadXRateController c;
  for (float t : {0.05f, 0.364f, 0.4f, 0.8f, 1.0f}) {
    const auto pwm = c.step(setpoint(0, 0, 0, t), {0, 0, 0});
    for (float v : pwm) EXPECT_FLOAT_EQ(v, t);
  }
  static_assert(QuadXRateController::kDt == 1.0f / 120.0f);
}

TEST(QuadXRateController, MixerSignsPerAxis) {
  const double k = kUnitRollTorque, y = kUnitYawTorque;
  {  // +roll: m1, m2 (+y side) up; m0, m3 down.
    QuadXRateController c;
    expect_pwm(c.step(setpoint(1, 0, 0, 0.4f), {0, 0, 0}), 0.4 - k, 0.4 + k, 0.4 + k, 0.4 - k);
  }
  {  // +pitch: m1, m3 (-x side) up; m0, m2 down.
    QuadXRateController c;
    expect_pwm(c.step(setpoint(0, 1, 0, 0.4f), {0, 0, 0}), 0.4 - k, 0.4 + k, 0.4 - k, 0.4 + k);
  }
  {  // +yaw: m2, m3 (reaction torque +) up; m0, m1 down.
    QuadXRateController c;
    expect_pwm(c.step(setpoint(0, 0, 1, 0.4f), {0, 0, 0}), 0.4 - y, 0.4 - y, 0.4 + y, 0.4 + y);
  }
  {  // Error is set-point minus measurement: measured p = 0.5 with set-point 0 is a -roll command.
    QuadXRateController c;
    const double h = 0.5 * k;
    expect_pwm(c.step(setpoint(0, 0, 0, 0.4f), {0.5f, 0, 0}), 0.4 + h, 0.4 - h, 0.4 - h, 0.4 + h);
  }
}

// The mixer against the geometry, not the table: with thrust ~ pwm^2 at rotor (x_i, y_i) along
// body z, torque = sum r_i x F_i = (sum y_i F_i, -sum x_i F_i); yaw = sum s_i F_i with reaction
// signs [-,-,+,+]. Each rate command must produce torque about its own axis only, positive.
TEST(QuadXRateController, MixerMatchesRotorGeometry) {
  const double x[4] = {0.028, -0.028, 0.028, -0.028};
  const double y[4] = {-0.028, 0.028, 0.028, -0.028};
  const double s[4] = {-1, -1, 1, 1};
  for (int axis = 0; axis < 3; ++axis) {
    QuadXRateController c;
    std::array<float, 3> rates{};
    rates[axis] = 1.0f;
    const auto pwm = c.step(setpoint(rates[0], rates[1], rates[2], 0.4f), {0, 0, 0});
    double torque[3] = {0, 0, 0};
    for (int m = 0; m < 4; ++m) {
      const double f = double(pwm[m]) * pwm[m];
      torque[0] += y[m] * f;
      torque[1] += -x[m] * f;
      torque[2] += s[m] * f;
    }
    for (int j = 0; j < 3; ++j) {
      if (j == axis)
        EXPECT_GT(torque[j], 1e-5) << "axis " << axis;
      else
        EXPECT_NEAR(torque[j], 0.0, 1e-9) << "axis " << axis << " leaks into " << j;
    }
  }
}

TEST(QuadXRateController, PwmIsClippedTo005And1) {
  QuadXRateController c;
  for (float v : c.step(setpoint(0, 0, 0, 0.0f), {0, 0, 0})) EXPECT_FLOAT_EQ(v, 0.05f);
  for (float v : c.step(setpoint(0, 0, 0, -0.5f), {0, 0, 0})) EXPECT_FLOAT_EQ(v, 0.05f);
  for (float v : c.step(setpoint(0, 0, 0, 1.5f), {0, 0, 0})) EXPECT_FLOAT_EQ(v, 1.0f);
  {  // Full thrust plus +roll: m1, m2 saturate at 1; m0, m3 = 1 - k.
    QuadXRateController d;
    const double k = kUnitRollTorque;
    expect_pwm(d.step(setpoint(1, 0, 0, 1.0f), {0, 0, 0}), 1.0 - k, 1.0, 1.0, 1.0 - k);
  }
  {  // Huge roll error: torque clamped to 1 (P alone is 4): m0, m3 = 0.5 - 1 -> 0.05; m1, m2 =
     // 1.5 -> 1.
    QuadXRateController d;
    expect_pwm(d.step(setpoint(100, 0, 0, 0.5f), {0, 0, 0}), 0.05, 1.0, 1.0, 0.05);
  }
}

TEST(QuadXRateController, PidStateAcrossStepsAndReset) {
  QuadXRateController c;
  const double k = kUnitRollTorque;
  expect_pwm(c.step(setpoint(1, 0, 0, 0.4f), {0, 0, 0}), 0.4 - k, 0.4 + k, 0.4 + k, 0.4 - k);
  // Second step, same error: D = 0, I = 2 * 5e-7/120 -> torque 0.04 + 8.33e-9.
  const double k2 = 0.04 + 2 * 5e-7 / 120.0;
  expect_pwm(c.step(setpoint(1, 0, 0, 0.4f), {0, 0, 0}), 0.4 - k2, 0.4 + k2, 0.4 + k2, 0.4 - k2);
  c.reset();
  expect_pwm(c.step(setpoint(1, 0, 0, 0.4f), {0, 0, 0}), 0.4 - k, 0.4 + k, 0.4 + k, 0.4 - k);
  // Yaw integral: 120 steps (1 s) of unit error integrate Ki * 1 = 2.7e-4.
  QuadXRateController yaw;
  std::array<float, 4> pwm{};
  for (int i = 0; i < 120; ++i) pwm = yaw.step(setpoint(0, 0, 1, 0.4f), {0, 0, 0});
  const double t = 0.08 + 2.7e-4;
  expect_pwm(pwm, 0.4 - t, 0.4 - t, 0.4 + t, 0.4 + t);
}

// ---------------------------------------------------------------------------------------------
// quadx_action: rate = pi * a, T = 0.4 * (a + 1)
// ---------------------------------------------------------------------------------------------

TEST(QuadXAction, ToSetpointMapping) {
  auto s = to_setpoint({0.0f, 0.0f, 0.0f, 0.0f});
  EXPECT_EQ(s.clipped, 0);
  EXPECT_EQ(s.non_finite, 0);
  for (float r : s.setpoint.body_rates) EXPECT_EQ(r, 0.0f);
  EXPECT_NEAR(s.setpoint.thrust, 0.4, kTol);
  s = to_setpoint({1.0f, -1.0f, 0.5f, -1.0f});
  EXPECT_EQ(s.clipped, 0);  // the endpoints are in range
  EXPECT_NEAR(s.setpoint.body_rates[0], kPiD, 1e-6);
  EXPECT_NEAR(s.setpoint.body_rates[1], -kPiD, 1e-6);
  EXPECT_NEAR(s.setpoint.body_rates[2], kPiD / 2, 1e-6);
  EXPECT_EQ(s.setpoint.thrust, 0.0f);  // thrust endpoint 0, exactly
  s = to_setpoint({0.0f, 0.0f, 0.0f, 1.0f});
  EXPECT_FLOAT_EQ(s.setpoint.thrust, 0.8f);  // thrust endpoint 0.8
  s = to_setpoint({0.0f, 0.0f, 0.0f, -0.5f});
  EXPECT_NEAR(s.setpoint.thrust, 0.2, kTol);
  EXPECT_NEAR(kQuadXMaxRate, kPiD, 1e-6);
  EXPECT_FLOAT_EQ(kQuadXMaxThrust, 0.8f);
}

TEST(QuadXAction, ClipsAndCountsOutOfRange) {
  const auto s = to_setpoint({2.0f, -3.0f, 0.25f, 1.5f});
  EXPECT_EQ(s.clipped, 3);
  EXPECT_EQ(s.non_finite, 0);
  EXPECT_NEAR(s.setpoint.body_rates[0], kPiD, 1e-6);
  EXPECT_NEAR(s.setpoint.body_rates[1], -kPiD, 1e-6);
  EXPECT_NEAR(s.setpoint.body_rates[2], kPiD / 4, 1e-6);
  EXPECT_FLOAT_EQ(s.setpoint.thrust, 0.8f);
  const auto t = to_setpoint({0.0f, 0.0f, 0.0f, -1e30f});
  EXPECT_EQ(t.clipped, 1);
  EXPECT_EQ(t.setpoint.thrust, 0.0f);
  EXPECT_EQ(to_setpoint({1.0000001f, 0, 0, 0}).clipped, 1);
}

TEST(QuadXAction, NonFiniteBecomesNeutralAndIsCounted) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const auto s = to_setpoint({nan, inf, -inf, nan});
  EXPECT_EQ(s.non_finite, 4);
  EXPECT_EQ(s.clipped, 0);  // inf is counted as non-finite, not as clipped
  for (float r : s.setpoint.body_rates) EXPECT_EQ(r, 0.0f);
  EXPECT_NEAR(s.setpoint.thrust, 0.4, kTol);  // neutral thrust, a = 0
  const auto mixed = to_setpoint({nan, 5.0f, 0.5f, inf});
  EXPECT_EQ(mixed.non_finite, 2);
  EXPECT_EQ(mixed.clipped, 1);
}

TEST(QuadXAction, ToNormalizedInvertsAndClips) {
  QuadXSetpoint sp;
  sp.thrust = 0.0f;
  EXPECT_FLOAT_EQ(to_normalized(sp)[3], -1.0f);
  sp.thrust = 0.8f;
  EXPECT_FLOAT_EQ(to_normalized(sp)[3], 1.0f);
  sp.thrust = 0.4f;
  EXPECT_NEAR(to_normalized(sp)[3], 0.0, kTol);
  sp.thrust = 1.0f;  // beyond 0.8: clipped
  EXPECT_EQ(to_normalized(sp)[3], 1.0f);
  sp.thrust = -0.2f;
  EXPECT_EQ(to_normalized(sp)[3], -1.0f);
  sp.body_rates = {10.0f, -10.0f, 1.0f};
  const auto a = to_normalized(sp);
  EXPECT_EQ(a[0], 1.0f);
  EXPECT_EQ(a[1], -1.0f);
  EXPECT_NEAR(a[2], 1.0 / kPiD, kTol);
  // Round trip over a grid of in-range actions.
  for (float a0 = -1.0f; a0 <= 1.0f; a0 += 0.25f)
    for (float a3 = -1.0f; a3 <= 1.0f; a3 += 0.125f) {
      const QuadXAction in = {a0, -a0, 0.5f * a0, a3};
      const auto s = to_setpoint(in);
      const auto back = to_normalized(s.setpoint);
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(back[i], in[i], 1e-6) << a0 << " " << a3;
    }
}

// ---------------------------------------------------------------------------------------------
// QuadXPidOracle at dt = 1/30: velocity PID (1, 1, 1, limit 1) -> (roll, pitch) =
// (-out_y, out_x); rate = clip(3 * (cmd - angle), 0.4 pi); height PID (0.3, 0.5, 0, limit 0.8)
// on dz - vz, thrust clipped to [0, 0.8]; result normalised (rate / pi, T / 0.4 - 1).
// ---------------------------------------------------------------------------------------------

namespace ob = quadx_obs;
using Obs = std::array<float, ob::size(1)>;
constexpr float kDt = 1.0f / 30.0f;
constexpr double kMaxRateNorm = 0.4;  // clip(., 0.4 pi) / pi

Obs obs_with(std::array<float, 3> delta, std::array<float, 3> vel = {0, 0, 0},
             std::array<float, 3> euler = {0, 0, 0}) {
  Obs o{};
  for (int i = 0; i < 3; ++i) {
    o[ob::kTargets + i] = delta[i];
    o[ob::kLinearVelocity + i] = vel[i];
    o[ob::kEuler + i] = euler[i];
  }
  return o;
}

void expect_action(const QuadXAction& a, double p, double q, double r, double t) {
  EXPECT_NEAR(a[0], p, kTol);
  EXPECT_NEAR(a[1], q, kTol);
  EXPECT_NEAR(a[2], r, kTol);
  EXPECT_NEAR(a[3], t, kTol);
}

TEST(QuadXPidOracle, ObservationLayout) {
  static_assert(ob::size(1) == 23 && ob::size(3) == 29);
  static_assert(ob::kTargets == ob::kAttitudeSize);
}

TEST(QuadXPidOracle, ZeroDeltaAndVelocityGiveZeroRatesAndZeroThrust) {
  QuadXPidOracle o(kDt);
  const Obs obs = obs_with({0, 0, 0});
  // Height PID output 0 -> thrust 0 -> normalised -1; no rate commands.
  expect_action(o.step(obs.data()), 0, 0, 0, -1);
}

TEST(QuadXPidOracle, TargetAheadGivesPositivePitchRate) {
  QuadXPidOracle o(kDt);
  const Obs obs = obs_with({1, 0, 0});
  // e_x = 1: P 1 + I 1/30 + D 1*(1-0)*30 = 31.03 -> limit 1 = pitch_cmd; q = clip(3, 0.4 pi).
  expect_action(o.step(obs.data()), 0, kMaxRateNorm, 0, -1);
}

TEST(QuadXPidOracle, TargetToPlusYGivesNegativeRollRate) {
  QuadXPidOracle o(kDt);
  const Obs obs = obs_with({0, 1, 0});
  // out_y = 1 -> roll_cmd = -out_y = -1 -> p = clip(-3, 0.4 pi).
  expect_action(o.step(obs.data()), -kMaxRateNorm, 0, 0, -1);
}

TEST(QuadXPidOracle, UnsaturatedVelocityLoopByHand) {
  QuadXPidOracle o(kDt);
  const Obs ahead = obs_with({0.01f, 0, 0});
  // out_x = 0.01 + 0.01/30 + 0.01*30 = 0.3103333; q = 3 * 0.3103333 = 0.931 rad/s.
  expect_action(o.step(ahead.data()), 0, 3.0 * (0.01 + 0.01 / 30 + 0.3) / kPiD, 0, -1);
  // Same error again: I = 0.02/30, D = 0: out_x = 0.0106667, q = 0.032.
  expect_action(o.step(ahead.data()), 0, 3.0 * (0.01 + 0.02 / 30) / kPiD, 0, -1);
  // Moving sideways at +0.01 m/s with no target: e_y = -0.01, out_y = -0.3103333,
  // roll_cmd = +0.3103333: a positive roll to brake (+roll tilts thrust toward -y).
  QuadXPidOracle side(kDt);
  const Obs drift = obs_with({0, 0, 0}, {0, 0.01f, 0});
  expect_action(side.step(drift.data()), 3.0 * (0.01 + 0.01 / 30 + 0.3) / kPiD, 0, 0, -1);
}

TEST(QuadXPidOracle, AngleLoopFeedsBackTheAttitude) {
  QuadXPidOracle o(kDt);
  const Obs tilted = obs_with({0, 0, 0}, {0, 0, 0}, {0.1f, -0.2f, 0.7f});
  // p = 3 * (0 - 0.1) = -0.3; q = 3 * (0 + 0.2) = 0.6; yaw ignored, r = 0.
  expect_action(o.step(tilted.data()), -0.3 / kPiD, 0.6 / kPiD, 0, -1);
}

TEST(QuadXPidOracle, ForwardVelocityGivesNegativePitch) {
  QuadXPidOracle o(kDt);
  const Obs moving = obs_with({0, 0, 0}, {0.5f, 0, 0});
  // e_x = -0.5: -0.5 - 0.5/30 - 15 -> -1; q = clip(-3, 0.4 pi).
  expect_action(o.step(moving.data()), 0, -kMaxRateNorm, 0, -1);
}

TEST(QuadXPidOracle, HeightLoop) {
  const Obs level = obs_with({0, 0, 0});
  const Obs above = obs_with({0, 0, 1});
  QuadXPidOracle a(kDt), b(kDt);
  const float t_level = a.step(level.data())[3];
  const float t_above = b.step(above.data())[3];
  EXPECT_GT(t_above, t_level);
  // dz = 1: T = 0.3 + 0.5/30 = 0.3166667 -> T/0.4 - 1 = -0.2083333.
  EXPECT_NEAR(t_above, (0.3 + 0.5 / 30) / 0.4 - 1.0, kTol);
  // Climbing at 1 m/s with no height error: T = -0.3 - 0.5/30 < 0 -> clipped to 0 -> -1.
  QuadXPidOracle c(kDt);
  EXPECT_NEAR(c.step(obs_with({0, 0, 0}, {0, 0, 1}).data())[3], -1.0, kTol);
  // Sinking at 1 m/s at the target height: e = 0 - (-1) = 1 -> T = 0.3166667, as for dz = 1.
  QuadXPidOracle e(kDt);
  EXPECT_NEAR(e.step(obs_with({0, 0, 0}, {0, 0, -1}).data())[3], (0.3 + 0.5 / 30) / 0.4 - 1.0,
              kTol);
  // dz = 10: T = 3 + ... -> PID limit 0.8 -> normalised 1.
  QuadXPidOracle d(kDt);
  EXPECT_NEAR(d.step(obs_with({0, 0, 10}).data())[3], 1.0, kTol);
}

TEST(QuadXPidOracle, HeightIntegratorLimitAndMemory) {
  QuadXPidOracle o(kDt);
  const Obs above = obs_with({0, 0, 1});
  const Obs level = obs_with({0, 0, 0});
  const Obs below = obs_with({0, 0, -1});
  float t = 0.0f;
  for (int i = 0; i < 10; ++i) t = o.step(above.data())[3];
  // I = 10 * 0.5/30 = 0.1666667; T = 0.3 + 0.1666667 = 0.4666667 -> 0.1666667.
  EXPECT_NEAR(t, (0.3 + 10 * 0.5 / 30) / 0.4 - 1.0, kTol);
  // The integral persists: dz = 0 -> T = 0.1666667 -> -0.5833333.
  EXPECT_NEAR(o.step(level.data())[3], (10 * 0.5 / 30) / 0.4 - 1.0, kTol);
  // Integral limit 0.8: after 100 more steps I = 0.8 (1.83 unclamped); then dz = -1:
  // I = 0.8 - 0.5/30 = 0.7833333, T = -0.3 + 0.7833333 = 0.4833333 -> 0.2083333.
  for (int i = 0; i < 100; ++i) o.step(above.data());
  EXPECT_NEAR(o.step(below.data())[3], (-0.3 + 0.8 - 0.5 / 30) / 0.4 - 1.0, kTol);
}

TEST(QuadXPidOracle, ResetClearsTheIntegrators) {
  QuadXPidOracle o(kDt);
  const Obs obs = obs_with({0.01f, -0.01f, 1.0f});
  QuadXPidOracle fresh(kDt);
  const QuadXAction first = fresh.step(obs.data());
  for (int i = 0; i < 25; ++i) o.step(obs.data());
  const QuadXAction stale = o.step(obs.data());
  EXPECT_GT(std::fabs(stale[3] - first[3]), 0.1f);  // integrators have moved it
  o.reset();
  const QuadXAction again = o.step(obs.data());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(again[i], first[i]) << i;
  // And first itself is the hand value: out = 0.3103333 on x, -0.3103333 on y.
  const double v = 3.0 * (0.01 + 0.01 / 30 + 0.3) / kPiD;
  expect_action(first, v, v, 0, (0.3 + 0.5 / 30) / 0.4 - 1.0);
}

TEST(QuadXPidOracle, NonFiniteObservationRepeatsTheLastActionAndLeavesTheLoopsAlone) {
  QuadXPidOracle o(kDt), twin(kDt);
  const Obs a = obs_with({0.3f, -0.2f, 0.5f}), b = obs_with({-0.1f, 0.4f, 1.0f});
  const QuadXAction neutral = o.step([] {
    Obs bad = obs_with({0, 0, 0});
    bad[ob::kTargets] = std::numeric_limits<float>::quiet_NaN();
    return bad;
  }()
                                         .data());
  // Before any valid step: the neutral command (no rates, zero thrust).
  expect_action(neutral, 0, 0, 0, -1);
  const QuadXAction first = o.step(a.data());
  twin.step(a.data());
  // One bad value in each field the cascade reads: the last action again, nothing integrated.
  for (int field :
       {ob::kTargets, ob::kTargets + 2, ob::kLinearVelocity + 1, ob::kEuler, ob::kEuler + 1}) {
    for (float bad :
         {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
      Obs poisoned = b;
      poisoned[field] = bad;
      const QuadXAction held = o.step(poisoned.data());
      for (int i = 0; i < 4; ++i) EXPECT_EQ(held[i], first[i]) << field << " " << i;
    }
  }
  EXPECT_EQ(o.rejected_observations(), 11u);
  // The next finite observation gives what an oracle that never saw the bad ones gives.
  const QuadXAction after = o.step(b.data()), want = twin.step(b.data());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(after[i], want[i]) << i;
  // A bad value the cascade does not read (the yaw rate) is not a reason to hold.
  Obs yaw = b;
  yaw[ob::kAngularVelocity + 2] = std::numeric_limits<float>::quiet_NaN();
  o.step(yaw.data());
  EXPECT_EQ(o.rejected_observations(), 11u);
}

TEST(QuadXPidOracle, ReadsOnlyTheFirstTargetAndTheFeedbackStates) {
  std::array<float, ob::size(3)> big{};
  Obs small{};
  const float delta[3] = {0.3f, -0.2f, 0.5f};
  for (int i = 0; i < 3; ++i) big[ob::kTargets + i] = small[ob::kTargets + i] = delta[i];
  // Later targets, angular velocity, position, previous action and throttles are not inputs.
  for (int i = 3; i < 9; ++i) big[ob::kTargets + i] = 7.0f;
  for (int i = 0; i < 3; ++i) big[ob::kAngularVelocity + i] = 2.0f;
  for (int i = 0; i < 3; ++i) big[ob::kPosition + i] = -3.0f;
  for (int i = 0; i < 4; ++i) big[ob::kPreviousAction + i] = 0.9f;
  for (int i = 0; i < 4; ++i) big[ob::kThrottles + i] = 0.6f;
  big[ob::kEuler + 2] = 1.0f;  // yaw
  QuadXPidOracle a(kDt), b(kDt);
  for (int step = 0; step < 3; ++step) {
    const auto x = a.step(big.data());
    const auto y = b.step(small.data());
    for (int i = 0; i < 4; ++i) EXPECT_EQ(x[i], y[i]);
    EXPECT_EQ(x[2], 0.0f);  // yaw rate command is always 0
  }
}

}  // namespace

// --- The oracle interface ---------------------------------------------------------------

namespace {

TEST(OracleInterface, PidOracleAndCallablesModelIt) {
  static_assert(ccge::control::Oracle<ccge::control::QuadXPidOracle, 4>);
  static_assert(!ccge::control::Oracle<int, 4>);
  int calls = 0;
  auto scripted = ccge::control::make_oracle<4>([&calls](const float* obs) {
    ++calls;
    return std::array<float, 4>{obs[0], -obs[0], 0.0f, 1.0f};
  });
  static_assert(ccge::control::Oracle<decltype(scripted), 4>);
  const float obs[1] = {0.25f};
  scripted.reset();
  const std::array<float, 4> a = scripted.step(obs);
  EXPECT_EQ(a[0], 0.25f);
  EXPECT_EQ(a[1], -0.25f);
  EXPECT_EQ(a[3], 1.0f);
  EXPECT_EQ(calls, 1);
}

}  // namespace
