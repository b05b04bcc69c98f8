// SIGINT and SIGTERM (what a terminal, Slurm and systemd send) for a training run: the first
// asks the run to stop at the next episode end, with a final checkpoint; a second ends the
// process at once, after removing the temporary file being written (file_io.hpp), so neither
// leaves a temporary file or a half-written one behind.
#pragma once

#include <csignal>

namespace ccge::host {

// Installs the handlers (idempotent).
void install_stop_signals() noexcept;
// The first stop signal received (SIGINT or SIGTERM), or 0.
int stop_signal() noexcept;

}  // namespace ccge::host
