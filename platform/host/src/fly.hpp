// `ccge fly`: flies the PID oracle on a task and writes the trajectory as CSV.
#pragma once

#include <cstdint>
#include <string>

namespace ccge::host {

struct FlyOptions {
  std::string task = "waypoints";  // waypoints | hover
  std::uint64_t seed = 1;
  int episodes = 1;
  std::string out = "ccge-fly";  // directory: trajectory.csv, targets.csv
};

int run_fly(const FlyOptions& options);

}  // namespace ccge::host
