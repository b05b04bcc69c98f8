// The host runtime's thread placement and pacing (platform/host/include/ccge_host/runtime.hpp):
// pinning to an allowed core works and a missing core is refused; a SCHED_FIFO request is
// either granted or refused cleanly (the thread unchanged); the pacer keeps absolute deadlines
// and counts a missed one. Timing assertions are one-sided or generous: the machine is shared.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "ccge_host/runtime.hpp"

namespace {

int first_allowed_core() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return -1;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) return c;
  return -1;
}

TEST(HostRuntime, PinsToAnAllowedCoreAndRefusesAMissingOne) {
  EXPECT_GE(ccge::host::usable_cores(), 1);
  const int core = first_allowed_core();
  ASSERT_GE(core, 0);
  int ok = -1, missing = -1, on = -1;
  std::thread t([&] {
    ok = ccge::host::pin_current_thread(core);
    on = sched_getcpu();
    missing = ccge::host::pin_current_thread(100000);
  });
  t.join();
  EXPECT_EQ(ok, 0);
  EXPECT_EQ(on, core);
  EXPECT_EQ(missing, EINVAL);
}

TEST(HostRuntime, RealtimeIsGrantedOrRefusedCleanly) {
  int result = -1, policy_after = -1;
  std::thread t([&] {
    result = ccge::host::make_current_thread_realtime(1);
    sched_param p{};
    pthread_getschedparam(pthread_self(), &policy_after, &p);
  });
  t.join();
  if (result == 0) {
    EXPECT_EQ(policy_after, SCHED_FIFO);
  } else {
    EXPECT_EQ(result, EPERM);
    EXPECT_EQ(policy_after, SCHED_OTHER);
  }
}

TEST(HostRuntime, DescribeSaysWhatHappened) {
  ccge::host::ThreadSetup s;
  s.core = 1;
  s.pin_error = EINVAL;
  s.priority = 80;
  s.realtime_error = EPERM;
  char buf[256];
  const std::string d = ccge::host::describe(s, buf, sizeof buf);
  EXPECT_NE(d.find("core 1 (not pinned"), std::string::npos) << d;
  EXPECT_NE(d.find("SCHED_FIFO refused"), std::string::npos) << d;
  s.pinned = true;
  s.pin_error = 0;
  s.realtime = true;
  s.realtime_error = 0;
  EXPECT_STREQ(ccge::host::describe(s, buf, sizeof buf), "core 1 (pinned), SCHED_FIFO 80");
}

TEST(HostRuntime, MonotonicClockAdvances) {
  const std::int64_t a = ccge::host::monotonic_ns();
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const std::int64_t b = ccge::host::monotonic_ns();
  EXPECT_GE(b - a, 2000000);
}

TEST(Pacer, KeepsAbsoluteDeadlines) {
  constexpr std::int64_t kPeriod = 1000000;  // 1 kHz
  ccge::host::Pacer pacer(kPeriod);
  const std::int64_t t0 = ccge::host::monotonic_ns();
  pacer.start();
  for (int k = 0; k < 20; ++k) pacer.wait();
  const std::int64_t elapsed = ccge::host::monotonic_ns() - t0;
  EXPECT_EQ(pacer.waits(), 20u);
  EXPECT_GE(elapsed, 20 * kPeriod);              // never early
  EXPECT_LT(elapsed, 20 * kPeriod + 500000000);  // and no drift worth the name
}

TEST(Pacer, CountsAMissAndSkipsThePassedDeadlines) {
  constexpr std::int64_t kPeriod = 1000000;
  ccge::host::Pacer pacer(kPeriod);
  pacer.start();
  std::this_thread::sleep_for(std::chrono::microseconds(5500));  // overrun 5 deadlines
  EXPECT_FALSE(pacer.wait());
  EXPECT_EQ(pacer.misses(), 1u);
  EXPECT_GE(pacer.skipped_periods(), 4u);
  EXPECT_GE(pacer.worst_lateness_ns(), 4500000);
}

}  // namespace
