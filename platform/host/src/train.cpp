#include "train.hpp"

#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_host/file_io.hpp"
#include "checkpoint.hpp"
#include "train_dispatch.hpp"
#include "train_sizes.hpp"
#include "train_tasks.hpp"

namespace ccge::host {

namespace train {
volatile std::sig_atomic_t g_stop_requested = 0;
}  // namespace train

namespace {

using train::Algo;
using train::TaskId;

struct TrainOptions {
  std::string task = "waypoints";
  std::string algo = "ccge";
  std::string uncertainty = "explicit";
  std::string oracle_use = "both";
  std::int64_t steps = 100000;
  std::uint64_t seed = 1;
  std::string out = "ccge-train";
  rl::LearnerConfig learner{};    // hyper-parameters bound to the flags
  rl::TrainingConfig training{};  // idem
  bool no_learn_alpha = false;
  std::int64_t eval_every = 10000;
  int eval_episodes = 10;
  std::int64_t checkpoint_every = 50000;
  bool no_replay_in_checkpoint = false;
  std::string resume;
  int hidden = train::kDefaultHidden;
  int batch = train::kDefaultBatch;
  // How the session runs (may be given with --resume).
  std::string runtime = "single-core";
  bool free_learner = false;
  int max_lead = 8;
  int publish_every = 1;
  double control_rate = 0.0;
  int rt_priority = 0;
  int control_core = -1;
  int learner_core = -1;
};

struct ExportOptions {
  std::string checkpoint;
  std::string out;
  bool best = false;
};

TrainOptions g_train;
ExportOptions g_export;

// Pendulum's learner defaults (the values that work there), used where the flag is not given.
constexpr float kPendulumLr = 1e-3f;
constexpr float kPendulumAlphaLr = 3e-4f;
constexpr float kPendulumTau = 0.005f;

extern "C" void on_sigint(int) {
  train::g_stop_requested = 1;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C aborts
}

// A configuration error names a field first ("actor_lr must be in (0, 1)"): say which flag
// and value that is.
std::string explain(const char* error, const rl::LearnerConfig& c, const rl::TrainingConfig& t) {
  struct Field {
    const char* field;
    const char* flag;
    double value;
  };
  const Field fields[] = {
      {"gamma", "--gamma", static_cast<double>(c.gamma)},
      {"tau", "--tau", static_cast<double>(c.tau)},
      {"actor_lr", "--actor-lr", static_cast<double>(c.actor_lr)},
      {"critic_lr", "--critic-lr", static_cast<double>(c.critic_lr)},
      {"alpha_lr", "--alpha-lr", static_cast<double>(c.alpha_lr)},
      {"weight_decay", "--weight-decay", static_cast<double>(c.weight_decay)},
      {"max_grad_norm", "--max-grad-norm", static_cast<double>(c.max_grad_norm)},
      {"initial_log_alpha", "--initial-log-alpha", static_cast<double>(c.initial_log_alpha)},
      {"target_entropy", "--target-entropy", static_cast<double>(c.target_entropy)},
      {"lambda", "--lambda", static_cast<double>(c.lambda)},
      {"q_epsilon", "--q-epsilon", static_cast<double>(c.q_epsilon)},
      {"uncertainty_offset_scale", "--uncertainty-offset-scale",
       static_cast<double>(c.uncertainty_offset_scale)},
      {"learning_starts", "--learning-starts", static_cast<double>(t.learning_starts)},
      {"updates_per_step", "--updates-per-step", static_cast<double>(t.updates_per_step)},
      {"random_steps", "--random-steps", static_cast<double>(t.random_steps)},
  };
  const std::string e = error;
  const std::string first = e.substr(0, e.find(' '));
  for (const Field& f : fields)
    if (first == f.field) {
      char value[64];
      std::snprintf(value, sizeof value, "%g", f.value);
      return std::string(f.flag) + " " + value + " is invalid: " + e;
    }
  return e;
}

int fail(const std::string& message, int code = 2) {
  std::fprintf(stderr, "ccge train: %s\n", message.c_str());
  return code;
}

int dispatch(train::Request& r) {
  std::signal(SIGINT, on_sigint);
  switch (r.settings.task) {
    case TaskId::Waypoints: return train::train_waypoints(r);
    case TaskId::Hover: return train::train_hover(r);
    case TaskId::Pendulum: return train::train_pendulum(r);
  }
  return 2;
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
  if (std::string e = read_file(file_path, bytes); !e.empty()) {
    std::fprintf(stderr, "%s: %s\n", tool, e.c_str());
    return false;
  }
  if (std::string e = train::parse_checkpoint(bytes, view); !e.empty()) {
    std::fprintf(stderr, "%s: refusing checkpoint '%s': %s (the file is left as it is)\n", tool,
                 file_path.c_str(), e.c_str());
    return false;
  }
  return true;
}

// The session's runtime from the flags (checked: flags that need two-core).
bool runtime_settings(const CLI::App& cmd, const TrainOptions& o, train::RuntimeSettings& r,
                      std::string& error) {
  r.mode = o.runtime == "two-core" ? train::RuntimeMode::TwoCore : train::RuntimeMode::SingleCore;
  const bool two = r.mode == train::RuntimeMode::TwoCore;
  if (!two)
    for (const char* flag : {"--max-lead", "--free-learner", "--publish-every", "--learner-core"})
      if (cmd.count(flag) > 0) {
        error = std::string(flag) + " needs --runtime two-core";
        return false;
      }
  if (o.free_learner && cmd.count("--max-lead") > 0) {
    error = "--max-lead has no meaning with --free-learner (the control loop never waits)";
    return false;
  }
  r.free_learner = o.free_learner;
  r.max_lead = o.max_lead;
  r.publish_every = o.publish_every;
  r.control_rate_hz = o.control_rate;
  r.rt_priority = o.rt_priority;
  r.control_core = o.control_core >= 0 ? o.control_core : two ? 0 : -1;
  r.learner_core = o.learner_core >= 0 ? o.learner_core : two ? 1 : -1;
  if (two && r.control_core == r.learner_core) {
    error = "--control-core and --learner-core must differ";
    return false;
  }
  return true;
}

bool is_runtime_flag(const std::string& name) {
  for (const char* f : {"--runtime", "--max-lead", "--free-learner", "--publish-every",
                        "--control-rate", "--rt-priority", "--control-core", "--learner-core"})
    if (name == f) return true;
  return false;
}

int resume_run(const CLI::App& cmd, const TrainOptions& o) {
  for (const CLI::Option* opt : cmd.get_options()) {
    if (opt->count() == 0) continue;
    const std::string name = opt->get_name();
    if (name == "--resume" || name == "--steps" || name == "--help" || is_runtime_flag(name))
      continue;
    return fail("--resume continues a run with the configuration in its checkpoint; " + name +
                " cannot be given with it (only --steps, the new total, and the runtime flags)");
  }
  train::RuntimeSettings runtime;
  if (std::string e; !runtime_settings(cmd, o, runtime, e)) return fail(e);
  std::string path, dir;
  std::vector<std::uint8_t> bytes;
  train::CheckpointView view;
  if (!read_checkpoint(o.resume, path, dir, bytes, view, "ccge train")) return 1;
  train::Request r;
  r.settings = view.settings;
  if (cmd.count("--steps") > 0) r.settings.total_steps = o.steps;
  if (r.settings.total_steps < static_cast<std::int64_t>(view.descriptor.env_steps))
    return fail("the checkpoint is at step " + std::to_string(view.descriptor.env_steps) +
                "; --steps (the new total) must be at least that");
  if (const char* e = task_config_error(r.settings.task))
    return fail(std::string("task configuration: ") + e);
  r.state = view.state;
  r.state.sessions += 1;
  r.out = dir;
  r.resume = &view;
  r.runtime = runtime;
  return dispatch(r);
}

}  // namespace

CLI::App* add_train_command(CLI::App& app) {
  TrainOptions& o = g_train;
  CLI::App* c = app.add_subcommand(
      "train", "train SAC or CCGE on a task: evaluations, logs, checkpoints, policy export");
  c->option_defaults()->always_capture_default();
  const std::string sizes = train::supported_sizes_text();

  c->add_option("--task", o.task, "waypoints, hover or pendulum")
      ->check(CLI::IsMember({"waypoints", "hover", "pendulum"}));
  c->add_option("--algo", o.algo, "ccge (oracle-guided) or sac (no oracle)")
      ->check(CLI::IsMember({"ccge", "sac"}));
  c->add_option("--uncertainty", o.uncertainty,
                "critic uncertainty: explicit (learned head) or implicit (ensemble spread)")
      ->check(CLI::IsMember({"explicit", "implicit"}));
  c->add_option("--oracle-use", o.oracle_use,
                "ccge: both (guidance and supervision), guidance or supervision")
      ->check(CLI::IsMember({"both", "guidance", "supervision"}));
  c->add_option("--lambda", o.learner.lambda, "confidence scale (follow the oracle when k >= it)");
  c->add_option("--steps", o.steps, "environment steps in total (on --resume: the new total)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  c->add_option("--seed", o.seed, "seed of the learner, the episodes and the replay sampling");
  c->add_option("--out", o.out, "run directory (logs, checkpoint, policy)");
  c->add_option("--hidden", o.hidden, "hidden width (compile-time: pairs " + sizes + ")");
  c->add_option("--batch", o.batch, "batch size (compile-time: pairs " + sizes + ")");

  c->add_option("--gamma", o.learner.gamma, "discount");
  c->add_option("--tau", o.learner.tau, "Polyak rate of the target critics (pendulum: 0.005)");
  c->add_option("--actor-lr", o.learner.actor_lr, "actor AdamW learning rate (pendulum: 1e-3)");
  c->add_option("--critic-lr", o.learner.critic_lr, "critic AdamW learning rate (pendulum: 1e-3)");
  c->add_option("--alpha-lr", o.learner.alpha_lr,
                "Adam learning rate of log alpha (pendulum: 3e-4)");
  c->add_option("--weight-decay", o.learner.weight_decay, "AdamW decoupled weight decay");
  c->add_option("--max-grad-norm", o.learner.max_grad_norm, "gradient-norm clip (0: none)");
  c->add_option("--initial-log-alpha", o.learner.initial_log_alpha, "initial log alpha");
  c->add_flag("--no-learn-alpha", o.no_learn_alpha,
              "fixed alpha = exp(initial log alpha) (no entropy tuning)");
  c->add_option("--target-entropy", o.learner.target_entropy, "entropy target of the alpha step")
      ->default_str("-dim(A)");
  c->add_option("--q-epsilon", o.learner.q_epsilon, "k = improvement / max(|Q|, q-epsilon)");
  c->add_option("--uncertainty-offset-scale", o.learner.uncertainty_offset_scale,
                "explicit uncertainty: per-critic offset b ~ scale U(0, 1)");
  c->add_option("--learning-starts", o.training.learning_starts,
                "transitions stored before the first update");
  c->add_option("--updates-per-step", o.training.updates_per_step, "updates per environment step");
  c->add_option("--random-steps", o.training.random_steps, "first steps act uniformly at random");
  c->add_option("--env-seed", o.training.env_seed, "base of the training episodes' seeds")
      ->default_str("from --seed");
  c->add_option("--sample-seed", o.training.sample_seed, "seed of the replay sampling")
      ->default_str("from --seed");

  c->add_option("--eval-every", o.eval_every, "evaluate every K environment steps")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  c->add_option("--eval-episodes", o.eval_episodes, "deterministic episodes per evaluation")
      ->check(CLI::Range(1, 100000));
  c->add_option("--checkpoint-every", o.checkpoint_every,
                "checkpoint at the first episode end after every C steps (0: only at the end)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{1000000000000}));
  c->add_flag("--no-replay-in-checkpoint", o.no_replay_in_checkpoint,
              "leave the replay store out of checkpoints (smaller; a resume is then not exact)");
  c->add_option("--resume", o.resume,
                "continue the run in DIR from DIR/checkpoint.bin (only --steps and the runtime "
                "flags may be given)");
  c->add_option("--runtime", o.runtime,
                "single-core: each step followed by its updates, on one thread (exactly "
                "reproducible); two-core: control loop and learner on two cores")
      ->check(CLI::IsMember({"single-core", "two-core"}));
  c->add_option("--max-lead", o.max_lead,
                "two-core: steps the control loop may run ahead of the learner (the staleness "
                "of the parameters it acts with)")
      ->check(CLI::Range(1, 1024));
  c->add_flag("--free-learner", o.free_learner,
              "two-core: the learner updates continuously on what has arrived and the control "
              "loop never waits for it (ignores --updates-per-step and --max-lead)");
  c->add_option("--publish-every", o.publish_every,
                "two-core: learner updates between parameter publications")
      ->check(CLI::Range(1, 1000000));
  c->add_option("--control-rate", o.control_rate,
                "pace the control loop at this rate in Hz, on absolute deadlines (0: as fast as "
                "possible)")
      ->check(CLI::Range(0.0, 100000.0));
  c->add_option("--rt-priority", o.rt_priority,
                "SCHED_FIFO priority for the control thread where permitted (0: do not ask)")
      ->check(CLI::Range(0, 99));
  c->add_option("--control-core", o.control_core,
                "core of the control thread (-1: core 0 with --runtime two-core, else not pinned)")
      ->check(CLI::Range(-1, 1023));
  c->add_option("--learner-core", o.learner_core,
                "two-core: core of the learner thread (-1: core 1)")
      ->check(CLI::Range(-1, 1023));
  return c;
}

int run_train(const CLI::App& cmd) {
  const TrainOptions& o = g_train;
  if (!o.resume.empty()) return resume_run(cmd, o);

  train::RunSettings s;
  if (!train::parse_task(o.task, s.task)) return fail("unknown task '" + o.task + "'");
  s.algo = o.algo == "sac" ? Algo::Sac : Algo::Ccge;
  if (s.task == TaskId::Pendulum && s.algo == Algo::Ccge)
    return fail("--task pendulum has no oracle, so --algo ccge cannot run on it (use --algo sac)");
  if (!train::sizes_supported(o.hidden, o.batch))
    return fail("--hidden " + std::to_string(o.hidden) + " --batch " + std::to_string(o.batch) +
                " is not a supported pair; the learner's sizes are compile-time, supported "
                "(hidden/batch): " +
                train::supported_sizes_text());
  s.hidden = o.hidden;
  s.batch = o.batch;
  s.seed = o.seed;
  s.total_steps = o.steps;
  s.eval_every = o.eval_every;
  s.eval_episodes = o.eval_episodes;
  s.checkpoint_every = o.checkpoint_every;
  s.replay_in_checkpoint = !o.no_replay_in_checkpoint;

  rl::LearnerConfig c = o.learner;
  if (s.task == TaskId::Pendulum) {
    if (cmd.count("--actor-lr") == 0) c.actor_lr = kPendulumLr;
    if (cmd.count("--critic-lr") == 0) c.critic_lr = kPendulumLr;
    if (cmd.count("--alpha-lr") == 0) c.alpha_lr = kPendulumAlphaLr;
    if (cmd.count("--tau") == 0) c.tau = kPendulumTau;
  }
  if (s.algo == Algo::Sac) {
    c.oracle = rl::OracleUse::Off;
  } else {
    c.oracle = o.oracle_use == "guidance"      ? rl::OracleUse::GuidanceOnly
               : o.oracle_use == "supervision" ? rl::OracleUse::SupervisionOnly
                                               : rl::OracleUse::Both;
  }
  c.uncertainty =
      o.uncertainty == "implicit" ? rl::Uncertainty::Implicit : rl::Uncertainty::Explicit;
  c.learn_alpha = !o.no_learn_alpha;
  c.target_entropy_is_default = cmd.count("--target-entropy") == 0;
  c.seed = o.seed;

  rl::TrainingConfig t = o.training;
  if (cmd.count("--env-seed") == 0) t.env_seed = rl::episode_seed(o.seed, 0xE5);
  if (cmd.count("--sample-seed") == 0) t.sample_seed = rl::episode_seed(o.seed, 0x5A);
  s.training = t;

  train::RuntimeSettings runtime;
  if (std::string e; !runtime_settings(cmd, o, runtime, e)) return fail(e);
  if (const char* e = c.error()) return fail(explain(e, c, t));
  if (const char* e = t.error()) return fail(explain(e, c, t));
  if (const char* e = task_config_error(s.task))
    return fail(std::string("task configuration: ") + e);
  if (s.algo == Algo::Sac)
    for (const char* flag : {"--lambda", "--oracle-use"})
      if (cmd.count(flag) > 0)
        std::fprintf(stderr, "ccge train: note: %s has no effect with --algo sac\n", flag);

  train::Request r;
  r.settings = s;
  r.learner = c;
  r.out = o.out;
  r.runtime = runtime;
  return dispatch(r);
}

CLI::App* add_export_command(CLI::App& app) {
  ExportOptions& o = g_export;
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
  const ExportOptions& o = g_export;
  std::string path, dir;
  std::vector<std::uint8_t> bytes;
  train::CheckpointView view;
  if (!read_checkpoint(o.checkpoint, path, dir, bytes, view, "ccge export")) return 1;
  const std::string out = o.out.empty() ? dir : o.out;
  const train::PolicyChoice which = o.best ? train::PolicyChoice::Best : train::PolicyChoice::Last;
  switch (view.descriptor.task) {
    case TaskId::Waypoints: return train::export_waypoints(view, out, which);
    case TaskId::Hover: return train::export_hover(view, out, which);
    case TaskId::Pendulum: return train::export_pendulum(view, out, which);
  }
  return 2;
}

}  // namespace ccge::host
