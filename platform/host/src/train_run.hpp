// One `ccge train` session for a task and a (hidden, batch) pair: allocation, resume, the
// training loop with evaluations, logs, checkpoints and progress, and the export at the end.
// Included by the per-task translation units only (train_<task>.cpp).
#pragma once

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ccge/nn/serialize.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_host/file_io.hpp"
#include "ccge_host/fp_env.hpp"
#include "ccge_host/policy_export.hpp"
#include "ccge_host/runtime.hpp"
#include "ccge_host/two_core_training.hpp"
#include "checkpoint.hpp"
#include "evaluation.hpp"
#include "train_dispatch.hpp"
#include "train_report.hpp"
#include "train_sizes.hpp"
#include "train_tasks.hpp"

namespace ccge::host::train {

// ccge::nn::save of the actor (the bytes of policy.bin); empty if it cannot be serialised.
template <typename Actor>
std::vector<std::uint8_t> serialize_actor(const Actor& actor) {
  std::vector<std::uint8_t> blob(nn::serialized_size<Actor>());
  if (nn::save(actor, blob.data(), blob.size()) != blob.size()) blob.clear();
  return blob;
}

// DIR/STEM.bin (blob: serialize_actor(actor)) and DIR/STEM.hpp (policy_export.hpp): "policy"
// for the run's last policy, "best_policy" for its best evaluation's.
template <typename Actor>
std::string write_policy_files(const Actor& actor, const std::vector<std::uint8_t>& blob,
                               const std::string& dir, const char* stem,
                               const std::string& source) {
  if (blob.empty()) return "cannot serialise the actor";
  const std::string base = dir + "/" + stem;
  if (std::string e = write_file_atomic(base + ".bin", blob.data(), blob.size()); !e.empty())
    return e;
  PolicyHeaderOptions options;
  options.source = source;
  return write_file_atomic(base + ".hpp", policy_header(actor, options));
}
template <typename Actor>
std::string write_policy_files(const Actor& actor, const std::string& dir, const char* stem,
                               const std::string& source) {
  return write_policy_files(actor, serialize_actor(actor), dir, stem, source);
}

template <typename Task, int Hidden, int Batch>
class Session {
 public:
  using Env = typename Task::Env;
  using Oracle = typename Task::Oracle;
  using LearnerT = rl::Learner<float, Env::kObservationSize, Env::kActionSize, Hidden, Batch>;
  using Actor = typename LearnerT::Actor;
  using Loop = rl::TrainingLoop<Env, Oracle, LearnerT, kReplayCapacity>;
  using TwoCore = TwoCoreTraining<Loop>;
  using Clock = std::chrono::steady_clock;

  explicit Session(Request& request)
      : req_(request), settings_(request.settings), state_(request.state) {}

  int run() {
    enable_flush_to_zero();  // this thread trains
    const bool resume = req_.resume != nullptr;
    const bool oracle_on = resume ? req_.resume->descriptor.algo == Algo::Ccge
                                  : req_.learner.oracle != rl::OracleUse::Off;
    // Everything large is allocated here, once.
    env_ = Task::make_env();
    eval_env_ = Task::make_env();
    oracle_ = Task::make_oracle(oracle_on && Task::kHasOracle);
    learner_ = std::make_unique<LearnerT>(resume ? rl::LearnerConfig{} : req_.learner);
    loop_ = std::make_unique<Loop>(*env_, *oracle_, *learner_, settings_.training);
    if (resume) {
      if (!load_checkpoint()) return 1;
    } else {
      state_ = RunState{};
      state_.next_eval_step = settings_.eval_every;
      state_.next_checkpoint_step = settings_.checkpoint_every;
    }
    if (!loop_->ok()) {
      std::fprintf(stderr, "ccge train: %s\n", loop_->config_error());
      return 2;
    }
    if (!open_logs(resume)) return 1;
    start_step_ = static_cast<std::int64_t>(loop_->env_steps());
    start_updates_ = learner_->stats().updates;
    if (!start_runtime()) return 2;
    print_start(resume);
    const int rc = train();
    std::fclose(episodes_);
    return rc;
  }

 private:
  // ---------------------------------------------------------------------------------------
  // Resume.

  bool load_checkpoint() {
    const CheckpointView& v = *req_.resume;
    const Descriptor& d = v.descriptor;
    auto refuse = [](const std::string& why) {
      std::fprintf(stderr, "ccge train: cannot resume: %s\n", why.c_str());
      return false;
    };
    if (d.obs != static_cast<std::uint32_t>(LearnerT::kObs) ||
        d.act != static_cast<std::uint32_t>(LearnerT::kAct) ||
        d.critics != static_cast<std::uint32_t>(LearnerT::kCritics))
      return refuse("the checkpoint's observation/action/critic sizes (" + std::to_string(d.obs) +
                    "/" + std::to_string(d.act) + "/" + std::to_string(d.critics) +
                    ") differ from this ccge's " + task_name(Task::kId) + " learner");
    if (v.learner_size != LearnerT::kStateBytes)
      return refuse("learner state is " + std::to_string(v.learner_size) + " bytes, expected " +
                    std::to_string(LearnerT::kStateBytes));
    if (v.loop_size != Loop::state_bytes(d.with_replay))
      return refuse("training-loop state is " + std::to_string(v.loop_size) + " bytes, expected " +
                    std::to_string(Loop::state_bytes(d.with_replay)));
    if (const auto e = learner_->load(v.learner, v.learner_size); e != LearnerT::LoadError::Ok)
      return refuse(std::string("learner state: ") + LearnerT::describe(e));
    if (!loop_->load(v.loop, v.loop_size)) return refuse("training-loop state is malformed");
    if (state_.best_step >= 0) {
      best_actor_ = std::make_unique<Actor>();
      if (const nn::LoadError e =
              nn::load(*best_actor_, state_.best_policy.data(), state_.best_policy.size());
          e != nn::LoadError::Ok)
        return refuse(std::string("the best policy: ") + nn::describe(e));
    }
    const rl::LearnerConfig& c = learner_->config();
    if (loop_->env_steps() != d.env_steps || loop_->episodes() != d.episodes ||
        c.oracle != d.oracle_use || c.uncertainty != d.uncertainty)
      return refuse("the checkpoint's pieces disagree with each other (corrupt)");
    if (!d.with_replay)
      std::fprintf(stderr,
                   "ccge train: note: the checkpoint holds no replay store; the resumed run starts "
                   "with an empty one and will differ from an uninterrupted run\n");
    return true;
  }

  // ---------------------------------------------------------------------------------------
  // Runtime: the thread placement, the pacer, and in two-core mode the learner thread with its
  // acting copy on this (the control) thread.

  bool start_runtime() {
    const RuntimeSettings& rt = req_.runtime;
    control_setup_ = setup_current_thread(rt.control_core, rt.rt_priority);
    if (rt.control_rate_hz > 0.0)
      pacer_ = std::make_unique<Pacer>(static_cast<std::int64_t>(1e9 / rt.control_rate_hz + 0.5));
    if (rt.mode != RuntimeMode::TwoCore) return true;
    TwoCoreOptions o;
    o.work = rt.free_learner ? LearnerWork::Free : LearnerWork::Locked;
    o.max_lead = rt.max_lead;
    o.publish_every = rt.publish_every;
    o.learner_core = rt.learner_core;
    o.acting_seed = rl::episode_seed(settings_.seed ^ 0xAC7ULL, state_.sessions);
    if (const char* e = TwoCore::error(o)) {
      std::fprintf(stderr, "ccge train: two-core runtime: %s\n", e);
      return false;
    }
    policy_ = std::make_unique<LearnerT>(*learner_);  // the acting copy (same configuration)
    two_core_ = std::make_unique<TwoCore>(*loop_, *learner_, *policy_, o);
    two_core_->start();
    return true;
  }

  bool step() {
    if (pacer_ != nullptr) pacer_->wait();
    return two_core_ != nullptr ? two_core_->step() : loop_->step();
  }

  // While alive, the learner thread is at rest (two-core), so the learner and the replay store
  // may be read here: evaluations and checkpoints.
  struct LearnerAtRest {
    explicit LearnerAtRest(TwoCore* t) : two_core(t) {
      if (two_core != nullptr) two_core->pause();
    }
    ~LearnerAtRest() {
      if (two_core != nullptr) two_core->resume();
    }
    LearnerAtRest(const LearnerAtRest&) = delete;
    LearnerAtRest& operator=(const LearnerAtRest&) = delete;
    TwoCore* two_core;
  };

  void fill_runtime_report() {
    RuntimeReport& r = runtime_report_;
    const RuntimeSettings& rt = req_.runtime;
    char buf[256];
    r.mode = rt.mode == RuntimeMode::TwoCore ? "two-core" : "single-core";
    r.control_rate_hz = rt.control_rate_hz;
    r.deadline_misses = pacer_ != nullptr ? pacer_->misses() : 0;
    r.control_thread = describe(control_setup_, buf, sizeof buf);
    const double t = session_seconds() - overhead_s_;
    const double steps =
        static_cast<double>(static_cast<std::int64_t>(loop_->env_steps()) - start_step_);
    r.steps_per_second = t > 0 ? steps / t : 0.0;
    std::uint64_t updates = learner_->stats().updates - start_updates_;
    if (two_core_ != nullptr) {
      const TwoCoreStats st = two_core_->stats();
      r.learner_work = learner_work_name(two_core_->options().work);
      r.max_lead = two_core_->options().max_lead;
      r.publish_every = two_core_->options().publish_every;
      r.learner_thread = describe(st.learner_thread, buf, sizeof buf);
      r.pickups = st.pickups;
      r.corrupt_pickups = st.corrupt;
      r.queue_drops = st.queue_drops;
      r.lead_waits = st.lead_waits;
      r.learner_updates = st.updates;
      r.publications = st.publications;
      r.mean_age_updates = st.mean_age_updates;
      r.max_age_updates = st.max_age_updates;
      r.mean_age_us = st.mean_age_us;
      r.max_age_us = st.max_age_us;
      r.mean_lag_steps = st.mean_lag_steps;
      r.max_lag_steps = st.max_lag_steps;
      updates = st.updates;
    }
    r.updates_per_second = t > 0 ? static_cast<double>(updates) / t : 0.0;
  }

  // ---------------------------------------------------------------------------------------
  // Logs.

  bool open_logs(bool resume) {
    namespace fs = std::filesystem;
    const std::string& dir = req_.out;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
      std::fprintf(stderr, "ccge train: cannot create '%s': %s\n", dir.c_str(),
                   ec.message().c_str());
      return false;
    }
    eval_path_ = dir + "/eval.csv";
    episodes_path_ = dir + "/episodes.csv";
    checkpoint_path_ = dir + "/checkpoint.bin";
    summary_path_ = dir + "/summary.json";
    if (resume) {
      std::string warning;
      if (std::string e =
              truncate_csv(episodes_path_, kEpisodesHeader, state_.episodes_logged, warning);
          !e.empty()) {
        std::fprintf(stderr, "ccge train: %s\n", e.c_str());
        return false;
      }
      if (!warning.empty()) std::fprintf(stderr, "ccge train: warning: %s\n", warning.c_str());
      if (!restore_best_policy()) return false;
    } else {
      if (fs::exists(checkpoint_path_, ec))
        std::fprintf(stderr, "ccge train: note: '%s' held a run; starting a new one there\n",
                     dir.c_str());
      for (const char* stale : {"/checkpoint.bin", "/policy.bin", "/policy.hpp", "/best_policy.bin",
                                "/best_policy.hpp", "/summary.json"})
        fs::remove(dir + stale, ec);
      if (!write_text(episodes_path_, kEpisodesHeader)) return false;
    }
    if (!write_eval_csv()) return false;
    episodes_ = std::fopen(episodes_path_.c_str(), "a");
    if (episodes_ == nullptr) {
      std::fprintf(stderr, "ccge train: cannot append to '%s'\n", episodes_path_.c_str());
      return false;
    }
    return true;
  }

  // Writes text to path atomically; a failure is reported and returns false.
  static bool write_text(const std::string& path, const std::string& text) {
    if (std::string e = write_file_atomic(path, text); !e.empty()) {
      std::fprintf(stderr, "ccge train: %s\n", e.c_str());
      return false;
    }
    return true;
  }

  bool write_eval_csv() { return write_text(eval_path_, eval_csv(state_.rows)); }

  // ---------------------------------------------------------------------------------------
  // The best evaluation's policy: kept in the run state (so in every checkpoint) and on disk
  // as best_policy.bin/.hpp, which always hold the policy of the run state's best_step.

  // The policy headers' provenance line: "ccge train (waypoints, ccge, seed 1, <at>)".
  std::string source_text(const std::string& at) const {
    return "ccge train (" + std::string(task_name(Task::kId)) + ", " + algo_name(settings_.algo) +
           ", seed " + std::to_string(settings_.seed) + ", " + at + ")";
  }
  std::string best_source() const {
    return source_text("best evaluation at step " + std::to_string(state_.best_step));
  }

  // On resume: best_policy.bin/.hpp are rewritten from the checkpoint (a later session may
  // have written a best that this checkpoint does not hold), or removed when it holds none.
  // load_checkpoint() has validated the checkpoint's best policy into best_actor_.
  bool restore_best_policy() {
    std::error_code ec;
    if (state_.best_tracked_from_step < 0) {  // run state version 1
      state_.best_tracked_from_step = static_cast<std::int64_t>(loop_->env_steps());
      std::printf(
          "ccge train: note: the checkpoint predates best-policy tracking; best_policy.bin will "
          "hold the best evaluation from step %lld on\n",
          static_cast<long long>(state_.best_tracked_from_step));
    }
    if (state_.best_step < 0) {
      for (const char* stale : {"/best_policy.bin", "/best_policy.hpp"})
        std::filesystem::remove(req_.out + stale, ec);
      return true;
    }
    const std::string e = write_policy_files(*best_actor_, state_.best_policy, req_.out,
                                             "best_policy", best_source());
    best_actor_.reset();
    if (!e.empty()) {
      std::fprintf(stderr, "ccge train: %s\n", e.c_str());
      return false;
    }
    return true;
  }

  // After an evaluation (learner at rest): when it ranks above every earlier one considered,
  // its policy becomes the best.
  void keep_if_best() {
    const EvalRow& row = state_.rows.back();
    if (best_row(state_.rows, Task::kId == TaskId::Waypoints, state_.best_tracked_from_step) !=
        &row)
      return;
    std::vector<std::uint8_t> blob = serialize_actor(learner_->actor());
    if (blob.empty()) {
      std::fprintf(stderr, "\nccge train: cannot serialise the best policy\n");
      return;  // the previous best stays
    }
    state_.best_policy = std::move(blob);
    state_.best_step = static_cast<std::int64_t>(row.step);
    if (std::string e = write_policy_files(learner_->actor(), state_.best_policy, req_.out,
                                           "best_policy", best_source());
        !e.empty())
      std::fprintf(stderr, "\nccge train: best policy not written: %s\n", e.c_str());
  }

  void log_episode() {
    const rl::EpisodeSummary& e = loop_->last_episode();
    std::fprintf(episodes_, "%llu,%.9g,%d,%d,%d,%d\n",
                 static_cast<unsigned long long>(loop_->env_steps()), e.ret, e.length,
                 e.targets_reached, e.oracle_steps, e.terminated ? 1 : 0);
  }

  void print_start(bool resume) const {
    const rl::LearnerConfig& c = learner_->config();
    std::printf("ccge train: %s", task_name(Task::kId));
    if constexpr (Task::kId == TaskId::Waypoints) {
      if (Env::kObservedTargets == 1)
        std::printf(" (observing the next target)");
      else
        std::printf(" (observing the next %d targets)", Env::kObservedTargets);
    }
    std::printf(", %s", algo_name(settings_.algo));
    if (settings_.algo == Algo::Ccge)
      std::printf(" (%s uncertainty, oracle %s, lambda %g)", uncertainty_name(c.uncertainty),
                  oracle_use_name(c.oracle), static_cast<double>(c.lambda));
    std::printf(", hidden %d, batch %d, seed %llu, %lld steps -> %s\n", Hidden, Batch,
                static_cast<unsigned long long>(settings_.seed),
                static_cast<long long>(settings_.total_steps), req_.out.c_str());
    char control[256], learner[256];
    describe(control_setup_, control, sizeof control);
    if (two_core_ != nullptr) {
      const TwoCoreOptions& o = two_core_->options();
      describe(two_core_->stats().learner_thread, learner, sizeof learner);
      std::printf("ccge train: two-core runtime: control on %s; learner on %s, %s", control,
                  learner, learner_work_name(o.work));
      if (o.work == LearnerWork::Locked) std::printf(" (at most %d steps ahead)", o.max_lead);
      std::printf(", publishing every %d update(s)\n", o.publish_every);
    } else if (control_setup_.core >= 0 || control_setup_.priority > 0) {
      std::printf("ccge train: single-core runtime on %s\n", control);
    }
    if (pacer_ != nullptr)
      std::printf("ccge train: control loop paced at %g Hz\n", req_.runtime.control_rate_hz);
    if (resume)
      std::printf("ccge train: resumed from the checkpoint at step %lld (%zu evaluations so far)\n",
                  static_cast<long long>(start_step_), state_.rows.size());
    std::fflush(stdout);
  }

  // ---------------------------------------------------------------------------------------
  // Evaluation: deterministic policy on the evaluation env; no training stream is touched.

  EvalRow evaluate() {
    EvalRow row;
    double ret_sum = 0.0, targets_sum = 0.0, length_sum = 0.0;
    int crashes = 0;
    const int m = settings_.eval_episodes;
    for (int i = 0; i < m; ++i) {
      const EpisodeOutcome e = run_eval_episode(
          *eval_env_, i, [&](const float* obs) { return learner_->act_deterministic(obs); });
      targets_sum += e.targets_reached;
      crashes += e.terminated ? 1 : 0;
      length_sum += e.length;
      ret_sum += e.episode_return;
    }
    row.step = loop_->env_steps();
    row.episodes = loop_->episodes();
    row.mean_return = ret_sum / m;
    row.mean_targets = targets_sum / m;
    row.crash_rate = static_cast<double>(crashes) / m;
    row.mean_length = length_sum / m;

    const rl::LearnerStats& s = learner_->stats();
    const EvalRow prev = state_.rows.empty() ? EvalRow{} : state_.rows.back();
    const std::uint64_t decisions = s.decisions - prev.decisions;
    const std::uint64_t samples = s.actor_samples - prev.actor_samples;
    row.guidance_ratio = decisions > 0
                             ? static_cast<double>(s.oracle_decisions - prev.oracle_decisions) /
                                   static_cast<double>(decisions)
                             : 0.0;
    row.supervised_fraction =
        samples > 0 ? static_cast<double>(s.supervised_samples - prev.supervised_samples) /
                          static_cast<double>(samples)
                    : 0.0;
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
    row.supervised_samples = s.supervised_samples;
    row.actor_samples = s.actor_samples;
    row.rejected_critic_steps = s.rejected_critic_steps;
    row.rejected_actor_steps = s.rejected_actor_steps;
    row.rejected_alpha_steps = s.rejected_alpha_steps;
    row.rejected_observations = s.rejected_observations;
    row.rejected_transitions = loop_->replay().rejected();
    row.train_time_s = train_time();
    row.wall_time_s = wall_time();
    const double dt = row.train_time_s - prev.train_time_s;
    row.steps_per_second = dt > 0 ? static_cast<double>(row.step - prev.step) / dt : 0.0;
    return row;
  }

  // Runs an evaluation now and records it (eval.csv rewritten, summary refreshed).
  void record_evaluation(Progress& progress) {
    const auto t0 = Clock::now();
    LearnerAtRest at_rest(two_core_.get());
    state_.rows.push_back(evaluate());
    keep_if_best();
    write_eval_csv();
    write_summary(false);
    overhead_s_ += seconds_since(t0);
    progress.evaluation(state_.rows.back(), settings_.total_steps);
  }

  // ---------------------------------------------------------------------------------------
  // Checkpoints: serialised into buffer_ at an episode boundary, sealed and written later.

  bool serialize() {
    LearnerAtRest at_rest(two_core_.get());
    const bool with_replay = settings_.replay_in_checkpoint;
    RunState st = state_;
    st.episodes_logged = loop_->episodes();
    st.train_time_s = train_time();
    st.wall_time_s = wall_time();
    const std::vector<std::uint8_t> run = encode_run(settings_, st);
    const std::size_t loop_bytes = Loop::state_bytes(with_replay);
    layout_ = checkpoint_layout(LearnerT::kStateBytes, loop_bytes, run.size());
    buffer_.resize(layout_.total);
    Descriptor d;
    d.task = Task::kId;
    d.algo = settings_.algo;
    d.oracle_use = learner_->config().oracle;
    d.uncertainty = learner_->config().uncertainty;
    d.obs = LearnerT::kObs;
    d.act = LearnerT::kAct;
    d.hidden = Hidden;
    d.batch = Batch;
    d.critics = LearnerT::kCritics;
    d.replay_capacity = kReplayCapacity;
    d.with_replay = with_replay;
    d.env_steps = loop_->env_steps();
    d.episodes = loop_->episodes();
    write_checkpoint_frame(buffer_.data(), layout_, d);
    if (learner_->save(buffer_.data() + layout_.learner_offset, LearnerT::kStateBytes) !=
            LearnerT::kStateBytes ||
        loop_->save(buffer_.data() + layout_.loop_offset, loop_bytes, with_replay) != loop_bytes) {
      std::fprintf(stderr, "ccge train: cannot serialise the checkpoint at step %llu\n",
                   static_cast<unsigned long long>(loop_->env_steps()));
      buffered_step_ = -1;
      return false;
    }
    std::memcpy(buffer_.data() + layout_.run_offset, run.data(), run.size());
    buffered_step_ = static_cast<std::int64_t>(loop_->env_steps());
    return true;
  }

  bool write_checkpoint() {
    if (buffered_step_ < 0) return false;
    std::fflush(episodes_);  // every episode the checkpoint counts is in episodes.csv first
    seal_checkpoint(buffer_.data(), layout_);
    if (std::string e = write_file_atomic(checkpoint_path_, buffer_.data(), layout_.total);
        !e.empty()) {
      std::fprintf(stderr, "\nccge train: checkpoint not written: %s\n", e.c_str());
      return false;
    }
    written_step_ = buffered_step_;
    return true;
  }

  // ---------------------------------------------------------------------------------------
  // The run.

  int train() {
    const std::int64_t total = settings_.total_steps;
    const std::int64_t window = Task::max_episode_steps(*env_) + 1;
    const std::int64_t k = settings_.eval_every, c = settings_.checkpoint_every;
    session_start_ = Clock::now();
    buffer_.reserve(checkpoint_layout(LearnerT::kStateBytes,
                                      Loop::state_bytes(settings_.replay_in_checkpoint),
                                      4096 + (static_cast<std::size_t>(total / k) + 4) * 256 +
                                          nn::serialized_size<Actor>())
                        .total);
    // The start is an episode boundary: it is the final checkpoint if no other comes.
    const auto t_start = Clock::now();
    serialize();
    if (req_.resume != nullptr) written_step_ = buffered_step_;  // that file is on disk
    overhead_s_ += seconds_since(t_start);

    Progress progress(total, Task::kId == TaskId::Waypoints);
    bool interrupted = false, told = false;
    if (pacer_ != nullptr) pacer_->start();
    while (static_cast<std::int64_t>(loop_->env_steps()) < total) {
      const double overhead_before = overhead_s_;
      const bool ended = step();
      const auto s = static_cast<std::int64_t>(loop_->env_steps());
      if (ended) log_episode();
      if (s >= state_.next_eval_step) {
        state_.next_eval_step = (s / k + 1) * k;
        record_evaluation(progress);
      }
      if (!loop_->in_episode()) {
        const auto t0 = Clock::now();
        if (c > 0 && s >= state_.next_checkpoint_step) {
          state_.next_checkpoint_step = (s / c + 1) * c;
          if (serialize()) write_checkpoint();
        } else if (s + window > total || g_stop_requested != 0) {
          serialize();  // possibly the last boundary of the run
        }
        overhead_s_ += seconds_since(t0);
        if (g_stop_requested != 0) {
          interrupted = true;
          break;
        }
      } else if (g_stop_requested != 0 && !told) {
        told = true;
        progress.finish();
        std::fprintf(stderr,
                     "ccge train: stopping at the end of this episode (Ctrl-C again aborts)\n");
      }
      if ((s & 63) == 0) progress.tick(s, session_steps_per_second());
      // After an evaluation or a checkpoint the real-time schedule starts afresh: the pause is
      // not a missed deadline of the control loop.
      if (pacer_ != nullptr && overhead_s_ != overhead_before) pacer_->start();
    }
    const std::int64_t done = static_cast<std::int64_t>(loop_->env_steps());
    progress.tick(done, session_steps_per_second());
    if (two_core_ != nullptr) two_core_->stop();  // every transition taken in and learned from
    if (buffered_step_ >= 0 && buffered_step_ != written_step_) {
      const auto t0 = Clock::now();
      write_checkpoint();
      overhead_s_ += seconds_since(t0);
    }
    // The final evaluation (after the checkpoint: a resumed run does not inherit it).
    if (state_.rows.empty() || static_cast<std::int64_t>(state_.rows.back().step) != done)
      record_evaluation(progress);
    progress.finish();

    if (std::string e = write_policy_files(learner_->actor(), req_.out, "policy",
                                           source_text("step " + std::to_string(done)));
        !e.empty()) {
      std::fprintf(stderr, "ccge train: policy export failed: %s\n", e.c_str());
      return 1;
    }
    if (!write_summary(true, interrupted)) return 1;
    print_end(done, interrupted);
    return interrupted ? 130 : 0;
  }

  bool write_summary(bool finished, bool interrupted = false) {
    SummaryInfo i;
    i.settings = &settings_;
    i.learner = &learner_->config();
    i.target_entropy = learner_->target_entropy();
    i.observation_size = Env::kObservationSize;
    i.rows = &state_.rows;
    i.targets_task = Task::kId == TaskId::Waypoints;
    i.finished = finished;
    i.interrupted = interrupted;
    i.steps_done = static_cast<std::int64_t>(loop_->env_steps());
    i.resumed_from = req_.resume != nullptr ? start_step_ : -1;
    i.checkpoint_step = written_step_;
    i.wall_time_s = wall_time();
    i.train_time_s = train_time();
    i.session_steps_per_second = session_steps_per_second();
    i.sessions = state_.sessions;
    i.dir = req_.out;
    i.eval_csv = eval_path_;
    i.episodes_csv = episodes_path_;
    i.checkpoint = checkpoint_path_;
    i.policy_bin = req_.out + "/policy.bin";
    i.policy_hpp = req_.out + "/policy.hpp";
    i.plot_command = plot_command();
    i.best_policy_step = state_.best_step;
    i.best_tracked_from_step = state_.best_tracked_from_step;
    i.best_policy_bin = req_.out + "/best_policy.bin";
    i.best_policy_hpp = req_.out + "/best_policy.hpp";
    fill_runtime_report();
    i.runtime = &runtime_report_;
    return write_text(summary_path_, summary_json(i));
  }

  std::string plot_command() const {
    return "scripts/plot_learning.py " + req_.out + "/learning.png " + req_.out;
  }

  void print_end(std::int64_t done, bool interrupted) const {
    const bool targets = Task::kId == TaskId::Waypoints;
    std::printf("ccge train: %s at step %lld: %lld steps this session in %.1f s (%.0f steps/s)\n",
                interrupted ? "interrupted" : "done", static_cast<long long>(done),
                static_cast<long long>(done - start_step_), wall_time() - state_wall_base_,
                session_steps_per_second());
    const EvalRow& last = state_.rows.back();
    std::printf("  final evaluation (%d episodes): %s\n", settings_.eval_episodes,
                eval_brief(last, targets).c_str());
    if (const EvalRow* best = best_row(state_.rows, targets))
      std::printf("  best evaluation at step %llu: %s\n",
                  static_cast<unsigned long long>(best->step), eval_brief(*best, targets).c_str());
    std::printf("  eval.csv      %s\n", eval_path_.c_str());
    std::printf("  episodes.csv  %s\n", episodes_path_.c_str());
    if (written_step_ >= 0)
      std::printf("  checkpoint    %s (step %lld; continue: ccge train --resume %s --steps N)\n",
                  checkpoint_path_.c_str(), static_cast<long long>(written_step_),
                  req_.out.c_str());
    std::printf("  policy        %s/policy.bin, %s/policy.hpp\n", req_.out.c_str(),
                req_.out.c_str());
    if (state_.best_step >= 0) {
      std::printf("  best policy   %s/best_policy.bin, %s/best_policy.hpp (step %lld",
                  req_.out.c_str(), req_.out.c_str(), static_cast<long long>(state_.best_step));
      if (state_.best_tracked_from_step > 0)
        std::printf("; best of the evaluations from step %lld on",
                    static_cast<long long>(state_.best_tracked_from_step));
      std::printf(")\n");
    }
    std::printf("  summary       %s\n", summary_path_.c_str());
    std::printf("  plot          %s\n", plot_command().c_str());
  }

  // ---------------------------------------------------------------------------------------
  // Time: wall time of all sessions, and the part spent in training steps (no evaluation,
  // checkpoint or log writing).

  static double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  }
  double session_seconds() const { return seconds_since(session_start_); }
  double wall_time() const { return state_wall_base_ + session_seconds(); }
  double train_time() const { return state_train_base_ + session_seconds() - overhead_s_; }
  double session_steps_per_second() const {
    const double t = session_seconds() - overhead_s_;
    return t > 0
               ? static_cast<double>(static_cast<std::int64_t>(loop_->env_steps()) - start_step_) /
                     t
               : 0.0;
  }

  Request& req_;
  RunSettings& settings_;
  RunState& state_;
  std::unique_ptr<Env> env_, eval_env_;
  std::unique_ptr<Oracle> oracle_;
  std::unique_ptr<LearnerT> learner_;
  std::unique_ptr<Loop> loop_;
  std::unique_ptr<LearnerT> policy_;   // two-core: the acting copy
  std::unique_ptr<Actor> best_actor_;  // resume: the checkpoint's best policy, until written
  std::unique_ptr<TwoCore> two_core_;
  std::unique_ptr<Pacer> pacer_;
  ThreadSetup control_setup_{};
  RuntimeReport runtime_report_{};
  std::uint64_t start_updates_ = 0;
  std::FILE* episodes_ = nullptr;
  std::string eval_path_, episodes_path_, checkpoint_path_, summary_path_;
  std::vector<std::uint8_t> buffer_;
  CheckpointLayout layout_{};
  std::int64_t buffered_step_ = -1, written_step_ = -1, start_step_ = 0;
  Clock::time_point session_start_ = Clock::now();
  double overhead_s_ = 0.0;
  double state_wall_base_ = state_.wall_time_s;
  double state_train_base_ = state_.train_time_s;
};

template <typename Task>
int train_task(Request& request) {
  int rc = 2;
  const bool supported =
      with_sizes(request.settings.hidden, request.settings.batch, [&](auto sizes) {
        using P = decltype(sizes);
        auto session = std::make_unique<Session<Task, P::kHidden, P::kBatch>>(request);
        rc = session->run();
      });
  if (!supported) std::fprintf(stderr, "ccge train: unsupported hidden/batch pair\n");
  return rc;
}

template <typename Task, int Hidden, int Batch>
int export_sized(const CheckpointView& v, const std::string& out, PolicyChoice which) {
  using Env = typename Task::Env;
  using LearnerT = rl::Learner<float, Env::kObservationSize, Env::kActionSize, Hidden, Batch>;
  using Actor = typename LearnerT::Actor;
  if (v.descriptor.obs != static_cast<std::uint32_t>(LearnerT::kObs) ||
      v.descriptor.act != static_cast<std::uint32_t>(LearnerT::kAct) ||
      v.learner_size != LearnerT::kStateBytes) {
    std::fprintf(stderr, "ccge export: the checkpoint's learner does not fit task %s\n",
                 task_name(Task::kId));
    return 1;
  }
  auto learner = std::make_unique<LearnerT>();
  if (const auto e = learner->load(v.learner, v.learner_size); e != LearnerT::LoadError::Ok) {
    std::fprintf(stderr, "ccge export: learner state: %s\n", LearnerT::describe(e));
    return 1;
  }
  const bool best = which == PolicyChoice::Best;
  std::unique_ptr<Actor> best_actor;
  if (best) {
    if (v.state.best_step < 0) {
      const std::string why =
          v.state.best_tracked_from_step < 0
              ? "it predates best-policy tracking"
              : "no evaluation since step " + std::to_string(v.state.best_tracked_from_step);
      std::fprintf(stderr,
                   "ccge export: the checkpoint holds no best policy (%s); export its last "
                   "policy without --best\n",
                   why.c_str());
      return 1;
    }
    best_actor = std::make_unique<Actor>();
    if (const nn::LoadError e =
            nn::load(*best_actor, v.state.best_policy.data(), v.state.best_policy.size());
        e != nn::LoadError::Ok) {
      std::fprintf(stderr, "ccge export: the best policy: %s\n", nn::describe(e));
      return 1;
    }
  }
  const std::uint64_t step =
      best ? static_cast<std::uint64_t>(v.state.best_step) : v.descriptor.env_steps;
  const std::string source =
      "ccge export (" + std::string(task_name(Task::kId)) + ", " + algo_name(v.descriptor.algo) +
      ", " + (best ? "best evaluation at step " : "step ") + std::to_string(step) + ")";
  const char* stem = best ? "best_policy" : "policy";
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  // --best writes the checkpoint's own bytes (what best_policy.bin held when it was written).
  const std::string e =
      best ? write_policy_files(*best_actor, v.state.best_policy, out, stem, source)
           : write_policy_files(learner->actor(), out, stem, source);
  if (!e.empty()) {
    std::fprintf(stderr, "ccge export: %s\n", e.c_str());
    return 1;
  }
  std::printf("ccge export: %s/%s.bin and %s/%s.hpp (%s, hidden %d, %s %llu)\n", out.c_str(), stem,
              out.c_str(), stem, task_name(Task::kId), Hidden,
              best ? "best evaluation at step" : "step", static_cast<unsigned long long>(step));
  return 0;
}

template <typename Task>
int export_task(const CheckpointView& v, const std::string& out, PolicyChoice which) {
  int rc = 2;
  with_sizes(static_cast<int>(v.descriptor.hidden), static_cast<int>(v.descriptor.batch),
             [&](auto sizes) {
               using P = decltype(sizes);
               rc = export_sized<Task, P::kHidden, P::kBatch>(v, out, which);
             });
  return rc;
}

}  // namespace ccge::host::train
