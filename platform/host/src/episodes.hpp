// Flying controllers on a task's evaluation episodes (evaluation.hpp: the same episodes for
// every run, seed and tool), episode by episode, and the statistics of such flights: what
// `ccge eval` reports and `ccge train` prints at the end of a run.
#pragma once

#include <vector>

#include "run_settings.hpp"
#include "sized_run.hpp"

namespace ccge::host::train {

// One controller's flights, in episode order.
struct Flown {
  std::vector<double> targets, returns, lengths;
  std::vector<int> crashed;  // 1 where the episode terminated (crash or left the dome)
  std::uint64_t rejected_observations = 0;
};

// Evaluation episodes first .. first + count - 1 flown by a saved policy, or by the task's
// oracle (the task must have one: has_oracle()).
Flown fly_policy(TaskId task, SizedPolicy& policy, int first, int count);
Flown fly_oracle(TaskId task, int first, int count);
bool has_oracle(TaskId task);

// Mean and its standard error (sample standard deviation / sqrt(n); 0 for one value).
struct MeanSe {
  double mean = 0.0, se = 0.0;
};
MeanSe mean_se(const std::vector<double>& v);
// a[i] - b[i] over paired episodes.
std::vector<double> paired_differences(const std::vector<double>& a, const std::vector<double>& b);
double crash_rate(const Flown& f);
double mean_length(const Flown& f);

}  // namespace ccge::host::train
