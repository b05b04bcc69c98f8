// Tests of ccge::sim::Pendulum against Gymnasium's Pendulum-v1 formulas (re-derived here in
// double, independently of the header), its TimeLimit(200) truncation, seeding and action
// sanitising, and physical properties of the model (energy, small-oscillation period).
#include "ccge_sim/pendulum.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace {

using ccge::sim::Pendulum;

constexpr double kPiD = 3.14159265358979323846;

// Gymnasium's Pendulum-v1 step, transcribed in double from classic_control/pendulum.py.
struct GymParams {
  double g = 10.0, m = 1.0, l = 1.0, dt = 0.05, max_speed = 8.0, max_torque = 2.0;
};
struct GymStep {
  double th, thdot, reward;
};

// Python's float %: the result takes the sign of the divisor.
double py_mod(double a, double b) {
  double r = std::fmod(a, b);
  if (r != 0.0 && ((r < 0.0) != (b < 0.0))) r += b;
  return r;
}
double gym_angle_normalize(double x) { return py_mod(x + kPiD, 2.0 * kPiD) - kPiD; }

GymStep gym_step(double th, double thdot, double u, const GymParams& p = {}) {
  u = std::clamp(u, -p.max_torque, p.max_torque);
  const double costs = std::pow(gym_angle_normalize(th), 2) + 0.1 * thdot * thdot + 0.001 * (u * u);
  double newthdot =
      thdot + (3 * p.g / (2 * p.l) * std::sin(th) + 3.0 / (p.m * p.l * p.l) * u) * p.dt;
  newthdot = std::clamp(newthdot, -p.max_speed, p.max_speed);
  const double newth = th + newthdot * p.dt;
  return {newth, newthdot, -costs};
}

// Continuous-time invariant at zero torque: d/dt [0.5 thdot^2 + (3g/2l) cos th] =
// thdot (thddot - (3g/2l) sin th) = 0 with thddot = (3g/2l) sin th.
double energy(double th, double thdot, double g, double l) {
  return 0.5 * thdot * thdot + 1.5 * g / l * std::cos(th);
}

TEST(Pendulum, DefaultsAreGymnasiums) {
  const Pendulum::Config c;
  EXPECT_TRUE(c.valid());
  EXPECT_EQ(c.error(), nullptr);
  EXPECT_FLOAT_EQ(c.g, 10.0f);
  EXPECT_FLOAT_EQ(c.m, 1.0f);
  EXPECT_FLOAT_EQ(c.l, 1.0f);
  EXPECT_FLOAT_EQ(c.dt, 0.05f);
  EXPECT_FLOAT_EQ(c.max_speed, 8.0f);
  EXPECT_FLOAT_EQ(c.max_torque, 2.0f);
  EXPECT_EQ(c.max_steps, 200);
  EXPECT_FLOAT_EQ(c.reset_theta, static_cast<float>(kPiD));
  EXPECT_FLOAT_EQ(c.reset_theta_dot, 1.0f);
  static_assert(Pendulum::kObservationSize == 3 && Pendulum::kActionSize == 1);
  const Pendulum p;
  EXPECT_TRUE(p.ok());
  EXPECT_EQ(p.config_error(), nullptr);
}

// One step worked by hand: th = 0.3, thdot = -0.5, a = 0.25 -> u = 0.5.
//   sin(0.3) = 0.295520207;  thddot = 15 * 0.295520207 + 3 * 0.5 = 5.932803100
//   newthdot = -0.5 + 0.05 * 5.932803100 = -0.203359845
//   newth    = 0.3 + 0.05 * -0.203359845 = 0.289832008
//   cost     = 0.3^2 + 0.1 * 0.25 + 0.001 * 0.25 = 0.11525
TEST(Pendulum, OneStepByHand) {
  Pendulum p;
  p.reset_to(0.3f, -0.5f);
  const auto r = p.step({0.25f});
  EXPECT_NEAR(p.theta_dot(), -0.203359845, 1e-6);
  EXPECT_NEAR(p.theta(), 0.289832008, 1e-6);
  EXPECT_NEAR(r.reward, -0.11525, 1e-6);
  EXPECT_NEAR(p.last_torque(), 0.5, 1e-7);
  EXPECT_NEAR(r.observation[0], std::cos(0.289832008), 1e-6);
  EXPECT_NEAR(r.observation[1], std::sin(0.289832008), 1e-6);
  EXPECT_NEAR(r.observation[2], -0.203359845, 1e-6);
  EXPECT_FALSE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.info.clipped_actions, 0);
  EXPECT_EQ(r.info.non_finite_actions, 0);
  // The same numbers from the transcribed Gymnasium formula (checks the reference too).
  const GymStep g = gym_step(0.3, -0.5, 0.5);
  EXPECT_NEAR(g.thdot, -0.203359845, 1e-9);
  EXPECT_NEAR(g.th, 0.289832008, 1e-9);
  EXPECT_NEAR(g.reward, -0.11525, 1e-12);
}

// Speed clipping, and the cost uses the OLD state: th = 1.5, thdot = 7.9, a = 1 (u = 2):
//   newthdot = 7.9 + 0.05 * (15 sin 1.5 + 6) = 8.948... -> clipped to 8
//   newth    = 1.5 + 0.05 * 8 = 1.9           (theta from the clipped speed)
//   cost     = 2.25 + 0.1 * 62.41 + 0.001 * 4 = 8.495
TEST(Pendulum, SpeedClipAndCostOnOldState) {
  Pendulum p;
  p.reset_to(1.5f, 7.9f);
  const auto r = p.step({1.0f});
  EXPECT_FLOAT_EQ(p.theta_dot(), 8.0f);
  EXPECT_NEAR(p.theta(), 1.9, 1e-6);
  EXPECT_NEAR(r.reward, -8.495, 1e-5);
  EXPECT_EQ(r.info.clipped_actions, 0);  // a = 1 is in range
  // Negative side: th = -1.5, thdot = -7.9, a = -1 -> thdot = -8, th = -1.9.
  p.reset_to(-1.5f, -7.9f);
  const auto r2 = p.step({-1.0f});
  EXPECT_FLOAT_EQ(p.theta_dot(), -8.0f);
  EXPECT_NEAR(p.theta(), -1.9, 1e-6);
  EXPECT_NEAR(r2.reward, -8.495, 1e-5);
}

// New speed from the OLD theta (semi-implicit Euler), not from the updated one: at th = 0.5,
// thdot = 2, u = 0: newthdot = 2 + 0.75 sin(0.5) = 2.359569; using sin of the new theta
// (0.5 + 0.05 * 2.36 = 0.618) would give 2.434, far outside the tolerance.
TEST(Pendulum, SpeedUsesOldTheta) {
  Pendulum p;
  p.reset_to(0.5f, 2.0f);
  p.step({0.0f});
  EXPECT_NEAR(p.theta_dot(), 2.0 + 0.75 * 0.479425539, 1e-6);
  EXPECT_NEAR(p.theta(), 0.5 + 0.05 * (2.0 + 0.75 * 0.479425539), 1e-6);
}

// Reward uses the normalised angle: th = 4 -> 4 - 2 pi = -2.283185307; th = -4 -> +2.283...;
// th = 2 pi + 0.1 -> 0.1. Zero speed, zero torque.
TEST(Pendulum, RewardNormalisesTheAngle) {
  const double a = 4.0 - 2.0 * kPiD;  // -2.283185307
  struct Case {
    float th;
    double cost;
  } cases[] = {{4.0f, a * a},       {-4.0f, a * a}, {6.3831853f, 0.01},
               {-6.1831853f, 0.01}, {0.0f, 0.0},    {3.0f, 9.0}};
  for (const auto& c : cases) {
    Pendulum p;
    p.reset_to(c.th, 0.0f);
    EXPECT_NEAR(p.step({0.0f}).reward, -c.cost, 2e-5) << "th = " << c.th;
  }
  EXPECT_NEAR(Pendulum::angle_normalize(4.0f), a, 1e-6);
  EXPECT_NEAR(Pendulum::angle_normalize(-4.0f), -a, 1e-6);
  EXPECT_NEAR(Pendulum::angle_normalize(20.0f), gym_angle_normalize(20.0), 1e-5);
  EXPECT_NEAR(Pendulum::angle_normalize(-20.0f), gym_angle_normalize(-20.0), 1e-5);
  EXPECT_NEAR(Pendulum::angle_normalize(1.0f), 1.0, 1e-6);
  EXPECT_NEAR(Pendulum::angle_normalize(-1.0f), -1.0, 1e-6);
}

TEST(Pendulum, UprightAtRestIsAnEquilibriumWithZeroReward) {
  Pendulum p;
  const auto obs = p.reset_to(0.0f, 0.0f);
  EXPECT_FLOAT_EQ(obs[0], 1.0f);
  EXPECT_FLOAT_EQ(obs[1], 0.0f);
  for (int i = 0; i < 10; ++i) {
    const auto r = p.step({0.0f});
    EXPECT_EQ(r.reward, 0.0f);
    EXPECT_EQ(p.theta(), 0.0f);
    EXPECT_EQ(p.theta_dot(), 0.0f);
  }
}

// Along whole random episodes, every step matches the double Gymnasium step from the same
// (float) state, and the reward stays within Gymnasium's documented range
// [-(pi^2 + 0.1 * 64 + 0.001 * 4), 0] = [-16.2736044, 0].
TEST(Pendulum, EpisodesMatchGymnasiumStepByStep) {
  ccge::Rng actions(99);
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    Pendulum p;
    p.reset(seed);
    for (int t = 0; t < 200; ++t) {
      const float a = actions.uniform(-1.2f, 1.2f);
      const double th = p.theta(), thdot = p.theta_dot();
      const GymStep g = gym_step(th, thdot, 2.0 * std::clamp(double(a), -1.0, 1.0));
      const auto r = p.step({a});
      const double tol = 1e-5 * (1.0 + std::fabs(g.th));
      ASSERT_NEAR(p.theta_dot(), g.thdot, 1e-5) << "seed " << seed << " t " << t;
      ASSERT_NEAR(p.theta(), g.th, tol) << "seed " << seed << " t " << t;
      ASSERT_NEAR(r.reward, g.reward, 1e-4 * (1.0 + std::fabs(g.reward)));
      ASSERT_NEAR(r.observation[0], std::cos(g.th), tol);
      ASSERT_NEAR(r.observation[1], std::sin(g.th), tol);
      ASSERT_EQ(r.observation[2], p.theta_dot());
      ASSERT_GE(r.reward, -16.2736044f - 1e-4f);
      ASSERT_LE(r.reward, 0.0f);
      ASSERT_LE(std::fabs(p.theta_dot()), 8.0f);
      ASSERT_FALSE(r.terminated);
    }
  }
}

TEST(Pendulum, TruncatesAtExactly200Steps) {
  Pendulum p;
  for (std::uint64_t seed : {1u, 2u}) {
    p.reset(seed);
    EXPECT_EQ(p.elapsed_steps(), 0);
    for (int t = 1; t <= 200; ++t) {
      const auto r = p.step({0.3f});
      EXPECT_FALSE(r.terminated);
      EXPECT_EQ(r.truncated, t == 200) << "step " << t;
      EXPECT_EQ(p.elapsed_steps(), t);
    }
    // Stepping on without a reset keeps the episode truncated.
    EXPECT_TRUE(p.step({0.0f}).truncated);
  }
  Pendulum::Config c;
  c.max_steps = 5;
  Pendulum short_episode(c);
  ASSERT_TRUE(short_episode.ok());
  short_episode.reset(3);
  for (int t = 1; t <= 5; ++t) EXPECT_EQ(short_episode.step({0.0f}).truncated, t == 5);
  short_episode.reset_to(0.1f, 0.0f);  // reset_to restarts the count too
  EXPECT_FALSE(short_episode.step({0.0f}).truncated);
}

TEST(Pendulum, DeterministicFromTheSeed) {
  Pendulum a, b;
  const auto oa = a.reset(12345);
  b.reset(777);
  for (int t = 0; t < 30; ++t) b.step({0.9f});  // b has history; its reset must not depend on it
  const auto ob = b.reset(12345);
  EXPECT_EQ(std::memcmp(oa.data(), ob.data(), sizeof oa), 0);
  ccge::Rng actions(5);
  for (int t = 0; t < 200; ++t) {
    const float act = actions.uniform(-1.0f, 1.0f);
    const auto ra = a.step({act});
    const auto rb = b.step({act});
    ASSERT_EQ(std::memcmp(ra.observation.data(), rb.observation.data(), sizeof ra.observation), 0);
    ASSERT_EQ(ra.reward, rb.reward);
  }
  // Different seeds give different starts.
  Pendulum c;
  const auto o1 = c.reset(1);
  const auto o2 = c.reset(2);
  EXPECT_NE(std::memcmp(o1.data(), o2.data(), sizeof o1), 0);
}

// Reset draws theta then thetadot from ccge::Rng(seed), uniform over [-pi, pi] x [-1, 1].
TEST(Pendulum, ResetDistribution) {
  Pendulum p;
  for (std::uint64_t seed : {0u, 1u, 42u, 0xdeadbeefu}) {
    p.reset(seed);
    ccge::Rng rng(seed);
    const float th = rng.uniform(-3.14159265f, 3.14159265f);
    const float thd = rng.uniform(-1.0f, 1.0f);
    EXPECT_EQ(p.theta(), th);
    EXPECT_EQ(p.theta_dot(), thd);
  }
  const int n = 5000;
  double s_th = 0, s_th2 = 0, s_v = 0, s_v2 = 0;
  double min_th = 10, max_th = -10, min_v = 10, max_v = -10;
  for (int i = 0; i < n; ++i) {
    const auto obs = p.reset(static_cast<std::uint64_t>(i));
    const double th = p.theta(), v = p.theta_dot();
    ASSERT_GE(th, -kPiD - 1e-6);
    ASSERT_LE(th, kPiD + 1e-6);
    ASSERT_GE(v, -1.0);
    ASSERT_LE(v, 1.0);
    ASSERT_NEAR(obs[0], std::cos(th), 1e-6);
    ASSERT_NEAR(obs[1], std::sin(th), 1e-6);
    ASSERT_EQ(obs[2], p.theta_dot());
    ASSERT_EQ(p.elapsed_steps(), 0);
    s_th += th;
    s_th2 += th * th;
    s_v += v;
    s_v2 += v * v;
    min_th = std::min(min_th, th);
    max_th = std::max(max_th, th);
    min_v = std::min(min_v, v);
    max_v = std::max(max_v, v);
  }
  // Uniform on [-h, h]: mean 0, variance h^2 / 3. sd of the mean: pi/sqrt(3)/sqrt(5000) = 0.026.
  EXPECT_NEAR(s_th / n, 0.0, 0.1);
  EXPECT_NEAR(s_th2 / n, kPiD * kPiD / 3.0, 0.15);
  EXPECT_NEAR(s_v / n, 0.0, 0.035);
  EXPECT_NEAR(s_v2 / n, 1.0 / 3.0, 0.03);
  EXPECT_LT(min_th, -0.99 * kPiD);
  EXPECT_GT(max_th, 0.99 * kPiD);
  EXPECT_LT(min_v, -0.99);
  EXPECT_GT(max_v, 0.99);
}

TEST(Pendulum, ResetRangesAreConfigurable) {
  Pendulum::Config c;
  c.reset_theta = 0.1f;
  c.reset_theta_dot = 0.0f;
  Pendulum p(c);
  ASSERT_TRUE(p.ok());
  for (std::uint64_t s = 0; s < 200; ++s) {
    p.reset(s);
    ASSERT_LE(std::fabs(p.theta()), 0.1f);
    ASSERT_EQ(p.theta_dot(), 0.0f);
  }
}

// Out-of-range actions are clipped to [-1, 1] and counted; NaN/inf become 0 and are counted.
TEST(Pendulum, ActionsAreSanitisedAndCounted) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  struct Case {
    float a;
    float torque;
    int clipped, non_finite;
  } cases[] = {{0.5f, 1.0f, 0, 0},    {1.0f, 2.0f, 0, 0},  {-1.0f, -2.0f, 0, 0},
               {1.0001f, 2.0f, 1, 0}, {1e30f, 2.0f, 1, 0}, {-5.0f, -2.0f, 1, 0},
               {-3e38f, -2.0f, 1, 0}, {nan, 0.0f, 0, 1},   {inf, 0.0f, 0, 1},
               {-inf, 0.0f, 0, 1},    {0.0f, 0.0f, 0, 0}};
  for (const auto& c : cases) {
    Pendulum p, ref;
    p.reset_to(0.7f, -0.3f);
    ref.reset_to(0.7f, -0.3f);
    const auto r = p.step({c.a});
    const auto rr = ref.step({c.torque / 2.0f});  // the equivalent in-range action
    EXPECT_EQ(p.last_torque(), c.torque) << "a = " << c.a;
    EXPECT_EQ(r.info.clipped_actions, c.clipped) << "a = " << c.a;
    EXPECT_EQ(r.info.non_finite_actions, c.non_finite) << "a = " << c.a;
    EXPECT_EQ(p.theta(), ref.theta()) << "a = " << c.a;
    EXPECT_EQ(p.theta_dot(), ref.theta_dot()) << "a = " << c.a;
    EXPECT_EQ(r.reward, rr.reward) << "a = " << c.a;
    EXPECT_TRUE(std::isfinite(r.reward) && std::isfinite(r.observation[0]) &&
                std::isfinite(r.observation[1]) && std::isfinite(r.observation[2]));
  }
  // Torque cost at full torque from the upright rest state: 0.001 * 2^2.
  Pendulum p;
  p.reset_to(0.0f, 0.0f);
  EXPECT_NEAR(p.step({1e9f}).reward, -0.004, 1e-7);
}

// m and l enter the torque term as 3 / (m l^2); with g = 0 only the torque acts.
TEST(Pendulum, MassAndLengthScaleTheTorque) {
  struct Case {
    float m, l, max_torque, a;
    double thdot;
  } cases[] = {
      {2.0f, 1.0f, 2.0f, 1.0f, 3.0 / 2.0 * 2.0 * 0.05},  // 0.15
      {1.0f, 2.0f, 2.0f, 1.0f, 3.0 / 4.0 * 2.0 * 0.05},  // 0.075
      {1.0f, 1.0f, 0.5f, -1.0f, -3.0 * 0.5 * 0.05},      // max_torque scales the action
  };
  for (const auto& c : cases) {
    Pendulum::Config cfg;
    cfg.g = 0.0f;
    cfg.m = c.m;
    cfg.l = c.l;
    cfg.max_torque = c.max_torque;
    Pendulum p(cfg);
    ASSERT_TRUE(p.ok());
    p.reset_to(0.0f, 0.0f);
    p.step({c.a});
    EXPECT_NEAR(p.theta_dot(), c.thdot, 1e-7);
    EXPECT_NEAR(p.theta(), c.thdot * 0.05, 1e-8);
  }
}

// Zero torque, no speed clipping, small dt: E = 0.5 thdot^2 + (3g/2l) cos th is conserved up
// to the O(dt) oscillation of symplectic Euler, and the error shrinks with dt. A sign error in
// the gravity term (e.g. the hanging position made unstable) breaks this immediately.
double max_energy_error(float dt, float g, float l, int seconds) {
  Pendulum::Config c;
  c.dt = dt;
  c.g = g;
  c.l = l;
  c.max_speed = 1e6f;
  c.max_steps = 1 << 30;
  Pendulum p(c);
  if (!p.ok()) return 1e9;
  p.reset_to(2.0f, 0.5f);  // swings through the bottom (th = pi) with large amplitude
  const double e0 = energy(2.0, 0.5, g, l);
  double worst = 0.0;
  const int steps = static_cast<int>(std::lround(seconds / double(dt)));
  for (int i = 0; i < steps; ++i) {
    p.step({0.0f});
    worst = std::max(worst, std::fabs(energy(p.theta(), p.theta_dot(), g, l) - e0));
  }
  return worst;
}

TEST(Pendulum, ZeroTorqueConservesEnergy) {
  const double e_fine = max_energy_error(1e-3f, 10.0f, 1.0f, 10);
  const double e_coarse = max_energy_error(1e-2f, 10.0f, 1.0f, 10);
  EXPECT_LT(e_fine, 0.05);  // E ranges over ~[-15, 15]
  EXPECT_GT(e_coarse, 3.0 * e_fine);
  EXPECT_LT(e_coarse, 0.5);
  EXPECT_LT(max_energy_error(1e-3f, 9.81f, 0.5f, 10), 0.1);
}

// Small oscillations about the hanging position th = pi: phi'' = -(3g/2l) phi, period
// 2 pi / sqrt(3g/2l) = 1.6223 s for g = 10, l = 1 and 2.2943 s for l = 2.
double measured_period(float g, float l) {
  Pendulum::Config c;
  c.dt = 1e-3f;
  c.g = g;
  c.l = l;
  c.max_steps = 1 << 30;
  Pendulum p(c);
  p.reset_to(3.14159265f + 0.05f, 0.0f);
  double prev = p.theta() - kPiD, first = -1.0, last = -1.0;
  int crossings = 0;
  for (int i = 1; i <= 20000; ++i) {
    p.step({0.0f});
    const double phi = p.theta() - kPiD;
    if (prev < 0.0 && phi >= 0.0) {  // upward zero crossing, linear interpolation
      const double t = (i - 1 + prev / (prev - phi)) * 1e-3;
      if (first < 0.0) first = t;
      last = t;
      ++crossings;
    }
    prev = phi;
  }
  return crossings > 1 ? (last - first) / (crossings - 1) : -1.0;
}

TEST(Pendulum, SmallOscillationPeriod) {
  EXPECT_NEAR(measured_period(10.0f, 1.0f), 2.0 * kPiD / std::sqrt(15.0), 0.002 * 1.6223);
  EXPECT_NEAR(measured_period(10.0f, 2.0f), 2.0 * kPiD / std::sqrt(7.5), 0.002 * 2.2943);
}

TEST(Pendulum, InvalidConfigIsRefused) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  struct Case {
    const char* field;  // the message starts with it
    void (*edit)(Pendulum::Config&, float, float);
  };
  const Case cases[] = {
      {"g ", [](Pendulum::Config& c, float n, float) { c.g = n; }},
      {"g ", [](Pendulum::Config& c, float, float) { c.g = -1.0f; }},
      {"g ", [](Pendulum::Config& c, float, float i) { c.g = i; }},
      {"m ", [](Pendulum::Config& c, float, float) { c.m = 0.0f; }},
      {"m ", [](Pendulum::Config& c, float n, float) { c.m = n; }},
      {"l ", [](Pendulum::Config& c, float, float) { c.l = -1.0f; }},
      {"dt ", [](Pendulum::Config& c, float, float) { c.dt = 0.0f; }},
      {"dt ", [](Pendulum::Config& c, float, float i) { c.dt = i; }},
      {"max_speed ", [](Pendulum::Config& c, float, float) { c.max_speed = 0.0f; }},
      {"max_speed ", [](Pendulum::Config& c, float, float i) { c.max_speed = i; }},
      {"max_torque ", [](Pendulum::Config& c, float, float) { c.max_torque = -2.0f; }},
      {"max_torque ", [](Pendulum::Config& c, float n, float) { c.max_torque = n; }},
      {"max_steps ", [](Pendulum::Config& c, float, float) { c.max_steps = 0; }},
      {"reset_theta ", [](Pendulum::Config& c, float, float) { c.reset_theta = -0.1f; }},
      {"reset_theta_dot ", [](Pendulum::Config& c, float n, float) { c.reset_theta_dot = n; }},
      {"3 ", [](Pendulum::Config& c, float, float) { c.m = c.l = 1e-20f; }},
      {"3 ", [](Pendulum::Config& c, float, float) { c.g = 3e38f; }},
  };
  for (const auto& k : cases) {
    Pendulum::Config c;
    k.edit(c, nan, inf);
    EXPECT_FALSE(c.valid()) << k.field;
    ASSERT_NE(c.error(), nullptr) << k.field;
    EXPECT_EQ(std::strncmp(c.error(), k.field, std::strlen(k.field)), 0) << c.error();
    Pendulum p(c);
    EXPECT_FALSE(p.ok()) << k.field;
    ASSERT_NE(p.config_error(), nullptr);
    EXPECT_STREQ(p.config_error(), c.error());
    // Falls back to the defaults and stays usable.
    EXPECT_EQ(p.config().g, 10.0f);
    EXPECT_EQ(p.config().max_steps, 200);
    p.reset(1);
    const auto r = p.step({0.5f});
    EXPECT_TRUE(std::isfinite(r.reward) && std::isfinite(r.observation[2]));
  }
  // Boundary values that are valid.
  Pendulum::Config ok;
  ok.g = 0.0f;
  ok.max_torque = 0.0f;
  ok.max_steps = 1;
  ok.reset_theta = 0.0f;
  ok.reset_theta_dot = 0.0f;
  EXPECT_TRUE(ok.valid()) << ok.error();
  static_assert(Pendulum::Config{}.valid(), "the defaults are valid at compile time");
}

TEST(Pendulum, ResetToSanitisesNonFiniteState) {
  Pendulum p;
  const auto obs =
      p.reset_to(std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity());
  EXPECT_EQ(p.theta(), 0.0f);
  EXPECT_EQ(p.theta_dot(), 0.0f);
  EXPECT_FLOAT_EQ(obs[0], 1.0f);
}

// Integration check that the task is solvable as Gymnasium's is: energy pumping
// u = k (E* - E) thdot (dE/dt = thdot * 3u / (m l^2)) until near the top, then PD. Every seed
// must end balanced upright, with an episode return in the range good Pendulum-v1 policies get.
TEST(Pendulum, EnergyShapingSwingUpBalances) {
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    Pendulum p;
    p.reset(seed);
    double ret = 0.0;
    bool truncated = false;
    for (int t = 0; t < 200 && !truncated; ++t) {
      const double th = Pendulum::angle_normalize(p.theta()), thd = p.theta_dot();
      double u;
      if (std::cos(th) > 0.85) {
        u = -(10.0 * th + 2.0 * thd);
      } else {
        u = 0.5 * (15.0 - energy(th, thd, 10.0, 1.0)) * thd;
      }
      const auto r = p.step({static_cast<float>(u / 2.0)});
      ret += r.reward;
      truncated = r.truncated;
    }
    EXPECT_TRUE(truncated);
    EXPECT_LT(std::fabs(Pendulum::angle_normalize(p.theta())), 0.05f) << "seed " << seed;
    EXPECT_LT(std::fabs(p.theta_dot()), 0.1f) << "seed " << seed;
    EXPECT_GT(ret, -500.0) << "seed " << seed;
  }
}

}  // namespace
