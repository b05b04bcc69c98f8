// `ccge sitl`: training on the learning firmware image under QEMU, in the loop with the host's
// simulator (sitl_run.cpp; docs/firmware.md, "Learning on the flight controller").
#pragma once

namespace CLI {
class App;
}

namespace ccge::host {

// Registers the subcommand (its options live in sitl_run.cpp).
CLI::App* add_sitl_command(CLI::App& app);
// Runs it after parsing; returns the process exit code.
int run_sitl();

}  // namespace ccge::host
