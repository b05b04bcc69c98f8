#include "ccge_sim/quadx_tasks.hpp"

#include <cmath>
#include <stdexcept>

namespace ccge::sim {

namespace o = control::quadx_obs;

namespace {

constexpr int kControlHz = 120;
constexpr double kTwoPi = 6.283185307179586;

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

double norm3(const std::array<double, 3>& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

// The shift's own streams, seeded from the episode's seed apart from the episode's stream.
constexpr std::uint64_t kSpreadStream = 0x7370726561640001ULL;
constexpr std::uint64_t kSensorNoiseStream = 0x6e6f697365000002ULL;

const char* validate_common(int agent_hz, double max_duration, double flight_dome,
                            const QuadXStartState& start, const QuadXRandomization& r,
                            const QuadXShift& shift, const QuadXParams& vehicle) {
  if (!(agent_hz > 0 && agent_hz <= kControlHz && kControlHz % agent_hz == 0))
    return "agent_hz must divide the 120 Hz control rate (e.g. 30, 40, 60, 120)";
  if (!finite_positive(max_duration) || agent_hz * max_duration < 1.0)
    return "max_duration must be finite and last at least one agent step";
  if (!finite_positive(flight_dome)) return "flight_dome must be finite and > 0";
  if (const char* e = validate(vehicle)) return e;
  if (const char* e = validate(r)) return e;
  if (const char* e = validate(shift)) return e;
  if (const char* e = validate(start, vehicle)) return e;
  if (start.position[2] - r.position < 0.5 * vehicle.box[2])
    return "start z minus randomization.position must keep the vehicle above the ground";
  if (start.position[2] - r.position - shift.spread_position < 0.5 * vehicle.box[2])
    return "shift.spread_position: start z minus randomization.position and the spread must "
           "keep the vehicle above the ground";
  if (norm3(start.position) + std::sqrt(3.0) * r.position >= flight_dome)
    return "the start position (with randomisation) must lie inside the flight dome";
  if (norm3(start.position) + std::sqrt(3.0) * (r.position + shift.spread_position) >= flight_dome)
    return "shift.spread_position: the start position (with randomisation and spread) must lie "
           "inside the flight dome";
  return nullptr;
}

}  // namespace

const char* validate(const QuadXWaypointsConfig& c) {
  if (!(c.num_targets >= 1 && c.num_targets <= kQuadXMaxTargets))
    return "num_targets must be in [1, 16]";
  if (!finite_positive(c.reach_distance)) return "reach_distance must be finite and > 0";
  if (const char* e = validate_common(c.agent_hz, c.max_duration, c.flight_dome, c.start,
                                      c.randomization, c.shift, c.vehicle))
    return e;
  if (!(0.9 * c.flight_dome > 1.0))
    return "flight_dome must exceed 1/0.9 m (targets are sampled at 1 to 0.9 dome)";
  return nullptr;
}

const char* validate(const QuadXHoverConfig& c) {
  if (const char* e = validate_common(c.agent_hz, c.max_duration, c.flight_dome, c.start,
                                      c.randomization, c.shift, c.vehicle))
    return e;
  for (double v : c.hover_point)
    if (!std::isfinite(v)) return "hover_point must be finite";
  if (norm3(c.hover_point) >= c.flight_dome) return "hover_point must lie inside the flight dome";
  return nullptr;
}

namespace {

template <typename Config>
const Config& checked(const Config& c) {
  if (const char* e = validate(c)) throw std::invalid_argument(e);
  return c;
}

}  // namespace

namespace detail {

QuadXTaskBase::QuadXTaskBase(const QuadXParams& vehicle, int agent_hz, double max_duration)
    : vehicle_(vehicle),
      substeps_(kControlHz / agent_hz),
      max_steps_(static_cast<int>(std::lround(agent_hz * max_duration))) {}

void QuadXTaskBase::reset_vehicle(const QuadXStartState& nominal, const QuadXRandomization& r,
                                  const QuadXShift& shift, std::uint64_t seed, Rng& rng) {
  QuadXStartState start = nominal;
  if (shift.has_spread()) {
    // Twelve draws in a fixed order, whatever the widths.
    Rng spread(seed ^ kSpreadStream);
    auto jitter = [&spread](double half_width) {
      return half_width * static_cast<double>(spread.uniform(-1.0f, 1.0f));
    };
    for (double& p : start.position) p += jitter(shift.spread_position);
    for (double& e : start.euler) e += jitter(shift.spread_euler);
    for (double& v : start.linear_velocity) v += jitter(shift.spread_linear_velocity);
    for (double& w : start.angular_velocity) w += jitter(shift.spread_angular_velocity);
  }
  shift_ = shift;
  sensor_noise_rng_.seed(seed ^ kSensorNoiseStream);
  start_ = start;
  const ResetStatus status = vehicle_.reset(start, r, shift, rng);
  // Validated with the configuration; a failure here is a programming error.
  if (status != ResetStatus::kOk) throw std::logic_error(to_string(status));
  previous_action_.fill(0.0f);
  step_count_ = 0;
  episode_over_ = false;
  last_info_ = StepInfo{};
  last_terminated_ = last_truncated_ = false;
}

void QuadXTaskBase::add_sensor_noise(float* obs, int targets) {
  if (!shift_.has_sensor_noise()) return;
  auto add = [this](float* v, int n, double sd) {
    for (int i = 0; i < n; ++i)
      v[i] += static_cast<float>(sd * static_cast<double>(sensor_noise_rng_.normal()));
  };
  add(obs + o::kAngularVelocity, 3, shift_.noise_angular_velocity);
  add(obs + o::kEuler, 3, shift_.noise_euler);
  add(obs + o::kLinearVelocity, 3, shift_.noise_linear_velocity);
  add(obs + o::kPosition, 3, shift_.noise_position);
  add(obs + o::kTargets, 3 * targets, shift_.noise_position);
}

bool QuadXTaskBase::repeat_final_step(StepInfo& info, float& reward, bool& terminated,
                                      bool& truncated) const {
  if (!episode_over_) return false;
  const int clipped = info.clipped_actions, non_finite = info.non_finite_actions;
  info = last_info_;
  info.clipped_actions = clipped;
  info.non_finite_actions = non_finite;
  reward = 0.0f;
  terminated = last_terminated_;
  truncated = last_truncated_;
  return true;
}

bool QuadXTaskBase::contain_divergence(StepInfo& info) {
  if (!vehicle_.diverged()) return false;
  vehicle_.reset(start_);
  previous_action_.fill(0.0f);
  info.diverged = true;
  return true;
}

bool QuadXTaskBase::crashed_or_left_dome(StepInfo& info, double dome) const {
  if (vehicle_.ever_contacted()) info.crashed = true;
  if (norm3(vehicle_.state().position) > dome) info.out_of_dome = true;
  return info.crashed || info.out_of_dome;
}

void QuadXTaskBase::end_step(const StepInfo& info, bool terminated, bool& truncated) {
  ++step_count_;
  if (step_count_ >= max_steps_) truncated = true;
  episode_over_ = terminated || truncated;
  last_info_ = info;
  last_terminated_ = terminated;
  last_truncated_ = truncated;
}

control::QuadXSetpoint QuadXTaskBase::begin_step(const control::QuadXAction& action,
                                                 StepInfo& info) {
  const control::SanitizedSetpoint s = control::to_setpoint(action);
  info.clipped_actions = s.clipped;
  info.non_finite_actions = s.non_finite;
  previous_action_ = control::to_normalized(s.setpoint);
  return s.setpoint;
}

void QuadXTaskBase::write_attitude(float* obs) const {
  const QuadXState& s = vehicle_.state();
  for (int i = 0; i < 3; ++i) {
    obs[o::kAngularVelocity + i] = static_cast<float>(s.angular_velocity[i]);
    obs[o::kEuler + i] = static_cast<float>(s.euler[i]);
    obs[o::kLinearVelocity + i] = static_cast<float>(s.linear_velocity[i]);
    obs[o::kPosition + i] = static_cast<float>(s.position[i]);
  }
  for (int i = 0; i < 4; ++i) {
    obs[o::kPreviousAction + i] = previous_action_[i];
    obs[o::kThrottles + i] = static_cast<float>(vehicle_.throttles()[i]);
  }
}

void QuadXTaskBase::write_delta(const std::array<double, 3>& target, float* out) const {
  const QuadXState& s = vehicle_.state();
  const std::array<double, 9>& R = s.rotation;
  const double d[3] = {target[0] - s.position[0], target[1] - s.position[1],
                       target[2] - s.position[2]};
  for (int i = 0; i < 3; ++i)
    out[i] = static_cast<float>(R[i] * d[0] + R[3 + i] * d[1] + R[6 + i] * d[2]);
}

// ---------------------------------------------------------------------------------------------

WaypointsEngine::WaypointsEngine(const QuadXWaypointsConfig& config)
    : QuadXTaskBase(checked(config).vehicle, config.agent_hz, config.max_duration),
      config_(config) {}

void WaypointsEngine::reset(std::uint64_t seed, float* obs, int observed_targets) {
  Rng rng(seed);
  reset_vehicle(config_.start, config_.randomization, config_.shift, seed, rng);
  // PyFlyt's WaypointHandler: theta, phi ~ U[0, 2 pi), d ~ U[1, 0.9 dome),
  // target = (d sin phi cos theta, d sin phi sin theta, max(|d cos phi|, 0.1)).
  num_targets_ = config_.num_targets;
  double theta[kQuadXMaxTargets], phi[kQuadXMaxTargets];
  for (int i = 0; i < num_targets_; ++i) theta[i] = kTwoPi * static_cast<double>(rng.uniform());
  for (int i = 0; i < num_targets_; ++i) phi[i] = kTwoPi * static_cast<double>(rng.uniform());
  for (int i = 0; i < num_targets_; ++i) {
    const double d = 1.0 + (0.9 * config_.flight_dome - 1.0) * static_cast<double>(rng.uniform());
    const double z = std::fabs(d * std::cos(phi[i]));
    targets_[i] = {d * std::sin(phi[i]) * std::cos(theta[i]),
                   d * std::sin(phi[i]) * std::sin(theta[i]), z > 0.1 ? z : 0.1};
  }
  reached_ = 0;
  distance_ = distance_to_active();
  write_observation(obs, observed_targets);
  add_sensor_noise(obs, remaining_observed(observed_targets));
}

int WaypointsEngine::remaining_observed(int observed_targets) const {
  const int remaining = num_targets_ - reached_;
  return remaining < observed_targets ? (remaining > 0 ? remaining : 0) : observed_targets;
}

void WaypointsEngine::set_targets_for_testing(const std::array<double, 3>* targets, int count) {
  num_targets_ = count < 1 ? 1 : (count > kQuadXMaxTargets ? kQuadXMaxTargets : count);
  for (int i = 0; i < num_targets_; ++i) targets_[i] = targets[i];
  reached_ = 0;
  distance_ = distance_to_active();
}

double WaypointsEngine::distance_to_active() const {
  if (reached_ >= num_targets_) return 0.0;
  const std::array<double, 3>& p = vehicle_.state().position;
  const std::array<double, 3>& t = targets_[reached_];
  return norm3({t[0] - p[0], t[1] - p[1], t[2] - p[2]});
}

void WaypointsEngine::write_observation(float* obs, int observed_targets) const {
  write_attitude(obs);
  for (int k = 0; k < observed_targets; ++k) {
    float* out = obs + o::kTargets + 3 * k;
    const int index = reached_ + k;
    if (index < num_targets_) {
      write_delta(targets_[index], out);
    } else {
      out[0] = out[1] = out[2] = 0.0f;
    }
  }
}

void WaypointsEngine::step(const control::QuadXAction& action, float* obs, int observed_targets,
                           float& reward, bool& terminated, bool& truncated, StepInfo& info) {
  info = StepInfo{};
  const control::QuadXSetpoint setpoint = begin_step(action, info);
  if (repeat_final_step(info, reward, terminated, truncated)) {  // past the end: nothing moves
    write_observation(obs, observed_targets);
    add_sensor_noise(obs, remaining_observed(observed_targets));
    return;
  }
  terminated = truncated = false;
  double r = -0.1;
  for (int k = 0; k < substeps_; ++k) {
    vehicle_.control_step(setpoint);
    if (contain_divergence(info)) {
      distance_ = distance_to_active();
      terminated = true;
      r = 0.0;
      break;
    }
    const double previous_distance = distance_;
    distance_ = distance_to_active();
    if (crashed_or_left_dome(info, config_.flight_dome)) {
      terminated = true;
      r = -100.0;
    }
    if (terminated) break;
    if (!config_.sparse_reward) {
      const double progress = previous_distance - distance_;
      r += (progress > 0.0 ? 3.0 * progress : 0.0) + 0.1 / distance_;
    }
    if (distance_ < config_.reach_distance) {
      r = 100.0;
      ++reached_;
      distance_ = distance_to_active();
      if (reached_ >= num_targets_) {
        truncated = true;
        break;
      }
    }
  }
  info.targets_reached = reached_;
  reward = static_cast<float>(r);
  end_step(info, terminated, truncated);
  write_observation(obs, observed_targets);
  add_sensor_noise(obs, remaining_observed(observed_targets));
}

// ---------------------------------------------------------------------------------------------

HoverEngine::HoverEngine(const QuadXHoverConfig& config)
    : QuadXTaskBase(checked(config).vehicle, config.agent_hz, config.max_duration),
      config_(config) {}

void HoverEngine::reset(std::uint64_t seed, float* obs) {
  Rng rng(seed);
  reset_vehicle(config_.start, config_.randomization, config_.shift, seed, rng);
  write_observation(obs);
  add_sensor_noise(obs, 1);
}

void HoverEngine::write_observation(float* obs) const {
  write_attitude(obs);
  write_delta(config_.hover_point, obs + o::kTargets);
}

void HoverEngine::step(const control::QuadXAction& action, float* obs, float& reward,
                       bool& terminated, bool& truncated, StepInfo& info) {
  info = StepInfo{};
  const control::QuadXSetpoint setpoint = begin_step(action, info);
  if (repeat_final_step(info, reward, terminated, truncated)) {
    write_observation(obs);
    add_sensor_noise(obs, 1);
    return;
  }
  terminated = truncated = false;
  double r = -0.1;
  for (int k = 0; k < substeps_; ++k) {
    vehicle_.control_step(setpoint);
    if (contain_divergence(info)) {
      terminated = true;
      r = 0.0;
      break;
    }
    const QuadXState& s = vehicle_.state();
    if (crashed_or_left_dome(info, config_.flight_dome)) {
      terminated = true;
      r = -100.0;
    }
    if (terminated) break;
    const std::array<double, 3>& h = config_.hover_point;
    const double linear = norm3({s.position[0] - h[0], s.position[1] - h[1], s.position[2] - h[2]});
    const double angular = std::sqrt(s.euler[0] * s.euler[0] + s.euler[1] * s.euler[1]);
    const double yaw_rate = s.angular_velocity[2];
    r += 1.0 - (linear + angular) - 0.01 * yaw_rate * yaw_rate;
  }
  reward = static_cast<float>(r);
  end_step(info, terminated, truncated);
  write_observation(obs);
  add_sensor_noise(obs, 1);
}

}  // namespace detail

}  // namespace ccge::sim
