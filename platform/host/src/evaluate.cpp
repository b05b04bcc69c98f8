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
#include "field_options.hpp"
#include "run_files.hpp"
#include "run_settings.hpp"
#include "sized_guard.hpp"
#include "sized_run.hpp"
#include "tasks.hpp"
#include "text.hpp"

namespace ccge::host {

namespace {

using train::Flown;
using train::mean_se;
using train::MeanSe;
using train::TaskId;

struct EvalOptions {
  std::string task = "waypoints";
  std::string policy;   // policy.bin, or the run directory holding it
  std::string guard;    // guard.bin, or the run directory holding it
  std::string lambdas;  // --guard: deploy lambdas, comma-separated (default: the training one)
  int hold = 0;         // --guard: steps the oracle keeps control once it takes it
  int episodes = 100;
  int first_episode = 0;  // evaluation episodes first_episode .. first_episode + episodes - 1
  bool no_oracle = false;
  std::string json;        // optional: the summary as JSON (written atomically)
  std::string trajectory;  // optional: a directory for the first episode's flights
  sim::QuadXShift shift{};
  std::unique_ptr<FieldOptions> shift_options;
};
EvalOptions g_eval;

// The largest guard.bin this ccge could write (a 256-wide guard is ~1.2 MB).
constexpr std::uint64_t kMaxGuardBytes = 64u << 20;

// The largest policy.bin this ccge could write (a 256-wide actor is ~350 KB).
constexpr std::uint64_t kMaxPolicyBytes = 64u << 20;

int refuse(const std::string& path, const std::string& why) {
  std::fprintf(stderr, "ccge eval: refusing '%s': %s\n", path.c_str(), why.c_str());
  return 1;
}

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
  nlohmann::json j = {{"mean_return", r.mean}, {"se_return", r.se},     {"mean_targets", t.mean},
                      {"se_targets", t.se},    {"crash_rate", crashes}, {"mean_length", length}};
  if (!f.oracle_share.empty()) {
    const MeanSe share = mean_se(f.oracle_share);
    j["oracle_share"] = share.mean;
    j["se_oracle_share"] = share.se;
  }
  return j;
}

// a - b over the same episodes: targets, return and crashes, mean and standard error.
nlohmann::json paired(const char* name, const Flown& a, const Flown& b, bool with_targets) {
  const MeanSe t = mean_se(train::paired_differences(a.targets, b.targets));
  const MeanSe r = mean_se(train::paired_differences(a.returns, b.returns));
  std::vector<double> ca(a.crashed.begin(), a.crashed.end()),
      cb(b.crashed.begin(), b.crashed.end());
  const MeanSe c = mean_se(train::paired_differences(ca, cb));
  if (with_targets)
    std::printf(
        "  %s, episode by episode: targets %+.2f +- %.2f, crash rate %+.2f +- %.2f, return "
        "%+.1f +- %.1f\n",
        name, t.mean, t.se, c.mean, c.se, r.mean, r.se);
  else
    std::printf("  %s, episode by episode: return %+.1f +- %.1f, crash rate %+.2f +- %.2f\n", name,
                r.mean, r.se, c.mean, c.se);
  return {{"mean_targets", t.mean}, {"se_targets", t.se},   {"mean_return", r.mean},
          {"se_return", r.se},      {"crash_rate", c.mean}, {"se_crash_rate", c.se}};
}

bool write_trajectory(const std::string& dir, const char* stem, const train::Trajectory& t) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  for (const auto& [name, text] : {std::pair{std::string(stem) + ".csv", t.csv},
                                   std::pair{std::string("targets.csv"), t.targets_csv}})
    if (std::string e = write_file_atomic(dir + "/" + name, text); !e.empty()) {
      std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
      return false;
    }
  return true;
}

// "0.03,0.1" -> {0.03, 0.1}; false when an item is not a finite number.
bool read_lambdas(const std::string& text, std::vector<float>& out) {
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t end = text.find(',', at);
    const std::string item =
        text.substr(at, end == std::string::npos ? std::string::npos : end - at);
    double v = 0.0;
    if (!read_real(item, v)) return false;
    out.push_back(static_cast<float>(v));
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return !out.empty();
}

// The shift as JSON: every field by name (all zero or one: none).
nlohmann::json shift_json(const sim::QuadXShift& shift) {
  nlohmann::json j = nlohmann::json::object();
  for_each_field(shift, [&j](const auto& field) { j[field.name] = field.value; });
  return j;
}

int run_guard_eval(const EvalOptions& o, TaskId task) {
  std::error_code ec;
  const std::string path =
      std::filesystem::is_directory(o.guard, ec) ? o.guard + "/guard.bin" : o.guard;
  if (o.no_oracle) {
    std::fprintf(stderr, "ccge eval: --guard flies the oracle: --no-oracle has no meaning\n");
    return 2;
  }
  std::vector<std::uint8_t> bytes;
  if (std::string e = read_file(path, bytes, kMaxGuardBytes); !e.empty()) {
    std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
    return 1;
  }
  std::string why;
  auto guard = train::make_sized_guard(task, bytes, why);
  if (guard == nullptr)
    return refuse(path, "not a " + std::string(train::task_name(task)) + " guard: " + why);
  train::RecordedRun recorded;
  if (std::string e = train::read_recorded_run(path, recorded); !e.empty())
    return refuse(path, "its run's summary: " + e);
  if (recorded.found && recorded.task != train::task_name(task))
    return refuse(path, "its run (summary.json) trained on " + recorded.task + ", not " +
                            train::task_name(task));
  std::vector<float> lambdas;
  if (o.lambdas.empty())
    lambdas.push_back(guard->info().training_lambda);
  else if (!read_lambdas(o.lambdas, lambdas)) {
    std::fprintf(stderr, "ccge eval: --lambda '%s': not a comma-separated list of numbers\n",
                 o.lambdas.c_str());
    return 2;
  }
  for (float l : lambdas) {
    rl::GuardSettings settings = rl::guard_settings(guard->info(), o.hold);
    settings.lambda = l;
    if (const char* bad = guard->configure(settings)) {
      std::fprintf(stderr, "ccge eval: --lambda %g --hold %d: invalid %s\n", static_cast<double>(l),
                   o.hold, bad);
      return 2;
    }
  }
  const bool with_targets = task == TaskId::Waypoints;
  std::printf(
      "ccge eval: %s (%s guard, hidden %d, %s uncertainty, trained at lambda %g), %d "
      "evaluation episodes from %d\n",
      path.c_str(), train::task_name(task), guard->hidden(),
      train::uncertainty_name(guard->info().uncertainty),
      static_cast<double>(guard->info().training_lambda), o.episodes, o.first_episode);
  nlohmann::json j;
  j["tool"] = "ccge eval";
  j["task"] = train::task_name(task);
  j["guard_file"] = path;
  j["hidden"] = guard->hidden();
  j["uncertainty"] = train::uncertainty_name(guard->info().uncertainty);
  j["training_lambda"] = guard->info().training_lambda;
  j["hold"] = o.hold;
  j["episodes"] = o.episodes;
  j["first_episode"] = o.first_episode;
  j["episode_seed_base"] = train::kEvalSeedBase;
  j["shift"] = shift_json(o.shift);
  const bool trajectories = !o.trajectory.empty();
  train::Trajectory tp, to, tg;
  const Flown policy = train::fly_guard_policy(task, *guard, o.first_episode, o.episodes, o.shift,
                                               trajectories ? &tp : nullptr);
  j["policy"] = report("policy", policy, with_targets);
  const Flown oracle =
      train::fly_oracle(task, o.first_episode, o.episodes, o.shift, trajectories ? &to : nullptr);
  j["oracle"] = report("oracle", oracle, with_targets);
  nlohmann::json guarded = nlohmann::json::array();
  for (std::size_t i = 0; i < lambdas.size(); ++i) {
    rl::GuardSettings settings = rl::guard_settings(guard->info(), o.hold);
    settings.lambda = lambdas[i];
    guard->configure(settings);
    const Flown g = train::fly_guarded(task, *guard, o.first_episode, o.episodes, o.shift,
                                       trajectories && i == 0 ? &tg : nullptr);
    const std::string name =
        format("guarded (lambda %g, hold %d)", static_cast<double>(lambdas[i]), o.hold);
    std::printf("  %s:\n", name.c_str());
    nlohmann::json r = report("guarded", g, with_targets);
    std::printf("    the oracle flew %.1f%% of the steps; %.2f hand-overs an episode\n",
                100.0 * mean_se(g.oracle_share).mean,
                static_cast<double>(g.handovers) / static_cast<double>(o.episodes));
    r["lambda"] = lambdas[i];
    r["handovers_per_episode"] = static_cast<double>(g.handovers) / static_cast<double>(o.episodes);
    r["minus_policy"] = paired("guarded - policy", g, policy, with_targets);
    r["minus_oracle"] = paired("guarded - oracle", g, oracle, with_targets);
    guarded.push_back(r);
  }
  j["guarded"] = guarded;
  if (trajectories) {
    if (!write_trajectory(o.trajectory, "trajectory", tg) ||
        !write_trajectory(o.trajectory, "policy_trajectory", tp) ||
        !write_trajectory(o.trajectory, "oracle_trajectory", to))
      return 1;
    std::printf("  trajectories of episode %d: %s (plot: scripts/plot_trajectory.py %s)\n",
                o.first_episode, o.trajectory.c_str(), o.trajectory.c_str());
  }
  if (!o.json.empty()) {
    if (std::string e = write_file_atomic(o.json, j.dump(2) + "\n"); !e.empty()) {
      std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
      return 1;
    }
    std::printf("  summary: %s\n", o.json.c_str());
  }
  return 0;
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
                "policy.bin or best_policy.bin (or the run directory: its policy.bin)");
  c->add_option("--episodes", o.episodes, "evaluation episodes (the first ones are ccge train's)")
      ->check(CLI::Range(1, 100000));
  c->add_option("--first-episode", o.first_episode,
                "start at this evaluation episode: with --first-episode E, where E is the run's "
                "--eval-episodes, none of the episodes that chose best_policy.bin is flown")
      ->check(CLI::Range(0, 1000000));
  c->add_flag("--no-oracle", o.no_oracle, "do not fly the oracle");
  c->add_option("--guard", o.guard,
                "guard.bin (or its run directory): fly its policy alone, the oracle alone and the "
                "guard (the policy, handing control to the oracle when its critics say so) on the "
                "same episodes");
  c->add_option("--lambda", o.lambdas,
                "--guard: deploy lambda(s), comma-separated (larger: the policy flies more; "
                "default: the training lambda)");
  c->add_option("--hold", o.hold, "--guard: steps the oracle keeps control once it takes it")
      ->check(CLI::Range(0, 1000000));
  c->add_option("--trajectory", o.trajectory,
                "write the first episode's flights here (trajectory CSVs as ccge fly writes them, "
                "with who flew each step; scripts/plot_trajectory.py draws them)");
  c->add_option("--json", o.json, "also write the summary to this JSON file");
  // The distribution shifts of the simulator (ccge_sim/quadx.hpp, QuadXShift): each flag a
  // physical parameter with its unit; all off by default.
  o.shift_options = std::make_unique<FieldOptions>(*c);
  o.shift_options->add(o.shift);
  return c;
}

int run_eval(const CLI::App&) {
  EvalOptions& o = g_eval;
  enable_flush_to_zero();  // as the training thread that ran ccge train's evaluations
  std::error_code ec;
  train::TaskId task{};
  if (!train::parse_task(o.task, task)) {
    std::fprintf(stderr, "ccge eval: unknown task '%s'\n", o.task.c_str());
    return 2;
  }
  if (std::string e = o.shift_options->apply(); !e.empty()) {
    std::fprintf(stderr, "ccge eval: %s\n", e.c_str());
    return 2;
  }
  if (!o.shift_options->given_flags().empty()) {
    if (!train::has_oracle(task)) {
      std::fprintf(stderr, "ccge eval: the shifts are QuadX's; %s has none\n", o.task.c_str());
      return 2;
    }
    if (const char* e = train::shift_error(task, o.shift)) {
      std::fprintf(stderr, "ccge eval: %s\n", e);
      return 2;
    }
  }
  if (o.guard.empty() == o.policy.empty()) {
    std::fprintf(stderr, "ccge eval: give --policy FILE or --guard FILE (one of them)\n");
    return 2;
  }
  if (!o.guard.empty()) return run_guard_eval(o, task);
  if (!o.lambdas.empty() || o.hold != 0) {
    std::fprintf(stderr, "ccge eval: --lambda and --hold are deploy settings of --guard\n");
    return 2;
  }
  const std::string path =
      std::filesystem::is_directory(o.policy, ec) ? o.policy + "/policy.bin" : o.policy;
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
              ", hidden " + train::policy_hidden_text(task) + "): " + why;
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
  j["shift"] = shift_json(o.shift);
  const Flown mine = train::fly_policy(task, *policy, o.first_episode, o.episodes, o.shift);
  j["policy"] = report("policy", mine, with_targets);
  if (with_oracle) {
    const Flown pid = train::fly_oracle(task, o.first_episode, o.episodes, o.shift);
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
