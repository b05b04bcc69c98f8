// fw_sitl_handover: the control step in an interrupt, preempting the learner's updates at many
// points, hands every transition over whole, once, or counts it dropped.
//
// The SITL image's own objects and sizes (sitl_image.hpp, in sitl.ld's regions), with a
// synthetic environment instead of the host: timer 0 (IRQ 8) interrupts at an odd period that
// changes every time (40k to 480k instructions, against ~4.3M for an update), and each
// interrupt is one control step of OnboardControl on a made-up observation (a hash of the step
// number), with episodes of varying length, terminal steps, and now and then a few evaluation
// steps between two training steps. The main loop is the free-mode learner: it takes
// transitions out of the SPSC queue into the compact replay and updates back to back.
//
// Checked, for every transition the learner takes: it was sent and not yet taken (never taken
// twice, never one the queue dropped, never overwritten while it is read: the learner lingers
// over each one), it comes after the previous one, and each field is the
// value the interrupt used: observation and next observation (step k and k + 1), reward and
// flags of step k + 1, the action the interrupt executed and the oracle's action (a second
// oracle fed the same observations); and the replay holds exactly it. At the end: every
// transition formed was taken or counted dropped (and some were dropped: bursts of short
// periods overflow the queue), the counts of both sides agree, updates ran while preempted
// hundreds of times, every parameter pick-up verified its checksum and versions only grew, and
// nothing touched the heap. Exit 0 on success; each failed check has its own code (printed).
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "board.hpp"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"
#include "sitl_image.hpp"

namespace {

namespace board = ccge_fw::board;
using namespace ccge_fw::sitl_image;
using Transition = Control::Transition;

constexpr std::uint32_t kSteps = 2500;  // timer interrupts (messages to the control side)
constexpr std::uint32_t kNoStep = 0xFFFFFFFFu;

enum class Status : std::uint8_t { None = 0, Sent, Dropped, Taken };

struct StepLog {
  std::array<float, kAct> action{}, oracle_action{};
  float reward = 0;
  bool terminated = false, truncated = false, episode_start = false;
  std::atomic<Status> status{Status::None};  // of the transition from this step's action
};

__attribute__((section(".learner"))) Placed<Learning> g_learning;
__attribute__((section(".shared"))) Placed<Queue> g_queue;
__attribute__((section(".shared"))) Placed<ParamSnapshot> g_snapshot;
__attribute__((section(".shared"))) float g_initial_params[Learner::kRolloutParams];
__attribute__((section(".shared"))) Placed<StepLog> g_log_storage[kSteps + 1];
__attribute__((section(".control"))) Placed<Oracle> g_oracle;
__attribute__((section(".control"))) Placed<Oracle> g_shadow_oracle;
__attribute__((section(".control"))) Placed<Control> g_control;

StepLog& log_of(std::uint32_t k) { return *g_log_storage[k]; }

// --- the synthetic environment ------------------------------------------------------------------

std::uint32_t mix(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7FEB352Du;
  x ^= x >> 15;
  x *= 0x846CA68Bu;
  x ^= x >> 16;
  return x;
}
float unit(std::uint32_t h) { return static_cast<float>(h >> 8) * (2.0f / 16777216.0f) - 1.0f; }
float observation_value(std::uint32_t k, int i) {
  return unit(mix(k * 64u + static_cast<std::uint32_t>(i) + 0x1234u));
}
void observation(std::uint32_t k, float* out) {
  for (int i = 0; i < kObs; ++i) out[i] = observation_value(k, i);
}
float reward_of(std::uint32_t k) { return 10.0f * unit(mix(k ^ 0xABCDEFu)); }

// Interrupt's own.
std::uint32_t g_step = 0;          // next training step number
std::uint32_t g_episode_left = 0;  // actions left in the episode (0: the next is its start)
std::uint32_t g_episode = 0;
bool g_ending = false;  // the next step ends the episode
std::uint32_t g_messages = 0, g_eval_messages = 0;
std::uint32_t g_period_state = 12345;
std::uint32_t g_last_version = 0;
std::uint32_t g_failures_isr = 0;
std::atomic<bool> g_in_update{false};
std::atomic<std::uint32_t> g_preempted_updates{0};
std::atomic<bool> g_done{false};

void fail_isr(const char* what) {
  if (g_failures_isr++ == 0) {
    ccge_fw_write("fw_sitl_handover: control side: ");
    ccge_fw_write(what);
    ccge_fw_write("\n");
  }
}

void eval_steps(std::uint32_t n) {
  float obs[kObs];
  ccge::rl::OnboardStep e;
  e.evaluate = true;
  e.step = kNoStep;
  for (std::uint32_t j = 0; j < n; ++j) {
    observation(0x40000000u + g_eval_messages++, obs);
    e.episode_start = j == 0;
    e.observation = obs;
    const auto out = g_control->step(e);
    if (!out.acted || out.transition_sent || out.transition_dropped)
      fail_isr("an evaluation step formed a transition");
  }
}

void control_step() {
  if (g_in_update.load(std::memory_order_relaxed))
    g_preempted_updates.store(g_preempted_updates.load(std::memory_order_relaxed) + 1,
                              std::memory_order_relaxed);
  const std::uint32_t k = g_step++;
  float obs[kObs];
  observation(k, obs);
  StepLog& log = log_of(k);
  ccge::rl::OnboardStep s;
  s.step = k;
  s.observation = obs;
  if (g_episode_left == 0 && !g_ending) {
    s.episode_start = true;
    g_episode_left = 3 + mix(g_episode++ * 7919u) % 60u;
    g_shadow_oracle->reset();
  } else {
    s.reward = reward_of(k);
    if (g_ending) {
      s.terminated = (mix(k) & 1u) != 0;
      s.truncated = !s.terminated;
      g_ending = false;
    }
  }
  log.reward = s.reward;
  log.terminated = s.terminated;
  log.truncated = s.truncated;
  log.episode_start = s.episode_start;
  const auto out = g_control->step(s);
  if (k > 0 && !s.episode_start) {
    // This step completed the transition of step k - 1's action (if that step acted).
    StepLog& prev = log_of(k - 1);
    if (out.transition_sent) prev.status.store(Status::Sent, std::memory_order_relaxed);
    if (out.transition_dropped) prev.status.store(Status::Dropped, std::memory_order_relaxed);
  }
  const bool ends = s.terminated || s.truncated;
  if (out.acted == ends) fail_isr("acted on a terminal step, or not on a live one");
  if (out.acted) {
    log.action = out.action;
    log.oracle_action = g_shadow_oracle->step(obs);
    if (--g_episode_left == 0) g_ending = true;
  }
  const std::uint32_t version = static_cast<std::uint32_t>(g_control->counts().params_version);
  if (version < g_last_version) fail_isr("the parameters went back to an older version");
  g_last_version = version;
  ++g_messages;
  if (mix(k ^ 0x5555u) % 17u == 0u) eval_steps(1 + mix(k) % 4u);
}

}  // namespace

extern "C" void handover_timer_handler() {
  board::kTimer0.clear_interrupt();
  if (g_done.load(std::memory_order_relaxed)) return;
  control_step();
  // Odd periods from 1,001 to 12,001 ticks (40k to 480k instructions), in bursts of short
  // ones now and then so that the queue overflows.
  g_period_state = mix(g_period_state + 1u);
  const bool burst = (g_period_state >> 28) == 0u;
  const std::uint32_t period =
      (burst ? 1001u + g_period_state % 2000u : 1001u + g_period_state % 11000u) | 1u;
  board::kTimer0.set_reload(period);
  if (g_step >= kSteps) {
    board::kTimer0.stop();
    g_done.store(true, std::memory_order_release);
  }
}

namespace {

int g_failure_code = 0;
void fail(int code, const char* what) {
  if (g_failure_code == 0) g_failure_code = code;
  ccge_fw_write("fw_sitl_handover: FAILED ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(code));
  ccge_fw_write(": ");
  ccge_fw_write(what);
  ccge_fw_write("\n");
}

std::uint32_t g_last_taken = kNoStep;
std::uint32_t g_taken = 0;
Transition g_copy;

bool same_floats(const float* a, const float* b, int n) {
  return std::memcmp(a, b, sizeof(float) * static_cast<std::size_t>(n)) == 0;
}

// Called with the transition in its queue slot, before it is stored: it lingers there for a
// varying while (up to ~20k instructions), so that control steps land in the middle of the
// read, then checks that the slot did not change under it, then checks the values.
void inspect(const Transition& t) {
  g_copy = t;
  ++g_taken;
  for (volatile std::uint32_t spin = mix(g_taken) % 5000u; spin > 0;) spin = spin - 1;
  if (std::memcmp(&g_copy, &t, sizeof t) != 0) fail(21, "a transition overwritten while taken");
  if (t.step >= kSteps) {
    fail(10, "a transition with a step number never used");
    return;
  }
  StepLog& log = log_of(t.step);
  const Status was = log.status.exchange(Status::Taken, std::memory_order_relaxed);
  if (was == Status::Taken) fail(11, "a transition taken twice");
  if (was == Status::Dropped) fail(12, "a transition counted dropped arrived");
  if (was == Status::None) fail(13, "a transition arrived that was never sent");
  if (g_last_taken != kNoStep && t.step <= g_last_taken) fail(14, "transitions out of order");
  g_last_taken = t.step;
  float obs[kObs], next[kObs];
  observation(t.step, obs);
  observation(t.step + 1, next);
  const StepLog& after = log_of(t.step + 1);
  if (!same_floats(t.observation.data(), obs, kObs)) fail(15, "a torn observation");
  if (!same_floats(t.next_observation.data(), next, kObs)) fail(16, "a torn next observation");
  if (!same_floats(t.action.data(), log.action.data(), kAct)) fail(17, "a torn action");
  if (!same_floats(t.oracle_action.data(), log.oracle_action.data(), kAct))
    fail(18, "a torn oracle action");
  if (t.reward != after.reward || t.terminated != after.terminated ||
      t.truncated != after.truncated)
    fail(19, "a torn reward or flags");
}

void take_and_check() {
  while (g_learning->take_one(inspect)) {
    const auto& r = g_learning->replay();
    const auto stored = r.at(r.size() - 1);
    if (!same_floats(stored.observation.data(), g_copy.observation.data(), kObs) ||
        !same_floats(stored.next_observation.data(), g_copy.next_observation.data(), kObs) ||
        stored.action != g_copy.action || stored.oracle_action != g_copy.oracle_action ||
        stored.reward != g_copy.reward || stored.terminated != g_copy.terminated ||
        stored.truncated != g_copy.truncated)
      fail(20, "the replay does not hold the transition taken");
  }
}

}  // namespace

int main() {
  const std::uint32_t heap_before = ccge_fw_heap_requests();
  g_queue.make();
  g_snapshot.make();
  g_oracle.make(make_oracle());
  g_shadow_oracle.make(make_oracle());
  g_control.make(*g_oracle, *g_queue, *g_snapshot);
  g_learning.make(*g_queue, *g_snapshot);
  for (auto& l : g_log_storage) l.make();

  ccge::rl::LearnerConfig lc;
  lc.seed = 7;
  ccge::rl::TrainingConfig tc;
  tc.learning_starts = 64;
  tc.random_steps = 20;
  tc.sample_seed = 8;
  g_learning->reset(lc, tc);
  g_learning->learner().export_rollout_parameters(g_initial_params);
  g_control->reset(lc, tc, 9, g_initial_params);

  board::install_vector_table();
  board::set_handler(board::kTimer0Irq, handover_timer_handler);
  board::set_priority(board::kTimer0Irq, 0x40);
  board::kTimer0.start(3001);
  board::enable_irq(board::kTimer0Irq);

  std::uint32_t updates = 0;
  while (!g_done.load(std::memory_order_acquire)) {
    take_and_check();
    if (g_learning->ready()) {
      g_in_update.store(true, std::memory_order_relaxed);
      g_learning->update_once();
      g_in_update.store(false, std::memory_order_relaxed);
      ++updates;
    }
  }
  board::disable_irq(board::kTimer0Irq);
  take_and_check();

  // Every transition formed was taken or counted dropped; the counts agree.
  std::uint32_t taken = 0, dropped = 0;
  for (std::uint32_t k = 0; k < kSteps; ++k) {
    const Status s = log_of(k).status.load();
    if (s == Status::Sent) fail(30, "a transition sent was never taken");
    taken += s == Status::Taken ? 1u : 0u;
    dropped += s == Status::Dropped ? 1u : 0u;
  }
  const auto& cc = g_control->counts();
  const auto lc2 = g_learning->counts();
  if (taken != cc.transitions_sent || taken != g_taken || taken != lc2.transitions)
    fail(31, "transitions taken, sent and stored differ");
  if (dropped != cc.transitions_dropped || dropped != g_queue->drops())
    fail(32, "transitions dropped and counted differ");
  if (dropped == 0) fail(33, "no transition was dropped: the bursts did not overflow the queue");
  if (g_failures_isr != 0) fail(34, "the control side saw a failure (printed above)");
  if (cc.corrupt_pickups != 0) fail(35, "a parameter publication failed its checksum");
  if (cc.pickups < 20) fail(36, "too few parameter pick-ups");
  if (g_preempted_updates.load() < 300) fail(37, "too few control steps preempted an update");
  if (updates < 50 || lc2.updates != updates) fail(38, "too few updates");
  const auto& ls = g_learning->learner().stats();
  if (ls.rejected_critic_steps + ls.rejected_actor_steps + ls.rejected_alpha_steps != 0 ||
      !std::isfinite(ls.critic_loss) || !std::isfinite(ls.actor_loss))
    fail(39, "the learner's statistics are not clean");
  if (cc.eval_steps == 0 || cc.discontinuities != 0) fail(40, "evaluation steps or continuity");
  if (ccge_fw_heap_requests() != heap_before) fail(41, "the heap was asked for memory");

  ccge_fw_write("fw_sitl_handover: ");
  ccge_fw_write_u32(g_messages);
  ccge_fw_write(" control steps (+");
  ccge_fw_write_u32(g_eval_messages);
  ccge_fw_write(" evaluation), ");
  ccge_fw_write_u32(taken);
  ccge_fw_write(" transitions taken whole, ");
  ccge_fw_write_u32(dropped);
  ccge_fw_write(" dropped and counted, ");
  ccge_fw_write_u32(updates);
  ccge_fw_write(" updates preempted ");
  ccge_fw_write_u32(g_preempted_updates.load());
  ccge_fw_write(" times, ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(cc.pickups));
  ccge_fw_write(" pick-ups: ");
  ccge_fw_write(g_failure_code == 0 ? "ok\n" : "FAILED\n");
  return g_failure_code;
}
