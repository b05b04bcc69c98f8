// Distribution shifts of the QuadX simulator (QuadXShift): off by default (the same episodes,
// bit for bit, as a simulator without them), each with the physical effect it names, and bad
// values refused with the field's name.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/crc32.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

namespace o = ccge::control::quadx_obs;
using ccge::Rng;
using ccge::control::QuadXAction;
using ccge::control::QuadXOracleGains;
using ccge::control::QuadXPidOracle;
using ccge::sim::QuadX;
using ccge::sim::QuadXHover;
using ccge::sim::QuadXHoverConfig;
using ccge::sim::QuadXParams;
using ccge::sim::QuadXRandomization;
using ccge::sim::QuadXShift;
using ccge::sim::QuadXStartState;
using ccge::sim::QuadXWaypoints;
using ccge::sim::QuadXWaypointsConfig;
using ccge::sim::ResetStatus;

// CRC-32 over every observation and reward of `episodes` episodes flown by the PID oracle.
template <typename Task>
std::uint32_t episode_fingerprint(Task& task, QuadXPidOracle oracle, std::uint64_t first_seed,
                                  int episodes) {
  std::uint32_t crc = 0;
  auto add = [&crc](const void* p, std::size_t n) {
    crc = ccge::crc32(static_cast<const std::uint8_t*>(p), n, crc);
  };
  for (int e = 0; e < episodes; ++e) {
    auto obs = task.reset(first_seed + static_cast<std::uint64_t>(e));
    oracle.reset();
    add(obs.data(), sizeof obs);
    for (int step = 0; step < 1000; ++step) {
      const auto r = task.step(oracle.step(obs.data()));
      add(r.observation.data(), sizeof r.observation);
      add(&r.reward, sizeof r.reward);
      const std::uint8_t flags[2] = {r.terminated, r.truncated};
      add(flags, 2);
      obs = r.observation;
      if (r.terminated || r.truncated) break;
    }
  }
  return crc;
}

// Waypoints with the per-episode randomisation on (start jitter, mass, motors, wind force,
// motor noise), so every draw of the episode's stream is part of the fingerprint.
QuadXWaypointsConfig randomized_waypoints() {
  QuadXWaypointsConfig c;
  c.randomization.position = 0.1;
  c.randomization.euler = 0.05;
  c.randomization.linear_velocity = 0.1;
  c.randomization.angular_velocity = 0.1;
  c.randomization.mass_fraction = 0.1;
  c.randomization.motor_fraction = 0.05;
  c.randomization.wind_force = 0.01;
  c.vehicle.motor_noise = 0.02;
  return c;
}

// Fingerprints of the simulator without any shift (the same episodes must come out of it, bit
// for bit, when every shift is off), with GCC 12 on x86-64: GCC contracts
// a * b + c into FMAs where the target has them (-march=native), which changes the bits, so
// those builds have their own values.
#if defined(__FMA__)
constexpr std::uint32_t kWaypointsFingerprint = 0x0a77ecd7u;
constexpr std::uint32_t kRandomizedWaypointsFingerprint = 0x034a8ae8u;
constexpr std::uint32_t kHoverFingerprint = 0x757fb86bu;
#else
constexpr std::uint32_t kWaypointsFingerprint = 0xa421c443u;
constexpr std::uint32_t kRandomizedWaypointsFingerprint = 0xa9583637u;
constexpr std::uint32_t kHoverFingerprint = 0x8e700b49u;
#endif

TEST(QuadXShift, OffByDefaultGivesTheRecordedEpisodes) {
  QuadXWaypoints<1> waypoints;
  const std::uint32_t w = episode_fingerprint(waypoints, QuadXPidOracle(1.0f / 30.0f), 1, 3);
  QuadXWaypoints<1> randomized(randomized_waypoints());
  const std::uint32_t rw = episode_fingerprint(randomized, QuadXPidOracle(1.0f / 30.0f), 7, 3);
  QuadXHover hover;
  const std::uint32_t h =
      episode_fingerprint(hover, QuadXPidOracle(1.0f / 40.0f, QuadXOracleGains::hover()), 1, 2);
  std::printf("fingerprints: waypoints 0x%08xu, randomized 0x%08xu, hover 0x%08xu\n", w, rw, h);
  EXPECT_EQ(w, kWaypointsFingerprint);
  EXPECT_EQ(rw, kRandomizedWaypointsFingerprint);
  EXPECT_EQ(h, kHoverFingerprint);
}

TEST(QuadXShift, InactiveFieldsDoNotChangeAnything) {
  // Every shift off, with the fields that only matter when it is on set to other values.
  QuadXShift off;
  off.wind_direction = 1.3;
  off.gust_time_constant = 5.0;
  off.weak_motor = 2;
  QuadXWaypointsConfig c = randomized_waypoints();
  c.shift = off;
  QuadXWaypoints<1> task(c);
  EXPECT_EQ(episode_fingerprint(task, QuadXPidOracle(1.0f / 30.0f), 7, 3),
            kRandomizedWaypointsFingerprint);
  QuadXHoverConfig h;
  h.shift = off;
  QuadXHover hover(h);
  EXPECT_EQ(
      episode_fingerprint(hover, QuadXPidOracle(1.0f / 40.0f, QuadXOracleGains::hover()), 1, 2),
      kHoverFingerprint);
}

TEST(QuadXShift, AShiftChangesTheEpisode) {  // the fingerprint can tell
  QuadXWaypointsConfig c;
  c.shift.mass_scale = 1.01;
  QuadXWaypoints<1> task(c);
  EXPECT_NE(episode_fingerprint(task, QuadXPidOracle(1.0f / 30.0f), 1, 3), kWaypointsFingerprint);
}

// ---------------------------------------------------------------------------------------------
// The vehicle's part, against hand-worked physics.

QuadXStartState at_height(double z) {
  QuadXStartState s;
  s.position = {0.0, 0.0, z};
  return s;
}

void reset_with(QuadX& quad, const QuadXShift& shift, double z = 2.0, std::uint64_t seed = 1) {
  Rng rng(seed);
  ASSERT_EQ(quad.reset(at_height(z), QuadXRandomization{}, shift, rng), ResetStatus::kOk);
}

// Drag on the velocity relative to the air, per body axis, level vehicle: along each world
// axis m du/dt = -c u |u| with u = w - v, u(0) = w, so v = w - w / (1 + c w t / m) and the
// displacement is x(t) = w t - (m / c) ln(1 + c w t / m) (w >= 0; mirrored for w < 0).
double drift_along_axis(double w, double t, double mass, double c) {
  const double a = std::fabs(w);
  const double x = a * t - (mass / c) * std::log1p(c * a * t / mass);
  return w < 0.0 ? -x : x;
}

TEST(QuadXShift, SteadyWindPushesAlongItsDirection) {
  const QuadXParams p;
  QuadXShift shift;
  shift.wind_speed = 4.0;
  shift.wind_direction = 2.0;  // towards (-0.42, 0.91)
  QuadX quad;
  reset_with(quad, shift);
  const double wx = 4.0 * std::cos(2.0), wy = 4.0 * std::sin(2.0);
  EXPECT_DOUBLE_EQ(quad.air_velocity()[0], wx);
  EXPECT_DOUBLE_EQ(quad.air_velocity()[1], wy);
  EXPECT_EQ(quad.air_velocity()[2], 0.0);
  const double h = p.hover_throttle();
  quad.set_steady_motors({h, h, h, h});
  const int steps = 3 * 240;  // 3 s
  for (int i = 0; i < steps; ++i) quad.physics_step();
  const double t = steps * QuadX::kPhysicsDt;
  const double ex = drift_along_axis(wx, t, p.mass, p.linear_drag);
  const double ey = drift_along_axis(wy, t, p.mass, p.linear_drag);
  const auto& pos = quad.state().position;
  std::printf("wind 4 m/s for 3 s: drift (%.5f, %.5f) m, hand-worked (%.5f, %.5f), dz %.2g\n",
              pos[0], pos[1], ex, ey, pos[2] - 2.0);
  EXPECT_LT(ex, -0.1);  // the drift is large enough to measure
  EXPECT_GT(ey, 0.3);
  EXPECT_NEAR(pos[0], ex, 0.01 * std::fabs(ex));
  EXPECT_NEAR(pos[1], ey, 0.01 * std::fabs(ey));
  EXPECT_NEAR(pos[2], 2.0, 1e-6);  // level: the horizontal wind does not lift or sink it
  for (double e : quad.state().euler) EXPECT_NEAR(e, 0.0, 1e-9);  // no torque from the drag
  // Without the shift the same hover does not move.
  QuadX still;
  reset_with(still, QuadXShift{});
  still.set_steady_motors({h, h, h, h});
  for (int i = 0; i < steps; ++i) still.physics_step();
  EXPECT_NEAR(still.state().position[0], 0.0, 1e-9);
  EXPECT_NEAR(still.state().position[1], 0.0, 1e-9);
}

TEST(QuadXShift, GustsAreAGaussMarkovProcessOfTheGivenStdAndTimeConstant) {
  const QuadXParams p;
  QuadXShift shift;
  shift.wind_speed = 1.0;  // towards +x
  shift.gust_std = 1.5;
  shift.gust_time_constant = 0.25;
  const double h = p.hover_throttle();
  const int lag = 60;  // 0.25 s at 240 Hz: the correlation there is e^-1
  double sum[2] = {}, sum2[2] = {}, cross[2] = {};
  long n = 0, pairs = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    QuadX quad;
    reset_with(quad, shift, 2.0, seed);
    quad.set_steady_motors({h, h, h, h});
    std::vector<double> gx, gy;
    for (int i = 0; i < 240 * 20; ++i) {  // 20 s per episode
      quad.physics_step();
      gx.push_back(quad.air_velocity()[0] - 1.0);
      gy.push_back(quad.air_velocity()[1]);
      EXPECT_EQ(quad.air_velocity()[2], 0.0);
    }
    for (std::size_t i = 0; i < gx.size(); ++i) {
      const double g[2] = {gx[i], gy[i]};
      for (int a = 0; a < 2; ++a) {
        sum[a] += g[a];
        sum2[a] += g[a] * g[a];
      }
      ++n;
      if (i + lag < gx.size()) {
        cross[0] += gx[i] * gx[i + lag];
        cross[1] += gy[i] * gy[i + lag];
        ++pairs;
      }
    }
  }
  for (int a = 0; a < 2; ++a) {
    const double mean = sum[a] / n, var = sum2[a] / n - mean * mean;
    const double corr = cross[a] / pairs / (sum2[a] / n);
    std::printf("gust axis %d: mean %.3f m/s, std %.3f m/s (1.5), correlation at tau %.3f (%.3f)\n",
                a, mean, std::sqrt(var), corr, std::exp(-1.0));
    EXPECT_NEAR(mean, 0.0, 0.15);
    EXPECT_NEAR(std::sqrt(var), 1.5, 0.1);
    EXPECT_NEAR(corr, std::exp(-1.0), 0.06);
  }
  // Reproducible from the reset's stream; another seed gives other gusts.
  QuadX a, b, c;
  reset_with(a, shift, 2.0, 5);
  reset_with(b, shift, 2.0, 5);
  reset_with(c, shift, 2.0, 6);
  for (int i = 0; i < 100; ++i) {
    a.physics_step();
    b.physics_step();
    c.physics_step();
  }
  EXPECT_EQ(a.air_velocity(), b.air_velocity());
  EXPECT_NE(a.air_velocity(), c.air_velocity());
}

TEST(QuadXShift, HeavierVehicleNeedsSqrtMassMoreThrottle) {
  const QuadXParams p;
  QuadXShift shift;
  shift.mass_scale = 1.2;
  const double h = p.hover_throttle();
  // Thrust ~ throttle^2: sqrt(1.2) x the hover throttle holds the heavier vehicle ...
  {
    QuadX quad;
    reset_with(quad, shift);
    EXPECT_DOUBLE_EQ(quad.mass(), 1.2 * p.mass);
    const double t = h * std::sqrt(1.2);
    quad.set_steady_motors({t, t, t, t});
    for (int i = 0; i < 240; ++i) quad.physics_step();
    EXPECT_NEAR(quad.state().position[2], 2.0, 1e-6);
  }
  // ... and the nominal hover throttle lets it sink at g (1 - 1 / 1.2) (drag is ~1% here).
  {
    QuadX quad;
    reset_with(quad, shift);
    quad.set_steady_motors({h, h, h, h});
    for (int i = 0; i < 120; ++i) quad.physics_step();
    const double expected = -p.gravity * (1.0 - 1.0 / 1.2) * 0.5;
    EXPECT_NEAR(quad.world_linear_velocity()[2], expected, 0.02 * std::fabs(expected));
  }
  // The hover oracle's height loop finds it: its mean throttle over the last 5 s of a hover
  // episode rises by sqrt(1.2).
  auto mean_throttle = [](const QuadXShift& s) {
    QuadXHoverConfig c;
    c.shift = s;
    QuadXHover task(c);
    QuadXPidOracle oracle(1.0f / 40.0f, QuadXOracleGains::hover());
    auto obs = task.reset(3);
    oracle.reset();
    double sum = 0.0;
    int n = 0;
    for (int step = 0; step < 400; ++step) {
      const auto r = task.step(oracle.step(obs.data()));
      obs = r.observation;
      EXPECT_FALSE(r.terminated);
      if (step >= 200)
        for (int m = 0; m < 4; ++m, ++n) sum += obs[o::kThrottles + m];
    }
    return sum / n;
  };
  const double nominal = mean_throttle(QuadXShift{}), heavy = mean_throttle(shift);
  std::printf("hover oracle mean throttle: %.5f nominal, %.5f at mass x1.2 (ratio %.5f, %.5f)\n",
              nominal, heavy, heavy / nominal, std::sqrt(1.2));
  EXPECT_NEAR(heavy / nominal, std::sqrt(1.2), 0.005);
}

// One physics step from rest with steady motors: angular acceleration (body frame).
std::array<double, 3> angular_acceleration(const QuadXShift& shift,
                                           const std::array<double, 4>& throttle) {
  QuadX quad;
  reset_with(quad, shift);
  quad.set_steady_motors(throttle);
  quad.physics_step();
  const std::array<double, 3> w = quad.state().angular_velocity;
  return {w[0] / QuadX::kPhysicsDt, w[1] / QuadX::kPhysicsDt, w[2] / QuadX::kPhysicsDt};
}

TEST(QuadXShift, InertiaScaleDividesTheAngularAcceleration) {
  const QuadXParams p;
  const double h = p.hover_throttle(), d = 0.05;
  const std::array<double, 4> roll = {h - d, h + d, h + d, h - d};
  QuadXShift shift;
  shift.inertia_scale = 2.5;
  const auto nominal = angular_acceleration(QuadXShift{}, roll);
  const auto scaled = angular_acceleration(shift, roll);
  EXPECT_GT(nominal[0], 10.0);
  EXPECT_NEAR(scaled[0], nominal[0] / 2.5, 1e-9 * nominal[0]);
  // The mass is not scaled: the same throttle still hovers.
  QuadX quad;
  reset_with(quad, shift);
  quad.set_steady_motors({h, h, h, h});
  for (int i = 0; i < 240; ++i) quad.physics_step();
  EXPECT_NEAR(quad.state().position[2], 2.0, 1e-6);
}

TEST(QuadXShift, WeakMotorGivesTheTorqueOfItsMissingThrust) {
  const QuadXParams p;
  const double h = p.hover_throttle(), scale = 0.7;
  const double rpm = h * p.max_rpm(), f = p.kf * rpm * rpm;
  for (int m = 0; m < 4; ++m) {
    QuadXShift shift;
    shift.weak_motor = m;
    shift.weak_motor_thrust_scale = scale;
    const auto alpha = angular_acceleration(shift, {h, h, h, h});
    // The missing thrust df = (scale - 1) f at (x, y): tau = (y df, -x df, 0); its reaction
    // torque sign kq rpm^2 is scaled as well: tau_z = sign (scale - 1) kq rpm^2.
    const double df = (scale - 1.0) * f;
    const double tau[3] = {ccge::sim::kRotorY[m] * p.arm * df, -ccge::sim::kRotorX[m] * p.arm * df,
                           ccge::sim::kRotorTorqueSign[m] * (scale - 1.0) * p.kq * rpm * rpm};
    for (int i = 0; i < 3; ++i) {
      const double expected = tau[i] / p.inertia[i];
      EXPECT_GT(std::fabs(expected), 1.0);
      EXPECT_NEAR(alpha[i], expected, 0.02 * std::fabs(expected)) << "motor " << m << " axis " << i;
      EXPECT_EQ(alpha[i] > 0.0, expected > 0.0) << "motor " << m << " axis " << i;
    }
  }
  // Motor 0 sits at (+x, -y) and turns with reaction sign -: weakened, it rolls the vehicle
  // right (+), pitches it up (+) and yaws it left (+).
  QuadXShift m0;
  m0.weak_motor_thrust_scale = scale;
  const auto a0 = angular_acceleration(m0, {h, h, h, h});
  EXPECT_GT(a0[0], 0.0);
  EXPECT_GT(a0[1], 0.0);
  EXPECT_GT(a0[2], 0.0);
}

// ---------------------------------------------------------------------------------------------
// The task's part.

TEST(QuadXShift, SensorNoiseHasTheGivenStdOnTheReturnedObservationOnly) {
  QuadXHoverConfig noisy;
  noisy.shift.noise_angular_velocity = 0.2;
  noisy.shift.noise_euler = 0.05;
  noisy.shift.noise_linear_velocity = 0.1;
  noisy.shift.noise_position = 0.03;
  const double sd[5] = {0.2, 0.05, 0.1, 0.03, 0.03};  // the last: the hover point's delta
  const int offset[5] = {o::kAngularVelocity, o::kEuler, o::kLinearVelocity, o::kPosition,
                         o::kTargets};
  // The hover oracle flies the noisy task: the returned observation minus the true one.
  QuadXHover task(noisy);
  double sum2[5] = {}, sum[5] = {};
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    QuadXPidOracle oracle(1.0f / 40.0f, QuadXOracleGains::hover());
    auto obs = task.reset(seed);
    for (int step = 0; step < 400; ++step) {
      const auto truth = task.observation();  // noise-free
      for (int g = 0; g < 5; ++g)
        for (int i = 0; i < 3; ++i) {
          const double e = obs[offset[g] + i] - truth[offset[g] + i];
          sum[g] += e;
          sum2[g] += e * e;
        }
      ++n;
      // Previous action and throttles are the vehicle's own: no noise.
      for (int i = o::kPreviousAction; i < o::kTargets; ++i) EXPECT_EQ(obs[i], truth[i]);
      const auto r = task.step(oracle.step(obs.data()));
      obs = r.observation;
      if (r.terminated || r.truncated) break;
    }
  }
  EXPECT_GE(n, 1600);
  for (int g = 0; g < 5; ++g) {
    const double mean = sum[g] / (3.0 * n), std_dev = std::sqrt(sum2[g] / (3.0 * n) - mean * mean);
    std::printf("noise group %d: std %.5f (%.5f), mean %.5f, %d samples\n", g, std_dev, sd[g], mean,
                3 * n);
    EXPECT_NEAR(std_dev, sd[g], 0.05 * sd[g]);  // the estimate's std is ~1.0%
    EXPECT_NEAR(mean, 0.0, 0.1 * sd[g]);
  }
  // An open-loop flight: the state, rewards and ends do not depend on the noise.
  QuadXHover a(noisy), clean(QuadXHoverConfig{});
  a.reset(5);
  clean.reset(5);
  for (int step = 0; step < 60; ++step) {
    const QuadXAction act = {0.02f * std::sin(0.1f * static_cast<float>(step)), 0.0f, 0.0f, -0.05f};
    const auto r = a.step(act), rc = clean.step(act);
    EXPECT_EQ(r.reward, rc.reward);
    EXPECT_EQ(r.terminated, rc.terminated);
    const auto truth = a.observation();
    EXPECT_EQ(std::memcmp(truth.data(), rc.observation.data(), sizeof truth), 0);
    EXPECT_NE(std::memcmp(r.observation.data(), rc.observation.data(), sizeof truth), 0);
  }
  // Reproducible from the episode's seed.
  const auto a1 = QuadXHover(noisy).reset(9), a2 = QuadXHover(noisy).reset(9);
  EXPECT_EQ(std::memcmp(a1.data(), a2.data(), sizeof a1), 0);
}

TEST(QuadXShift, SensorNoiseLeavesTheZeroPaddingOfAbsentTargets) {
  QuadXWaypointsConfig c;
  c.num_targets = 1;
  c.shift.noise_position = 0.05;
  QuadXWaypoints<3> task(c);
  const auto obs = task.reset(2);
  EXPECT_NE(obs[o::kTargets], task.observation()[o::kTargets]);
  for (int i = 3; i < 9; ++i) EXPECT_EQ(obs[o::kTargets + i], 0.0f);
}

TEST(QuadXShift, SpreadWidensTheStartAndKeepsTheTargets) {
  QuadXWaypointsConfig c;
  c.shift.spread_position = 0.5;
  c.shift.spread_euler = 0.2;
  c.shift.spread_linear_velocity = 0.3;
  c.shift.spread_angular_velocity = 0.4;
  QuadXWaypoints<1> task(c), plain;
  double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9}, roll_max = 0.0;
  for (std::uint64_t seed = 0; seed < 300; ++seed) {
    const auto obs = task.reset(seed);
    plain.reset(seed);
    for (int i = 0; i < 3; ++i) {
      const double p = obs[o::kPosition + i];
      lo[i] = std::min(lo[i], p);
      hi[i] = std::max(hi[i], p);
    }
    roll_max = std::max(roll_max, std::fabs(static_cast<double>(obs[o::kEuler])));
    EXPECT_LE(std::fabs(task.vehicle().world_linear_velocity()[0]), 0.3);
    for (int k = 0; k < 5; ++k) EXPECT_EQ(task.target(k), plain.target(k)) << "seed " << seed;
  }
  const double nominal[3] = {0.0, 0.0, 1.0};
  for (int i = 0; i < 3; ++i) {
    std::printf("start axis %d in [%.3f, %.3f] (nominal %.1f +- 0.5)\n", i, lo[i], hi[i],
                nominal[i]);
    EXPECT_GE(lo[i], nominal[i] - 0.5 - 1e-6);
    EXPECT_LE(hi[i], nominal[i] + 0.5 + 1e-6);
    EXPECT_LT(lo[i], nominal[i] - 0.45);  // 300 draws fill the range
    EXPECT_GT(hi[i], nominal[i] + 0.45);
  }
  EXPECT_LE(roll_max, 0.2 + 1e-6);
  EXPECT_GT(roll_max, 0.18);
}

TEST(QuadXShift, BadValuesAreRefusedWithTheFieldsName) {
  // Every field of the list: NaN, infinities and values just outside its range are refused
  // with its name; its bounds (where closed) are accepted.
  int fields = 0;
  QuadXShift list;
  for_each_field(list, [&fields](const auto& field) {
    ++fields;
    using V = std::remove_cvref_t<decltype(field.value)>;
    const std::string name = std::string("shift.") + field.name;
    std::vector<double> bad;
    if constexpr (std::is_floating_point_v<V>) {
      bad = {field.min - 1e-3 - std::fabs(field.min) * 1e-3,
             field.max + 1e-3 + std::fabs(field.max) * 1e-3, std::nan(""),
             static_cast<double>(INFINITY), -static_cast<double>(INFINITY)};
    } else {
      bad = {field.min - 1.0, field.max + 1.0};
    }
    if (field.min_open) bad.push_back(field.min);
    for (double v : bad) {
      QuadXShift s;
      for_each_field(s, [&](auto f) {
        if (std::string(f.name) == field.name) f.value = static_cast<V>(v);
      });
      const char* e = ccge::sim::validate(s);
      ASSERT_NE(e, nullptr) << name << " = " << v;
      EXPECT_EQ(std::string(e).rfind(name + " must be in ", 0), 0u) << e;
    }
    for (double v : {field.min, field.max}) {
      if (v == field.min && field.min_open) continue;
      QuadXShift s;
      for_each_field(s, [&](auto f) {
        if (std::string(f.name) == field.name) f.value = static_cast<V>(v);
      });
      EXPECT_EQ(ccge::sim::validate(s), nullptr) << name << " = " << v;
    }
  });
  EXPECT_EQ(fields, 16);
  std::printf("e.g. %s\n", [] {
    QuadXShift s;
    s.weak_motor_thrust_scale = 0.0;
    return ccge::sim::validate(s);
  }());
  EXPECT_EQ(ccge::sim::validate(QuadXShift{}), nullptr);

  // The tasks refuse them at construction, with the same message ...
  QuadXWaypointsConfig w;
  w.shift.mass_scale = 0.0;
  try {
    QuadXWaypoints<1> task(w);
    ADD_FAILURE() << "accepted shift.mass_scale = 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("shift.mass_scale"), std::string::npos) << e.what();
  }
  // ... including a spread that would start the vehicle underground or outside the dome.
  QuadXHoverConfig h;
  h.shift.spread_position = 0.995;
  EXPECT_NE(ccge::sim::validate(h), nullptr);
  EXPECT_NE(std::string(ccge::sim::validate(h)).find("shift.spread_position"), std::string::npos);
  QuadXHoverConfig far;
  far.start.position = {0.0, 0.0, 2.5};
  far.shift.spread_position = 0.4;
  EXPECT_NE(ccge::sim::validate(far), nullptr);
  // The vehicle's reset refuses them and changes nothing.
  QuadX quad;
  Rng rng(1);
  QuadXShift bad;
  bad.gust_std = -1.0;
  EXPECT_EQ(quad.reset(at_height(2.0), QuadXRandomization{}, bad, rng),
            ResetStatus::kInvalidParameters);
  EXPECT_EQ(quad.state().position[2], 1.0);  // still the constructor's start
}

}  // namespace
