#include "train.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_host/file_io.hpp"
#include "checkpoint.hpp"
#include "field_options.hpp"
#include "run_files.hpp"
#include "run_settings.hpp"
#include "sized_run.hpp"
#include "tasks.hpp"
#include "training_run.hpp"

namespace ccge::host {

namespace {

using train::Algo;
using train::TaskId;

// Everything `ccge train` reads from its command line: the field lists' structs, bound to
// their options, and the few options that are not settings of a run.
struct TrainCommand {
  train::RunSettings settings;
  rl::LearnerConfig learner;
  train::RuntimeSettings runtime;
  std::string out = "ccge-run";
  std::string resume;
  bool overwrite = false;
  std::unique_ptr<FieldOptions> options;
};
TrainCommand g_train;

struct ExportCommand {
  std::string checkpoint;
  std::string out;
  bool best = false;
};
ExportCommand g_export;

int fail(const std::string& message, int code = 2) {
  std::fprintf(stderr, "ccge train: %s\n", message.c_str());
  return code;
}

const char* task_config_error(TaskId task) {
  switch (task) {
    case TaskId::Waypoints: return train::WaypointsTask::validate();
    case TaskId::Hover: return train::HoverTask::validate();
    case TaskId::Pendulum: return train::PendulumTask::validate();
  }
  return "unknown task";
}

// Reads and validates DIR/checkpoint.bin (or a checkpoint file given directly).
bool read_checkpoint(const std::string& where, std::string& file_path, std::string& dir,
                     std::vector<std::uint8_t>& bytes, train::CheckpointView& view,
                     const char* tool) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(where, ec)) {
    dir = where;
    file_path = where + "/checkpoint.bin";
  } else {
    file_path = where;
    dir = fs::path(where).parent_path().string();
    if (dir.empty()) dir = ".";
  }
  if (std::string e = read_file(file_path, bytes, train::kMaxCheckpointBytes); !e.empty()) {
    std::fprintf(stderr, "%s: %s\n", tool, e.c_str());
    return false;
  }
  if (std::string e = train::parse_checkpoint(bytes, view); !e.empty()) {
    std::fprintf(stderr, "%s: refusing checkpoint '%s': %s (the file is left as it is)\n", tool,
                 file_path.c_str(), e.c_str());
    return false;
  }
  const train::Descriptor& d = view.descriptor;
  if (!train::sizes_supported(d.task, static_cast<int>(d.hidden), static_cast<int>(d.batch))) {
    std::fprintf(stderr,
                 "%s: refusing checkpoint '%s': hidden/batch %u/%u is not built into this ccge "
                 "(built: %s)\n",
                 tool, file_path.c_str(), d.hidden, d.batch, train::supported_sizes_text().c_str());
    return false;
  }
  return true;
}

// The runtime flags' checks (flags that need two-core, pairs that contradict each other).
std::string check_runtime(const FieldOptions& o, const train::RuntimeSettings& r) {
  const bool two = r.runtime == train::RuntimeMode::TwoCore;
  if (!two)
    for (const char* field : {"max_lead", "free_learner", "publish_every", "learner_core"})
      if (o.given(field)) return flag_of(field) + " needs --runtime two-core";
  if (r.free_learner && o.given("max_lead"))
    return "--max-lead has no meaning with --free-learner (the control loop never waits)";
  const int control = r.control_core >= 0 ? r.control_core : two ? 0 : -1;
  const int learner = r.learner_core >= 0 ? r.learner_core : two ? 1 : -1;
  if (two && control == learner) return "--control-core and --learner-core must differ";
  return {};
}

bool is_runtime_field(const std::string& flag) {
  bool found = false;
  train::RuntimeSettings r;
  for_each_field(r, [&](const auto& field) {
    found = found || flag == flag_of(field.name) || flag == "--no-" + flag_of(field.name).substr(2);
  });
  return found;
}

int resume_run(const TrainCommand& c) {
  for (const std::string& flag : c.options->given_flags())
    if (flag != "--steps" && !is_runtime_field(flag))
      return fail("--resume continues a run with the configuration in its checkpoint; " + flag +
                  " cannot be given with it (only --steps, the new total, and the runtime flags)");
  if (c.overwrite) return fail("--overwrite is for a new run; --resume continues one");
  if (std::string e = check_runtime(*c.options, c.runtime); !e.empty()) return fail(e);
  std::string path, dir;
  std::vector<std::uint8_t> bytes;
  train::CheckpointView view;
  if (!read_checkpoint(c.resume, path, dir, bytes, view, "ccge train")) return 1;
  train::TrainRequest r;
  r.settings = view.settings;
  if (c.options->given("steps")) r.settings.total_steps = c.settings.total_steps;
  if (r.settings.total_steps < static_cast<std::int64_t>(view.descriptor.env_steps))
    return fail("the checkpoint is at step " + std::to_string(view.descriptor.env_steps) +
                "; --steps (the new total) must be at least that");
  if (const char* e = task_config_error(r.settings.task))
    return fail(std::string("task configuration: ") + e);
  r.state = view.state;
  r.state.sessions += 1;
  r.out = dir;
  r.resume = &view;
  r.runtime = c.runtime;
  return train::run_training(r);
}

}  // namespace

CLI::App* add_train_command(CLI::App& app) {
  TrainCommand& c = g_train;
  CLI::App* cmd = app.add_subcommand(
      "train", "train SAC or CCGE on a task: evaluations, logs, checkpoints, policy export");
  c.options = std::make_unique<FieldOptions>(*cmd);
  c.options->add(c.settings);
  c.options->add(c.learner, {"seed", "target_entropy_is_default", "actor_loss"});
  c.options->add(c.runtime);
  cmd->add_option("--out", c.out, "run directory (logs, checkpoint, policy)")->default_str(c.out);
  cmd->add_flag("--overwrite", c.overwrite,
                "the run directory may hold a run: it is moved aside to DIR.replaced-N first");
  cmd->add_option("--resume", c.resume,
                  "continue the run in DIR from DIR/checkpoint.bin (only --steps and the runtime "
                  "flags may be given)");
  // What the field lists cannot say: the built sizes, the per-task defaults, derived seeds.
  const std::string sizes = train::supported_sizes_text();
  cmd->get_option("--hidden")
      ->description(
          "hidden width of the actor and the critics (compile-time; built hidden/batch "
          "pairs: " +
          sizes + ")")
      ->default_str("waypoints 128, hover and pendulum 64");
  cmd->get_option("--batch")
      ->description("batch size of an update (compile-time; built pairs: " + sizes + ")")
      ->default_str("waypoints 256, hover and pendulum 64");
  cmd->get_option("--lambda")->default_str("waypoints 0.03, hover 0.1");
  for (const char* lr : {"--actor-lr", "--critic-lr"})
    cmd->get_option(lr)->default_str("0.0004; pendulum 0.001");
  cmd->get_option("--alpha-lr")->default_str("0.01; pendulum 0.0003");
  cmd->get_option("--tau")->default_str("0.02; pendulum 0.005");
  cmd->get_option("--target-entropy")->default_str("-dim(A)");
  cmd->get_option("--env-seed")->default_str("from --seed");
  cmd->get_option("--sample-seed")->default_str("from --seed");
  cmd->get_option("--oracle-use")
      ->description(
          "ccge: both (guidance and supervision), guidance or supervision (sac, jsrl, awac: off)");
  return cmd;
}

int run_train(const CLI::App&) {
  TrainCommand& c = g_train;
  if (std::string e = c.options->apply(); !e.empty()) return fail(e);
  if (!c.resume.empty()) return resume_run(c);

  train::RunSettings& s = c.settings;
  for (const train::TaskDefault& d : train::kTaskDefaults)
    if (d.task == s.task) c.options->set_default(d.field, d.value);
  if (s.task == TaskId::Pendulum && train::algo_uses_oracle(s.algo))
    return fail(std::string("--task pendulum has no oracle, so --algo ") +
                train::algo_name(s.algo) + " cannot run on it (use --algo sac)");
  if (s.bootstrap_oracle && !train::algo_uses_oracle(s.algo))
    return fail("--bootstrap-oracle replaces the oracle: it needs --algo ccge, jsrl or awac");
  if (s.dense_reward && s.task != TaskId::Waypoints)
    return fail("--dense-reward is for --task waypoints (the other tasks' rewards are dense)");
  if (!train::sizes_supported(s.task, s.hidden, s.batch))
    return fail("--hidden " + std::to_string(s.hidden) + " --batch " + std::to_string(s.batch) +
                " is not built into this ccge; the learner's sizes are compile-time, built "
                "(hidden/batch): " +
                train::supported_sizes_text() +
                " (others: cmake -DCCGE_TRAIN_SIZES=..., docs/architecture.md)");

  rl::LearnerConfig l = c.learner;
  const std::string with_algo =
      std::string(" has no effect with --algo ") + train::algo_name(s.algo);
  auto note_unused = [&](const char* field) {
    if (c.options->given(field))
      std::fprintf(stderr, "ccge train: note: %s%s\n", flag_of(field).c_str(), with_algo.c_str());
  };
  if (s.algo != Algo::Ccge) {  // the baselines' learner never uses the oracle itself
    if (l.oracle != rl::OracleUse::Off) note_unused("oracle_use");
    note_unused("lambda");
    l.oracle = rl::OracleUse::Off;
  } else if (l.oracle == rl::OracleUse::Off) {
    return fail("--oracle-use off is plain SAC: use --algo sac");
  }
  l.actor_loss = s.algo == Algo::Awac ? rl::ActorLoss::Awac : rl::ActorLoss::Sac;
  if (s.algo != Algo::Jsrl) note_unused("jsrl_horizon");
  if (s.algo != Algo::Awac)
    for (const char* field : {"awac_lambda", "awac_demonstrations", "awac_pretrain_epochs"})
      note_unused(field);
  l.target_entropy_is_default = !c.options->given("target_entropy");
  l.seed = s.seed;
  if (!c.options->given("env_seed")) s.training.env_seed = rl::episode_seed(s.seed, 0xE5);
  if (!c.options->given("sample_seed")) s.training.sample_seed = rl::episode_seed(s.seed, 0x5A);
  if (std::string e = check_runtime(*c.options, c.runtime); !e.empty()) return fail(e);
  if (const char* bad = l.error()) return fail(std::string("invalid learner setting ") + bad);
  if (const char* bad = s.training.error())
    return fail(std::string("invalid training setting ") + bad);
  if (const char* e = task_config_error(s.task))
    return fail(std::string("task configuration: ") + e);

  train::TrainRequest r;
  r.settings = s;
  r.learner = l;
  r.out = c.out;
  r.runtime = c.runtime;
  r.overwrite = c.overwrite;
  return train::run_training(r);
}

CLI::App* add_export_command(CLI::App& app) {
  ExportCommand& o = g_export;
  CLI::App* c = app.add_subcommand(
      "export", "write policy.bin and policy.hpp (firmware header) from a training checkpoint");
  c->add_option("--checkpoint", o.checkpoint, "checkpoint file (or its run directory)")->required();
  c->add_option("--out", o.out, "output directory (default: the checkpoint's directory)");
  c->add_flag("--best", o.best,
              "the best evaluation's policy (as of the checkpoint) instead of the last: "
              "best_policy.bin and best_policy.hpp");
  return c;
}

int run_export(const CLI::App&) {
  const ExportCommand& o = g_export;
  std::string path, dir;
  std::vector<std::uint8_t> bytes;
  train::CheckpointView v;
  if (!read_checkpoint(o.checkpoint, path, dir, bytes, v, "ccge export")) return 1;
  const std::string out = o.out.empty() ? dir : o.out;
  const train::Descriptor& d = v.descriptor;
  auto refuse = [](const std::string& why) {
    std::fprintf(stderr, "ccge export: %s\n", why.c_str());
    return 1;
  };
  train::SizedRunSpec spec;
  spec.task = d.task;
  spec.hidden = static_cast<int>(d.hidden);
  spec.batch = static_cast<int>(d.batch);
  auto sized = train::make_sized_run(spec);
  if (sized == nullptr) return refuse("the checkpoint's sizes are not built into this ccge");
  if (d.obs != static_cast<std::uint32_t>(sized->observation_size()) ||
      d.act != static_cast<std::uint32_t>(sized->action_size()))
    return refuse(std::string("the checkpoint's learner does not fit task ") +
                  train::task_name(d.task) + " of this ccge (observation " + std::to_string(d.obs) +
                  ", this ccge's " + std::to_string(sized->observation_size()) + ")");
  if (std::string e = sized->restore_learner(v.learner, v.learner_size); !e.empty())
    return refuse(e);
  const bool best = o.best;
  std::vector<std::uint8_t> blob;
  if (best) {
    if (v.state.best_step < 0) {
      const std::string why =
          v.state.best_tracked_from_step < 0
              ? "it predates best-policy tracking"
              : "no evaluation since step " + std::to_string(v.state.best_tracked_from_step);
      return refuse("the checkpoint holds no best policy (" + why +
                    "); export its last policy without --best");
    }
    blob = v.state.best_policy;  // the checkpoint's own bytes
    std::string why;
    if (train::make_sized_policy(d.task, blob, why) == nullptr)
      return refuse("the best policy: " + why);
  } else {
    blob = sized->policy_blob();
  }
  const std::uint64_t step = best ? static_cast<std::uint64_t>(v.state.best_step) : d.env_steps;
  PolicyHeaderOptions options;
  options.source = "ccge export (" + std::string(train::task_name(d.task)) + ", " +
                   train::algo_name(d.algo) + ", " + (best ? "best evaluation at step " : "step ") +
                   std::to_string(step) + ")";
  const std::string header = sized->policy_header(blob, options);
  if (blob.empty() || header.empty()) return refuse("the policy is malformed");
  const char* stem = best ? "best_policy" : "policy";
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  const std::string base = out + "/" + stem;
  if (std::string e = write_file_atomic(base + ".bin", blob.data(), blob.size()); !e.empty())
    return refuse(e);
  if (std::string e = write_file_atomic(base + ".hpp", header); !e.empty()) return refuse(e);
  // The last policy's guard too (its critics are in the checkpoint; the best policy's are not).
  if (const std::vector<std::uint8_t> guard =
          best ? std::vector<std::uint8_t>{} : sized->guard_blob();
      !guard.empty()) {
    const std::string guard_header = sized->guard_header(guard, options.source);
    if (guard_header.empty()) return refuse("cannot write the guard header");
    if (std::string e = write_file_atomic(out + "/guard.bin", guard.data(), guard.size());
        !e.empty())
      return refuse(e);
    if (std::string e = write_file_atomic(out + "/guard.hpp", guard_header); !e.empty())
      return refuse(e);
    std::printf(
        "ccge export: %s/guard.bin and %s/guard.hpp (the policy with its critics and the "
        "oracle)\n",
        out.c_str(), out.c_str());
  }
  std::printf("ccge export: %s.bin and %s.hpp (%s, hidden %u, %s %llu)\n", base.c_str(),
              base.c_str(), train::task_name(d.task), d.hidden,
              best ? "best evaluation at step" : "step", static_cast<unsigned long long>(step));
  return 0;
}

}  // namespace ccge::host
