#include "episodes.hpp"

#include <cmath>
#include <memory>

#include "evaluation.hpp"
#include "tasks.hpp"

namespace ccge::host::train {

namespace {

template <typename Env, typename Act, typename BeforeEpisode>
Flown fly(Env& env, int first, int count, Act&& act, BeforeEpisode&& before_episode) {
  Flown f;
  for (int i = first; i < first + count; ++i) {
    before_episode();
    const EpisodeOutcome e = run_eval_episode(env, i, act);
    f.targets.push_back(e.targets_reached);
    f.returns.push_back(e.episode_return);
    f.lengths.push_back(e.length);
    f.crashed.push_back(e.terminated ? 1 : 0);
  }
  return f;
}

template <typename Task>
Flown fly_policy_on(SizedPolicy& policy, int first, int count) {
  using Env = typename Task::Env;
  auto env = Task::make_env();
  Flown f = fly(
      *env, first, count,
      [&](const float* obs) {
        typename Env::Action a{};
        policy.act(obs, a.data());
        return a;
      },
      [&] { policy.reset(); });
  f.rejected_observations = policy.rejected_observations();
  return f;
}

template <typename Task>
Flown fly_oracle_on(int first, int count) {
  auto env = Task::make_env();
  auto oracle = Task::make_oracle(true);
  return fly(
      *env, first, count, [&](const float* obs) { return oracle->step(obs); },
      [&] { oracle->reset(); });
}

}  // namespace

Flown fly_policy(TaskId task, SizedPolicy& policy, int first, int count) {
  switch (task) {
    case TaskId::Waypoints: return fly_policy_on<WaypointsTask>(policy, first, count);
    case TaskId::Hover: return fly_policy_on<HoverTask>(policy, first, count);
    case TaskId::Pendulum: return fly_policy_on<PendulumTask>(policy, first, count);
  }
  return {};
}

Flown fly_oracle(TaskId task, int first, int count) {
  switch (task) {
    case TaskId::Waypoints: return fly_oracle_on<WaypointsTask>(first, count);
    case TaskId::Hover: return fly_oracle_on<HoverTask>(first, count);
    case TaskId::Pendulum: break;
  }
  return {};
}

bool has_oracle(TaskId task) { return task != TaskId::Pendulum; }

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

}  // namespace ccge::host::train
