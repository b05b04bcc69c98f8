// The part of a training run whose types depend on compile-time sizes, behind small
// interfaces: the task's environments and oracle, the learner, the training loop and the
// runtime (SizedRun), and a saved policy (SizedPolicy). Everything else about a run (the
// schedule, the run directory and its files, the console, export) is ordinary code over these
// (training_run.hpp). One template implements them (sized_run_impl.hpp), instantiated for the
// (task, hidden, batch) combinations this ccge was built with (sizes.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_host/policy_export.hpp"
#include "ccge_host/two_core_training.hpp"
#include "run_settings.hpp"

namespace ccge::host::train {

// How the session runs (not part of the run: a resume may choose differently). Listed by
// for_each_field so the command line and its checks follow from it.
enum class RuntimeMode : std::uint8_t {
  SingleCore,  // one thread: each control step followed by its updates (exactly reproducible)
  TwoCore,     // control loop on one core, learner on another (ccge_host/two_core_training.hpp)
};
inline constexpr const char* kRuntimeModeNames[] = {"single-core", "two-core"};

struct RuntimeSettings {
  RuntimeMode runtime = RuntimeMode::SingleCore;
  bool free_learner = false;  // two-core: the learner updates continuously (no lock-step ratio)
  int max_lead = 8;           // two-core, locked: steps the control side may be ahead
  int publish_every = 1;      // two-core: learner updates between parameter publications
  double control_rate = 0.0;  // Hz; > 0: the control loop is paced at this rate (real time)
  int rt_priority = 0;        // > 0: SCHED_FIFO priority asked for the control thread
  int control_core = -1;      // core of the control thread (-1: see the help)
  int learner_core = -1;      // two-core: core of the learner thread (-1: core 1)
  int update_threads = 0;     // threads of each learner update (0: 2 where possible, else 1)
};

template <typename S, typename F>
requires std::is_same_v<std::remove_const_t<S>, RuntimeSettings>
constexpr void for_each_field(S& s, F&& f) {
  using Int = FieldRef<S, int>;
  f(Choice<FieldRef<S, RuntimeMode>>{
      "runtime",
      "single-core: each step followed by its updates, on one thread (exactly reproducible); "
      "two-core: control loop and learner on two cores",
      s.runtime, kRuntimeModeNames, 2});
  f(Flag<FieldRef<S, bool>>{"free_learner",
                            "two-core: the learner updates continuously on what has arrived and "
                            "the control loop never waits for it",
                            s.free_learner});
  f(Number<Int>{"max_lead",
                "two-core: steps the control loop may run ahead of the learner (the staleness "
                "of the parameters it acts with)",
                s.max_lead, 1, 1024});
  f(Number<Int>{"publish_every", "two-core: learner updates between parameter publications",
                s.publish_every, 1, 1000000});
  f(Number<FieldRef<S, double>>{"control_rate",
                                "pace the control loop at this rate in Hz, on absolute deadlines "
                                "(0: as fast as possible)",
                                s.control_rate, 0.0, 100000.0});
  f(Number<Int>{"rt_priority",
                "SCHED_FIFO priority for the control thread where permitted (0: do not ask)",
                s.rt_priority, 0, 99});
  f(Number<Int>{"control_core",
                "core of the control thread (-1: core 0 with --runtime two-core, else not "
                "pinned)",
                s.control_core, -1, 1023});
  f(Number<Int>{"learner_core", "two-core: core of the learner thread (-1: core 1)", s.learner_core,
                -1, 1023});
  f(Number<Int>{"update_threads",
                "threads that share each learner update, its critics' work split between them "
                "(the same results for any count; 0: 2 with the single-core runtime on a "
                "machine with 2 or more cores, else 1)",
                s.update_threads, 0, 2});
}

// A deterministic evaluation: the mean over its episodes.
struct EvalResult {
  double mean_return = 0, mean_targets = 0, crash_rate = 0, mean_length = 0;
};

// What a two-core session's threads exchanged (summary.json "runtime").
struct RuntimeCounters {
  int update_threads = 1;  // threads each learner update ran on
  bool two_core = false;
  TwoCoreOptions options{};
  TwoCoreStats stats{};
};

class SizedRun {
 public:
  virtual ~SizedRun() = default;

  virtual int observation_size() const = 0;
  virtual int action_size() const = 0;
  virtual int critics() const = 0;
  virtual int max_episode_steps() const = 0;
  virtual bool observes_targets() const = 0;  // the task counts targets reached
  virtual int observed_targets() const = 0;   // Waypoints: targets in the observation, else 0
  // Null when the learner's and the loop's configuration are valid, else the invalid field.
  virtual const char* config_error() const = 0;

  // The runtime of this session: the thread placement of the calling (control) thread is the
  // caller's; two-core starts the learner thread here. "" or what is wrong.
  virtual std::string start_runtime(const RuntimeSettings& settings, std::uint64_t acting_seed) = 0;
  // One environment step and its updates; true when it ended an episode.
  virtual bool step() = 0;
  // Two-core: the learner thread at rest (evaluations, checkpoints) and running again.
  virtual void pause() = 0;
  virtual void resume() = 0;
  // Two-core: every transition taken in and learned from, the thread joined.
  virtual void stop_runtime() = 0;
  virtual RuntimeCounters runtime_counters() const = 0;

  virtual std::uint64_t env_steps() const = 0;
  virtual std::uint64_t episodes() const = 0;
  virtual bool in_episode() const = 0;
  virtual const rl::EpisodeSummary& last_episode() const = 0;
  virtual const rl::LearnerStats& learner_stats() const = 0;
  virtual const rl::LearnerConfig& learner_config() const = 0;
  virtual float target_entropy() const = 0;
  virtual std::uint64_t rejected_transitions() const = 0;
  virtual std::uint32_t replay_capacity() const = 0;

  // The learner's deterministic policy on evaluation episodes [first, first + count).
  virtual EvalResult evaluate(int first, int count) = 0;

  // Checkpoint pieces: the learner's state and the loop's (optionally with the replay store).
  virtual std::size_t learner_state_bytes() const = 0;
  virtual std::size_t loop_state_bytes(bool with_replay) const = 0;
  virtual bool save_learner(std::uint8_t* out) const = 0;
  virtual bool save_loop(std::uint8_t* out, bool with_replay) const = 0;
  // "" or what is wrong; nothing changes on an error.
  virtual std::string restore_learner(const std::uint8_t* data, std::size_t size) = 0;
  virtual std::string restore_loop(const std::uint8_t* data, std::size_t size) = 0;

  // --bootstrap-oracle: the loop's oracle becomes the deterministic policy of `blob` (a
  // policy.bin of this shape, frozen) from the next step on. "" or what is wrong (nothing
  // changes then).
  virtual std::string adopt_oracle_policy(const std::vector<std::uint8_t>& blob) = 0;

  // The actor as policy.bin (ccge::nn::save) and as a firmware header (policy_export.hpp) of
  // a policy blob of this shape (the current one's or a kept one's); empty when it fails.
  virtual std::vector<std::uint8_t> policy_blob() const = 0;
  virtual std::string policy_header(const std::vector<std::uint8_t>& blob,
                                    const PolicyHeaderOptions& options) const = 0;

  // The learner's guard as it is now (guard.bin: the actor, the critics and their offsets, the
  // training's decision settings; ccge/rl/guard_file.hpp), and a guard file of this shape as a
  // firmware header (guard_export.hpp) whose probes are the first observations of evaluation
  // episode 0 flown by the guard at the training lambda. Empty for a task without an oracle.
  virtual std::vector<std::uint8_t> guard_blob() const = 0;
  virtual std::string guard_header(const std::vector<std::uint8_t>& blob,
                                   const std::string& source) const = 0;
};

// A saved policy (policy.bin) flown deterministically.
class SizedPolicy {
 public:
  virtual ~SizedPolicy() = default;
  virtual int hidden() const = 0;
  virtual void reset() = 0;  // before an episode
  virtual void act(const float* observation, float* action) = 0;
  virtual std::uint64_t rejected_observations() const = 0;
};

// What a run needs to build its sized part.
struct SizedRunSpec {
  TaskId task = TaskId::Waypoints;
  int hidden = 0, batch = 0;
  rl::LearnerConfig learner{};
  rl::TrainingConfig training{};
  bool oracle = true;             // the task's oracle acts (CCGE); off, its action is zeros (SAC)
  rl::ScheduleConfig schedule{};  // the loop's roll-in (JSRL, AWAC) and replay policy
  bool dense_reward = false;      // Waypoints: the training episodes' reward is the dense one
};

// Null when this ccge was not built for (task, hidden, batch).
std::unique_ptr<SizedRun> make_sized_run(const SizedRunSpec& spec);
bool sizes_supported(TaskId task, int hidden, int batch);
// "64/64, 128/256" (hidden/batch), as built.
std::string supported_sizes_text();

// The policy in `blob` for `task` at any hidden width this ccge was built with (the trained
// sizes', and for QuadX-Hover the SITL image's, sizes.hpp): the policy, or null with `error`
// saying why (a corrupt blob, or a shape of no supported width).
std::unique_ptr<SizedPolicy> make_sized_policy(TaskId task, const std::vector<std::uint8_t>& blob,
                                               std::string& error);
// "64, 128": the hidden widths `task` is trained at (its learners and guards).
std::string supported_hidden_text(TaskId task);
// "32, 64": the hidden widths of the policies of `task` make_sized_policy loads.
std::string policy_hidden_text(TaskId task);

}  // namespace ccge::host::train
