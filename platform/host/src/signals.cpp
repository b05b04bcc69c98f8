#include "signals.hpp"

#include <unistd.h>

#include "ccge_host/file_io.hpp"

namespace ccge::host {

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void on_stop_signal(int signal) {
  if (g_stop_signal == 0) {
    g_stop_signal = signal;
    return;
  }
  // The second signal: nothing half-written may stay behind. unlink and _exit are
  // async-signal-safe.
  const char* tmp = temporary_being_written();
  if (tmp[0] != '\0') ::unlink(tmp);
  ::_exit(128 + signal);
}

}  // namespace

void install_stop_signals() noexcept {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocked write returns EINTR and is retried
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int stop_signal() noexcept { return g_stop_signal; }

}  // namespace ccge::host
