#include "evaluate.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ccge/nn/serialize.hpp"
#include "ccge_host/file_io.hpp"
#include "ccge_host/fp_env.hpp"
#include "episodes.hpp"
#include "evaluation.hpp"
#include "run_files.hpp"
#include "run_settings.hpp"
#include "sized_run.hpp"
#include "tasks.hpp"

namespace ccge::host {

namespace {

using train::Flown;
using train::mean_se;
using train::MeanSe;

struct EvalOptions {
  std::string task = "waypoints";
  std::string policy;  // policy.bin, or the run directory holding it
  int episodes = 100;
  int first_episode = 0;  // evaluation episodes first_episode .. first_episode + episodes - 1
  bool no_oracle = false;
  std::string json;  // optional: the summary as JSON (written atomically)
};
EvalOptions g_eval;

// The largest policy.bin this ccge could write (a 256-wide actor is ~350 KB).
constexpr std::uint64_t kMaxPolicyBytes = 64u << 20;

nlohmann::json report(const char* who, const Flown& f, bool with_targets) {
  const MeanSe t = mean_se(f.targets), r = mean_se(f.returns);
  const double crashes = train::crash_rate(f), length = train::mean_length(f);
  if (with_targets)
    std::printf(
        "  %-7s targets reached %.2f +- %.2f, return %.1f +- %.1f, crashes %.0f%%, length %.0f\n",
        who, t.mean, t.se, r.mean, r.se, 100.0 * crashes, length);
  else
    std::printf("  %-7s return %.1f +- %.1f, crashes %.0f%%, length %.0f\n", who, r.mean, r.se,
                100.0 * crashes, length);
  return {{"mean_return", r.mean}, {"se_return", r.se},     {"mean_targets", t.mean},
          {"se_targets", t.se},    {"crash_rate", crashes}, {"mean_length", length}};
}

int refuse(const std::string& path, const std::string& why) {
  std::fprintf(stderr, "ccge eval: refusing '%s': %s\n", path.c_str(), why.c_str());
  return 1;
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
  enable_flush_to_zero();  // as the training thread that ran ccge train's evaluations
  std::error_code ec;
  const std::string path =
      std::filesystem::is_directory(o.policy, ec) ? o.policy + "/policy.bin" : o.policy;
  train::TaskId task{};
  if (!train::parse_task(o.task, task)) {
    std::fprintf(stderr, "ccge eval: unknown task '%s'\n", o.task.c_str());
    return 2;
  }
  std::vector<std::uint8_t> bytes;
  if (std::string e = read_file(path, bytes, kMaxPolicyBytes); !e.empty()) {
    std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
    return 1;
  }
  std::string why;
  auto policy = train::make_sized_policy(task, bytes, why);
  if (policy == nullptr) {
    std::string shape = why;
    if (why == nn::describe(nn::LoadError::ShapeMismatch)) {
      auto env_sizes = [&] {
        switch (task) {
          case train::TaskId::Waypoints:
            return std::pair{train::WaypointsTask::Env::kObservationSize,
                             train::WaypointsTask::Env::kActionSize};
          case train::TaskId::Hover:
            return std::pair{train::HoverTask::Env::kObservationSize,
                             train::HoverTask::Env::kActionSize};
          case train::TaskId::Pendulum: break;
        }
        return std::pair{train::PendulumTask::Env::kObservationSize,
                         train::PendulumTask::Env::kActionSize};
      }();
      shape = std::string("not a ") + train::task_name(task) + " policy (observation " +
              std::to_string(env_sizes.first) + ", action " + std::to_string(env_sizes.second) +
              ", hidden " + train::supported_hidden_text(task) + "): " + why;
      if (task == train::TaskId::Waypoints)
        shape += "; this ccge's Waypoints learner observes " +
                 std::to_string(train::kWaypointsObservedTargets) +
                 " target(s) (CMake CCGE_WAYPOINTS_OBSERVED_TARGETS)";
    }
    return refuse(path, shape);
  }
  // A policy blob records its shape, not its task, and two tasks can share a shape (Waypoints
  // observing one target and Hover both take 23 inputs): the run's summary.json tells them
  // apart.
  train::RecordedRun recorded;
  if (std::string e = train::read_recorded_run(path, recorded); !e.empty())
    return refuse(path, "its run's summary: " + e);
  if (recorded.found && recorded.task != train::task_name(task))
    return refuse(path, "its run (summary.json) trained on " + recorded.task + ", not " +
                            train::task_name(task));
  const bool with_oracle = train::has_oracle(task) && !o.no_oracle;
  const bool with_targets = task == train::TaskId::Waypoints;  // as ccge train reports
  if (o.first_episode == 0)
    std::printf(
        "ccge eval: %s (%s, hidden %d), %d evaluation episodes (ccge train evaluates the first "
        "--eval-episodes of them)\n",
        path.c_str(), train::task_name(task), policy->hidden(), o.episodes);
  else
    std::printf(
        "ccge eval: %s (%s, hidden %d), evaluation episodes %d to %d (ccge train evaluates "
        "episodes 0 to --eval-episodes - 1)\n",
        path.c_str(), train::task_name(task), policy->hidden(), o.first_episode,
        o.first_episode + o.episodes - 1);
  nlohmann::json j;
  j["tool"] = "ccge eval";
  j["task"] = train::task_name(task);
  j["policy_file"] = path;
  j["hidden"] = policy->hidden();
  j["episodes"] = o.episodes;
  j["first_episode"] = o.first_episode;
  j["episode_seed_base"] = train::kEvalSeedBase;
  const Flown mine = train::fly_policy(task, *policy, o.first_episode, o.episodes);
  j["policy"] = report("policy", mine, with_targets);
  if (with_oracle) {
    const Flown pid = train::fly_oracle(task, o.first_episode, o.episodes);
    j["oracle"] = report("oracle", pid, with_targets);
    // Paired over the same episodes: the spread of the differences, not of each controller.
    const MeanSe t = mean_se(train::paired_differences(mine.targets, pid.targets));
    const MeanSe r = mean_se(train::paired_differences(mine.returns, pid.returns));
    if (with_targets)
      std::printf(
          "  policy - oracle, episode by episode: targets %+.2f +- %.2f, return %+.1f +- %.1f\n",
          t.mean, t.se, r.mean, r.se);
    else
      std::printf("  policy - oracle, episode by episode: return %+.1f +- %.1f\n", r.mean, r.se);
    j["policy_minus_oracle"] = {{"mean_targets", t.mean},
                                {"se_targets", t.se},
                                {"mean_return", r.mean},
                                {"se_return", r.se}};
  } else {
    j["oracle"] = nullptr;
  }
  if (mine.rejected_observations > 0)
    std::printf("  note: %llu non-finite observations were answered with a zero action\n",
                static_cast<unsigned long long>(mine.rejected_observations));
  j["rejected_observations"] = mine.rejected_observations;
  if (!o.json.empty()) {
    if (std::string e = write_file_atomic(o.json, j.dump(2) + "\n"); !e.empty()) {
      std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
      return 1;
    }
    std::printf("  summary: %s\n", o.json.c_str());
  }
  return 0;
}

}  // namespace ccge::host
