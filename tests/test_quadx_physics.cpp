// QuadX vehicle dynamics on ODE: free fall, hover, torques, drag, ground contact, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "ccge_sim/quadx.hpp"

namespace {

using ccge::sim::QuadX;
using ccge::sim::QuadXParams;
using ccge::sim::QuadXStartState;
using ccge::sim::ResetStatus;

constexpr double kDt = QuadX::kPhysicsDt;

QuadXStartState at(double x, double y, double z) {
  QuadXStartState s;
  s.position = {x, y, z};
  return s;
}

// Thrust of one rotor at a throttle.
double rotor_thrust(const QuadXParams& p, double throttle) {
  const double rpm = throttle * p.max_rpm();
  return p.kf * rpm * rpm;
}

TEST(QuadXPhysics, DerivedConstants) {
  const QuadXParams p;
  EXPECT_NEAR(p.max_rpm(), 39778.0, 1.0);
  EXPECT_NEAR(rotor_thrust(p, 1.0), 0.5, 1e-12);
  EXPECT_NEAR(p.hover_throttle(), 0.364, 5e-4);
  EXPECT_NEAR(4.0 * rotor_thrust(p, p.hover_throttle()), p.mass * p.gravity, 1e-12);
  EXPECT_EQ(ccge::sim::validate(p), nullptr);
}

TEST(QuadXPhysics, FreeFallMatchesGravity) {
  QuadXParams p;
  p.linear_drag = 0.0;  // pure gravity
  QuadX quad(p);
  ASSERT_EQ(quad.reset(at(0, 0, 20)), ResetStatus::kOk);
  quad.set_steady_motors({0, 0, 0, 0});
  const int n = 240;  // 1 s
  for (int i = 0; i < n; ++i) quad.physics_step();
  const double t = n * kDt;
  EXPECT_NEAR(quad.time(), t, 1e-12);
  EXPECT_NEAR(quad.world_linear_velocity()[2], -p.gravity * t, 1e-9);
  // Semi-implicit Euler: z = z0 - g dt^2 n (n + 1) / 2, within dt of the continuous parabola.
  EXPECT_NEAR(quad.state().position[2], 20.0 - 0.5 * p.gravity * t * t, p.gravity * t * kDt);
  EXPECT_NEAR(quad.state().position[2], 20.0 - p.gravity * kDt * kDt * n * (n + 1) / 2.0, 1e-9);
  EXPECT_EQ(quad.state().position[0], 0.0);
  EXPECT_EQ(quad.contact_count(), 0);
}

TEST(QuadXPhysics, HoverThrottleHoldsAltitude) {
  const QuadXParams p;
  QuadX quad(p);
  ASSERT_EQ(quad.reset(at(0, 0, 1)), ResetStatus::kOk);
  const double h = p.hover_throttle();
  quad.set_steady_motors({h, h, h, h});
  double max_drift = 0.0;
  for (int i = 0; i < 480; ++i) {  // 2 s
    quad.physics_step();
    max_drift = std::fmax(max_drift, std::fabs(quad.state().position[2] - 1.0));
  }
  std::printf("hover drift over 2 s at throttle %.5f (pwm held): %.3g m\n", h, max_drift);
  EXPECT_LT(max_drift, 0.05);
  EXPECT_LT(std::hypot(quad.state().position[0], quad.state().position[1]), 1e-9);
}

TEST(QuadXPhysics, HoverThrustThroughRateControllerHoldsAltitude) {
  const QuadXParams p;
  QuadX quad(p);
  ASSERT_EQ(quad.reset(at(0, 0, 1)), ResetStatus::kOk);
  ccge::control::QuadXSetpoint sp;
  sp.thrust = static_cast<float>(p.hover_throttle());
  const double h = static_cast<double>(sp.thrust);
  quad.set_steady_motors({h, h, h, h});
  double max_drift = 0.0;
  for (int i = 0; i < 240; ++i) {  // 2 s of 120 Hz control steps
    quad.control_step(sp);
    max_drift = std::fmax(max_drift, std::fabs(quad.state().position[2] - 1.0));
  }
  std::printf("hover drift over 2 s through the rate controller: %.3g m\n", max_drift);
  EXPECT_LT(max_drift, 0.05);
  EXPECT_EQ(quad.pwm()[0], h);
}

TEST(QuadXPhysics, MotorLagIsFirstOrder) {
  const QuadXParams p;
  QuadX quad(p);
  ASSERT_EQ(quad.reset(at(0, 0, 5)), ResetStatus::kOk);
  quad.set_pwm({1.0, 0.5, 0.25, 0.0});
  quad.physics_step();
  const double a = kDt / p.motor_tau;
  EXPECT_NEAR(quad.throttles()[0], a * 1.0, 1e-15);
  EXPECT_NEAR(quad.throttles()[1], a * 0.5, 1e-15);
  EXPECT_NEAR(quad.throttles()[2], a * 0.25, 1e-15);
  EXPECT_EQ(quad.throttles()[3], 0.0);
  quad.physics_step();
  EXPECT_NEAR(quad.throttles()[0], a + a * (1.0 - a), 1e-15);
}

// One physics step from rest with steady motors: angular acceleration = I^-1 tau.
std::array<double, 3> angular_acceleration(const std::array<double, 4>& throttle) {
  QuadX quad;
  EXPECT_EQ(quad.reset(at(0, 0, 2)), ResetStatus::kOk);
  quad.set_steady_motors(throttle);
  quad.physics_step();
  const std::array<double, 3> w = quad.state().angular_velocity;
  return {w[0] / kDt, w[1] / kDt, w[2] / kDt};
}

double relative_error(double measured, double expected) {
  return std::fabs(measured - expected) / std::fabs(expected);
}

TEST(QuadXPhysics, DifferentialThrustGivesIInverseTau) {
  const QuadXParams p;
  const double h = p.hover_throttle(), d = 0.05;
  const double up = rotor_thrust(p, h + d), down = rotor_thrust(p, h - d);
  // Roll: m1, m2 (+y) up, m0, m3 (-y) down. tau_x = sum y_i F_i.
  {
    const auto alpha = angular_acceleration({h - d, h + d, h + d, h - d});
    const double tau = p.arm * (2.0 * up - 2.0 * down);
    std::printf("roll: measured %.6g, expected %.6g rad/s^2 (error %.3g%%)\n", alpha[0],
                tau / p.inertia[0], 100.0 * relative_error(alpha[0], tau / p.inertia[0]));
    EXPECT_LT(relative_error(alpha[0], tau / p.inertia[0]), 0.02);
    EXPECT_NEAR(alpha[1], 0.0, 1e-6 * std::fabs(alpha[0]));
    EXPECT_NEAR(alpha[2], 0.0, 1e-6 * std::fabs(alpha[0]));
  }
  // Pitch: m1, m3 (-x) up, m0, m2 (+x) down. tau_y = -sum x_i F_i.
  {
    const auto alpha = angular_acceleration({h - d, h + d, h - d, h + d});
    const double tau = p.arm * (2.0 * up - 2.0 * down);
    std::printf("pitch: measured %.6g, expected %.6g rad/s^2\n", alpha[1], tau / p.inertia[1]);
    EXPECT_LT(relative_error(alpha[1], tau / p.inertia[1]), 0.02);
    EXPECT_NEAR(alpha[0], 0.0, 1e-6 * std::fabs(alpha[1]));
  }
  // Yaw: m2, m3 (reaction sign +) up, m0, m1 (-) down: tau_z = kq sum sign_i rpm_i^2.
  {
    const auto alpha = angular_acceleration({h - d, h - d, h + d, h + d});
    const double r_up = (h + d) * p.max_rpm(), r_down = (h - d) * p.max_rpm();
    const double tau = p.kq * (2.0 * r_up * r_up - 2.0 * r_down * r_down);
    std::printf("yaw: measured %.6g, expected %.6g rad/s^2\n", alpha[2], tau / p.inertia[2]);
    EXPECT_LT(relative_error(alpha[2], tau / p.inertia[2]), 0.02);
    EXPECT_NEAR(alpha[0], 0.0, 1e-6 * std::fabs(alpha[2]));
    EXPECT_NEAR(alpha[1], 0.0, 1e-6 * std::fabs(alpha[2]));
  }
}

TEST(QuadXPhysics, YawReactionTorqueDirection) {
  const QuadXParams p;
  const double h = p.hover_throttle();
  // Faster m2 and m3 (signs +) yaw positive; faster m0 and m1 (signs -) yaw negative.
  EXPECT_GT(angular_acceleration({h, h, h + 0.1, h + 0.1})[2], 0.0);
  EXPECT_LT(angular_acceleration({h + 0.1, h + 0.1, h, h})[2], 0.0);
  // Through the rate controller: a positive yaw-rate set-point yields a positive yaw rate.
  QuadX quad;
  ASSERT_EQ(quad.reset(at(0, 0, 2)), ResetStatus::kOk);
  quad.set_steady_motors({h, h, h, h});
  ccge::control::QuadXSetpoint sp;
  sp.thrust = static_cast<float>(h);
  sp.body_rates = {0.0f, 0.0f, 1.0f};
  for (int i = 0; i < 24; ++i) quad.control_step(sp);
  EXPECT_GT(quad.state().angular_velocity[2], 0.1);
  EXPECT_GT(quad.pwm()[2], quad.pwm()[0]);
}

TEST(QuadXPhysics, LinearDragOpposesMotion) {
  QuadXParams p;
  p.gravity = 0.0;
  for (double v0 : {3.0, -3.0}) {
    QuadX quad(p);
    QuadXStartState s = at(0, 0, 2);
    s.linear_velocity = {v0, 0.5 * v0, -v0};
    ASSERT_EQ(quad.reset(s), ResetStatus::kOk);
    quad.set_steady_motors({0, 0, 0, 0});
    quad.physics_step();
    const auto v = quad.world_linear_velocity();
    // Deceleration c v^2 / m on each axis, towards zero.
    const double expected = v0 - std::copysign(p.linear_drag * v0 * v0 / p.mass * kDt, v0);
    EXPECT_NEAR(v[0], expected, 1e-3 * std::fabs(v0 - expected));
    EXPECT_LT(std::fabs(v[0]), std::fabs(v0));
    EXPECT_LT(std::fabs(v[1]), std::fabs(0.5 * v0));
    EXPECT_LT(std::fabs(v[2]), std::fabs(v0));
    for (int i = 0; i < 240; ++i) quad.physics_step();
    const auto v1 = quad.world_linear_velocity();
    EXPECT_LT(std::fabs(v1[0]), std::fabs(v[0]));
    EXPECT_EQ(std::signbit(v1[0]), std::signbit(v0));  // slows, never reverses
  }
}

TEST(QuadXPhysics, AngularDragOpposesRotation) {
  QuadXParams p;
  p.gravity = 0.0;
  for (double w0 : {20.0, -20.0}) {
    QuadX quad(p);
    QuadXStartState s = at(0, 0, 2);
    s.angular_velocity = {0.0, 0.0, w0};  // about the body z axis (no gyroscopic coupling)
    ASSERT_EQ(quad.reset(s), ResetStatus::kOk);
    quad.set_steady_motors({0, 0, 0, 0});
    quad.physics_step();
    const double w = quad.state().angular_velocity[2];
    const double expected = w0 - std::copysign(p.angular_drag * w0 * w0 / p.inertia[2] * kDt, w0);
    EXPECT_NEAR(w, expected, 1e-3 * std::fabs(w0 - expected));
    EXPECT_LT(std::fabs(w), std::fabs(w0));
  }
}

TEST(QuadXPhysics, DropOntoGroundComesToRest) {
  QuadX quad;
  QuadXStartState s = at(0.3, -0.2, 0.5);
  s.euler = {0.2, -0.1, 0.5};
  ASSERT_EQ(quad.reset(s), ResetStatus::kOk);
  quad.set_steady_motors({0, 0, 0, 0});
  bool touched = false;
  for (int i = 0; i < 3 * 240; ++i) {
    quad.physics_step();
    touched = touched || quad.contact_count() > 0;
    ASSERT_GT(quad.state().position[2], 0.0) << "fell through the ground at step " << i;
  }
  EXPECT_TRUE(touched);
  EXPECT_TRUE(quad.ever_contacted());
  EXPECT_GT(quad.contact_count(), 0);
  const auto v = quad.world_linear_velocity();
  EXPECT_LT(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), 1e-3);
  const auto& w = quad.state().angular_velocity;
  EXPECT_LT(std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), 1e-2);
  // Resting flat on its box: centre at half the box height, level.
  EXPECT_NEAR(quad.state().position[2], 0.5 * quad.params().box[2], 2e-3);
  EXPECT_NEAR(quad.state().euler[0], 0.0, 1e-2);
  EXPECT_NEAR(quad.state().euler[1], 0.0, 1e-2);
}

TEST(QuadXPhysics, MotorNoiseIsZeroMeanAndOffByDefault) {
  {
    QuadX quad;
    ASSERT_EQ(quad.reset(at(0, 0, 50)), ResetStatus::kOk);
    quad.set_steady_motors({0.5, 0.5, 0.5, 0.5});
    quad.physics_step();
    EXPECT_EQ(quad.throttles()[0], 0.5);  // no noise by default
  }
  QuadXParams p;
  p.motor_noise = 0.02;
  p.gravity = 0.0;
  QuadX quad(p);
  ccge::Rng rng(11);
  ASSERT_EQ(quad.reset(at(0, 0, 50), {}, rng), ResetStatus::kOk);
  quad.set_steady_motors({0.5, 0.5, 0.5, 0.5});
  double sum = 0.0, sum_sq = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    quad.physics_step();
    sum += quad.throttles()[0];
    sum_sq += (quad.throttles()[0] - 0.5) * (quad.throttles()[0] - 0.5);
  }
  EXPECT_NEAR(sum / n, 0.5, 1e-3);         // no bias
  EXPECT_GT(std::sqrt(sum_sq / n), 5e-3);  // but noisy
}

TEST(QuadXPhysics, RandomisationIsReproducibleAndOffByDefault) {
  ccge::sim::QuadXRandomization r;
  r.position = 0.1;
  r.euler = 0.1;
  r.mass_fraction = 0.1;
  r.wind_force = 0.01;
  QuadX a, b;
  ccge::Rng ra(5), rb(5);
  ASSERT_EQ(a.reset(QuadXStartState{}, r, ra), ResetStatus::kOk);
  ASSERT_EQ(b.reset(QuadXStartState{}, r, rb), ResetStatus::kOk);
  EXPECT_EQ(a.state().position, b.state().position);
  EXPECT_EQ(a.mass(), b.mass());
  EXPECT_NE(a.state().position[0], 0.0);
  EXPECT_NE(a.mass(), a.params().mass);
  EXPECT_NE(a.wind()[0], 0.0);
  ccge::Rng rc(5);
  ASSERT_EQ(a.reset(QuadXStartState{}, {}, rc), ResetStatus::kOk);
  EXPECT_EQ(a.state().position[0], 0.0);
  EXPECT_EQ(a.mass(), a.params().mass);
  EXPECT_EQ(a.wind()[0], 0.0);
}

TEST(QuadXPhysics, WindAndMotorRandomisationActOnTheBody) {
  QuadXParams p;
  p.gravity = 0.0;
  p.linear_drag = 0.0;
  QuadX quad(p);
  ccge::sim::QuadXRandomization r;
  r.wind_force = 0.01;
  r.motor_fraction = 0.2;
  ccge::Rng rng(21);
  ASSERT_EQ(quad.reset(at(0, 0, 2), r, rng), ResetStatus::kOk);
  quad.set_steady_motors({0, 0, 0, 0});
  quad.physics_step();
  const auto wind = quad.wind();
  EXPECT_GT(std::hypot(wind[0], wind[1]), 0.0);
  const auto v = quad.world_linear_velocity();
  EXPECT_NEAR(v[0], wind[0] / quad.mass() * kDt, 1e-12);
  EXPECT_NEAR(v[1], wind[1] / quad.mass() * kDt, 1e-12);
  EXPECT_EQ(v[2], 0.0);
  // kf scaled: hover throttle of the nominal vehicle no longer balances gravity exactly.
  QuadX nominal(QuadXParams{}), scaled(QuadXParams{});
  ccge::Rng ra(21);
  ASSERT_EQ(scaled.reset(at(0, 0, 2), r, ra), ResetStatus::kOk);
  ASSERT_EQ(nominal.reset(at(0, 0, 2)), ResetStatus::kOk);
  const double h = QuadXParams{}.hover_throttle();
  for (QuadX* q : {&nominal, &scaled}) {
    q->set_steady_motors({h, h, h, h});
    for (int i = 0; i < 24; ++i) q->physics_step();
  }
  EXPECT_NEAR(nominal.world_linear_velocity()[2], 0.0, 1e-9);
  EXPECT_GT(std::fabs(scaled.world_linear_velocity()[2]), 1e-3);
}

TEST(QuadXPhysics, ResetRefusesBadStartStates) {
  QuadX quad;
  ASSERT_EQ(quad.reset(at(1, 2, 3)), ResetStatus::kOk);
  QuadXStartState bad = at(0, 0, 1);
  bad.position[1] = std::nan("");
  EXPECT_EQ(quad.reset(bad), ResetStatus::kNonFiniteStart);
  bad = at(0, 0, 1);
  bad.angular_velocity[2] = INFINITY;
  EXPECT_EQ(quad.reset(bad), ResetStatus::kNonFiniteStart);
  EXPECT_EQ(quad.reset(at(0, 0, -1)), ResetStatus::kStartBelowGround);
  EXPECT_NE(ccge::sim::validate(bad, quad.params()), nullptr);
  EXPECT_STRNE(ccge::sim::to_string(ResetStatus::kNonFiniteStart), "ok");
  // Nothing changed: still at the last good start.
  EXPECT_EQ(quad.state().position[0], 1.0);
  EXPECT_EQ(quad.state().position[2], 3.0);
  ccge::sim::QuadXRandomization r;
  r.mass_fraction = -1.0;
  ccge::Rng rng(1);
  EXPECT_EQ(quad.reset(at(0, 0, 1), r, rng), ResetStatus::kInvalidParameters);
}

TEST(QuadXPhysics, InvalidParametersAreRefused) {
  QuadXParams p;
  p.mass = -1.0;
  EXPECT_NE(ccge::sim::validate(p), nullptr);
  EXPECT_THROW(QuadX{p}, std::invalid_argument);
  p = QuadXParams{};
  p.kf = std::nan("");
  EXPECT_THROW(QuadX{p}, std::invalid_argument);
  p = QuadXParams{};
  p.motor_tau = 1e-4;  // shorter than a physics step: the explicit lag would overshoot
  EXPECT_THROW(QuadX{p}, std::invalid_argument);
}

TEST(QuadXPhysics, NonFiniteStateIsDetectedNotIntegrated) {
  QuadX quad;
  ASSERT_EQ(quad.reset(at(0, 0, 1)), ResetStatus::kOk);
  quad.inject_linear_velocity_for_testing({std::nan(""), 0.0, 0.0});
  quad.physics_step();
  EXPECT_TRUE(quad.diverged());
  ASSERT_EQ(quad.reset(at(0, 0, 1)), ResetStatus::kOk);
  EXPECT_FALSE(quad.diverged());
  quad.physics_step();
  EXPECT_TRUE(std::isfinite(quad.state().position[2]));
}

}  // namespace
