// `ccge fly`: flies the PID oracle on a task and writes the trajectory as CSV.
#pragma once

#include <cstdint>
#include <string>

#include "ccge_sim/quadx.hpp"

namespace ccge::host {

struct FlyOptions {
  std::string task = "waypoints";  // waypoints | hover
  std::uint64_t seed = 1;
  int episodes = 1;
  std::string out = "ccge-fly";  // directory: trajectory.csv, targets.csv
  sim::QuadXShift shift{};       // distribution shifts (docs/sim.md), all off by default
};

int run_fly(const FlyOptions& options);

}  // namespace ccge::host
