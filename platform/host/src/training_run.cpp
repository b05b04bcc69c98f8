#include "training_run.hpp"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "ccge_host/file_io.hpp"
#include "ccge_host/fp_env.hpp"
#include "ccge_host/runtime.hpp"
#include "console.hpp"
#include "episodes.hpp"
#include "run_files.hpp"
#include "signals.hpp"
#include "text.hpp"

namespace ccge::host::train {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// A controller's flights in brief: "3.90 targets" (target tasks) or "return -152.3".
std::string level_text(const Flown& f, bool targets) {
  return targets ? format("%.2f targets", mean_se(f.targets).mean)
                 : format("return %.1f", mean_se(f.returns).mean);
}

// A policy against the oracle on the same episodes (the policy's episodes are the oracle's).
struct Comparison {
  std::string label;  // "final policy", "best policy (step N)"
  int first = 0;
  Flown policy, oracle;
};

class TrainingRun {
 public:
  explicit TrainingRun(TrainRequest& r)
      : req_(r), settings_(r.settings), state_(r.state), paths_(r.out) {}

  int run() {
    enable_flush_to_zero();  // this thread trains
    install_stop_signals();
    const bool resume = req_.resume != nullptr;
    if (!resume) {
      std::string moved;
      if (std::string e = claim_for_new_run(req_.out, req_.overwrite, &moved); !e.empty())
        return fail(e, 2);
      if (!moved.empty())
        std::printf("ccge train: --overwrite: the run that was in '%s' is now in '%s'\n",
                    req_.out.c_str(), moved.c_str());
    }
    clean_stale_temporaries();
    if (!make_sized()) return 2;
    if (resume) {
      if (std::string e = restore(); !e.empty()) return fail("cannot resume: " + e, 1);
    } else {
      state_ = RunState{};
      state_.next_eval_step = settings_.eval_every;
      state_.next_checkpoint_step = settings_.checkpoint_every;
    }
    if (const char* bad = sized_->config_error())
      return fail(std::string("invalid configuration: ") + bad, 2);
    if (!open_logs(resume)) return 1;
    start_step_ = static_cast<std::int64_t>(sized_->env_steps());
    start_updates_ = sized_->learner_stats().updates;
    state_wall_base_ = state_.wall_time_s;
    state_train_base_ = state_.train_time_s;
    if (!start_runtime()) return 2;
    if (has_oracle(settings_.task))
      oracle_level_ = fly_oracle(settings_.task, 0, settings_.eval_episodes);
    print_start(resume);
    const int rc = train();
    std::fclose(episodes_);
    return rc;
  }

 private:
  bool targets_task() const { return sized_->observes_targets(); }

  int fail(const std::string& message, int code) {
    std::fprintf(stderr, "ccge train: %s\n", message.c_str());
    return code;
  }

  // A write that failed: reported at once, the run then ends at the next episode end.
  void write_failed(const std::string& what) {
    std::fprintf(stderr, "\nccge train: %s\n", what.c_str());
    if (write_failures_.empty())
      std::fprintf(stderr,
                   "ccge train: stopping at the end of this episode: the run's files are "
                   "incomplete (exit code 1); what is on disk is kept\n");
    write_failures_.push_back(what);
  }

  void clean_stale_temporaries() {
    std::uint64_t bytes = 0;
    if (const int n = remove_stale_temporaries(req_.out, &bytes); n > 0)
      std::printf(
          "ccge train: removed %d temporary file(s) (%.1f MB) that runs no longer running left "
          "in %s\n",
          n, static_cast<double>(bytes) / 1e6, req_.out.c_str());
  }

  bool make_sized() {
    SizedRunSpec spec;
    spec.task = settings_.task;
    spec.hidden = settings_.hidden;
    spec.batch = settings_.batch;
    spec.learner = req_.resume != nullptr ? rl::LearnerConfig{} : req_.learner;
    spec.training = settings_.training;
    spec.oracle = algo_uses_oracle(settings_.algo);
    spec.schedule = settings_.schedule;
    spec.schedule.roll_in = roll_in_of(settings_.algo);
    spec.dense_reward = settings_.dense_reward;
    sized_ = make_sized_run(spec);
    if (sized_ == nullptr) {
      fail("--hidden " + std::to_string(spec.hidden) + " --batch " + std::to_string(spec.batch) +
               " is not built into this ccge (built: " + supported_sizes_text() +
               "; others: CMake -DCCGE_TRAIN_SIZES, docs/architecture.md)",
           2);
      return false;
    }
    return true;
  }

  // ---------------------------------------------------------------------------------------
  // Resume.

  std::string restore() {
    const CheckpointView& v = *req_.resume;
    const Descriptor& d = v.descriptor;
    if (d.obs != static_cast<std::uint32_t>(sized_->observation_size()) ||
        d.act != static_cast<std::uint32_t>(sized_->action_size()) ||
        d.critics != static_cast<std::uint32_t>(sized_->critics()))
      return "the checkpoint's observation/action/critic sizes (" + std::to_string(d.obs) + "/" +
             std::to_string(d.act) + "/" + std::to_string(d.critics) +
             ") differ from this ccge's " + task_name(settings_.task) + " learner (" +
             std::to_string(sized_->observation_size()) + "/" +
             std::to_string(sized_->action_size()) + "/" + std::to_string(sized_->critics()) + ")";
    if (d.replay_capacity != sized_->replay_capacity())
      return "replay capacity " + std::to_string(d.replay_capacity) + " differs from this ccge's " +
             std::to_string(sized_->replay_capacity());
    if (v.loop_size != sized_->loop_state_bytes(d.with_replay))
      return "training-loop state is " + std::to_string(v.loop_size) + " bytes, expected " +
             std::to_string(sized_->loop_state_bytes(d.with_replay));
    if (std::string e = sized_->restore_learner(v.learner, v.learner_size); !e.empty()) return e;
    if (std::string e = sized_->restore_loop(v.loop, v.loop_size); !e.empty()) return e;
    if (state_.best_step >= 0) {
      std::string why;
      if (make_sized_policy(settings_.task, state_.best_policy, why) == nullptr)
        return "the best policy: " + why;
    }
    if (state_.oracle_step >= 0)
      if (std::string e = sized_->adopt_oracle_policy(state_.oracle_policy); !e.empty())
        return "the bootstrapped oracle: " + e;
    const rl::LearnerConfig& c = sized_->learner_config();
    if (sized_->env_steps() != d.env_steps || sized_->episodes() != d.episodes ||
        c.oracle != d.oracle_use || c.uncertainty != d.uncertainty ||
        (c.actor_loss == rl::ActorLoss::Awac) != (settings_.algo == Algo::Awac))
      return "the checkpoint's pieces disagree with each other (corrupt)";
    if (!d.with_replay)
      std::fprintf(stderr,
                   "ccge train: note: the checkpoint holds no replay store; the resumed run starts "
                   "with an empty one and will differ from an uninterrupted run\n");
    return {};
  }

  // ---------------------------------------------------------------------------------------
  // Runtime: the thread placement, the pacer, and in two-core mode the learner thread.

  bool start_runtime() {
    const RuntimeSettings& rt = req_.runtime;
    const bool two = rt.runtime == RuntimeMode::TwoCore;
    RuntimeSettings placed = rt;
    placed.control_core = rt.control_core >= 0 ? rt.control_core : two ? 0 : -1;
    placed.learner_core = rt.learner_core >= 0 ? rt.learner_core : two ? 1 : -1;
    placed.update_threads = rt.update_threads > 0         ? rt.update_threads
                            : !two && usable_cores() >= 2 ? 2
                                                          : 1;
    control_setup_ = setup_current_thread(placed.control_core, rt.rt_priority);
    if (rt.control_rate > 0.0)
      pacer_ = std::make_unique<Pacer>(static_cast<std::int64_t>(1e9 / rt.control_rate + 0.5));
    if (std::string e = sized_->start_runtime(
            placed, rl::episode_seed(settings_.seed ^ 0xAC7ULL, state_.sessions));
        !e.empty()) {
      fail("two-core runtime: " + e, 2);
      return false;
    }
    return true;
  }

  bool step() {
    if (pacer_ != nullptr) pacer_->wait();
    return sized_->step();
  }

  // While alive, the learner thread is at rest (two-core), so the learner and the replay store
  // may be read here: evaluations and checkpoints.
  struct LearnerAtRest {
    explicit LearnerAtRest(SizedRun& r) : run(r) { run.pause(); }
    ~LearnerAtRest() { run.resume(); }
    LearnerAtRest(const LearnerAtRest&) = delete;
    LearnerAtRest& operator=(const LearnerAtRest&) = delete;
    SizedRun& run;
  };

  // ---------------------------------------------------------------------------------------
  // Logs.

  bool open_logs(bool resume) {
    if (resume) {
      std::string warning;
      if (std::string e =
              truncate_csv(paths_.episodes_csv, kEpisodesHeader, state_.episodes_logged, warning);
          !e.empty()) {
        fail(e, 1);
        return false;
      }
      if (!warning.empty()) std::fprintf(stderr, "ccge train: warning: %s\n", warning.c_str());
      if (!restore_best_policy()) return false;
    } else if (std::string e = write_file_atomic(paths_.episodes_csv, kEpisodesHeader);
               !e.empty()) {
      fail(e, 1);
      return false;
    }
    if (std::string e = write_file_atomic(paths_.eval_csv, eval_csv(state_.rows)); !e.empty()) {
      fail(e, 1);
      return false;
    }
    episodes_ = std::fopen(paths_.episodes_csv.c_str(), "a");
    if (episodes_ == nullptr) {
      fail("cannot append to '" + paths_.episodes_csv + "': " + std::strerror(errno), 1);
      return false;
    }
    return true;
  }

  void log_episode() {
    const std::string row = episode_row(sized_->env_steps(), sized_->last_episode());
    if (std::fputs(row.c_str(), episodes_) < 0 && !episodes_failed_) {
      episodes_failed_ = true;
      write_failed("cannot append to '" + paths_.episodes_csv + "': " + std::strerror(errno));
    }
  }

  // ---------------------------------------------------------------------------------------
  // The best evaluation's policy: kept in the run state (so in every checkpoint) and on disk
  // as best_policy.bin/.hpp, which always hold the policy of the run state's best_step.

  // The policy headers' provenance line: "ccge train (waypoints, ccge, seed 1, <at>)".
  std::string source_text(const std::string& at) const {
    return "ccge train (" + std::string(task_name(settings_.task)) + ", " +
           algo_name(settings_.algo) + ", seed " + std::to_string(settings_.seed) + ", " + at + ")";
  }
  std::string best_source() const {
    return source_text("best evaluation at step " + std::to_string(state_.best_step));
  }

  // DIR/STEM.bin (the blob) and DIR/STEM.hpp (policy_export.hpp): "" or what failed.
  std::string write_policy_files(const std::vector<std::uint8_t>& blob, const std::string& bin,
                                 const std::string& hpp, const std::string& source) const {
    if (blob.empty()) return "cannot serialise the actor";
    if (std::string e = write_file_atomic(bin, blob.data(), blob.size()); !e.empty()) return e;
    PolicyHeaderOptions options;
    options.source = source;
    const std::string header = sized_->policy_header(blob, options);
    if (header.empty()) return "cannot write the policy header";
    return write_file_atomic(hpp, header);
  }

  // DIR/guard.bin and DIR/guard.hpp of the learner now (QuadX tasks): "" or what failed.
  std::string write_guard_files(const std::string& source) const {
    const std::vector<std::uint8_t> blob = sized_->guard_blob();
    if (blob.empty()) return {};  // no oracle to hand control to
    if (std::string e = write_file_atomic(paths_.guard_bin, blob.data(), blob.size()); !e.empty())
      return e;
    const std::string header = sized_->guard_header(blob, source);
    if (header.empty()) return "cannot write the guard header";
    return write_file_atomic(paths_.guard_hpp, header);
  }

  // On resume: best_policy.bin/.hpp are rewritten from the checkpoint (a later session may
  // have written a best that this checkpoint does not hold), or removed when it holds none.
  bool restore_best_policy() {
    std::error_code ec;
    if (state_.best_tracked_from_step < 0) {  // run state version 1
      state_.best_tracked_from_step = static_cast<std::int64_t>(sized_->env_steps());
      std::printf(
          "ccge train: note: the checkpoint predates best-policy tracking; best_policy.bin will "
          "hold the best evaluation from step %lld on\n",
          static_cast<long long>(state_.best_tracked_from_step));
    }
    if (state_.best_step < 0) {
      for (const std::string& stale : {paths_.best_policy_bin, paths_.best_policy_hpp})
        std::filesystem::remove(stale, ec);
      return true;
    }
    if (std::string e = write_policy_files(state_.best_policy, paths_.best_policy_bin,
                                           paths_.best_policy_hpp, best_source());
        !e.empty()) {
      fail("best policy: " + e, 1);
      return false;
    }
    return true;
  }

  // After an evaluation: the run's best (best_row's order) becomes best_policy.bin/.hpp.
  void keep_if_best() {
    const EvalRow* best = best_row(state_.rows, targets_task(), state_.best_tracked_from_step);
    if (best != &state_.rows.back()) return;
    state_.best_step = static_cast<std::int64_t>(best->step);
    state_.best_policy = sized_->policy_blob();
    if (std::string e = write_policy_files(state_.best_policy, paths_.best_policy_bin,
                                           paths_.best_policy_hpp, best_source());
        !e.empty())
      write_failed("best policy not written: " + e);
  }

  // --bootstrap-oracle: after an evaluation, a learner that ranks above the loop's current
  // oracle on the same evaluation episodes (best_row's order: more targets, then a higher
  // return; a tie keeps the oracle) becomes the oracle, frozen. The current oracle's level is
  // the task oracle's flight of those episodes, or the row at which its policy was adopted.
  // True when it adopted.
  bool bootstrap_oracle() {
    if (!settings_.bootstrap_oracle || oracle_level_.returns.empty()) return false;
    const EvalRow& row = state_.rows.back();
    EvalRow bar;
    if (state_.oracle_step >= 0) {
      for (const EvalRow& r : state_.rows)
        if (static_cast<std::int64_t>(r.step) == state_.oracle_step) bar = r;
    } else {
      bar.mean_targets = mean_se(oracle_level_.targets).mean;
      bar.mean_return = mean_se(oracle_level_.returns).mean;
    }
    const std::vector<EvalRow> pair = {bar, row};
    if (best_row(pair, targets_task()) != &pair[1]) return false;
    std::vector<std::uint8_t> blob = sized_->policy_blob();
    if (std::string e = sized_->adopt_oracle_policy(blob); !e.empty()) {
      write_failed("bootstrapped oracle not adopted: " + e);
      return false;
    }
    state_.oracle_step = static_cast<std::int64_t>(row.step);
    state_.oracle_policy = std::move(blob);
    return true;
  }

  // ---------------------------------------------------------------------------------------
  // Evaluation: the deterministic policy on the evaluation episodes; no training stream is
  // touched.

  EvalRow evaluate() {
    EvalRow row;
    const EvalResult e = sized_->evaluate(0, settings_.eval_episodes);
    row.step = sized_->env_steps();
    row.episodes = sized_->episodes();
    row.mean_return = e.mean_return;
    row.mean_targets = e.mean_targets;
    row.crash_rate = e.crash_rate;
    row.mean_length = e.mean_length;

    const rl::LearnerStats& s = sized_->learner_stats();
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
    row.rejected_transitions = sized_->rejected_transitions();
    row.train_time_s = train_time();
    row.wall_time_s = wall_time();
    const double dt = row.train_time_s - prev.train_time_s;
    row.steps_per_second = dt > 0 ? static_cast<double>(row.step - prev.step) / dt : 0.0;
    return row;
  }

  // Runs an evaluation now and records it (eval.csv rewritten, summary refreshed).
  void record_evaluation(Progress& progress) {
    const auto t0 = Clock::now();
    bool adopted = false;
    {
      LearnerAtRest at_rest(*sized_);
      state_.rows.push_back(evaluate());
      keep_if_best();
      adopted = bootstrap_oracle();
    }
    if (std::string e = write_file_atomic(paths_.eval_csv, eval_csv(state_.rows)); !e.empty())
      write_failed("eval.csv not written: " + e);
    write_summary(false, false);
    overhead_s_ += seconds_since(t0);
    progress.evaluation(state_.rows.back(), settings_.total_steps);
    if (adopted) {
      progress.finish();
      std::printf("ccge train: step %lld: the learner's policy is the oracle from now on (%s)\n",
                  static_cast<long long>(state_.oracle_step),
                  eval_brief(state_.rows.back(), targets_task()).c_str());
      std::fflush(stdout);
    }
  }

  // ---------------------------------------------------------------------------------------
  // Checkpoints: serialised into buffer_ at an episode boundary, sealed and written later.

  bool serialize() {
    LearnerAtRest at_rest(*sized_);
    const bool with_replay = settings_.replay_in_checkpoint;
    RunState st = state_;
    st.episodes_logged = sized_->episodes();
    st.train_time_s = train_time();
    st.wall_time_s = wall_time();
    const std::vector<std::uint8_t> run = encode_run(settings_, st);
    const std::size_t learner_bytes = sized_->learner_state_bytes();
    const std::size_t loop_bytes = sized_->loop_state_bytes(with_replay);
    layout_ = checkpoint_layout(learner_bytes, loop_bytes, run.size());
    buffer_.resize(layout_.total);
    Descriptor d;
    const rl::LearnerConfig& c = sized_->learner_config();
    d.task = settings_.task;
    d.algo = settings_.algo;
    d.oracle_use = c.oracle;
    d.uncertainty = c.uncertainty;
    d.obs = static_cast<std::uint32_t>(sized_->observation_size());
    d.act = static_cast<std::uint32_t>(sized_->action_size());
    d.hidden = static_cast<std::uint32_t>(settings_.hidden);
    d.batch = static_cast<std::uint32_t>(settings_.batch);
    d.critics = static_cast<std::uint32_t>(sized_->critics());
    d.replay_capacity = sized_->replay_capacity();
    d.with_replay = with_replay;
    d.env_steps = sized_->env_steps();
    d.episodes = sized_->episodes();
    write_checkpoint_frame(buffer_.data(), layout_, d);
    if (!sized_->save_learner(buffer_.data() + layout_.learner_offset) ||
        !sized_->save_loop(buffer_.data() + layout_.loop_offset, with_replay)) {
      write_failed("cannot serialise the checkpoint at step " +
                   std::to_string(sized_->env_steps()));
      buffered_step_ = -1;
      return false;
    }
    std::memcpy(buffer_.data() + layout_.run_offset, run.data(), run.size());
    buffered_step_ = static_cast<std::int64_t>(sized_->env_steps());
    return true;
  }

  bool write_checkpoint() {
    if (buffered_step_ < 0) return false;
    // Every episode the checkpoint counts is in episodes.csv first.
    if (std::fflush(episodes_) != 0 && !episodes_failed_) {
      episodes_failed_ = true;
      write_failed("cannot append to '" + paths_.episodes_csv + "': " + std::strerror(errno));
    }
    seal_checkpoint(buffer_.data(), layout_);
    if (std::string e = write_file_atomic(paths_.checkpoint, buffer_.data(), layout_.total);
        !e.empty()) {
      write_failed("checkpoint not written: " + e +
                   (written_step_ >= 0 ? " (the checkpoint on disk is at step " +
                                             std::to_string(written_step_) + ")"
                                       : std::string()));
      return false;
    }
    written_step_ = buffered_step_;
    return true;
  }

  // ---------------------------------------------------------------------------------------
  // The run.

  int train() {
    const std::int64_t total = settings_.total_steps;
    const std::int64_t window = sized_->max_episode_steps() + 1;
    const std::int64_t k = settings_.eval_every, c = settings_.checkpoint_every;
    session_start_ = Clock::now();
    buffer_.reserve(checkpoint_layout(sized_->learner_state_bytes(),
                                      sized_->loop_state_bytes(settings_.replay_in_checkpoint),
                                      4096 + (static_cast<std::size_t>(total / k) + 4) * 256 +
                                          sized_->policy_blob().size())
                        .total);
    // The start is an episode boundary: it is the final checkpoint if no other comes.
    const auto t_start = Clock::now();
    serialize();
    if (req_.resume != nullptr) written_step_ = buffered_step_;  // that file is on disk
    overhead_s_ += seconds_since(t_start);

    Progress progress(total, targets_task());
    bool told = false;
    if (pacer_ != nullptr) pacer_->start();
    while (static_cast<std::int64_t>(sized_->env_steps()) < total) {
      const double overhead_before = overhead_s_;
      const bool ended = step();
      const auto s = static_cast<std::int64_t>(sized_->env_steps());
      if (ended) log_episode();
      if (s >= state_.next_eval_step) {
        state_.next_eval_step = (s / k + 1) * k;
        record_evaluation(progress);
      }
      const bool stopping = stop_signal() != 0 || !write_failures_.empty();
      if (!sized_->in_episode()) {
        const auto t0 = Clock::now();
        if (c > 0 && s >= state_.next_checkpoint_step) {
          state_.next_checkpoint_step = (s / c + 1) * c;
          if (serialize()) write_checkpoint();
        } else if (s + window > total || stopping) {
          serialize();  // possibly the last boundary of the run
        }
        overhead_s_ += seconds_since(t0);
        if (stopping) {
          interrupted_ = stop_signal() != 0;
          break;
        }
      } else if (stopping && !told) {
        told = true;
        progress.finish();
        if (stop_signal() != 0)
          std::fprintf(stderr,
                       "ccge train: %s: stopping at the end of this episode (a second signal "
                       "aborts)\n",
                       stop_signal() == SIGTERM ? "SIGTERM" : "SIGINT");
      }
      if ((s & 63) == 0) progress.tick(s, session_steps_per_second());
      // After an evaluation or a checkpoint the real-time schedule starts afresh: the pause is
      // not a missed deadline of the control loop.
      if (pacer_ != nullptr && overhead_s_ != overhead_before) pacer_->start();
    }
    const std::int64_t done = static_cast<std::int64_t>(sized_->env_steps());
    progress.tick(done, session_steps_per_second());
    sized_->stop_runtime();  // two-core: every transition taken in and learned from
    if (buffered_step_ >= 0 && buffered_step_ != written_step_) {
      const auto t0 = Clock::now();
      write_checkpoint();
      overhead_s_ += seconds_since(t0);
    }
    // The final evaluation (after the checkpoint: a resumed run does not inherit it).
    if (state_.rows.empty() || static_cast<std::int64_t>(state_.rows.back().step) != done)
      record_evaluation(progress);
    progress.finish();

    if (std::string e =
            write_policy_files(sized_->policy_blob(), paths_.policy_bin, paths_.policy_hpp,
                               source_text("step " + std::to_string(done)));
        !e.empty())
      write_failed("policy export failed: " + e);
    if (std::string e = write_guard_files(source_text("step " + std::to_string(done))); !e.empty())
      write_failed("guard export failed: " + e);
    if (!interrupted_ && write_failures_.empty()) compare_with_oracle();
    const bool finished = !interrupted_ && write_failures_.empty();
    write_summary(finished, true);
    print_end(done);
    if (!write_failures_.empty()) {
      std::fprintf(stderr, "ccge train: the run's files are incomplete:\n");
      for (const std::string& w : write_failures_) std::fprintf(stderr, "  %s\n", w.c_str());
      return 1;
    }
    return interrupted_ ? 130 : 0;
  }

  // The final policy (and the best, on episodes that did not choose it) against the task's
  // oracle on the same evaluation episodes.
  void compare_with_oracle() {
    const int n = settings_.final_episodes;
    if (n <= 0 || !has_oracle(settings_.task)) return;
    auto compare = [&](const std::vector<std::uint8_t>& blob, const std::string& label, int first) {
      std::string why;
      auto policy = make_sized_policy(settings_.task, blob, why);
      if (policy == nullptr) return;
      Comparison c;
      c.label = label;
      c.first = first;
      c.policy = fly_policy(settings_.task, *policy, first, n);
      c.oracle = fly_oracle(settings_.task, first, n);
      comparisons_.push_back(std::move(c));
    };
    compare(sized_->policy_blob(), "final policy", 0);
    if (state_.best_step >= 0)
      compare(state_.best_policy, "best policy (step " + std::to_string(state_.best_step) + ")",
              settings_.eval_episodes);
  }

  void write_summary(bool finished, bool at_end) {
    const rl::LearnerConfig& c = sized_->learner_config();
    nlohmann::json j;
    j["tool"] = "ccge train";
    j["finished"] = finished;
    j["interrupted"] = interrupted_;
    j["files_complete"] = write_failures_.empty();
    if (!write_failures_.empty()) j["write_failures"] = write_failures_;
    j["config"] = config_json(settings_, c, sized_->target_entropy(), sized_->replay_capacity(),
                              sized_->observation_size());
    j["steps_done"] = sized_->env_steps();
    j["sessions"] = state_.sessions;
    j["resumed_from_step"] = req_.resume != nullptr ? nlohmann::json(start_step_) : nullptr;
    j["wall_time_s"] = wall_time();
    j["train_time_s"] = train_time();
    j["steps_per_second"] = session_steps_per_second();
    j["runtime"] = runtime_json();
    j["evaluations"] = state_.rows.size();
    j["final_eval"] = state_.rows.empty() ? nlohmann::json(nullptr) : row_json(state_.rows.back());
    const EvalRow* best = best_row(state_.rows, targets_task());
    j["best_eval"] = best != nullptr ? row_json(*best) : nlohmann::json(nullptr);
    if (!oracle_level_.returns.empty()) {
      nlohmann::json o = flown_json(oracle_level_);
      o["first_episode"] = 0;
      j["oracle"] = o;  // the oracle on the evaluation episodes of eval.csv
    }
    if (at_end) {
      nlohmann::json cmp = nlohmann::json::array();
      for (const Comparison& x : comparisons_) {
        const MeanSe dt = mean_se(paired_differences(x.policy.targets, x.oracle.targets));
        const MeanSe dr = mean_se(paired_differences(x.policy.returns, x.oracle.returns));
        cmp.push_back(
            {{"policy_file", x.label == "final policy" ? "policy.bin" : "best_policy.bin"},
             {"label", x.label},
             {"first_episode", x.first},
             {"policy", flown_json(x.policy)},
             {"oracle", flown_json(x.oracle)},
             {"policy_minus_oracle",
              {{"mean_targets", dt.mean},
               {"se_targets", dt.se},
               {"mean_return", dr.mean},
               {"se_return", dr.se}}}});
      }
      j["against_oracle"] = cmp;
    }
    j["paths"] = {{"dir", paths_.dir},
                  {"eval_csv", paths_.eval_csv},
                  {"episodes_csv", paths_.episodes_csv},
                  {"checkpoint", paths_.checkpoint},
                  {"checkpoint_step", written_step_ >= 0 ? nlohmann::json(written_step_) : nullptr},
                  {"policy_bin", paths_.policy_bin},
                  {"policy_hpp", paths_.policy_hpp},
                  {"guard_bin", sized_->guard_blob().empty() ? nlohmann::json(nullptr)
                                                             : nlohmann::json(paths_.guard_bin)},
                  {"plot", plot_command()}};
    j["bootstrapped_oracle"] = {
        {"enabled", settings_.bootstrap_oracle},
        {"adopted_at_step",
         state_.oracle_step >= 0 ? nlohmann::json(state_.oracle_step) : nullptr}};
    j["best_policy"] = {
        {"step", state_.best_step >= 0 ? nlohmann::json(state_.best_step) : nullptr},
        {"tracked_from_step", state_.best_tracked_from_step},
        {"policy_bin", paths_.best_policy_bin},
        {"policy_hpp", paths_.best_policy_hpp}};
    if (std::string e = write_file_atomic(paths_.summary, j.dump(2) + "\n"); !e.empty())
      write_failed("summary.json not written: " + e);
  }

  nlohmann::json runtime_json() const {
    const RuntimeSettings& rt = req_.runtime;
    char buf[256];
    nlohmann::json r;
    r["mode"] = kRuntimeModeNames[static_cast<int>(rt.runtime)];
    r["control_rate_hz"] = rt.control_rate;
    r["deadline_misses"] = pacer_ != nullptr ? pacer_->misses() : 0;
    r["control_thread"] = describe(control_setup_, buf, sizeof buf);
    r["update_threads"] = sized_->runtime_counters().update_threads;
    const double t = session_seconds() - overhead_s_;
    const double steps =
        static_cast<double>(static_cast<std::int64_t>(sized_->env_steps()) - start_step_);
    r["steps_per_second"] = t > 0 ? steps / t : 0.0;
    std::uint64_t updates = sized_->learner_stats().updates - start_updates_;
    const RuntimeCounters rc = sized_->runtime_counters();
    if (rc.two_core) {
      const TwoCoreStats& st = rc.stats;
      r["learner_work"] = learner_work_name(rc.options.work);
      r["max_lead"] = rc.options.max_lead;
      r["publish_every"] = rc.options.publish_every;
      r["learner_thread"] = describe(st.learner_thread, buf, sizeof buf);
      r["parameter_pickups"] = st.pickups;
      r["corrupt_pickups"] = st.corrupt;
      r["queue_drops"] = st.queue_drops;
      r["lead_waits"] = st.lead_waits;
      r["learner_updates"] = st.updates;
      r["publications"] = st.publications;
      r["mean_parameter_age_updates"] = st.mean_age_updates;
      r["max_parameter_age_updates"] = st.max_age_updates;
      r["mean_parameter_age_us"] = st.mean_age_us;
      r["max_parameter_age_us"] = st.max_age_us;
      r["mean_lag_steps"] = st.mean_lag_steps;
      r["max_lag_steps"] = st.max_lag_steps;
      updates = st.updates;
    }
    r["updates_per_second"] = t > 0 ? static_cast<double>(updates) / t : 0.0;
    return r;
  }

  std::string plot_command() const {
    return "scripts/plot_learning.py " + paths_.plot + " " + paths_.dir;
  }

  void print_start(bool resume) const {
    const rl::LearnerConfig& c = sized_->learner_config();
    std::printf("ccge train: %s", task_name(settings_.task));
    if (const int n = sized_->observed_targets(); n == 1)
      std::printf(" (observing the next target)");
    else if (n > 1)
      std::printf(" (observing the next %d targets)", n);
    std::printf(", %s", algo_name(settings_.algo));
    const rl::ScheduleConfig& sc = settings_.schedule;
    if (settings_.algo == Algo::Ccge)
      std::printf(" (%s uncertainty, oracle %s, lambda %g)", uncertainty_name(c.uncertainty),
                  oracle_use_name(c.oracle), static_cast<double>(c.lambda));
    else if (settings_.algo == Algo::Jsrl)
      std::printf(" (the oracle acts the first h ~ U{0..%d} steps of each episode)",
                  sc.jsrl_horizon > 0 ? sc.jsrl_horizon : sized_->max_episode_steps());
    else if (settings_.algo == Algo::Awac)
      std::printf(" (%d oracle demonstrations, %d pre-training epochs, lambda %g)",
                  sc.awac_demonstrations, sc.awac_pretrain_epochs,
                  static_cast<double>(c.awac_lambda));
    if (sc.replay == rl::ReplayPolicy::Reservoir) std::printf(", reservoir replay");
    if (settings_.bootstrap_oracle) std::printf(", bootstrapped oracle");
    if (settings_.dense_reward) std::printf(", dense reward");
    std::printf(", hidden %d, batch %d, seed %llu, %lld steps -> %s\n", settings_.hidden,
                settings_.batch, static_cast<unsigned long long>(settings_.seed),
                static_cast<long long>(settings_.total_steps), req_.out.c_str());
    char control[256], learner[256];
    describe(control_setup_, control, sizeof control);
    const RuntimeCounters rc = sized_->runtime_counters();
    if (rc.two_core) {
      describe(rc.stats.learner_thread, learner, sizeof learner);
      std::printf("ccge train: two-core runtime: control on %s; learner on %s, %s", control,
                  learner, learner_work_name(rc.options.work));
      if (rc.options.work == LearnerWork::Locked)
        std::printf(" (at most %d steps ahead)", rc.options.max_lead);
      std::printf(", publishing every %d update(s)\n", rc.options.publish_every);
    } else if (control_setup_.core >= 0 || control_setup_.priority > 0) {
      std::printf("ccge train: single-core runtime on %s\n", control);
    }
    if (rc.update_threads > 1)
      std::printf("ccge train: each update's critics on %d threads\n", rc.update_threads);
    if (pacer_ != nullptr)
      std::printf("ccge train: control loop paced at %g Hz\n", req_.runtime.control_rate);
    if (!oracle_level_.returns.empty())
      std::printf("ccge train: the PID oracle on the %d evaluation episodes: %s\n",
                  settings_.eval_episodes, level_text(oracle_level_, targets_task()).c_str());
    if (resume)
      std::printf("ccge train: resumed from the checkpoint at step %lld (%zu evaluations so far)\n",
                  static_cast<long long>(start_step_), state_.rows.size());
    std::fflush(stdout);
  }

  void print_end(std::int64_t done) const {
    const bool targets = targets_task();
    std::printf("ccge train: %s at step %lld: %lld steps this session in %.1f s (%.0f steps/s)\n",
                interrupted_ ? "interrupted" : (write_failures_.empty() ? "done" : "stopped"),
                static_cast<long long>(done), static_cast<long long>(done - start_step_),
                wall_time() - state_wall_base_, session_steps_per_second());
    const EvalRow& last = state_.rows.back();
    std::printf("  final evaluation (%d episodes): %s\n", settings_.eval_episodes,
                eval_brief(last, targets).c_str());
    if (const EvalRow* best = best_row(state_.rows, targets))
      std::printf("  best evaluation at step %llu: %s\n",
                  static_cast<unsigned long long>(best->step), eval_brief(*best, targets).c_str());
    std::printf("  eval.csv      %s\n", paths_.eval_csv.c_str());
    std::printf("  episodes.csv  %s\n", paths_.episodes_csv.c_str());
    if (written_step_ >= 0)
      std::printf("  checkpoint    %s (step %lld; continue: ccge train --resume %s --steps N)\n",
                  paths_.checkpoint.c_str(), static_cast<long long>(written_step_),
                  req_.out.c_str());
    std::printf("  policy        %s, %s\n", paths_.policy_bin.c_str(), paths_.policy_hpp.c_str());
    if (has_oracle(settings_.task))
      std::printf(
          "  guard         %s, %s (the policy with its critics and the oracle: ccge eval "
          "--guard)\n",
          paths_.guard_bin.c_str(), paths_.guard_hpp.c_str());
    if (state_.best_step >= 0) {
      std::printf("  best policy   %s, %s (step %lld", paths_.best_policy_bin.c_str(),
                  paths_.best_policy_hpp.c_str(), static_cast<long long>(state_.best_step));
      if (state_.best_tracked_from_step > 0)
        std::printf("; best of the evaluations from step %lld on",
                    static_cast<long long>(state_.best_tracked_from_step));
      std::printf(")\n");
    }
    std::printf("  summary       %s\n", paths_.summary.c_str());
    std::printf("  plot          %s\n", plot_command().c_str());
    std::string who = algo_name(settings_.algo);
    for (char& ch : who) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    for (const Comparison& x : comparisons_) {
      const MeanSe d = targets ? mean_se(paired_differences(x.policy.targets, x.oracle.targets))
                               : mean_se(paired_differences(x.policy.returns, x.oracle.returns));
      std::printf(
          "ccge train: %s: %s %s, PID oracle %s, on the same %zu episodes%s (%s %+.2f +- %.2f)\n",
          x.label.c_str(), who.c_str(), level_text(x.policy, targets).c_str(),
          level_text(x.oracle, targets).c_str(), x.policy.returns.size(),
          x.first > 0 ? " it was not chosen on" : "",
          targets ? "paired difference in targets" : "paired difference in return", d.mean, d.se);
    }
  }

  // ---------------------------------------------------------------------------------------
  // Time: wall time of all sessions, and the part spent in training steps (no evaluation,
  // checkpoint or log writing).

  double session_seconds() const { return seconds_since(session_start_); }
  double wall_time() const { return state_wall_base_ + session_seconds(); }
  double train_time() const { return state_train_base_ + session_seconds() - overhead_s_; }
  double session_steps_per_second() const {
    const double t = session_seconds() - overhead_s_;
    return t > 0
               ? static_cast<double>(static_cast<std::int64_t>(sized_->env_steps()) - start_step_) /
                     t
               : 0.0;
  }

  TrainRequest& req_;
  RunSettings& settings_;
  RunState& state_;
  RunPaths paths_;
  std::unique_ptr<SizedRun> sized_;
  std::unique_ptr<Pacer> pacer_;
  ThreadSetup control_setup_{};
  std::uint64_t start_updates_ = 0;
  std::FILE* episodes_ = nullptr;
  bool episodes_failed_ = false;
  std::vector<std::string> write_failures_;
  bool interrupted_ = false;
  Flown oracle_level_;
  std::vector<Comparison> comparisons_;
  std::vector<std::uint8_t> buffer_;
  CheckpointLayout layout_{};
  std::int64_t buffered_step_ = -1, written_step_ = -1, start_step_ = 0;
  Clock::time_point session_start_ = Clock::now();
  double overhead_s_ = 0.0;
  double state_wall_base_ = 0.0;
  double state_train_base_ = 0.0;
};

}  // namespace

int run_training(TrainRequest& request) {
  auto run = std::make_unique<TrainingRun>(request);
  return run->run();
}

}  // namespace ccge::host::train
