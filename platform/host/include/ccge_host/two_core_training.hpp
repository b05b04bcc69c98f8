// Training with the control loop and the learner on two cores.
//
//   TwoCoreTraining<Loop, QueueCapacity = 1024>   Loop: a ccge::rl::TrainingLoop
//
// The control side (the thread that owns this object, pinned to core 0 by its caller) runs the
// loop's control half: at each step boundary it picks up the newest parameters from the
// snapshot into its acting copy of the learner, then oracle, policy.act (the CCGE decision),
// the environment step, and hands the transition to the learner through the SPSC queue. The
// learner thread (started here, pinned to core 1) takes transitions out of the queue into the
// replay store, updates, and publishes the rollout parameters (actor, critics, offsets) through
// the snapshot. The control side never takes a lock, never allocates and never waits inside a
// step: a full queue drops the transition (counted), a pick-up is one wait-free exchange.
//
// How much the learner does per transition (LearnerWork):
//   Locked     each transition is stored and followed by the loop's updates_per_step updates,
//              in order, exactly as TrainingLoop::step does; the control side stays at most
//              max_lead steps ahead (it waits between steps, never inside one). Same data and
//              update ratio as single-threaded training; the difference is that step t acts
//              with parameters up to max_lead steps (plus one pick-up) old.
//   Free       the learner stores whatever has arrived and runs one update, again and again,
//              as fast as it can; the control side never waits for it (real-time control,
//              where the ratio of updates to steps is whatever the two speeds give).
//   StoreOnly  transitions are stored, never learned from (the "learner idle" reference).
//
// pause() brings both sides to rest at a step boundary (every transition sent has been stored
// and, when Locked, learned from; the learner thread holds still) so that the owner can
// evaluate, read statistics or checkpoint the learner and the loop; resume() lets it go on.
// The counters that the acting copy keeps (decisions, oracle decisions) are handed to the
// learner at every pause, so its statistics and checkpoints count the rollouts.
//
// Results are not bit-reproducible from run to run (the staleness depends on timing); the
// single-threaded TrainingLoop::step is, and is the mode to use for exact resumes.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <thread>

#include "ccge/rl/training.hpp"
#include "ccge/rng.hpp"
#include "ccge/runtime/snapshot.hpp"
#include "ccge/runtime/spsc_queue.hpp"
#include "ccge_host/fp_env.hpp"
#include "ccge_host/runtime.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace ccge::host {

enum class LearnerWork : std::uint8_t { Locked, Free, StoreOnly };

constexpr const char* learner_work_name(LearnerWork w) noexcept {
  return w == LearnerWork::Locked ? "locked" : w == LearnerWork::Free ? "free" : "store-only";
}

struct TwoCoreOptions {
  LearnerWork work = LearnerWork::Locked;
  int max_lead = 8;       // Locked: steps the control side may be ahead (1 .. queue capacity)
  int publish_every = 1;  // learner updates between two parameter publications (>= 1)
  int learner_core = 1;   // core of the learner thread; -1: not pinned
  std::uint64_t acting_seed = 0x5eed;  // the acting copy's sampling stream (and warm-up actions)
};

// What the control side saw, and the learner's counters (read them while paused or stopped).
struct TwoCoreStats {
  std::uint64_t steps = 0;         // control steps
  std::uint64_t pickups = 0;       // parameter publications taken into the acting copy
  std::uint64_t corrupt = 0;       // publications refused by their checksum
  std::uint64_t queue_drops = 0;   // transitions dropped because the queue was full
  std::uint64_t lead_waits = 0;    // Locked: steps that first waited for the learner to catch up
  std::uint64_t updates = 0;       // learner updates
  std::uint64_t publications = 0;  // snapshots published
  std::uint64_t transitions = 0;   // transitions the learner took in
  double mean_age_updates = 0.0;   // parameters acted with: learner updates since publication
  double max_age_updates = 0.0;
  double mean_age_us = 0.0;  // ... and microseconds since publication
  double max_age_us = 0.0;
  double mean_lag_steps = 0.0;  // steps sent whose updates the parameters do not include
  double max_lag_steps = 0.0;   // (single-threaded training: 0)
  ThreadSetup learner_thread{};
};

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#endif
}

template <typename Loop, std::size_t QueueCapacity = 1024>
class TwoCoreTraining {
 public:
  using LearnerT = typename Loop::Learner;
  using Transition = typename Loop::Transition;
  static constexpr std::size_t kParams = LearnerT::kRolloutParams;
  using ParamSnapshot = runtime::Snapshot<kParams>;
  using Queue = runtime::SpscQueue<Transition, QueueCapacity>;

  // learner: the loop's learner (the learner thread's); policy: the copy that acts on the
  // control side (construct it as a copy of learner). Validate options with error() first.
  TwoCoreTraining(Loop& loop, LearnerT& learner, LearnerT& policy,
                  const TwoCoreOptions& options) noexcept
      : loop_(loop),
        learner_(learner),
        policy_(policy),
        options_(options),
        random_actions_(options.acting_seed ^ 0xA5A5A5A5A5A5A5A5ULL) {
    policy_.rng().seed(options.acting_seed);
  }
  TwoCoreTraining(const TwoCoreTraining&) = delete;
  TwoCoreTraining& operator=(const TwoCoreTraining&) = delete;
  ~TwoCoreTraining() { stop(); }

  static constexpr const char* error(const TwoCoreOptions& o) noexcept {
    if (o.work == LearnerWork::Locked &&
        (o.max_lead < 1 || static_cast<std::size_t>(o.max_lead) > QueueCapacity))
      return "max_lead must be in [1, queue capacity]";
    if (o.publish_every < 1) return "publish_every must be >= 1";
    return nullptr;
  }

  // Starts the learner thread (once). Its placement is in stats().learner_thread.
  void start() {
    if (thread_.joinable()) return;
    stop_.store(false, std::memory_order_relaxed);
    thread_ = std::thread([this] { learner_main(); });
    while (!running_.load(std::memory_order_acquire)) std::this_thread::yield();
  }

  // --- control side ----------------------------------------------------------------------

  // One control step: the step boundary (begin_step), then the control path (control_step).
  // Returns true when the step ended an episode (loop.last_episode()).
  bool step() noexcept {
    begin_step();
    return control_step();
  }

  // The step boundary: in Locked mode the wait for the learner, then the pick-up of the newest
  // parameters. Off the control path proper: a controller does it before reading its sensors.
  void begin_step() noexcept {
    wait_for_lead();
    pick_up();
  }

  // The control path: the loop's control half (oracle, decision, environment step) and the
  // hand-over of the transition.
  bool control_step() noexcept {
    Transition t;
    const bool ended = loop_.act_and_step(policy_, random_actions_, t);
    if (queue_.try_push(t)) ++sent_;
    ++stats_.steps;
    return ended;
  }

  // Locked: waits (between steps) until the control side is less than max_lead steps ahead
  // of the learner; step() does it first. Callers that time the step itself call it before.
  void wait_for_lead() noexcept {
    if (options_.work != LearnerWork::Locked || !ahead()) return;
    ++stats_.lead_waits;
    while (ahead()) cpu_relax();
  }

  // Takes the newest publication into the acting copy, if one is waiting; tracks the age of
  // the parameters in use.
  runtime::PollResult pick_up() noexcept {
    const runtime::PollResult p = snapshot_.poll(
        [this](const float* data, std::size_t) { policy_.import_rollout_parameters(data); });
    if (p.status == runtime::PollStatus::Updated) ++stats_.pickups;
    if (p.status == runtime::PollStatus::Corrupt) ++stats_.corrupt;
    const double lag = static_cast<double>(sent_ - processed_.load(std::memory_order_relaxed));
    ++picks_;
    stats_.mean_lag_steps += (lag - stats_.mean_lag_steps) / static_cast<double>(picks_);
    if (lag > stats_.max_lag_steps) stats_.max_lag_steps = lag;
    if (p.version != 0) {
      const std::uint64_t now = updates_.load(std::memory_order_relaxed);
      const double age_updates = now > p.version ? static_cast<double>(now - p.version) : 0.0;
      const double age_us =
          static_cast<double>(monotonic_ns() - static_cast<std::int64_t>(p.stamp)) * 1e-3;
      ++aged_;
      stats_.mean_age_updates +=
          (age_updates - stats_.mean_age_updates) / static_cast<double>(aged_);
      stats_.mean_age_us += (age_us - stats_.mean_age_us) / static_cast<double>(aged_);
      if (age_updates > stats_.max_age_updates) stats_.max_age_updates = age_updates;
      if (age_us > stats_.max_age_us) stats_.max_age_us = age_us;
    }
    return p;
  }

  // Brings the learner to rest at this step boundary (see above). Waits (the owner's thread,
  // between steps).
  void pause() noexcept {
    if (!thread_.joinable()) return;
    pause_.store(true, std::memory_order_release);
    while (!paused_.load(std::memory_order_acquire)) cpu_relax();
    learner_.set_rollout_counts(policy_.stats());
  }
  void resume() noexcept {
    if (!thread_.joinable()) return;
    pause_.store(false, std::memory_order_release);
    while (paused_.load(std::memory_order_acquire)) cpu_relax();
  }

  // Stops the learner thread after it has taken in everything sent (and learned from it,
  // when Locked). Idempotent.
  void stop() noexcept {
    if (!thread_.joinable()) return;
    pause();
    stop_.store(true, std::memory_order_release);
    pause_.store(false, std::memory_order_release);
    thread_.join();
    running_.store(false, std::memory_order_relaxed);
  }

  // Counters; the learner's figures are exact while paused or stopped.
  TwoCoreStats stats() const noexcept {
    TwoCoreStats s = stats_;
    s.queue_drops = queue_.drops();
    s.updates = updates_.load(std::memory_order_relaxed);
    s.publications = publications_.load(std::memory_order_relaxed);
    s.transitions = processed_.load(std::memory_order_relaxed);
    s.learner_thread = learner_setup_;
    return s;
  }
  const TwoCoreOptions& options() const noexcept { return options_; }
  // Learner updates so far (any thread; relaxed).
  std::uint64_t learner_updates() const noexcept {
    return updates_.load(std::memory_order_relaxed);
  }

 private:
  bool ahead() const noexcept {
    return sent_ - processed_.load(std::memory_order_acquire) >=
           static_cast<std::uint64_t>(options_.max_lead);
  }

  void learner_main() noexcept {
    learner_setup_ = setup_current_thread(options_.learner_core, 0);  // never real-time
    enable_flush_to_zero();
    running_.store(true, std::memory_order_release);
    std::uint64_t idle = 0;
    for (;;) {
      bool worked = false;
      switch (options_.work) {
        case LearnerWork::Locked:
          if (queue_.consume([this](const Transition& t) { learn_locked(t); }, 1) == 1) {
            worked = true;
            processed_.store(processed_.load(std::memory_order_relaxed) + 1,
                             std::memory_order_release);
          }
          break;
        case LearnerWork::Free: {
          const std::size_t n = drain();
          worked = n != 0;
          // No update while a pause is requested: the owner wants the learner at rest.
          if (!pause_.load(std::memory_order_acquire) && loop_.ready_to_update()) {
            loop_.update_once();
            count_update_and_publish();
            worked = true;
          }
          break;
        }
        case LearnerWork::StoreOnly: worked = drain() != 0; break;
      }
      if (worked) {
        idle = 0;
        continue;
      }
      // Nothing waiting: the queue is empty (and the learner is at rest) here.
      if (pause_.load(std::memory_order_acquire)) {
        if (queue_.size_approx() != 0) continue;  // a last transition arrived meanwhile
        paused_.store(true, std::memory_order_release);
        while (pause_.load(std::memory_order_acquire)) cpu_relax();
        paused_.store(false, std::memory_order_release);
        if (stop_.load(std::memory_order_acquire)) return;
        continue;
      }
      if (stop_.load(std::memory_order_acquire)) return;
      // Spin briefly (when training, the next transition is microseconds away), then sleep in
      // short naps (the control side is paced, or stopped): no core burnt on waiting.
      if (++idle < 4096)
        cpu_relax();
      else
        std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
  }

  std::size_t drain() noexcept {
    const std::size_t n = queue_.consume([this](const Transition& t) { loop_.store(t); });
    if (n != 0)
      processed_.store(processed_.load(std::memory_order_relaxed) + n, std::memory_order_release);
    return n;
  }

  void learn_locked(const Transition& t) noexcept {
    loop_.store(t);
    if (!loop_.ready_to_update()) return;
    for (int u = 0; u < loop_.config().updates_per_step; ++u) {
      loop_.update_once();
      count_update_and_publish();
    }
  }

  void count_update_and_publish() noexcept {
    const std::uint64_t u = updates_.load(std::memory_order_relaxed) + 1;
    updates_.store(u, std::memory_order_relaxed);
    if (u - last_published_ >= static_cast<std::uint64_t>(options_.publish_every)) {
      snapshot_.publish(u, static_cast<std::uint64_t>(monotonic_ns()),
                        [this](float* dst) { learner_.export_rollout_parameters(dst); });
      last_published_ = u;
      publications_.store(publications_.load(std::memory_order_relaxed) + 1,
                          std::memory_order_relaxed);
    }
  }

  Loop& loop_;
  LearnerT& learner_;
  LearnerT& policy_;
  TwoCoreOptions options_;
  Rng random_actions_;  // control side's warm-up actions
  Queue queue_;
  ParamSnapshot snapshot_;
  std::thread thread_;
  // Control side's own.
  alignas(runtime::kCacheLine) std::uint64_t sent_ = 0;
  std::uint64_t aged_ = 0, picks_ = 0;
  TwoCoreStats stats_{};
  // Learner side's own.
  alignas(runtime::kCacheLine) std::uint64_t last_published_ = 0;
  ThreadSetup learner_setup_{};
  // Shared.
  alignas(runtime::kCacheLine) std::atomic<std::uint64_t> processed_{0};
  alignas(runtime::kCacheLine) std::atomic<std::uint64_t> updates_{0};
  std::atomic<std::uint64_t> publications_{0};
  alignas(runtime::kCacheLine) std::atomic<bool> pause_{false};
  std::atomic<bool> paused_{false};
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
};

}  // namespace ccge::host
