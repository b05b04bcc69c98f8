// `ccge sitl`: QuadX-Hover or QuadX-Waypoints on the host's ODE simulator, flown by the learning
// firmware image under QEMU (software in the loop), with evaluations on `ccge train`'s
// evaluation episodes.
//
//   ccge sitl --firmware fw_sitl.elf --steps N [--task hover|waypoints] [--eval-every K]
//             [--eval-episodes E] [--seed S] [--mode locked|free] [--out DIR]
//             [--target qemu|host] [learner and training flags]
//
// The learner's and the loop's settings are `ccge train`'s flags, from the same field lists
// (--lambda, --actor-lr, --learning-starts, ...), with `ccge train --task TASK`'s defaults but
// the sizes (the image's); they travel to the target in the Hello, which validates them again.
// Waypoints is the task `ccge train` builds (observing one target: the image's 23 inputs).
//
// Each training step sends the observation, the reward and the episode flags and flies the
// action the target returns; every K training steps E deterministic evaluation episodes are
// flown with the target's deterministic policy (the target acts, the host simulates). At the
// end the target stops learning, one evaluation episode is flown again recording the target's
// actions, its policy is fetched and loaded into rl::DeterministicPolicy here, and the host's
// actions on the same observations must match to 1e-4 relative.
//
// The run directory holds what `ccge train` writes, in its formats (run_files.hpp), so that
// scripts/plot_learning.py draws both on one plot: eval.csv, episodes.csv (training episodes),
// summary.json (the configuration, the PID oracle on the same evaluation episodes, the last
// evaluation, the target's Stats, where the wall time went, the policy check) and
// policy.bin/.hpp (the target's final policy); besides them steps.csv (each control step's
// instruction counts), policy_check.csv (target and host actions) and qemu.log. Every file is
// written atomically.
//
// --target host runs the same onboard halves (ccge/rl/onboard.hpp) in this process in
// lockstep, with the image's sizes: the reference the on-target learner is compared with.
// Exit status: 0 when the run and its checks passed; 1 on a failed check; 2 on bad arguments
// or a link failure (the message says what the host waited for).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "../episodes.hpp"
#include "../evaluation.hpp"
#include "../field_options.hpp"
#include "../run_files.hpp"
#include "../sizes.hpp"
#include "../tasks.hpp"
#include "../text.hpp"
#include "ccge/control/quadx_oracle.hpp"
#include "ccge/nn/serialize.hpp"
#include "ccge/rl/onboard.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge/rng.hpp"
#include "ccge_host/file_io.hpp"
#include "ccge_host/policy_export.hpp"
#include "ccge_sim/quadx_tasks.hpp"
#include "sitl_command.hpp"
#include "sitl_target.hpp"

namespace {

namespace proto = ccge::link::sitl;
namespace rl = ccge::rl;
namespace train = ccge::host::train;
using ccge::host::sitl::SitlError;
using ccge::host::sitl::SitlOptions;
using ccge::host::sitl::SitlTarget;
using ccge::host::sitl::StepReply;
using Clock = std::chrono::steady_clock;

constexpr int kObs = ccge::sim::QuadXHover::kObservationSize;
constexpr int kAct = ccge::sim::QuadXHover::kActionSize;
constexpr int kImageHidden = train::kSitlHidden, kImageBatch = train::kSitlBatch,
              kImageSlots = train::kSitlReplaySlots;
// The image observes one target, as `ccge train --task waypoints` does by default.
constexpr bool kWaypointsFitsTheImage = train::WaypointsTask::Env::kObservationSize == kObs;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Options {
  std::string task = "hover";
  std::string firmware;
  std::string target = "qemu";
  std::string qemu = "qemu-system-arm";
  std::string machine = "mps2-an500";
  std::string out = "sitl-run";
  std::string mode = "locked";
  long steps = 1000;
  long eval_every = 500;
  int eval_episodes = 3;
  std::uint64_t seed = 1;
  rl::LearnerConfig learner;    // `ccge train`'s learner flags (FieldOptions)
  rl::TrainingConfig training;  // and its loop flags but the derived seeds
  std::unique_ptr<ccge::host::FieldOptions> fields;
  int hidden = kImageHidden, batch = kImageBatch;
  double timeout_s = 60.0;
  double policy_tolerance = 1e-4;
  bool skip_if_missing = false;
  bool inject_bad_frames = false;  // damaged frames at the start: counted, never acted on
  bool abandon = false;            // go silent at the end: the target must stop with 20
  double target_timeout_s = 0;     // the target's host-gone timeout (0: as --timeout)
  bool overwrite = false;          // move a run already in `out` aside first
};

// --- the in-process reference (same interface as SitlTarget) ---------------------------------

class HostReference {
 public:
  using Learner = rl::Learner<float, kObs, kAct, kImageHidden, kImageBatch>;
  using Oracle = ccge::control::QuadXPidOracle;
  using Control = rl::OnboardControl<kObs, kAct, kImageHidden, 2, Oracle, 16>;
  using Learning = rl::OnboardLearning<Learner, kImageSlots, 16>;

  const proto::HelloAck& start(const proto::Hello& h) {
    if (h.head.hidden != kImageHidden || h.head.batch != kImageBatch)
      throw SitlError("--target host is built for hidden 32, batch 32");
    if (h.learner.error() != nullptr || h.training.error() != nullptr)
      throw SitlError("invalid configuration");
    // The session's task's oracle, in place (the control side holds a reference to it).
    oracle_ = proto::task_oracle(static_cast<proto::Task>(h.head.task));
    learning_->reset(h.learner, h.training);
    std::vector<float> p(Learner::kRolloutParams);
    learning_->learner().export_rollout_parameters(p.data());
    control_->reset(h.learner, h.training, h.head.acting_seed, p.data());
    ack_.observation_size = kObs;
    ack_.action_size = kAct;
    ack_.hidden = kImageHidden;
    ack_.batch = kImageBatch;
    ack_.critics = 2;
    ack_.replay_slots = kImageSlots;
    ack_.learner_bytes = sizeof(Learning);
    ack_.policy_blob_bytes = ccge::nn::serialized_size<Learner::Actor>();
    return ack_;
  }
  StepReply step(std::uint32_t step, std::uint8_t flags, float reward, const float* obs) {
    rl::OnboardStep s;
    s.step = step;
    s.episode_start = (flags & proto::kEpisodeStart) != 0;
    s.terminated = (flags & proto::kTerminated) != 0;
    s.truncated = (flags & proto::kTruncated) != 0;
    s.evaluate = (flags & proto::kEvaluate) != 0;
    s.reward = reward;
    s.observation = obs;
    const auto out = control_->step(s);
    if (!finished_) learning_->run_locked();
    StepReply r;
    r.head.step = step;
    r.head.flags = static_cast<std::uint8_t>((out.acted ? 0 : proto::kNoAction) |
                                             (out.followed_oracle ? proto::kOracleExecuted : 0));
    std::copy(out.action.begin(), out.action.end(), r.action.begin());
    return r;
  }
  proto::Stats stats() {
    proto::Stats s;
    const auto& c = control_->counts();
    const auto& pc = control_->policy_counts();
    s.steps = static_cast<std::uint32_t>(c.steps);
    s.training_steps = static_cast<std::uint32_t>(c.training_steps);
    s.eval_steps = static_cast<std::uint32_t>(c.eval_steps);
    s.transitions_sent = static_cast<std::uint32_t>(c.transitions_sent);
    s.updates = learning_->counts().updates;
    s.replay_size = static_cast<std::uint32_t>(learning_->replay().size());
    s.decisions = static_cast<std::uint32_t>(pc.decisions);
    s.oracle_decisions = static_cast<std::uint32_t>(pc.oracle_decisions);
    const auto& ls = learning_->learner().stats();
    s.alpha = ls.alpha;
    s.mean_q = ls.mean_q;
    s.mean_uncertainty = ls.mean_uncertainty;
    s.critic_loss = ls.critic_loss;
    s.actor_loss = ls.actor_loss;
    return s;
  }
  proto::Finished finish() {
    finished_ = true;
    control_->pick_up();
    return {learning_->counts().transitions, learning_->counts().updates,
            learning_->counts().version};
  }
  std::vector<std::uint8_t> fetch_policy() {
    std::vector<std::uint8_t> blob(ccge::nn::serialized_size<Learner::Actor>());
    blob.resize(ccge::nn::save(control_->policy().actor(), blob.data(), blob.size()));
    return blob;
  }
  int bye() { return 0; }
  const proto::HelloAck& target_info() const { return ack_; }

 private:
  proto::HelloAck ack_{};
  Oracle oracle_ = proto::task_oracle(proto::Task::Hover);
  std::unique_ptr<Control::Queue> queue_ = std::make_unique<Control::Queue>();
  std::unique_ptr<Control::ParamSnapshot> snapshot_ = std::make_unique<Control::ParamSnapshot>();
  std::unique_ptr<Control> control_ = std::make_unique<Control>(oracle_, *queue_, *snapshot_);
  std::unique_ptr<Learning> learning_ = std::make_unique<Learning>(*queue_, *snapshot_);
  bool finished_ = false;
};

// --- the run -------------------------------------------------------------------------------

// The actions of a deterministic policy of the image's hidden width on recorded observations,
// and the policy as a C++ header (policy.hpp).
template <int H>
bool host_actions(const std::vector<std::uint8_t>& blob,
                  const std::vector<std::array<float, kObs>>& observations,
                  std::vector<std::array<float, kAct>>& actions, std::string& header,
                  std::string& error) {
  auto policy = std::make_unique<rl::DeterministicPolicy<float, kObs, kAct, H>>();
  const auto e = ccge::nn::load(policy->net(), blob.data(), blob.size());
  if (e != ccge::nn::LoadError::Ok) {
    error = std::string("the fetched policy does not load: ") + ccge::nn::describe(e);
    return false;
  }
  actions.clear();
  for (const auto& o : observations) actions.push_back(policy->act(o.data()));
  ccge::host::PolicyHeaderOptions options;
  options.source = "ccge sitl (the flight controller's final policy)";
  header = ccge::host::policy_header(policy->net(), options);
  return true;
}

bool host_actions(int hidden, const std::vector<std::uint8_t>& blob,
                  const std::vector<std::array<float, kObs>>& observations,
                  std::vector<std::array<float, kAct>>& actions, std::string& header,
                  std::string& error) {
  switch (hidden) {
    case 16: return host_actions<16>(blob, observations, actions, header, error);
    case 32: return host_actions<32>(blob, observations, actions, header, error);
    case 48: return host_actions<48>(blob, observations, actions, header, error);
    case 64: return host_actions<64>(blob, observations, actions, header, error);
    default:
      error = "no host policy of hidden width " + std::to_string(hidden) + " built in";
      return false;
  }
}

// Garbage and damaged frames ahead of the run, through the real link: the target must count
// each (kInjectedBadFrames of them), act on none, and take the next good frame.
constexpr std::uint32_t kInjectedBadFrames = 3;
int inject_bad_frames(SitlTarget& target) {
  const proto::Stats before = target.stats();
  std::vector<std::uint8_t> bytes;
  ccge::Rng rng(99);
  for (int i = 0; i < 64; ++i) bytes.push_back(static_cast<std::uint8_t>(rng.below(256)));
  std::array<float, kObs> obs{};
  auto damaged_step = [&](std::uint8_t version, std::size_t flip_byte) {
    std::vector<std::uint8_t> f(proto::kMaxFrame);
    ccge::link::FrameSender copy(version);
    copy.restart(target.next_sequence());
    const proto::StepHead head{0, proto::kEpisodeStart, 0.0f};
    const std::size_t n = proto::encode_with_floats(copy, proto::MessageType::Step, head,
                                                    obs.data(), kObs, f.data(), f.size());
    if (flip_byte < n) f[flip_byte] ^= 0x10;
    bytes.insert(bytes.end(), f.begin(), f.begin() + static_cast<long>(n));
  };
  damaged_step(proto::kVersion, ccge::link::kHeaderBytes + 20);  // payload: CRC refuses it
  damaged_step(proto::kVersion, 5);                              // sequence: header check
  damaged_step(proto::kVersion + 1, 1u << 30);                   // another protocol version
  target.expect_refusals(2);  // the CRC and the version refusals (a bad header says nothing)
  target.send_raw(bytes.data(), bytes.size());
  const proto::Stats after = target.stats();
  int failures = 0;
  auto check = [&](bool ok, const char* what) {
    if (!ok) {
      std::fprintf(stderr, "ccge sitl: FAILED (injected frames): %s\n", what);
      ++failures;
    }
  };
  check(after.bad_frames - before.bad_frames == kInjectedBadFrames, "bad frames not counted");
  check(after.bad_crc - before.bad_crc == 1, "the damaged payload was not refused by its CRC");
  check(after.bad_header - before.bad_header == 1, "the damaged header was not refused");
  check(after.bad_version - before.bad_version == 1, "the other version was not refused");
  check(after.skipped_bytes > before.skipped_bytes, "the garbage was not skipped");
  check(after.steps == before.steps, "a damaged Step was acted on");
  check(target.refusals().size() == 2, "the target did not report the two refusals");
  for (const std::string& r : target.refusals())
    std::printf("ccge sitl: the target: %s\n", r.c_str());
  std::printf(
      "ccge sitl: injected 64 bytes of garbage and %u damaged Steps: refused %u (crc %u, "
      "header %u, version %u), %u bytes skipped, none acted on\n",
      kInjectedBadFrames, after.bad_frames - before.bad_frames, after.bad_crc - before.bad_crc,
      after.bad_header - before.bad_header, after.bad_version - before.bad_version,
      after.skipped_bytes - before.skipped_bytes);
  return failures;
}

// One control step as the target reported it (steps.csv).
struct StepRecord {
  char kind;  // 't' training, 'e' evaluation
  std::uint8_t flags;
  std::uint32_t control_instructions, pickup_instructions;
};

template <typename Task, typename Target>
int run(Target& target, const Options& o, const proto::Hello& hello) {
  static_assert(Task::Env::kObservationSize == kObs && Task::Env::kActionSize == kAct,
                "the image's observation and action");
  constexpr bool kCountsTargets = Task::kId == train::TaskId::Waypoints;
  const auto t_start = Clock::now();
  std::error_code dir_error;
  std::filesystem::create_directories(o.out, dir_error);
  const proto::HelloAck& ack = target.start(hello);
  std::printf(
      "ccge sitl: target %s: observation %u, action %u, hidden %u, batch %u, replay %u slots, "
      "learner %u of %u bytes, mode %s\n",
      o.target == "host" ? "host (in process)"
      : ack.cpu == 7     ? "Cortex-M7 (QEMU mps2-an500)"
      : ack.cpu == 4     ? "Cortex-M4 (QEMU mps2-an386)"
                         : "firmware",
      ack.observation_size, ack.action_size, ack.hidden, ack.batch, ack.replay_slots,
      ack.learner_bytes, ack.learner_region_bytes, o.mode.c_str());
  std::fflush(stdout);

  int failures = 0;
  if constexpr (std::is_same_v<Target, SitlTarget>) {
    if (o.inject_bad_frames) failures += inject_bad_frames(target);
  }

  const auto env_storage = Task::make_env(), eval_env_storage = Task::make_env();
  auto& env = *env_storage;
  auto& eval_env = *eval_env_storage;
  double sim_s = 0;
  std::vector<StepRecord> records;
  auto record = [&](char kind, const StepReply& r) {
    records.push_back(
        {kind, r.head.flags, r.head.control_instructions, r.head.pickup_instructions});
  };
  std::vector<train::EvalRow> rows;
  double eval_s = 0;  // wall time in evaluations

  // The PID oracle on the evaluation episodes the target flies (summary.json's "oracle", the
  // level scripts/plot_learning.py draws).
  const train::Flown oracle = train::fly_oracle(Task::kId, 0, o.eval_episodes);
  std::printf(
      "ccge sitl: the PID oracle on the %d evaluation episodes: return %.1f, targets %.2f, "
      "crash %.0f%%\n",
      o.eval_episodes, train::mean_se(oracle.returns).mean, train::mean_se(oracle.targets).mean,
      100.0 * train::crash_rate(oracle));

  auto evaluate = [&](long step, long episodes) {
    const auto eval_start = Clock::now();
    double ret = 0, len = 0, targets = 0;
    int crashes = 0;
    for (int i = 0; i < o.eval_episodes; ++i) {
      bool first = true;
      const auto t0 = Clock::now();
      double wait = 0;
      const auto e = ccge::host::train::run_eval_episode(eval_env, i, [&](const float* obs) {
        const auto w0 = Clock::now();
        const StepReply r = target.step(
            0, static_cast<std::uint8_t>(proto::kEvaluate | (first ? proto::kEpisodeStart : 0)),
            0.0f, obs);
        wait += seconds_since(w0);
        record('e', r);
        first = false;
        std::array<float, kAct> a{};
        std::copy(r.action.begin(), r.action.begin() + kAct, a.begin());
        return a;
      });
      sim_s += seconds_since(t0) - wait;
      ret += e.episode_return;
      len += e.length;
      targets += e.targets_reached;
      crashes += e.terminated ? 1 : 0;
    }
    const proto::Stats s = target.stats();
    eval_s += seconds_since(eval_start);
    // ccge train's columns; those the target does not report (supervised samples) stay 0.
    train::EvalRow row;
    row.step = static_cast<std::uint64_t>(step);
    row.episodes = static_cast<std::uint64_t>(episodes);
    row.mean_return = ret / o.eval_episodes;
    row.mean_targets = targets / o.eval_episodes;
    row.crash_rate = static_cast<double>(crashes) / o.eval_episodes;
    row.mean_length = len / o.eval_episodes;
    const train::EvalRow prev = rows.empty() ? train::EvalRow{} : rows.back();
    // Since the previous evaluation, in the target's 32-bit counters.
    const std::uint32_t d = s.decisions - static_cast<std::uint32_t>(prev.decisions);
    const std::uint32_t od = s.oracle_decisions - static_cast<std::uint32_t>(prev.oracle_decisions);
    row.guidance_ratio = d > 0 ? static_cast<double>(od) / d : 0.0;
    row.alpha = static_cast<double>(s.alpha);
    row.entropy = static_cast<double>(s.entropy);
    row.mean_q = static_cast<double>(s.mean_q);
    row.mean_uncertainty = static_cast<double>(s.mean_uncertainty);
    row.critic_loss = static_cast<double>(s.critic_loss);
    row.uncertainty_loss = static_cast<double>(s.uncertainty_loss);
    row.actor_loss = static_cast<double>(s.actor_loss);
    row.updates = s.updates;
    row.decisions = s.decisions;
    row.oracle_decisions = s.oracle_decisions;
    row.rejected_critic_steps = s.rejected_critic_steps;
    row.rejected_actor_steps = s.rejected_actor_steps;
    row.rejected_alpha_steps = s.rejected_alpha_steps;
    row.rejected_observations = s.rejected_observations;
    row.rejected_transitions = s.rejected_transitions;
    row.wall_time_s = seconds_since(t_start);
    row.train_time_s = row.wall_time_s - eval_s;
    const double interval = row.train_time_s - prev.train_time_s;
    row.steps_per_second =
        interval > 0 ? static_cast<double>(row.step - prev.step) / interval : 0.0;
    rows.push_back(row);
    std::printf(
        "step %7ld/%ld  eval return %8.1f%s  crash %3.0f%%  length %5.1f  updates %7u  "
        "guided %4.1f%%  ctrl max %6u instr  %6.0f s\n",
        step, o.steps, row.mean_return,
        kCountsTargets ? ccge::host::format("  targets %4.2f", row.mean_targets).c_str() : "",
        100.0 * row.crash_rate, row.mean_length, s.updates, 100.0 * row.guidance_ratio,
        s.control_instructions_max, row.wall_time_s);
    std::fflush(stdout);
  };

  // Training: the step numbers run on across episodes (the target joins a transition only to
  // the step right after it).
  std::uint64_t episode = 0;
  const std::uint64_t env_seed = hello.training.env_seed;
  auto t0 = Clock::now();
  auto obs = env.reset(rl::episode_seed(env_seed, episode));
  sim_s += seconds_since(t0);
  std::uint8_t flags = proto::kEpisodeStart;
  float reward = 0;
  std::uint32_t step_no = 0;
  std::string episodes_csv = train::kEpisodesHeader;
  rl::EpisodeSummary current;
  for (long taken = 0; taken < o.steps;) {
    const StepReply r = target.step(step_no++, flags, reward, obs.data());
    record('t', r);
    if (!r.acted()) {
      ++episode;
      t0 = Clock::now();
      obs = env.reset(rl::episode_seed(env_seed, episode));
      sim_s += seconds_since(t0);
      flags = proto::kEpisodeStart;
      reward = 0;
      continue;
    }
    std::array<float, kAct> a{};
    std::copy(r.action.begin(), r.action.begin() + kAct, a.begin());
    t0 = Clock::now();
    const auto res = env.step(a);
    sim_s += seconds_since(t0);
    ++taken;
    current.ret += static_cast<double>(res.reward);
    ++current.length;
    if ((r.head.flags & proto::kOracleExecuted) != 0) ++current.oracle_steps;
    if (res.terminated || res.truncated) {
      current.targets_reached = res.info.targets_reached;
      current.terminated = res.terminated;
      current.truncated = res.truncated;
      episodes_csv += train::episode_row(static_cast<std::uint64_t>(taken), current);
      current = {};
    }
    obs = res.observation;
    reward = res.reward;
    flags = static_cast<std::uint8_t>((res.terminated ? proto::kTerminated : 0) |
                                      (res.truncated ? proto::kTruncated : 0));
    if (o.eval_every > 0 && taken % o.eval_every == 0) evaluate(taken, static_cast<long>(episode));
  }

  // The end: the final policy, flown once more on evaluation episode 0 by the target, and its
  // actions recomputed here from the fetched blob.
  const proto::Finished fin = target.finish();
  std::vector<std::array<float, kObs>> observations;
  std::vector<std::array<float, kAct>> target_actions;
  {
    bool first = true;
    ccge::host::train::run_eval_episode(eval_env, 0, [&](const float* o_ptr) {
      std::array<float, kObs> ob{};
      std::copy(o_ptr, o_ptr + kObs, ob.begin());
      observations.push_back(ob);
      const StepReply r = target.step(
          0, static_cast<std::uint8_t>(proto::kEvaluate | (first ? proto::kEpisodeStart : 0)), 0.0f,
          o_ptr);
      first = false;
      std::array<float, kAct> a{};
      std::copy(r.action.begin(), r.action.begin() + kAct, a.begin());
      target_actions.push_back(a);
      return a;
    });
  }
  const std::vector<std::uint8_t> blob = target.fetch_policy();
  std::vector<std::array<float, kAct>> mine;
  std::string error, policy_hpp;
  std::ostringstream check_file;
  double worst = 0, worst_abs = 0;
  if (!host_actions(ack.hidden, blob, observations, mine, policy_hpp, error)) {
    std::fprintf(stderr, "ccge sitl: %s\n", error.c_str());
    ++failures;
  } else {
    // Relative to the action's scale (its largest component, at least 1e-3): a component near
    // zero is the small difference of large terms in the last layer, where host and target
    // round differently (FMA contraction, summation order), so its own relative error says
    // nothing about the policy.
    check_file.precision(9);
    check_file << "index,target0,target1,target2,target3,host0,host1,host2,host3\n";
    for (std::size_t k = 0; k < mine.size(); ++k) {
      double scale = 1e-3, diff = 0;
      for (int i = 0; i < kAct; ++i) {
        const double t = static_cast<double>(target_actions[k][static_cast<std::size_t>(i)]);
        const double h = static_cast<double>(mine[k][static_cast<std::size_t>(i)]);
        scale = std::max(scale, std::fabs(t));
        diff = std::max(diff, std::fabs(t - h));
      }
      worst = std::max(worst, diff / scale);
      worst_abs = std::max(worst_abs, diff);
      check_file << k;
      for (float v : target_actions[k]) check_file << "," << v;
      for (float v : mine[k]) check_file << "," << v;
      check_file << "\n";
    }
    std::printf(
        "ccge sitl: final policy (%zu bytes, %u updates) on %zu observations: worst "
        "difference target/host %.3g relative to the action's scale (tolerance %.0e), "
        "%.3g absolute\n",
        blob.size(), fin.updates, observations.size(), worst, o.policy_tolerance, worst_abs);
    if (!(worst <= o.policy_tolerance)) {
      std::fprintf(stderr, "ccge sitl: FAILED: the host's actions differ from the target's\n");
      ++failures;
    }
  }
  const proto::Stats s = target.stats();
  int exit_code = 0;
  if constexpr (std::is_same_v<Target, SitlTarget>) {
    if (o.abandon) {
      // The host goes silent: the target must notice and stop with its host-gone code.
      const double wait = o.target_timeout_s + 30.0;
      const int code = target.wait_for_exit(wait);
      std::printf("ccge sitl: host silent; the target stopped with %d (%s)\n", code,
                  code == 20 ? "host gone, as it should" : "not the host-gone code 20");
      if (code != 20) ++failures;
    } else {
      exit_code = target.bye();
    }
  } else {
    exit_code = target.bye();
  }

  const double wall = seconds_since(t_start);
  nlohmann::json timing = {{"wall_s", wall}, {"sim_s", sim_s}, {"eval_s", eval_s}};
  if constexpr (std::is_same_v<Target, SitlTarget>) {
    const auto& t = target.timing();
    timing.update({{"send_s", t.send_s},
                   {"action_wait_s", t.action_wait_s},
                   {"learner_wait_s", t.learner_wait_s},
                   {"other_wait_s", t.other_wait_s},
                   {"steps", t.steps},
                   {"bytes_sent", t.bytes_sent},
                   {"bytes_received", t.bytes_received}});
    std::printf(
        "ccge sitl: wall %.1f s: simulation %.1f s, waiting for Actions %.1f s, for "
        "LearnerDone %.1f s, other replies %.1f s; %llu steps, %llu + %llu bytes\n",
        wall, sim_s, t.action_wait_s, t.learner_wait_s, t.other_wait_s,
        static_cast<unsigned long long>(t.steps), static_cast<unsigned long long>(t.bytes_sent),
        static_cast<unsigned long long>(t.bytes_received));
  }

  // Checks of the run's counters.
  auto check = [&](bool ok, const char* what) {
    if (!ok) {
      std::fprintf(stderr, "ccge sitl: FAILED: %s\n", what);
      ++failures;
    }
  };
  if (o.target == "qemu") {
    check(s.heap_requests == 0, "the target asked its heap for memory");
    check(exit_code == 0, "the target did not exit with 0");
    const std::uint32_t injected = o.inject_bad_frames ? kInjectedBadFrames : 0;
    check(s.bad_frames == injected, "the target refused frames other than the injected ones");
    check(s.refused_messages == 0, "the target refused messages");
    check(s.frames_received > 0, "the target counted no frames");
    check(s.corrupt_pickups == 0, "a parameter publication failed its checksum");
  }
  check(s.discontinuities == 0, "training steps did not follow each other");
  check(s.transitions_stored == s.transitions_sent || o.target == "host",
        "transitions sent and stored differ");
  check(s.queue_drops == 0 || o.mode == "free", "locked mode dropped transitions");
  for (float v : {s.critic_loss, s.actor_loss, s.alpha, s.mean_q, s.mean_uncertainty})
    check(std::isfinite(v), "a learner statistic is not finite");
  std::printf(
      "ccge sitl: %ld steps, %u updates, %u oracle decisions of %u, replay %u, "
      "control step %u instr max (%llu mean), pick-up %u max, update %u instr max (%llu mean), "
      "stack %u of %u bytes, heap requests %u, exit %d -> %s\n",
      o.steps, s.updates, s.oracle_decisions, s.decisions, s.replay_size,
      s.control_instructions_max,
      static_cast<unsigned long long>(s.steps > 0 ? s.control_instructions_total / s.steps : 0),
      s.pickup_instructions_max, s.update_instructions_max,
      static_cast<unsigned long long>(
          s.updates_measured > 0 ? s.update_instructions_total / s.updates_measured : 0),
      s.stack_bytes_used, s.stack_bytes, s.heap_requests, exit_code, o.out.c_str());

  // The run directory (every file atomically).
  std::string steps_csv = "kind,flags,control_instructions,pickup_instructions\n";
  for (const StepRecord& r : records)
    steps_csv += std::string(r.kind == 't' ? "train" : "eval") + "," +
                 std::to_string(static_cast<unsigned>(r.flags)) + "," +
                 std::to_string(r.control_instructions) + "," +
                 std::to_string(r.pickup_instructions) + "\n";
  nlohmann::json stats = nlohmann::json::object();
  {
    proto::Stats copy = s;
    for_each_field(copy, [&](const char* name, const auto& v) {
      if constexpr (std::is_floating_point_v<std::remove_cvref_t<decltype(v)>>)
        stats[name] = std::isfinite(v) ? nlohmann::json(static_cast<double>(v)) : nullptr;
      else
        stats[name] = v;
    });
  }
  nlohmann::json config = {
      {"task", o.task},
      {"algo", "ccge"},
      {"uncertainty", rl::kUncertaintyNames[static_cast<int>(hello.learner.uncertainty)]},
      {"oracle_use", rl::kOracleUseNames[static_cast<int>(hello.learner.oracle)]},
      {"lambda", static_cast<double>(hello.learner.lambda)},
      {"hidden", ack.hidden},
      {"batch", ack.batch},
      {"replay_capacity", ack.replay_slots},
      {"observation_size", ack.observation_size},
      {"seed", o.seed},
      {"steps", o.steps},
      {"eval_every", o.eval_every},
      {"eval_episodes", o.eval_episodes},
      {"mode", o.mode},
      {"target", o.target},
      {"machine", o.target == "qemu" ? o.machine : std::string()},
      {"firmware", o.firmware},
      {"learner", train::learner_config_json(hello.learner)},
      {"training", train::training_config_json(hello.training)}};
  nlohmann::json oracle_json = train::flown_json(oracle);
  oracle_json["first_episode"] = 0;
  nlohmann::json summary = {
      {"tool", "ccge sitl"},
      {"config", config},
      {"oracle", oracle_json},  // the PID oracle on the evaluation episodes of eval.csv
      {"last_evaluation", rows.empty() ? nlohmann::json(nullptr) : train::row_json(rows.back())},
      {"target_stats", stats},
      {"target_exit_code", exit_code},
      {"timing", timing},
      {"policy_check",
       {{"observations", observations.size()},
        {"worst_relative", worst},
        {"worst_absolute", worst_abs},
        {"tolerance", o.policy_tolerance}}},
      {"checks_failed", failures},
      {"paths",
       {{"dir", o.out},
        {"eval_csv", o.out + "/eval.csv"},
        {"episodes_csv", o.out + "/episodes.csv"},
        {"policy_bin", o.out + "/policy.bin"},
        {"policy_hpp",
         policy_hpp.empty() ? nlohmann::json(nullptr) : nlohmann::json(o.out + "/policy.hpp")},
        {"plot", "scripts/plot_learning.py " + o.out + "/learning.png " + o.out}}}};
  struct File {
    const char* name;
    std::string bytes;
  };
  std::vector<File> files = {
      {"eval.csv", train::eval_csv(rows)},
      {"episodes.csv", episodes_csv},
      {"steps.csv", steps_csv},
      {"policy.bin", std::string(blob.begin(), blob.end())},
  };
  if (!policy_hpp.empty()) {  // the fetched policy loaded here
    files.push_back({"policy.hpp", policy_hpp});
    files.push_back({"policy_check.csv", check_file.str()});
  }
  files.push_back({"summary.json", summary.dump(2) + "\n"});  // last: the run is complete
  for (const File& f : files)
    if (std::string e = ccge::host::write_file_atomic(o.out + "/" + f.name, f.bytes); !e.empty()) {
      std::fprintf(stderr, "ccge sitl: FAILED: %s\n", e.c_str());
      ++failures;
    }
  std::printf(
      "ccge sitl: the run is in %s; plot it with scripts/plot_learning.py %s/learning.png %s\n",
      o.out.c_str(), o.out.c_str(), o.out.c_str());
  if (failures == 0) std::printf("ccge sitl: PASS\n");
  return failures == 0 ? 0 : 1;
}

}  // namespace

namespace ccge::host {

namespace {
Options sitl_options;  // the subcommand's options, filled by the parser
}  // namespace

CLI::App* add_sitl_command(CLI::App& parent) {
  Options& o = sitl_options;
  CLI::App* cmd = parent.add_subcommand(
      "sitl",
      "train on the flight controller: the learning firmware image under QEMU flies "
      "QuadX-Hover or -Waypoints on this host's simulator over its UART (software in the loop)");
  CLI::App& app = *cmd;
  app.add_option("--task", o.task, "the task the image learns: hover or waypoints")
      ->check(CLI::IsMember({"hover", "waypoints"}));
  app.add_option("--firmware", o.firmware, "the SITL image (fw_sitl.elf)");
  app.add_option("--target", o.target, "qemu (the image) or host (the same halves in process)")
      ->check(CLI::IsMember({"qemu", "host"}));
  app.add_option("--qemu", o.qemu, "qemu-system-arm to run");
  app.add_option("--machine", o.machine, "QEMU machine: mps2-an500 (M7) or mps2-an386 (M4)");
  app.add_option("--out", o.out, "run directory");
  app.add_option("--mode", o.mode, "locked or free")->check(CLI::IsMember({"locked", "free"}));
  app.add_option("--steps", o.steps, "training steps")->check(CLI::PositiveNumber);
  app.add_option("--eval-every", o.eval_every, "evaluate every K training steps (0: never)");
  app.add_option("--eval-episodes", o.eval_episodes, "episodes per evaluation")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", o.seed, "seed of the learner, the episodes and the sampling");
  o.fields = std::make_unique<FieldOptions>(app);
  o.fields->add(o.learner, {"seed", "target_entropy_is_default", "actor_loss"});
  o.fields->add(o.training, {"env_seed", "sample_seed"});
  app.get_option("--target-entropy")->default_str("-dim(A)");
  app.add_option("--hidden", o.hidden, "the image's hidden width");
  app.add_option("--batch", o.batch, "the image's batch");
  app.add_option("--timeout", o.timeout_s, "seconds to wait for any reply");
  app.add_flag("--inject-bad-frames", o.inject_bad_frames,
               "send garbage and damaged frames first: the target must count and ignore them");
  app.add_flag("--overwrite", o.overwrite,
               "move a run --out already holds to DIR.replaced-N first (without it such a "
               "directory is refused)");
  app.add_flag("--abandon", o.abandon,
               "go silent at the end instead of Bye: the target must stop with 20 (host gone)");
  app.add_option("--target-timeout", o.target_timeout_s,
                 "seconds of host silence after which the target stops (default: --timeout)");
  app.add_flag("--skip-if-missing", o.skip_if_missing,
               "exit with 77 (a skipped test) when the firmware image does not exist");
  return cmd;
}

int run_sitl() {
  Options& o = sitl_options;
  if (std::string e = o.fields->apply(); !e.empty()) {
    std::fprintf(stderr, "ccge sitl: %s\n", e.c_str());
    return 2;
  }
  const train::TaskId task =
      o.task == "waypoints" ? train::TaskId::Waypoints : train::TaskId::Hover;
  if (task == train::TaskId::Waypoints && !kWaypointsFitsTheImage) {
    std::fprintf(stderr,
                 "ccge sitl: this ccge's Waypoints learner observes %d targets (%d inputs); the "
                 "image takes %d (one target: CCGE_WAYPOINTS_OBSERVED_TARGETS=1)\n",
                 train::kWaypointsObservedTargets, train::WaypointsTask::Env::kObservationSize,
                 kObs);
    return 2;
  }
  // `ccge train --task TASK`'s defaults where a flag is not given (its sizes are not flags here).
  for (const train::TaskDefault& d : train::kTaskDefaults)
    if (d.task == task) o.fields->set_default(d.field, d.value);
  if (o.learner.oracle == rl::OracleUse::Off) {
    std::fprintf(stderr, "ccge sitl: --oracle-use off is plain SAC: the image learns CCGE\n");
    return 2;
  }
  if (o.target == "qemu" && o.firmware.empty()) {
    std::fprintf(stderr, "ccge sitl: --firmware is required with --target qemu\n");
    return 2;
  }
  if (o.target == "qemu" && o.skip_if_missing && !std::filesystem::exists(o.firmware)) {
    std::printf(
        "ccge sitl: SKIPPED: no firmware image at %s (the host build makes it when "
        "CCGE_SITL_BUILD_FIRMWARE is on, or name one with CCGE_SITL_FIRMWARE)\n",
        o.firmware.c_str());
    return 77;
  }

  proto::Hello hello;
  hello.head.observation_size = kObs;
  hello.head.action_size = kAct;
  hello.head.hidden = static_cast<std::uint16_t>(o.hidden);
  hello.head.batch = static_cast<std::uint16_t>(o.batch);
  hello.head.critics = 2;
  hello.head.replay_capacity = 2000;
  hello.head.task = static_cast<std::uint8_t>(
      task == train::TaskId::Waypoints ? proto::Task::Waypoints : proto::Task::Hover);
  hello.head.mode = static_cast<std::uint8_t>(o.mode == "free" ? proto::LearnerMode::Free
                                                               : proto::LearnerMode::Locked);
  if (o.target_timeout_s <= 0) o.target_timeout_s = o.timeout_s;
  hello.head.host_timeout_ms =
      static_cast<std::uint32_t>(std::max(1.0, o.target_timeout_s) * 1000.0);
  // Seeds derived from --seed as `ccge train` derives them.
  hello.head.acting_seed = rl::episode_seed(o.seed, 0xAC);
  hello.learner = o.learner;
  hello.learner.target_entropy_is_default = !o.fields->given("target_entropy");
  hello.learner.seed = o.seed;
  hello.training = o.training;
  hello.training.env_seed = rl::episode_seed(o.seed, 0xE5);
  hello.training.sample_seed = rl::episode_seed(o.seed, 0x5A);
  if (const char* e = hello.learner.error()) {
    std::fprintf(stderr, "ccge sitl: invalid learner setting %s\n", e);
    return 2;
  }
  if (const char* e = hello.training.error()) {
    std::fprintf(stderr, "ccge sitl: invalid training setting %s\n", e);
    return 2;
  }
  // Never replace a run unasked: --overwrite moves it to DIR.replaced-N first, as ccge train's.
  if (const std::string held = train::first_run_file(o.out); !held.empty() && !o.overwrite) {
    std::fprintf(stderr,
                 "ccge sitl: --out %s already holds a run (%s): give another directory, or "
                 "--overwrite to move it to %s.replaced-N first\n",
                 o.out.c_str(), held.c_str(), o.out.c_str());
    return 2;
  }
  if (o.overwrite) {
    std::string moved_to;
    if (std::string e = train::claim_for_new_run(o.out, true, &moved_to); !e.empty()) {
      std::fprintf(stderr, "ccge sitl: %s\n", e.c_str());
      return 2;
    }
    if (!moved_to.empty())
      std::printf("ccge sitl: the earlier run moved to %s\n", moved_to.c_str());
  }
  try {
    const auto run_task = [&](auto& t) {
      if constexpr (kWaypointsFitsTheImage) {
        if (task == train::TaskId::Waypoints) return run<train::WaypointsTask>(t, o, hello);
      }
      return run<train::HoverTask>(t, o, hello);
    };
    if (o.target == "host") {
      auto ref = std::make_unique<HostReference>();
      return run_task(*ref);
    }
    SitlOptions so;
    so.firmware = o.firmware;
    so.qemu = o.qemu;
    so.machine = o.machine;
    so.reply_timeout_s = o.timeout_s;
    std::filesystem::create_directories(o.out);
    so.log_path = o.out + "/qemu.log";
    SitlTarget target(so);
    return run_task(target);
  } catch (const SitlError& e) {
    std::fprintf(stderr, "ccge sitl: %s\n", e.what());
    return 2;
  } catch (const std::filesystem::filesystem_error& e) {
    std::fprintf(stderr, "ccge sitl: %s\n", e.what());
    return 2;
  }
}

}  // namespace ccge::host
