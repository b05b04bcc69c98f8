#include "episodes.hpp"

#include <cmath>
#include <memory>

#include "evaluation.hpp"
#include "tasks.hpp"
#include "text.hpp"

namespace ccge::host::train {

namespace {

template <typename Task>
std::unique_ptr<typename Task::Env> make_env(const sim::QuadXShift& shift) {
  if constexpr (Task::kId == TaskId::Pendulum) {
    return Task::make_env();
  } else {
    auto config = Task::config();
    config.shift = shift;
    return std::make_unique<typename Task::Env>(config);
  }
}

// Appends one row of trajectory.csv (QuadX tasks).
template <typename Env>
void trajectory_row(std::string& out, const Env& env, int episode, int step, float dt,
                    const float* a, float reward, int reached, bool terminated, bool truncated,
                    int pilot, float k) {
  const auto& s = env.vehicle().state();
  out += format(
      "%d,%d,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%d,"
      "%d,%.6g\n",
      episode, step, static_cast<double>(step * dt), s.position[0], s.position[1], s.position[2],
      s.euler[0], s.euler[1], s.euler[2], s.linear_velocity[0], s.linear_velocity[1],
      s.linear_velocity[2], static_cast<double>(a[0]), static_cast<double>(a[1]),
      static_cast<double>(a[2]), static_cast<double>(a[3]), static_cast<double>(reward), reached,
      terminated ? 1 : 0, truncated ? 1 : 0, pilot, static_cast<double>(k));
}

template <typename Env>
void trajectory_targets(std::string& out, const Env& env, int episode) {
  if constexpr (requires { env.target(0); }) {
    for (int i = 0; i < env.config().num_targets; ++i)
      out += format("%d,%d,%.6f,%.6f,%.6f\n", episode, i, env.target(i)[0], env.target(i)[1],
                    env.target(i)[2]);
  } else {
    const auto& p = env.config().hover_point;
    out += format("%d,0,%.6f,%.6f,%.6f\n", episode, p[0], p[1], p[2]);
  }
}

// Flies episodes [first, first + count). act(obs, action) -> {pilot (0 policy, 1 oracle), k};
// before_episode() runs before each.
template <typename Task, typename Act, typename BeforeEpisode>
Flown fly(const sim::QuadXShift& shift, int first, int count, Act&& act,
          BeforeEpisode&& before_episode, Trajectory* trajectory) {
  using Env = typename Task::Env;
  auto env = make_env<Task>(shift);
  constexpr bool kQuadX = Task::kId != TaskId::Pendulum;
  float dt = 0.0f;
  if constexpr (kQuadX) dt = 1.0f / static_cast<float>(Task::config().agent_hz);
  Flown f;
  for (int i = first; i < first + count; ++i) {
    before_episode();
    auto obs = env->reset(rl::episode_seed(kEvalSeedBase, static_cast<std::uint64_t>(i)));
    const bool record = trajectory != nullptr && i == first;
    if constexpr (kQuadX) {
      if (record) {
        trajectory->csv = kTrajectoryHeader;
        trajectory->targets_csv = "episode,index,x,y,z\n";
        trajectory_targets(trajectory->targets_csv, *env, i);
        const float zero[Env::kActionSize] = {};
        trajectory_row(trajectory->csv, *env, i, 0, dt, zero, 0.0f, 0, false, false, 0, 0.0f);
      }
    }
    double ret = 0.0;
    int oracle_steps = 0;
    for (int length = 1;; ++length) {
      typename Env::Action a{};
      const auto [pilot, k] = act(obs.data(), a.data());
      oracle_steps += pilot;
      const auto r = env->step(a);
      ret += static_cast<double>(r.reward);
      obs = r.observation;
      if constexpr (kQuadX) {
        if (record)
          trajectory_row(trajectory->csv, *env, i, length, dt, a.data(), r.reward,
                         r.info.targets_reached, r.terminated, r.truncated, pilot, k);
      }
      if (r.terminated || r.truncated) {
        f.targets.push_back(r.info.targets_reached);
        f.returns.push_back(ret);
        f.lengths.push_back(length);
        f.crashed.push_back(r.terminated ? 1 : 0);
        f.oracle_share.push_back(static_cast<double>(oracle_steps) / length);
        break;
      }
    }
  }
  return f;
}

struct Flying {
  int pilot;
  float k;
};

template <typename Task>
Flown fly_policy_on(SizedPolicy& policy, int first, int count, const sim::QuadXShift& shift) {
  Flown f = fly<Task>(
      shift, first, count,
      [&](const float* obs, float* a) {
        policy.act(obs, a);
        return Flying{0, 0.0f};
      },
      [&] { policy.reset(); }, nullptr);
  f.rejected_observations = policy.rejected_observations();
  return f;
}

template <typename Task>
Flown fly_oracle_on(int first, int count, const sim::QuadXShift& shift, Trajectory* t) {
  auto oracle = Task::make_oracle(true);
  return fly<Task>(
      shift, first, count,
      [&](const float* obs, float* a) {
        const auto o = oracle->step(obs);
        for (std::size_t i = 0; i < o.size(); ++i) a[i] = o[i];
        return Flying{1, 0.0f};
      },
      [&] { oracle->reset(); }, t);
}

template <typename Task>
Flown fly_guard_policy_on(SizedGuard& guard, int first, int count, const sim::QuadXShift& shift,
                          Trajectory* t) {
  return fly<Task>(
      shift, first, count,
      [&](const float* obs, float* a) {
        guard.act_policy(obs, a);
        return Flying{0, 0.0f};
      },
      [] {}, t);
}

template <typename Task>
Flown fly_guarded_on(SizedGuard& guard, int first, int count, const sim::QuadXShift& shift,
                     Trajectory* t) {
  guard.reset_counts();
  Flown f = fly<Task>(
      shift, first, count,
      [&](const float* obs, float* a) {
        const GuardStepReport r = guard.step(obs, a);
        return Flying{r.pilot == rl::Pilot::Oracle ? 1 : 0, r.evaluated ? r.k : 0.0f};
      },
      [&] { guard.reset(); }, t);
  f.handovers = guard.counts().handovers;
  return f;
}

}  // namespace

Flown fly_policy(TaskId task, SizedPolicy& policy, int first, int count,
                 const sim::QuadXShift& shift) {
  switch (task) {
    case TaskId::Waypoints: return fly_policy_on<WaypointsTask>(policy, first, count, shift);
    case TaskId::Hover: return fly_policy_on<HoverTask>(policy, first, count, shift);
    case TaskId::Pendulum: return fly_policy_on<PendulumTask>(policy, first, count, shift);
  }
  return {};
}

Flown fly_oracle(TaskId task, int first, int count, const sim::QuadXShift& shift,
                 Trajectory* trajectory) {
  switch (task) {
    case TaskId::Waypoints: return fly_oracle_on<WaypointsTask>(first, count, shift, trajectory);
    case TaskId::Hover: return fly_oracle_on<HoverTask>(first, count, shift, trajectory);
    case TaskId::Pendulum: break;
  }
  return {};
}

Flown fly_guard_policy(TaskId task, SizedGuard& guard, int first, int count,
                       const sim::QuadXShift& shift, Trajectory* trajectory) {
  switch (task) {
    case TaskId::Waypoints:
      return fly_guard_policy_on<WaypointsTask>(guard, first, count, shift, trajectory);
    case TaskId::Hover:
      return fly_guard_policy_on<HoverTask>(guard, first, count, shift, trajectory);
    case TaskId::Pendulum: break;
  }
  return {};
}

Flown fly_guarded(TaskId task, SizedGuard& guard, int first, int count,
                  const sim::QuadXShift& shift, Trajectory* trajectory) {
  switch (task) {
    case TaskId::Waypoints:
      return fly_guarded_on<WaypointsTask>(guard, first, count, shift, trajectory);
    case TaskId::Hover: return fly_guarded_on<HoverTask>(guard, first, count, shift, trajectory);
    case TaskId::Pendulum: break;
  }
  return {};
}

bool has_oracle(TaskId task) { return task != TaskId::Pendulum; }

const char* shift_error(TaskId task, const sim::QuadXShift& shift) {
  switch (task) {
    case TaskId::Waypoints: {
      auto c = WaypointsTask::config();
      c.shift = shift;
      return sim::validate(c);
    }
    case TaskId::Hover: {
      auto c = HoverTask::config();
      c.shift = shift;
      return sim::validate(c);
    }
    case TaskId::Pendulum: break;
  }
  return nullptr;
}

MeanSe mean_se(const std::vector<double>& v) {
  MeanSe r;
  if (v.empty()) return r;
  const double n = static_cast<double>(v.size());
  double sum = 0.0;
  for (double x : v) sum += x;
  r.mean = sum / n;
  if (v.size() < 2) return r;
  double ss = 0.0;
  for (double x : v) ss += (x - r.mean) * (x - r.mean);
  r.se = std::sqrt(ss / (n - 1.0) / n);
  return r;
}

std::vector<double> paired_differences(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(a.size() < b.size() ? a.size() : b.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = a[i] - b[i];
  return d;
}

double crash_rate(const Flown& f) {
  if (f.crashed.empty()) return 0.0;
  int n = 0;
  for (int c : f.crashed) n += c;
  return static_cast<double>(n) / static_cast<double>(f.crashed.size());
}

double mean_length(const Flown& f) { return mean_se(f.lengths).mean; }

nlohmann::json flown_json(const Flown& f) {
  const MeanSe t = mean_se(f.targets), r = mean_se(f.returns);
  return {{"episodes", f.returns.size()}, {"mean_targets", t.mean}, {"se_targets", t.se},
          {"mean_return", r.mean},        {"se_return", r.se},      {"crash_rate", crash_rate(f)},
          {"mean_length", mean_length(f)}};
}

}  // namespace ccge::host::train
