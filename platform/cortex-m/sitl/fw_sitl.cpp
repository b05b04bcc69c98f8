// fw_sitl: the flight controller that learns, in the loop with a simulator on the host.
//
// No vehicle model on the target: each control step the host sends the observation, the
// reward and the episode flags over UART0 (ccge/link/sitl_protocol.hpp, in the frames of
// ccge/link/frame.hpp) and the target answers with the action. The target runs, from core/
// unchanged: the task's PID oracle (QuadX-Hover or -Waypoints), the CCGE decision and the
// policy's sample (RolloutPolicy), the compact replay ring, SAC/CCGE updates with explicit
// uncertainty (Learner), and the deterministic policy for evaluation steps.
//
// Scheduling (docs/firmware.md, "Learning on the target"):
//   link level (priority 0x40): UART0 receive (IRQ 0), the link service (IRQ 31, pended by
//     the main loop), timer 0 (IRQ 8, 10 ms: time, idle-line flush, host-gone watchdog).
//     The control step runs here, in the receive interrupt that completes a Step frame:
//     pick-up of the newest parameters, the transition's hand-over into the SPSC queue,
//     oracle, policy, CCGE decision, and the Action reply. Every frame the target sends is
//     sent at this level (the main loop asks the link service), so frames never interleave.
//   main loop (thread mode): the learner: transitions out of the queue into the replay,
//     updates, publication into the snapshot. Preempted by the link level; never waited for.
//   SysTick (priority 0): the instruction counter's wraps (instr_count.c).
// Locked mode: the host sends the next training step only after LearnerDone (the step's
// transition stored and its updates run), so the schedule is fixed and runs reproduce.
// Free mode: the main loop updates whenever the replay is ready; the host never waits.
//
// Exit codes (semihosting): 0 after Bye with no heap request; 20 when no frame has come for
// the Hello's host_timeout_ms (10 s before a Hello); 21 at Bye when the heap was asked for
// memory; faults as startup.c (100-107).
#include <atomic>
#include <cstdint>
#include <cstring>

#include "board.hpp"
#include "ccge/link/sitl_protocol.hpp"
#include "ccge/nn/serialize.hpp"
#include "ccge_fw/instr_count.h"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"
#include "sitl_image.hpp"

#ifndef CCGE_SITL_CPU
#define CCGE_SITL_CPU 0
#endif

extern "C" {
extern const char __learner_region_bytes[];
}

namespace {

namespace sitl = ccge::link::sitl;
namespace board = ccge_fw::board;
using namespace ccge_fw::sitl_image;
using sitl::MessageType;

enum ExitCode : int { kExitOk = 0, kExitHostGone = 20, kExitHeap = 21 };

constexpr int kLinkServiceIrq = 31;
constexpr std::uint8_t kLinkPriority = 0x40;
constexpr std::uint32_t kTickTicks = board::kPeripheralHz / 100u;  // 10 ms
constexpr std::uint32_t kTickMs = 10;
constexpr std::uint32_t kDefaultTimeoutMs = 10000;

using Actor = Learner::Actor;
constexpr std::size_t kBlobBytes = ccge::nn::serialized_size<Actor>();

// --- objects, by region (sitl.ld) -----------------------------------------------------------

__attribute__((section(".learner"))) Placed<Learning> g_learning;
__attribute__((section(".shared"))) Placed<Queue> g_queue;
__attribute__((section(".shared"))) Placed<ParamSnapshot> g_snapshot;
__attribute__((section(".shared"))) float g_initial_params[Learner::kRolloutParams];
__attribute__((section(".shared"))) std::uint8_t g_blob[kBlobBytes];
__attribute__((section(".control"))) Placed<Oracle> g_oracle;
__attribute__((section(".control"))) Placed<Control> g_control;
__attribute__((section(".control"))) Placed<sitl::Decoder> g_decoder;
__attribute__((section(".control"))) std::uint8_t g_tx[sitl::kMaxFrame];

// --- state between the link level and the main loop -----------------------------------------

enum class Phase : std::uint8_t {
  WaitingForHello,
  Configuring,  // the main loop builds the learner; steps are refused
  Running,
  Finishing,  // the main loop stops learning after its current update
  Finished,   // the control side holds the final parameters; evaluation steps only
};
std::atomic<Phase> g_phase{Phase::WaitingForHello};
sitl::Hello g_hello;              // written at the link level before Configuring
std::atomic<bool> g_hold{false};  // evaluation steps under way: the free learner holds
// Main loop -> link service.
std::atomic<bool> g_send_hello_ack{false};
std::atomic<bool> g_send_finished{false};
std::atomic<std::uint32_t> g_done_transitions{0};  // locked: taken and learned from
// Instruction counts. The counter (SysTick) is shared: a control step that runs while the main
// loop measures an update spoils that measurement, and says so.
std::atomic<bool> g_update_measurement_spoiled{false};

// Link level's own.
ccge::link::FrameSender g_sender(sitl::kVersion);
std::uint32_t g_frames_sent = 0, g_refused = 0;
std::uint32_t g_ticks = 0, g_ticks_since_frame = 0, g_rx_bytes_at_tick = 0, g_rx_bytes = 0;
std::uint32_t g_timeout_ticks = kDefaultTimeoutMs / kTickMs;
std::uint64_t g_session_start_ns = 0;
std::uint32_t g_reported_done = 0;
struct ControlTiming {
  std::uint32_t last = 0, max = 0, pickup_max = 0;
  std::uint64_t total = 0, pickup_total = 0;
} g_control_timing;

// Main loop's own (read by Stats: each a 32-bit word).
std::atomic<std::uint32_t> g_update_last{0}, g_update_max{0}, g_updates_measured{0};
std::atomic<std::uint32_t> g_update_total_lo{0}, g_update_total_hi{0};

std::uint64_t emulated_ns() {
  const std::uint32_t into = kTickTicks - board::kTimer0.value();
  return (static_cast<std::uint64_t>(g_ticks) * kTickTicks + into) * board::kInstructionsPerTick;
}

// --- sending (link level only) -------------------------------------------------------------

void send(std::size_t n) {
  if (n == 0) return;
  board::kUart0.write(g_tx, n);
  ++g_frames_sent;
}
void send_error(sitl::ErrorCode code, std::uint8_t type, const char* text) {
  ++g_refused;
  send(sitl::encode_error(g_sender, code, type, text, g_tx, sizeof g_tx));
}
void send_hello_ack(sitl::HelloStatus status) {
  sitl::HelloAck a;
  a.status = static_cast<std::uint8_t>(status);
  a.cpu = CCGE_SITL_CPU;
  a.observation_size = kObs;
  a.action_size = kAct;
  a.hidden = kHidden;
  a.batch = kBatch;
  a.critics = kCritics;
  a.replay_slots = kReplaySlots;
  a.learner_bytes = sizeof(Learning);
  a.learner_region_bytes =
      static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__learner_region_bytes));
  a.policy_blob_bytes = kBlobBytes;
  send(sitl::encode_message(g_sender, MessageType::HelloAck, a, g_tx, sizeof g_tx));
}
void send_learner_done() {
  const ccge::rl::OnboardLearningCounts c = g_learning->counts();
  send(sitl::encode_message(g_sender, MessageType::LearnerDone,
                            sitl::LearnerDone{c.transitions, c.updates, c.version}, g_tx,
                            sizeof g_tx));
}
void send_finished() {
  const ccge::rl::OnboardLearningCounts c = g_learning->counts();
  g_control->pick_up();
  send(sitl::encode_message(
      g_sender, MessageType::Finished,
      sitl::Finished{c.transitions, c.updates,
                     static_cast<std::uint32_t>(g_control->counts().params_version)},
      g_tx, sizeof g_tx));
}

sitl::Stats collect_stats() {
  sitl::Stats s;
  const ccge::rl::OnboardControlCounts& cc = g_control->counts();
  const ccge::rl::RolloutCounts& pc = g_control->policy_counts();
  const ccge::rl::OnboardLearningCounts lc = g_learning->counts();
  const ccge::rl::LearnerStats& ls = g_learning->learner().stats();
  s.steps = static_cast<std::uint32_t>(cc.steps);
  s.training_steps = static_cast<std::uint32_t>(cc.training_steps);
  s.eval_steps = static_cast<std::uint32_t>(cc.eval_steps);
  s.transitions_sent = static_cast<std::uint32_t>(cc.transitions_sent);
  s.queue_drops = static_cast<std::uint32_t>(cc.transitions_dropped);
  s.discontinuities = static_cast<std::uint32_t>(cc.discontinuities);
  s.transitions_stored = lc.transitions;
  s.rejected_transitions = static_cast<std::uint32_t>(g_learning->replay().rejected());
  s.replay_size = static_cast<std::uint32_t>(g_learning->replay().size());
  s.updates = lc.updates;
  s.publications = lc.publications;
  s.pickups = static_cast<std::uint32_t>(cc.pickups);
  s.corrupt_pickups = static_cast<std::uint32_t>(cc.corrupt_pickups);
  s.decisions = static_cast<std::uint32_t>(pc.decisions);
  s.oracle_decisions = static_cast<std::uint32_t>(pc.oracle_decisions);
  s.rejected_observations = static_cast<std::uint32_t>(pc.rejected_observations);
  s.rejected_critic_steps = static_cast<std::uint32_t>(ls.rejected_critic_steps);
  s.rejected_actor_steps = static_cast<std::uint32_t>(ls.rejected_actor_steps);
  s.rejected_alpha_steps = static_cast<std::uint32_t>(ls.rejected_alpha_steps);
  s.heap_requests = ccge_fw_heap_requests();
  s.set_link_counts(g_decoder->counts());
  s.refused_messages = g_refused;
  s.frames_sent = g_frames_sent;
  s.control_instructions_last = g_control_timing.last;
  s.control_instructions_max = g_control_timing.max;
  s.control_instructions_total = g_control_timing.total;
  s.pickup_instructions_max = g_control_timing.pickup_max;
  s.pickup_instructions_total = g_control_timing.pickup_total;
  s.update_instructions_last = g_update_last.load();
  s.update_instructions_max = g_update_max.load();
  s.update_instructions_total =
      (static_cast<std::uint64_t>(g_update_total_hi.load()) << 32) | g_update_total_lo.load();
  s.updates_measured = g_updates_measured.load();
  s.emulated_ns = emulated_ns() - g_session_start_ns;
  s.stack_bytes_used = board::stack_bytes_used();
  s.stack_bytes = board::stack_bytes();
  s.critic_loss = ls.critic_loss;
  s.uncertainty_loss = ls.uncertainty_loss;
  s.actor_loss = ls.actor_loss;
  s.alpha = ls.alpha;
  s.entropy = ls.entropy;
  s.mean_q = ls.mean_q;
  s.mean_uncertainty = ls.mean_uncertainty;
  s.supervised_fraction = ls.supervised_fraction;
  return s;
}

// --- messages (link level) -----------------------------------------------------------------

sitl::HelloStatus check_hello(const sitl::Hello& h) {
  const sitl::HelloHead& m = h.head;
  if (g_phase.load() != Phase::WaitingForHello) return sitl::HelloStatus::AlreadyRunning;
  if (m.observation_size != kObs || m.action_size != kAct || m.hidden != kHidden ||
      m.batch != kBatch || m.critics != kCritics)
    return sitl::HelloStatus::SizeMismatch;
  if (m.replay_capacity > static_cast<std::uint32_t>(kReplaySlots - 1))
    return sitl::HelloStatus::ReplayTooSmall;
  if (m.task != static_cast<std::uint8_t>(sitl::Task::Hover) &&
      m.task != static_cast<std::uint8_t>(sitl::Task::Waypoints))
    return sitl::HelloStatus::TaskMismatch;
  if (m.mode > static_cast<std::uint8_t>(sitl::LearnerMode::Free))
    return sitl::HelloStatus::BadMode;
  if (h.learner.error() != nullptr) return sitl::HelloStatus::BadLearnerConfig;
  if (h.training.error() != nullptr) return sitl::HelloStatus::BadTrainingConfig;
  return sitl::HelloStatus::Ok;
}

void on_hello(const ccge::link::FrameView& f) {
  sitl::Hello h;
  if (!sitl::decode_hello(f, h)) {
    send_error(sitl::ErrorCode::BadPayload, f.type, "Hello: a flag or choice out of range");
    return;
  }
  g_sender.restart();
  const sitl::HelloStatus status = check_hello(h);
  if (status != sitl::HelloStatus::Ok) {
    send_hello_ack(status);
    const char* field = status == sitl::HelloStatus::BadLearnerConfig    ? h.learner.error()
                        : status == sitl::HelloStatus::BadTrainingConfig ? h.training.error()
                                                                         : nullptr;
    send_error(sitl::ErrorCode::BadPayload, f.type,
               field != nullptr ? field : sitl::hello_status_name(status));
    return;
  }
  g_hello = h;
  g_timeout_ticks = (h.head.host_timeout_ms + kTickMs - 1) / kTickMs;
  g_phase.store(Phase::Configuring);  // the main loop builds the learner, then HelloAck
}

void on_step(const ccge::link::FrameView& f) {
  const Phase phase = g_phase.load();
  sitl::StepHead head;
  float obs[kObs];
  if (!sitl::decode_with_floats(f, head, obs, kObs) || (head.flags & ~sitl::kStepFlagsMask) != 0) {
    send_error(sitl::ErrorCode::BadPayload, f.type, "Step: not this image's observation size");
    return;
  }
  const bool evaluate = (head.flags & sitl::kEvaluate) != 0;
  if (phase != Phase::Running && !(evaluate && phase == Phase::Finished)) {
    send_error(phase == Phase::Finished || phase == Phase::Finishing
                   ? sitl::ErrorCode::Busy
                   : sitl::ErrorCode::NotConfigured,
               f.type, "Step: no session learning (Hello first; after Finish evaluation only)");
    return;
  }
  g_hold.store(evaluate);
  g_update_measurement_spoiled.store(true);
  // The step boundary (the pick-up of the newest parameters, which step() would otherwise do
  // first) and the control path, timed apart.
  ccge_fw_count_start();
  g_control->pick_up();
  const std::uint32_t pickup = ccge_fw_count_stop();
  ccge_fw_count_start();
  ccge::rl::OnboardStep s;
  s.step = head.step;
  s.episode_start = (head.flags & sitl::kEpisodeStart) != 0;
  s.terminated = (head.flags & sitl::kTerminated) != 0;
  s.truncated = (head.flags & sitl::kTruncated) != 0;
  s.evaluate = evaluate;
  s.reward = head.reward;
  s.observation = obs;
  const Control::Action out = g_control->step(s);
  const std::uint32_t instructions = ccge_fw_count_stop();

  g_control_timing.last = instructions;
  if (instructions > g_control_timing.max) g_control_timing.max = instructions;
  g_control_timing.total += instructions;
  if (pickup > g_control_timing.pickup_max) g_control_timing.pickup_max = pickup;
  g_control_timing.pickup_total += pickup;
  const ccge::rl::OnboardControlCounts& c = g_control->counts();
  sitl::ActionHead a;
  a.step = head.step;
  a.flags = static_cast<std::uint8_t>((out.acted ? 0 : sitl::kNoAction) |
                                      (out.followed_oracle ? sitl::kOracleExecuted : 0) |
                                      (out.rejected_observation ? sitl::kRejectedObservation : 0) |
                                      (out.random ? sitl::kRandomAction : 0));
  a.control_instructions = instructions;
  a.pickup_instructions = pickup;
  a.transitions_sent = static_cast<std::uint32_t>(c.transitions_sent);
  a.queue_drops = static_cast<std::uint32_t>(c.transitions_dropped);
  a.params_version = static_cast<std::uint32_t>(c.params_version);
  send(sitl::encode_with_floats(g_sender, MessageType::Action, a, out.action.data(), kAct, g_tx,
                                sizeof g_tx));
}

void on_policy_request(const ccge::link::FrameView& f) {
  if (g_phase.load() != Phase::Finished) {
    send_error(sitl::ErrorCode::Busy, f.type, "PolicyRequest: send Finish first");
    return;
  }
  g_control->pick_up();
  const std::size_t n = ccge::nn::save(g_control->policy().actor(), g_blob, sizeof g_blob);
  const std::uint32_t crc = ccge::crc32(g_blob, n);
  for (std::size_t at = 0; at < n; at += sitl::kMaxChunkData) {
    const std::size_t len = n - at < sitl::kMaxChunkData ? n - at : sitl::kMaxChunkData;
    const sitl::PolicyChunkHead head{static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(at),
                                     crc};
    send(sitl::encode_policy_chunk(g_sender, head, g_blob + at, len, g_tx, sizeof g_tx));
  }
}

[[noreturn]] void on_bye() {
  const std::uint32_t heap = ccge_fw_heap_requests();
  const int code = heap == 0 ? kExitOk : kExitHeap;
  send(sitl::encode_message(g_sender, MessageType::ByeAck,
                            sitl::ByeAck{heap, static_cast<std::uint8_t>(code)}, g_tx,
                            sizeof g_tx));
  if (code == kExitHeap) {
    ccge_fw_write("fw_sitl: heap requests during the run: ");
    ccge_fw_write_u32(heap);
    ccge_fw_write("\n");
  }
  ccge_fw_exit(code);
}

void handle(const ccge::link::FrameView& f) {
  g_ticks_since_frame = 0;
  switch (static_cast<MessageType>(f.type)) {
    case MessageType::Hello: on_hello(f); return;
    case MessageType::Step: on_step(f); return;
    case MessageType::StatsRequest: {
      if (g_phase.load() == Phase::WaitingForHello || g_phase.load() == Phase::Configuring) {
        send_error(sitl::ErrorCode::NotConfigured, f.type, "StatsRequest: Hello first");
        return;
      }
      const sitl::Stats s = collect_stats();
      send(sitl::encode_message(g_sender, MessageType::Stats, s, g_tx, sizeof g_tx));
      return;
    }
    case MessageType::Finish: {
      const Phase p = g_phase.load();
      if (p == Phase::Running) {
        g_phase.store(Phase::Finishing);  // the main loop answers (Finished) once stopped
      } else if (p == Phase::Finished) {
        send_finished();
      } else if (p != Phase::Finishing) {
        send_error(sitl::ErrorCode::NotConfigured, f.type, "Finish: no session");
      }
      return;
    }
    case MessageType::PolicyRequest: on_policy_request(f); return;
    case MessageType::Bye: on_bye();
    default: send_error(sitl::ErrorCode::UnexpectedType, f.type, "the target does not take this");
  }
}

}  // namespace

// --- interrupt handlers ----------------------------------------------------------------------

namespace {

// A frame with a valid header that the decoder refused (another protocol version, an unknown
// type, a length outside its type's range, a CRC or sequence failure) is answered with an
// Error that says so, so that the host can name the cause instead of waiting for a reply.
std::uint32_t g_refusals_reported = 0;
void report_refusals() {
  if (g_decoder->refused_with_valid_header() == g_refusals_reported) return;
  g_refusals_reported = g_decoder->refused_with_valid_header();
  char text[sitl::kMaxErrorText];
  sitl::describe_refusal(g_decoder->last_refused(), text, sizeof text);
  send(sitl::encode_error(g_sender, sitl::ErrorCode::RefusedFrame, g_decoder->last_refused().type,
                          text, g_tx, sizeof g_tx));
}

}  // namespace

extern "C" void sitl_uart0_rx_handler() {
  board::kUart0.clear_rx_interrupt();
  while (board::kUart0.rx_full()) {
    ++g_rx_bytes;
    if (g_decoder->feed(board::kUart0.read())) {
      do handle(g_decoder->frame());
      while (g_decoder->next());
    }
    report_refusals();
  }
}

extern "C" void sitl_link_service_handler() {
  if (g_send_hello_ack.exchange(false)) send_hello_ack(sitl::HelloStatus::Ok);
  const std::uint32_t done = g_done_transitions.load();
  if (done != g_reported_done) {
    g_reported_done = done;
    send_learner_done();
  }
  if (g_send_finished.exchange(false)) send_finished();
}

extern "C" void sitl_timer0_handler() {
  board::kTimer0.clear_interrupt();
  ++g_ticks;
  // A line idle for a whole tick with a partial frame held: the rest is not coming.
  if (g_rx_bytes == g_rx_bytes_at_tick && g_decoder->pending_bytes() != 0) {
    if (g_decoder->flush_partial()) {
      do handle(g_decoder->frame());
      while (g_decoder->next());
    }
  }
  report_refusals();
  g_rx_bytes_at_tick = g_rx_bytes;
  if (++g_ticks_since_frame > g_timeout_ticks) {
    ccge_fw_write("fw_sitl: no frame from the host for ");
    ccge_fw_write_u32(g_timeout_ticks * kTickMs);
    ccge_fw_write(" ms: stopping\n");
    ccge_fw_exit(kExitHostGone);
  }
}

// --- main loop: the learner ------------------------------------------------------------------

namespace {

void configure() {
  const sitl::Hello& h = g_hello;
  // The session's task's oracle, in place (the control side holds a reference to it; no
  // control step runs before Running).
  g_oracle.make(make_oracle(static_cast<sitl::Task>(h.head.task)));
  g_learning->reset(h.learner, h.training);
  g_learning->learner().export_rollout_parameters(g_initial_params);
  g_control->reset(h.learner, h.training, h.head.acting_seed, g_initial_params);
  g_done_transitions.store(0);
  __asm__ volatile("cpsid i" ::: "memory");
  g_reported_done = 0;
  g_session_start_ns = emulated_ns();
  __asm__ volatile("cpsie i" ::: "memory");
  g_phase.store(Phase::Running);
  g_send_hello_ack.store(true);
  board::pend_irq(kLinkServiceIrq);
}

void timed_update() {
  g_update_measurement_spoiled.store(false);
  ccge_fw_count_start();
  g_learning->update_once();
  const std::uint32_t n = ccge_fw_count_stop();
  if (g_update_measurement_spoiled.load()) return;
  g_update_last.store(n);
  if (n > g_update_max.load()) g_update_max.store(n);
  const std::uint64_t total =
      ((static_cast<std::uint64_t>(g_update_total_hi.load()) << 32) | g_update_total_lo.load()) + n;
  g_update_total_lo.store(static_cast<std::uint32_t>(total));
  g_update_total_hi.store(static_cast<std::uint32_t>(total >> 32));
  g_updates_measured.store(g_updates_measured.load() + 1);
}

void learn_locked() {
  if (!g_learning->take_one()) {
    board::sleep_unless(
        [] { return !g_queue->empty_approx() || g_phase.load() != Phase::Running; });
    return;
  }
  if (g_learning->ready())
    for (int u = 0; u < g_learning->training().updates_per_step; ++u) timed_update();
  g_done_transitions.store(g_done_transitions.load() + 1);
  board::pend_irq(kLinkServiceIrq);
}

void learn_free() {
  g_learning->drain();
  if (g_learning->ready() && !g_hold.load()) {
    timed_update();
    return;
  }
  board::sleep_unless([] {
    return !g_queue->empty_approx() || g_phase.load() != Phase::Running ||
           (g_learning->ready() && !g_hold.load());
  });
}

}  // namespace

int main() {
  board::paint_stack();
  g_queue.make();
  g_snapshot.make();
  g_oracle.make(make_oracle());
  g_control.make(*g_oracle, *g_queue, *g_snapshot);
  g_decoder.make();
  g_learning.make(*g_queue, *g_snapshot);

  board::install_vector_table();
  board::set_handler(board::kUart0RxIrq, sitl_uart0_rx_handler);
  board::set_handler(kLinkServiceIrq, sitl_link_service_handler);
  board::set_handler(board::kTimer0Irq, sitl_timer0_handler);
  for (int irq : {board::kUart0RxIrq, kLinkServiceIrq, board::kTimer0Irq})
    board::set_priority(irq, kLinkPriority);
  ccge_fw_count_start();  // configures SysTick (and calibrates) before any interrupt can
  (void)ccge_fw_count_stop();
  board::kUart0.start();
  board::kTimer0.start(kTickTicks - 1);
  for (int irq : {board::kUart0RxIrq, kLinkServiceIrq, board::kTimer0Irq}) board::enable_irq(irq);
  ccge_fw_write("fw_sitl: ready on UART0\n");

  for (;;) {
    switch (g_phase.load()) {
      case Phase::WaitingForHello:
      case Phase::Finished:
        board::sleep_unless([p = g_phase.load()] { return g_phase.load() != p; });
        break;
      case Phase::Configuring: configure(); break;
      case Phase::Running:
        if (g_hello.head.mode == static_cast<std::uint8_t>(sitl::LearnerMode::Locked))
          learn_locked();
        else
          learn_free();
        break;
      case Phase::Finishing:
        // Between updates: the last publication holds every update made. What is still queued
        // is stored (not learned from), so that the counts of both sides agree.
        g_learning->drain();
        g_phase.store(Phase::Finished);
        g_send_finished.store(true);
        board::pend_irq(kLinkServiceIrq);
        break;
    }
  }
}
