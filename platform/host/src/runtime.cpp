#include "ccge_host/runtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace ccge::host {

int usable_cores() noexcept {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return 1;
  const int n = CPU_COUNT(&set);
  return n > 0 ? n : 1;
}

int pin_current_thread(int core) noexcept {
  if (core < 0 || core >= CPU_SETSIZE) return EINVAL;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(core, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

int make_current_thread_realtime(int priority) noexcept {
  const int lo = sched_get_priority_min(SCHED_FIFO);
  const int hi = sched_get_priority_max(SCHED_FIFO);
  sched_param p{};
  p.sched_priority = priority < lo ? lo : (priority > hi ? hi : priority);
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
}

ThreadSetup setup_current_thread(int core, int priority) noexcept {
  ThreadSetup s;
  s.core = core;
  s.priority = priority;
  if (core >= 0) {
    s.pin_error = pin_current_thread(core);
    s.pinned = s.pin_error == 0;
  }
  if (priority > 0) {
    s.realtime_error = make_current_thread_realtime(priority);
    s.realtime = s.realtime_error == 0;
  }
  return s;
}

const char* describe(const ThreadSetup& s, char* out, int size) noexcept {
  if (out == nullptr || size <= 0) return "";
  char pin[96], sched[128];
  if (s.core < 0)
    std::snprintf(pin, sizeof pin, "any core");
  else if (s.pinned)
    std::snprintf(pin, sizeof pin, "core %d (pinned)", s.core);
  else
    std::snprintf(pin, sizeof pin, "core %d (not pinned: %s)", s.core, std::strerror(s.pin_error));
  if (s.priority <= 0)
    std::snprintf(sched, sizeof sched, "SCHED_OTHER");
  else if (s.realtime)
    std::snprintf(sched, sizeof sched, "SCHED_FIFO %d", s.priority);
  else
    std::snprintf(sched, sizeof sched, "SCHED_OTHER (SCHED_FIFO refused: %s)",
                  std::strerror(s.realtime_error));
  std::snprintf(out, static_cast<std::size_t>(size), "%s, %s", pin, sched);
  return out;
}

int lock_memory() noexcept { return mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno; }

std::int64_t monotonic_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

Pacer::Pacer(std::int64_t period_ns, std::int64_t spin_ns) noexcept
    : period_(period_ns > 0 ? period_ns : 1), spin_(spin_ns > 0 ? spin_ns : 0) {}

void Pacer::start() noexcept { next_ = monotonic_ns() + period_; }

bool Pacer::wait() noexcept {
  ++waits_;
  const std::int64_t now = monotonic_ns();
  if (now > next_) {
    const std::int64_t late = now - next_;
    if (late > worst_lateness_) worst_lateness_ = late;
    ++misses_;
    // Skip the deadlines already passed; the next one is the first still ahead.
    const std::int64_t passed = late / period_ + 1;
    skipped_ += static_cast<std::uint64_t>(passed - 1);
    next_ += passed * period_;
    return false;
  }
  const std::int64_t wake_at = next_ - spin_;
  if (wake_at > now) {
    timespec t{};
    t.tv_sec = static_cast<time_t>(wake_at / 1000000000);
    t.tv_nsec = static_cast<long>(wake_at % 1000000000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) == EINTR) {
    }
  }
  std::int64_t t_now = monotonic_ns();
  while (t_now < next_) t_now = monotonic_ns();  // the spin (none when spin_ is 0)
  const std::int64_t woke = t_now - next_;
  if (woke > worst_wakeup_) worst_wakeup_ = woke;
  next_ += period_;
  return true;
}

}  // namespace ccge::host
