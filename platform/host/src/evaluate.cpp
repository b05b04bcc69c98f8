#include "evaluate.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ccge/nn/serialize.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge_host/file_io.hpp"
#include "ccge_host/fp_env.hpp"
#include "checkpoint.hpp"
#include "evaluation.hpp"
#include "json.hpp"
#include "train_sizes.hpp"
#include "train_tasks.hpp"

namespace ccge::host {

namespace {

struct EvalOptions {
  std::string task = "waypoints";
  std::string policy;  // policy.bin, or the run directory holding it
  int episodes = 100;
  int first_episode = 0;  // evaluation episodes first_episode .. first_episode + episodes - 1
  bool no_oracle = false;
  std::string json;  // optional: the summary as JSON (written atomically)
};
EvalOptions g_eval;

// The episodes of one controller, in episode order.
struct Flown {
  std::vector<double> targets, returns;
  int crashes = 0;
  double length_sum = 0.0;
};

template <typename Env, typename Act, typename BeforeEpisode>
Flown fly_episodes(Env& env, int first, int episodes, Act&& act, BeforeEpisode&& before_episode) {
  Flown f;
  for (int i = first; i < first + episodes; ++i) {
    before_episode();
    const train::EpisodeOutcome e = train::run_eval_episode(env, i, act);
    f.targets.push_back(e.targets_reached);
    f.returns.push_back(e.episode_return);
    f.crashes += e.terminated ? 1 : 0;
    f.length_sum += e.length;
  }
  return f;
}

// Mean and its standard error (sample standard deviation / sqrt(n); 0 for one value).
struct MeanSe {
  double mean = 0.0, se = 0.0;
};
MeanSe mean_se(const std::vector<double>& v) {
  const double n = static_cast<double>(v.size());
  double sum = 0.0;
  for (double x : v) sum += x;
  MeanSe r;
  r.mean = sum / n;
  if (v.size() < 2) return r;
  double ss = 0.0;
  for (double x : v) ss += (x - r.mean) * (x - r.mean);
  r.se = std::sqrt(ss / (n - 1.0) / n);
  return r;
}

void report(const char* who, const Flown& f, bool with_targets, Json& j) {
  const MeanSe t = mean_se(f.targets), r = mean_se(f.returns);
  const double n = static_cast<double>(f.returns.size());
  if (with_targets)
    std::printf(
        "  %-7s targets reached %.2f +- %.2f, return %.1f +- %.1f, crashes %.0f%%, length %.0f\n",
        who, t.mean, t.se, r.mean, r.se, 100.0 * f.crashes / n, f.length_sum / n);
  else
    std::printf("  %-7s return %.1f +- %.1f, crashes %.0f%%, length %.0f\n", who, r.mean, r.se,
                100.0 * f.crashes / n, f.length_sum / n);
  j.begin(who);
  j.num("mean_return", r.mean);
  j.num("se_return", r.se);
  j.num("mean_targets", t.mean);
  j.num("se_targets", t.se);
  j.num("crash_rate", f.crashes / n);
  j.num("mean_length", f.length_sum / n);
  j.end();
}

template <typename Task, int Hidden>
int evaluate_policy(const EvalOptions& o, const std::string& path,
                    std::unique_ptr<rl::DeterministicPolicy<float, Task::Env::kObservationSize,
                                                            Task::Env::kActionSize, Hidden>>
                        policy) {
  enable_flush_to_zero();  // as the training thread that ran ccge train's evaluations
  auto env = Task::make_env();
  const bool with_oracle = Task::kHasOracle && !o.no_oracle;
  const bool with_targets = Task::kId == train::TaskId::Waypoints;  // as ccge train reports
  if (o.first_episode == 0)
    std::printf(
        "ccge eval: %s (%s, hidden %d), %d evaluation episodes (ccge train evaluates the first "
        "--eval-episodes of them)\n",
        path.c_str(), train::task_name(Task::kId), Hidden, o.episodes);
  else
    std::printf(
        "ccge eval: %s (%s, hidden %d), evaluation episodes %d to %d (ccge train evaluates "
        "episodes 0 to --eval-episodes - 1)\n",
        path.c_str(), train::task_name(Task::kId), Hidden, o.first_episode,
        o.first_episode + o.episodes - 1);
  Json j;
  j.str("tool", "ccge eval");
  j.str("task", train::task_name(Task::kId));
  j.str("policy_file", path);
  j.integer("hidden", Hidden);
  j.integer("episodes", o.episodes);
  j.integer("first_episode", o.first_episode);
  j.uinteger("episode_seed_base", train::kEvalSeedBase);
  const Flown mine = fly_episodes(
      *env, o.first_episode, o.episodes, [&](const float* obs) { return policy->act(obs); }, [] {});
  report("policy", mine, with_targets, j);
  if (with_oracle) {
    auto oracle = Task::make_oracle(true);
    const Flown pid = fly_episodes(
        *env, o.first_episode, o.episodes, [&](const float* obs) { return oracle->step(obs); },
        [&] { oracle->reset(); });
    report("oracle", pid, with_targets, j);
    // Paired over the same episodes: the spread of the differences, not of each controller.
    std::vector<double> dt(mine.targets.size()), dr(mine.returns.size());
    for (std::size_t i = 0; i < dt.size(); ++i) {
      dt[i] = mine.targets[i] - pid.targets[i];
      dr[i] = mine.returns[i] - pid.returns[i];
    }
    const MeanSe t = mean_se(dt), r = mean_se(dr);
    if (with_targets)
      std::printf(
          "  policy - oracle, episode by episode: targets %+.2f +- %.2f, return %+.1f +- %.1f\n",
          t.mean, t.se, r.mean, r.se);
    else
      std::printf("  policy - oracle, episode by episode: return %+.1f +- %.1f\n", r.mean, r.se);
    j.begin("policy_minus_oracle");
    j.num("mean_targets", t.mean);
    j.num("se_targets", t.se);
    j.num("mean_return", r.mean);
    j.num("se_return", r.se);
    j.end();
  } else {
    j.null("oracle");
  }
  if (policy->rejected_observations() > 0)
    std::printf("  note: %llu non-finite observations were answered with a zero action\n",
                static_cast<unsigned long long>(policy->rejected_observations()));
  j.uinteger("rejected_observations", policy->rejected_observations());
  if (!o.json.empty()) {
    if (std::string e = write_file_atomic(o.json, j.done()); !e.empty()) {
      std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
      return 1;
    }
    std::printf("  summary: %s\n", o.json.c_str());
  }
  return 0;
}

// The task named by the summary.json beside a policy file (`ccge train` writes its config's
// "task": "<name>"), or an empty string when there is none. A policy blob records its shape,
// not its task, and two tasks can share a shape (Waypoints observing one target and Hover both
// take 23 inputs), so the run directory is what tells them apart.
std::string recorded_task(const std::string& policy_path) {
  const std::filesystem::path summary =
      std::filesystem::path(policy_path).parent_path() / "summary.json";
  std::vector<std::uint8_t> bytes;
  if (!read_file(summary.string(), bytes).empty()) return {};
  const std::string text(bytes.begin(), bytes.end());
  const std::string key = "\"task\": \"";
  const std::size_t at = text.find(key);
  if (at == std::string::npos) return {};
  const std::size_t from = at + key.size();
  const std::size_t end = text.find('"', from);
  return end == std::string::npos ? std::string() : text.substr(from, end - from);
}

// Tries the policy file as the task's actor at each hidden width `ccge train` supports.
template <typename Task>
int evaluate_task(const EvalOptions& o, const std::string& path,
                  const std::vector<std::uint8_t>& bytes) {
  using Env = typename Task::Env;
  int rc = -1;  // -1: no width matched yet
  auto try_width = [&]<int Hidden>() {
    using Policy = rl::DeterministicPolicy<float, Env::kObservationSize, Env::kActionSize, Hidden>;
    if (rc >= 0) return;
    auto policy = std::make_unique<Policy>();
    const nn::LoadError e = nn::load(policy->net(), bytes.data(), bytes.size());
    if (e == nn::LoadError::Ok) {
      const std::string trained_on = recorded_task(path);
      if (!trained_on.empty() && trained_on != train::task_name(Task::kId)) {
        std::fprintf(stderr,
                     "ccge eval: refusing '%s': its run (summary.json) trained on %s, not %s\n",
                     path.c_str(), trained_on.c_str(), train::task_name(Task::kId));
        rc = 1;
        return;
      }
      rc = evaluate_policy<Task, Hidden>(o, path, std::move(policy));
    } else if (e != nn::LoadError::ShapeMismatch) {
      std::fprintf(stderr, "ccge eval: refusing '%s': %s\n", path.c_str(), nn::describe(e));
      rc = 1;
    }
  };
  [&]<typename... P>(train::SizeList<P...>) {
    (try_width.template operator()<P::kHidden>(), ...);
  }(train::SupportedSizes{});
  if (rc < 0) {
    std::fprintf(stderr,
                 "ccge eval: refusing '%s': not a %s policy (observation %d, action %d, hidden "
                 "%s): %s\n",
                 path.c_str(), train::task_name(Task::kId), Env::kObservationSize, Env::kActionSize,
                 train::supported_hidden_text().c_str(),
                 nn::describe(nn::LoadError::ShapeMismatch));
    if constexpr (Task::kId == train::TaskId::Waypoints)
      std::fprintf(stderr,
                   "ccge eval: this ccge's Waypoints learner observes %d target(s) (CMake "
                   "CCGE_WAYPOINTS_OBSERVED_TARGETS; runs before 2026-12-20 observed 2)\n",
                   Env::kObservedTargets);
    rc = 1;
  }
  return rc;
}

}  // namespace

CLI::App* add_eval_command(CLI::App& app) {
  EvalOptions& o = g_eval;
  CLI::App* c = app.add_subcommand(
      "eval",
      "fly a trained policy (policy.bin) on a task's evaluation episodes, beside the task's "
      "oracle on the same episodes");
  c->add_option("--task", o.task, "waypoints, hover or pendulum")
      ->check(CLI::IsMember({"waypoints", "hover", "pendulum"}));
  c->add_option("--policy", o.policy,
                "policy.bin or best_policy.bin (or the run directory: its policy.bin)")
      ->required();
  c->add_option("--episodes", o.episodes, "evaluation episodes (the first ones are ccge train's)")
      ->check(CLI::Range(1, 100000));
  c->add_option("--first-episode", o.first_episode,
                "start at this evaluation episode: with --first-episode E, where E is the run's "
                "--eval-episodes, none of the episodes that chose best_policy.bin is flown")
      ->check(CLI::Range(0, 1000000));
  c->add_flag("--no-oracle", o.no_oracle, "do not fly the oracle");
  c->add_option("--json", o.json, "also write the summary to this JSON file");
  return c;
}

int run_eval(const CLI::App&) {
  const EvalOptions& o = g_eval;
  std::error_code ec;
  const std::string path =
      std::filesystem::is_directory(o.policy, ec) ? o.policy + "/policy.bin" : o.policy;
  std::vector<std::uint8_t> bytes;
  if (std::string e = read_file(path, bytes); !e.empty()) {
    std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
    return 1;
  }
  train::TaskId task{};
  if (!train::parse_task(o.task, task)) {
    std::fprintf(stderr, "ccge eval: unknown task '%s'\n", o.task.c_str());
    return 2;
  }
  switch (task) {
    case train::TaskId::Waypoints: return evaluate_task<train::WaypointsTask>(o, path, bytes);
    case train::TaskId::Hover: return evaluate_task<train::HoverTask>(o, path, bytes);
    case train::TaskId::Pendulum: return evaluate_task<train::PendulumTask>(o, path, bytes);
  }
  return 2;
}

}  // namespace ccge::host
