// Host side of the two-core runtime: thread placement, the clock, and the pacer.
//
//   pin_current_thread(core)        affinity to one core (pthread_setaffinity_np)
//   make_current_thread_realtime(p) SCHED_FIFO at priority p where permitted (CAP_SYS_NICE or
//                                   an RLIMIT_RTPRIO allowance), else the thread stays as it
//                                   was and the result says why
//   setup_current_thread(core, p)   both, reported together (describe() for a log line)
//   lock_memory()                   mlockall where permitted (no page faults in the loop)
//   monotonic_ns()                  CLOCK_MONOTONIC in nanoseconds
//   Pacer                           fixed-rate loop with absolute deadlines (clock_nanosleep
//                                   TIMER_ABSTIME on CLOCK_MONOTONIC): no drift, and lateness
//                                   and missed deadlines are counted
//
// Every call here is a system call made at start-up, except monotonic_ns() (vDSO, no system
// call, no allocation) and Pacer::wait() (one clock read and at most one clock_nanosleep).
// Nothing throws; failures come back as errno values.
#pragma once

#include <cstdint>

namespace ccge::host {

// Cores this process may run on (sched_getaffinity), at least 1.
int usable_cores() noexcept;

// 0 on success, else the errno of pthread_setaffinity_np (EINVAL: no such core).
int pin_current_thread(int core) noexcept;

// 0 when the calling thread now runs SCHED_FIFO at priority (clamped to the policy's range),
// else the errno (EPERM: not permitted) and the thread's policy is unchanged.
int make_current_thread_realtime(int priority) noexcept;

struct ThreadSetup {
  int core = -1;      // requested core (-1: not pinned)
  int pin_error = 0;  // errno of the pinning, 0 when pinned
  bool pinned = false;
  int priority = 0;        // requested SCHED_FIFO priority (0: not requested)
  int realtime_error = 0;  // errno of the SCHED_FIFO request, 0 when granted
  bool realtime = false;
};

// Pins to core (when core >= 0) and asks for SCHED_FIFO at priority (when priority > 0),
// falling back cleanly: a refusal leaves the thread as it was and is reported.
ThreadSetup setup_current_thread(int core, int priority) noexcept;

// "core 0 (pinned), SCHED_FIFO 80" / "core 1 (not pinned: Invalid argument), SCHED_OTHER
// (SCHED_FIFO refused: Operation not permitted)". Writes at most size bytes into out.
const char* describe(const ThreadSetup& s, char* out, int size) noexcept;

// 0 when mlockall(MCL_CURRENT | MCL_FUTURE) succeeded, else its errno.
int lock_memory() noexcept;

std::int64_t monotonic_ns() noexcept;

// Fixed-rate pacing on absolute deadlines: deadline k = start + k * period. wait() sleeps until
// the next deadline; a step that overran it is counted as a miss, and the schedule skips the
// deadlines already passed (keeping the phase) rather than bursting to catch up.
//
// spin_ns > 0 sleeps only until spin_ns before the deadline and spins on the clock for the
// rest: the thread is running when the deadline comes instead of waiting to be woken (on a
// virtual machine a halted vCPU can take milliseconds to be scheduled again), at the price of
// a core busy for spin_ns of every period.
class Pacer {
 public:
  explicit Pacer(std::int64_t period_ns, std::int64_t spin_ns = 0) noexcept;

  // Starts the schedule: the first deadline is one period from now.
  void start() noexcept;
  // Sleeps until the next deadline. Returns false, without sleeping, when that deadline has
  // already passed (a miss); the next deadline is then the first one still in the future.
  bool wait() noexcept;

  std::int64_t period_ns() const noexcept { return period_; }
  std::uint64_t waits() const noexcept { return waits_; }
  std::uint64_t misses() const noexcept { return misses_; }  // deadlines overrun
  std::uint64_t skipped_periods() const noexcept { return skipped_; }
  std::int64_t worst_lateness_ns() const noexcept { return worst_lateness_; }  // at wait()
  // Wake-up lateness after the sleep (scheduler/timer jitter), worst seen.
  std::int64_t worst_wakeup_ns() const noexcept { return worst_wakeup_; }

 private:
  std::int64_t period_;
  std::int64_t spin_;
  std::int64_t next_ = 0;
  std::uint64_t waits_ = 0;
  std::uint64_t misses_ = 0;
  std::uint64_t skipped_ = 0;
  std::int64_t worst_lateness_ = 0;
  std::int64_t worst_wakeup_ = 0;
};

}  // namespace ccge::host
